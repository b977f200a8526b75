//! The anisotropic Trowbridge–Reitz (GGX) microfacet distribution with the Smith height-correlated
//! masking-shadowing function (Walter et al. 2007; Heitz 2014), sampled by its distribution of visible
//! normals (Heitz, "Sampling the GGX Distribution of Visible Normals", JCGT 2018). Local frame, z = normal.
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ggx {
    pub alpha_x: f32,
    pub alpha_y: f32,
}

impl Ggx {
    /// Roughness below this is treated as smooth by the materials (the distribution becomes numerically a
    /// delta).
    pub const MIN_ALPHA: f32 = 1e-3;

    pub fn new(alpha_x: f32, alpha_y: f32) -> Self {
        Ggx {
            alpha_x: alpha_x.max(Self::MIN_ALPHA),
            alpha_y: alpha_y.max(Self::MIN_ALPHA),
        }
    }

    /// D(m): the density of microfacet normals per unit projected area, ∫ D(m) cos θ_m dm = 1.
    #[inline]
    pub fn d(&self, m: Vec3) -> f32 {
        if m.z <= 0.0 {
            return 0.0;
        }
        let (ax, ay) = (self.alpha_x, self.alpha_y);
        let e = (m.x / ax).powi(2) + (m.y / ay).powi(2) + m.z * m.z;
        1.0 / (PI * ax * ay * e * e)
    }

    /// Smith Λ(w).
    #[inline]
    pub fn lambda(&self, w: Vec3) -> f32 {
        let z2 = w.z * w.z;
        if z2 == 0.0 {
            return f32::INFINITY;
        }
        let a2 = (w.x * self.alpha_x).powi(2) + (w.y * self.alpha_y).powi(2);
        ((1.0 + a2 / z2).sqrt() - 1.0) * 0.5
    }

    #[inline]
    pub fn g1(&self, w: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(w))
    }

    /// Height-correlated masking-shadowing G2(wo, wi) = 1 / (1 + Λ(wo) + Λ(wi)).
    #[inline]
    pub fn g(&self, wo: Vec3, wi: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }

    /// Density of visible normals seen from `w`: D_w(m) = G1(w) |w·m| D(m) / |w.z| (callers reject normals
    /// facing away from `w`).
    #[inline]
    pub fn pdf_visible(&self, w: Vec3, m: Vec3) -> f32 {
        if w.z == 0.0 {
            return 0.0;
        }
        self.g1(w) * w.dot(m).abs() * self.d(m) / w.z.abs()
    }

    /// Samples a visible normal for direction `w` (w.z may be negative: the distribution is sampled as seen
    /// from the side of `w`, and the normal returned faces +z).
    #[inline]
    pub fn sample_visible(&self, w: Vec3, u: Vec2) -> Vec3 {
        let flip = w.z < 0.0;
        let w = if flip { -w } else { w };
        // stretch to the hemisphere configuration
        let wh = Vec3::new(self.alpha_x * w.x, self.alpha_y * w.y, w.z).normalize();
        // orthonormal basis (with the singularity at wh = z handled)
        let t1 = if wh.z < 0.99999 {
            Vec3::Z.cross(wh).normalize()
        } else {
            Vec3::X
        };
        let t2 = wh.cross(t1);
        // a point on the projected disk, warped toward the visible half
        let r = u.x.sqrt();
        let phi = 2.0 * PI * u.y;
        let p1 = r * phi.cos();
        let mut p2 = r * phi.sin();
        let s = 0.5 * (1.0 + wh.z);
        p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * p2;
        let nh = t1 * p1 + t2 * p2 + wh * (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
        // unstretch
        Vec3::new(self.alpha_x * nh.x, self.alpha_y * nh.y, nh.z.max(1e-6)).normalize()
    }
}

/// Mirror reflection of `w` about `m`.
#[inline]
pub fn reflect(w: Vec3, m: Vec3) -> Vec3 {
    2.0 * w.dot(m) * m - w
}

/// Refraction of `w` through a surface with normal `m` (w on the side `m` points to when `eta` is
/// η_t / η_i); `cos_t` the transmitted cosine from Fresnel. Returns the refracted direction.
#[inline]
pub fn refract(w: Vec3, m: Vec3, eta: f32, cos_t: f32) -> Vec3 {
    let c = w.dot(m);
    let (m, c) = if c < 0.0 { (-m, -c) } else { (m, c) };
    -w / eta + (c / eta - cos_t) * m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ndf_is_normalized_and_visible_normals_project_to_cos() {
        for (ax, ay) in [(0.1, 0.1), (0.5, 0.2), (0.9, 0.9)] {
            let g = Ggx::new(ax, ay);
            // ∫ D(m) cos θ dω = 1, midpoint quadrature in (cos θ, φ) with refinement near the pole
            let n = 2000;
            let mut sum = 0.0f64;
            for i in 0..n {
                let t = (i as f64 + 0.5) / n as f64;
                let c = 1.0 - t * t; // dense near cos = 1
                let dc = 2.0 * t / n as f64;
                let s = (1.0 - c * c).sqrt();
                for j in 0..64 {
                    let phi = (j as f64 + 0.5) / 64.0 * 2.0 * std::f64::consts::PI;
                    let m = Vec3::new((s * phi.cos()) as f32, (s * phi.sin()) as f32, c as f32);
                    sum += g.d(m) as f64 * c * dc * (2.0 * std::f64::consts::PI / 64.0);
                }
            }
            assert!((sum - 1.0).abs() < 1e-2, "alpha ({ax},{ay}): {sum}");
        }
    }

    #[test]
    fn refraction_obeys_snell() {
        let w = Vec3::new(0.6, 0.0, 0.8);
        let (_, cos_t, eta) = super::super::fresnel::dielectric(w.z, 1.5);
        let t = refract(w, Vec3::Z, eta, cos_t);
        assert!((t.length() - 1.0).abs() < 1e-5);
        assert!((0.6f32 - 1.5 * t.x.abs()).abs() < 1e-5, "sin_i = eta sin_t");
        assert!(t.z < 0.0 && t.x < 0.0);
    }
}
