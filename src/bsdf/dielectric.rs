use super::{fresnel, BsdfSample, TransportMode};
use crate::math::Rgb;
use glam::{Vec2, Vec3};

/// A smooth dielectric interface (glass, water): specular reflection and refraction chosen by the exact
/// Fresnel reflectance. `eta` = η_inside / η_outside (the normal points outside). In radiance transport the
/// refracted radiance is scaled by (η_i/η_t)² (Veach 1997, §5.2); in importance transport it is not.
#[derive(Clone, Copy, Debug)]
pub struct Dielectric {
    pub eta: f32,
    pub reflectance: Rgb,
    pub transmittance: Rgb,
}

impl Dielectric {
    #[inline]
    pub fn sample(
        &self,
        wo: Vec3,
        u_lobe: f32,
        _u: Vec2,
        mode: TransportMode,
    ) -> Option<BsdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        let (f, cos_t, eta_rel) = fresnel::dielectric(wo.z, self.eta);
        if u_lobe < f {
            let wi = Vec3::new(-wo.x, -wo.y, wo.z);
            return Some(BsdfSample {
                wi,
                f: self.reflectance * (f / wi.z.abs()),
                pdf: f,
                delta: true,
                eta: 1.0,
            });
        }
        let wi = super::microfacet::refract(wo, Vec3::Z, eta_rel, cos_t);
        if wi.z == 0.0 || wi.z * wo.z > 0.0 {
            return None;
        }
        let mut ft = self.transmittance * ((1.0 - f) / wi.z.abs());
        if mode == TransportMode::Radiance {
            ft /= eta_rel * eta_rel;
        }
        Some(BsdfSample {
            wi,
            f: ft,
            pdf: 1.0 - f,
            delta: true,
            eta: eta_rel,
        })
    }
}

/// A thin dielectric slab (window glass): the two interfaces' inter-reflections summed in closed form,
/// R' = R + T²R / (1 − R²); transmission passes straight through, so no η² scaling (Mitsuba's
/// `thindielectric`).
#[derive(Clone, Copy, Debug)]
pub struct ThinDielectric {
    pub eta: f32,
    pub reflectance: Rgb,
    pub transmittance: Rgb,
}

impl ThinDielectric {
    #[inline]
    pub fn sample(
        &self,
        wo: Vec3,
        u_lobe: f32,
        _u: Vec2,
        _mode: TransportMode,
    ) -> Option<BsdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        let (mut r, _, _) = fresnel::dielectric(wo.z.abs(), self.eta);
        if r < 1.0 {
            let t = 1.0 - r;
            r += t * t * r / (1.0 - r * r);
        }
        let c = wo.z.abs();
        if u_lobe < r {
            Some(BsdfSample {
                wi: Vec3::new(-wo.x, -wo.y, wo.z),
                f: self.reflectance * (r / c),
                pdf: r,
                delta: true,
                eta: 1.0,
            })
        } else {
            Some(BsdfSample {
                wi: -wo,
                f: self.transmittance * ((1.0 - r) / c),
                pdf: 1.0 - r,
                delta: true,
                eta: 1.0,
            })
        }
    }
}
