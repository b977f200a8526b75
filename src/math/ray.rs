use glam::Vec3;

/// A ray `o + t d` for `t` in `(0, t_max)`. `d` is unit length unless stated otherwise (the shadow rays of
/// `Scene::visible` span their segment: `d` is the segment, `t_max` just below 1).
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
///
/// On x86-64 the three coordinates are moved at once with SSE2 (part of the x86-64 baseline, so no run-time
/// dispatch); `offset_ray_origin_scalar` is the same computation one coordinate at a time, bit for bit
/// (the tests compare the two), and the implementation elsewhere.
#[inline]
pub fn offset_ray_origin(p: Vec3, n: Vec3) -> Vec3 {
    #[cfg(target_arch = "x86_64")]
    {
        offset_ray_origin_sse2(p, n)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        offset_ray_origin_scalar(p, n)
    }
}

/// Below this magnitude a coordinate moves by a fixed fraction of the normal (Wächter and Binder's `origin`).
const OFFSET_ORIGIN: f32 = 1.0 / 32.0;
/// The fixed offset per unit normal near the origin (`float_scale`).
const OFFSET_FLOAT_SCALE: f32 = 1.0 / 65536.0;
/// The offset in ULPs per unit normal elsewhere (`int_scale`).
const OFFSET_INT_SCALE: f32 = 256.0;

/// [`offset_ray_origin`] one coordinate at a time.
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
#[inline]
pub fn offset_ray_origin_scalar(p: Vec3, n: Vec3) -> Vec3 {
    #[inline]
    fn one(p: f32, n: f32) -> f32 {
        // Moving the bits of p by `of` toward +∞ for p ≥ 0 is adding `of`; for p < 0 it is subtracting.
        // Both candidates are computed and one is selected, which compiles without branches.
        let of = (OFFSET_INT_SCALE * n) as i32;
        let bits = p.to_bits() as i32;
        let moved = f32::from_bits(bits.wrapping_add(if p < 0.0 { -of } else { of }) as u32);
        if p.abs() < OFFSET_ORIGIN {
            p + OFFSET_FLOAT_SCALE * n
        } else {
            moved
        }
    }
    Vec3::new(one(p.x, n.x), one(p.y, n.y), one(p.z, n.z))
}

/// [`offset_ray_origin_scalar`] on the three coordinates in one SSE2 register. Truncation (`cvttps2dq`)
/// agrees with `as i32` for every offset that can occur (|256 n| ≤ 256 for unit `n`; larger or NaN
/// components of `n` are no normals); the conditional negation is (of ^ m) − m with m = −1 where p < 0.
#[cfg(target_arch = "x86_64")]
#[inline]
fn offset_ray_origin_sse2(p: Vec3, n: Vec3) -> Vec3 {
    use std::arch::x86_64::*;
    // SAFETY: SSE2 is part of the x86-64 baseline; the intrinsics only read and write registers.
    unsafe {
        let pv = _mm_setr_ps(p.x, p.y, p.z, 0.0);
        let nv = _mm_setr_ps(n.x, n.y, n.z, 0.0);
        let of = _mm_cvttps_epi32(_mm_mul_ps(_mm_set1_ps(OFFSET_INT_SCALE), nv));
        let negative = _mm_castps_si128(_mm_cmplt_ps(pv, _mm_setzero_ps()));
        let of = _mm_sub_epi32(_mm_xor_si128(of, negative), negative);
        let moved = _mm_castsi128_ps(_mm_add_epi32(_mm_castps_si128(pv), of));
        let abs = _mm_andnot_ps(_mm_set1_ps(-0.0), pv);
        let near = _mm_cmplt_ps(abs, _mm_set1_ps(OFFSET_ORIGIN));
        let shifted = _mm_add_ps(pv, _mm_mul_ps(_mm_set1_ps(OFFSET_FLOAT_SCALE), nv));
        let q = _mm_or_ps(_mm_and_ps(near, shifted), _mm_andnot_ps(near, moved));
        let mut out = [0.0f32; 4];
        _mm_storeu_ps(out.as_mut_ptr(), q);
        Vec3::new(out[0], out[1], out[2])
    }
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

    /// The SSE2 offset is the scalar one bit for bit: both sides of zero, both branches (|p| below and
    /// above 1/32, and at it), signed zeros, infinities and NaN coordinates, normals of either sign.
    #[test]
    fn offset_sse2_matches_scalar_bitwise() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let special = [
            0.0f32,
            -0.0,
            OFFSET_ORIGIN,
            -OFFSET_ORIGIN,
            OFFSET_ORIGIN * (1.0 - f32::EPSILON),
            1e-30,
            -3e38,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ];
        let mut checked = 0;
        for i in 0..20_000 {
            let coord = |u: f32, k: usize| {
                if k.is_multiple_of(7) {
                    special[(u * special.len() as f32) as usize % special.len()]
                } else {
                    (u - 0.5) * 10f32.powi(k as i32 % 9 - 4)
                }
            };
            let p = Vec3::new(coord(next(), i), coord(next(), i + 1), coord(next(), i + 3));
            let n = (Vec3::new(next(), next(), next()) - 0.5).normalize_or(Vec3::Z);
            for n in [n, -n, Vec3::ZERO, Vec3::X, -Vec3::Z] {
                let a = offset_ray_origin_scalar(p, n);
                let b = offset_ray_origin(p, n);
                for k in 0..3 {
                    assert_eq!(
                        a[k].to_bits(),
                        b[k].to_bits(),
                        "p {p:?} n {n:?}: {a:?} vs {b:?}"
                    );
                }
                checked += 1;
            }
        }
        assert_eq!(checked, 100_000);
    }
}
