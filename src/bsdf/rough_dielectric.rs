use super::microfacet::{reflect, refract, Ggx};
use super::{fresnel, BsdfSample, TransportMode};
use crate::math::Rgb;
use glam::{Vec2, Vec3};

/// A rough dielectric interface (frosted glass): GGX microfacets with reflection and refraction (Walter et
/// al., "Microfacet Models for Refraction through Rough Surfaces", EGSR 2007), in the generalized half-vector
/// form of pbrt-v4 §9.7; sampled by visible normals, the lobe chosen by Fresnel. `eta` = η_inside/η_outside.
#[derive(Clone, Copy, Debug)]
pub struct RoughDielectric {
    pub ggx: Ggx,
    pub eta: f32,
    pub reflectance: Rgb,
    pub transmittance: Rgb,
}

impl RoughDielectric {
    /// The generalized half vector (facing +z) and relative index for a pair, or None for a pair no microfacet
    /// can join.
    #[inline]
    fn half(&self, wo: Vec3, wi: Vec3) -> Option<(Vec3, f32, bool)> {
        let (co, ci) = (wo.z, wi.z);
        if co == 0.0 || ci == 0.0 {
            return None;
        }
        let reflect = co * ci > 0.0;
        let etap = if reflect {
            1.0
        } else if co > 0.0 {
            self.eta
        } else {
            1.0 / self.eta
        };
        let mut m = wi * etap + wo;
        if m.length_squared() == 0.0 {
            return None;
        }
        m = m.normalize();
        if m.z < 0.0 {
            m = -m;
        }
        // microfacets facing away from either direction contribute nothing
        if m.dot(wi) * ci < 0.0 || m.dot(wo) * co < 0.0 {
            return None;
        }
        Some((m, etap, reflect))
    }

    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        let Some((m, etap, reflect)) = self.half(wo, wi) else {
            return Rgb::ZERO;
        };
        let f = fresnel::dielectric(wo.dot(m), self.eta).0;
        let d = self.ggx.d(m);
        let g = self.ggx.g(wo, wi);
        if reflect {
            return self.reflectance * (d * g * f / (4.0 * wi.z * wo.z).abs());
        }
        let denom = (wi.dot(m) + wo.dot(m) / etap).powi(2) * wi.z * wo.z;
        if denom == 0.0 {
            return Rgb::ZERO;
        }
        let mut ft = d * (1.0 - f) * g * (wi.dot(m) * wo.dot(m) / denom).abs();
        if mode == TransportMode::Radiance {
            ft /= etap * etap;
        }
        self.transmittance * ft
    }

    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3, _mode: TransportMode) -> f32 {
        let Some((m, etap, reflect)) = self.half(wo, wi) else {
            return 0.0;
        };
        let r = fresnel::dielectric(wo.dot(m), self.eta).0;
        let vis = self.ggx.pdf_visible(wo, m);
        if reflect {
            vis / (4.0 * wo.dot(m).abs()) * r
        } else {
            let dm_dwi = wi.dot(m).abs() / (wi.dot(m) + wo.dot(m) / etap).powi(2);
            vis * dm_dwi * (1.0 - r)
        }
    }

    #[inline]
    pub fn sample(
        &self,
        wo: Vec3,
        u_lobe: f32,
        u: Vec2,
        mode: TransportMode,
    ) -> Option<BsdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        let m = self.ggx.sample_visible(wo, u);
        let (r, cos_t, etap) = fresnel::dielectric(wo.dot(m), self.eta);
        if u_lobe < r {
            let wi = reflect(wo, m);
            if wi.z * wo.z <= 0.0 {
                return None;
            }
            BsdfSample::non_delta(wi, self.eval(wo, wi, mode), self.pdf(wo, wi, mode))
        } else {
            let wi = refract(wo, m, etap, cos_t);
            if wi.z * wo.z >= 0.0 {
                return None;
            }
            // the relative index `eval` divides radiance by (that of `half`: by the side of wo)
            let eta = if wo.z > 0.0 { self.eta } else { 1.0 / self.eta };
            BsdfSample::non_delta(wi, self.eval(wo, wi, mode), self.pdf(wo, wi, mode))
                .map(|s| s.refracted(eta))
        }
    }
}
