use glam::Vec3;

/// A ray `o + t d` for `t` in `(0, t_max)`. `d` is unit length unless stated otherwise.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    pub o: Vec3,
    pub d: Vec3,
    pub t_max: f32,
}

impl Ray {
    #[inline]
    pub fn new(o: Vec3, d: Vec3, t_max: f32) -> Self {
        Ray { o, d, t_max }
    }

    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.o + self.d * t
    }
}

/// Moves a surface point off its surface along the geometric normal `n`, on the side `n` points to, by a few
/// ULPs of its own magnitude: Wächter and Binder, "A Fast and Robust Method for Avoiding Self-Intersection",
/// Ray Tracing Gems (2019), ch. 6. Near the origin a small fixed offset takes over, far from it an integer
/// offset of the float bits, so the offset scales with the rounding error of the hit point itself.
#[inline]
pub fn offset_ray_origin(p: Vec3, n: Vec3) -> Vec3 {
    const ORIGIN: f32 = 1.0 / 32.0;
    const FLOAT_SCALE: f32 = 1.0 / 65536.0;
    const INT_SCALE: f32 = 256.0;
    #[inline]
    fn one(p: f32, n: f32) -> f32 {
        // Moving the bits of p by `of` toward +∞ for p ≥ 0 is adding `of`; for p < 0 it is subtracting.
        // Both candidates are computed and one is selected, which compiles without branches.
        let of = (INT_SCALE * n) as i32;
        let bits = p.to_bits() as i32;
        let moved = f32::from_bits(bits.wrapping_add(if p < 0.0 { -of } else { of }) as u32);
        if p.abs() < ORIGIN {
            p + FLOAT_SCALE * n
        } else {
            moved
        }
    }
    Vec3::new(one(p.x, n.x), one(p.y, n.y), one(p.z, n.z))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offset_moves_to_the_normal_side_at_every_scale() {
        for scale in [1e-3f32, 1.0, 1e3, 1e5] {
            for n in [Vec3::X, -Vec3::Y, Vec3::new(0.5, -0.5, 0.8).normalize()] {
                let p = Vec3::new(0.37, -1.3, 2.1) * scale;
                let q = offset_ray_origin(p, n);
                assert!((q - p).dot(n) > 0.0, "scale {scale} n {n}: {p} -> {q}");
                assert!((q - p).length() < 1e-3 * scale.max(1.0));
            }
        }
    }
}
