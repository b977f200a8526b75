use glam::{Vec2, Vec3};

/// An analytic sphere; `flip` makes its normals point inward (for enclosures such as a furnace).
#[derive(Clone, Copy, Debug)]
pub struct Sphere {
    pub center: Vec3,
    pub radius: f32,
    pub flip: bool,
}

impl Sphere {
    /// The nearest intersection with t in (0, t_max). Uses the stable form of Haines et al., "Precision
    /// Improvements for Ray/Sphere Intersection" (Ray Tracing Gems, ch. 7): the discriminant from the
    /// perpendicular offset, and the second root from the product of roots.
    #[inline]
    pub fn intersect(&self, o: Vec3, d: Vec3, t_max: f32) -> Option<f32> {
        let f = o - self.center;
        let a = d.length_squared();
        let b = -f.dot(d);
        let perp = f + (b / a) * d;
        let r2 = self.radius * self.radius;
        let disc = a * (r2 - perp.length_squared());
        if disc < 0.0 {
            return None;
        }
        let c = f.length_squared() - r2;
        let q = b + b.signum() * disc.sqrt();
        let (mut t0, mut t1) = (c / q, q / a);
        if q == 0.0 {
            t0 = 0.0;
            t1 = 0.0;
        }
        if t0 > t1 {
            std::mem::swap(&mut t0, &mut t1);
        }
        if t0 > 0.0 && t0 < t_max {
            Some(t0)
        } else if t1 > 0.0 && t1 < t_max {
            Some(t1)
        } else {
            None
        }
    }

    /// The outward (or, if flipped, inward) unit normal at a point on the sphere.
    #[inline]
    pub fn normal_at(&self, p: Vec3) -> Vec3 {
        let n = (p - self.center).normalize_or_zero();
        if self.flip {
            -n
        } else {
            n
        }
    }

    /// Projects a point onto the surface (removes the rounding error of o + t d).
    #[inline]
    pub fn reproject(&self, p: Vec3) -> Vec3 {
        self.center + self.radius * (p - self.center).normalize_or_zero()
    }

    /// Spherical (u, v) ∈ \[0,1\]²: u from the azimuth around +y, v from the polar angle.
    pub fn uv(&self, p: Vec3) -> Vec2 {
        let d = (p - self.center) / self.radius;
        let phi = d.z.atan2(d.x);
        let u = (phi / (2.0 * std::f32::consts::PI)).rem_euclid(1.0);
        let v = d.y.clamp(-1.0, 1.0).acos() / std::f32::consts::PI;
        Vec2::new(u, v)
    }

    /// ∂p/∂u, a tangent for shading frames.
    pub fn dpdu(&self, p: Vec3) -> Vec3 {
        let d = p - self.center;
        Vec3::new(-d.z, 0.0, d.x)
    }

    pub fn area(&self) -> f32 {
        4.0 * std::f32::consts::PI * self.radius * self.radius
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_from_outside_and_inside() {
        let s = Sphere {
            center: Vec3::new(0.0, 0.0, -5.0),
            radius: 1.0,
            flip: false,
        };
        let t = s.intersect(Vec3::ZERO, -Vec3::Z, f32::INFINITY).unwrap();
        assert!((t - 4.0).abs() < 1e-5);
        let t = s
            .intersect(Vec3::new(0.0, 0.0, -5.0), Vec3::X, f32::INFINITY)
            .unwrap();
        assert!((t - 1.0).abs() < 1e-6);
        assert!(s.intersect(Vec3::ZERO, Vec3::Z, f32::INFINITY).is_none());
        assert!(s.intersect(Vec3::ZERO, -Vec3::Z, 3.0).is_none());
        // far from the origin, a tiny sphere still hits precisely
        let far = Sphere {
            center: Vec3::new(1e5, 0.0, 0.0),
            radius: 0.01,
            flip: false,
        };
        let t = far.intersect(Vec3::ZERO, Vec3::X, f32::INFINITY).unwrap();
        assert!((t - (1e5 - 0.01)).abs() < 0.02);
    }
}
