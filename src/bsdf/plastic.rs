use super::{fresnel, BsdfSample, TransportMode};
use crate::math::{luminance, Rgb};
use crate::sampling::warp::{square_to_cosine_hemisphere, square_to_cosine_hemisphere_pdf};
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

/// A diffuse base under a smooth dielectric coat (Mitsuba's `plastic`, nonlinear variant): specular reflection
/// F(θ_o), plus a diffuse lobe (1 − F(θ_i))(1 − F(θ_o)) ρ / (π η² (1 − ρ F_dr,int)) accounting for light that
/// enters, scatters in the base, and leaves after internal reflections (F_dr,int: the diffuse Fresnel
/// reflectance seen from inside). Reciprocal; never reflects more than it receives.
#[derive(Clone, Copy, Debug)]
pub struct Plastic {
    pub diffuse: Rgb,
    pub specular: Rgb,
    pub eta: f32,
    pub fdr_int: f32,
}

impl Plastic {
    /// Probability of sampling the specular lobe at this incident cosine.
    #[inline]
    fn p_specular(&self, cos_o: f32) -> f32 {
        let f = fresnel::dielectric(cos_o, self.eta).0;
        let ws = f * luminance(self.specular);
        let wd = (1.0 - f) * luminance(self.diffuse);
        if ws + wd <= 0.0 {
            return 0.0;
        }
        ws / (ws + wd)
    }

    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3, _mode: TransportMode) -> Rgb {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Rgb::ZERO;
        }
        let fo = fresnel::dielectric(wo.z, self.eta).0;
        let fi = fresnel::dielectric(wi.z, self.eta).0;
        let base = self.diffuse / (Rgb::ONE - self.diffuse * self.fdr_int);
        base * ((1.0 - fo) * (1.0 - fi) * FRAC_1_PI / (self.eta * self.eta))
    }

    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3, _mode: TransportMode) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        (1.0 - self.p_specular(wo.z)) * square_to_cosine_hemisphere_pdf(wi)
    }

    #[inline]
    pub fn sample(
        &self,
        wo: Vec3,
        u_lobe: f32,
        u: Vec2,
        mode: TransportMode,
    ) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let ps = self.p_specular(wo.z);
        if u_lobe < ps {
            let f = fresnel::dielectric(wo.z, self.eta).0;
            return Some(BsdfSample {
                wi: Vec3::new(-wo.x, -wo.y, wo.z),
                f: self.specular * (f / wo.z),
                pdf: ps,
                delta: true,
                eta: 1.0,
            });
        }
        let wi = square_to_cosine_hemisphere(u);
        let pdf = (1.0 - ps) * square_to_cosine_hemisphere_pdf(wi);
        BsdfSample::non_delta(wi, self.eval(wo, wi, mode), pdf)
    }
}
