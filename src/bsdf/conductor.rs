use super::microfacet::{reflect, Ggx};
use super::{fresnel, BsdfSample, TransportMode};
use crate::math::Rgb;
use glam::{Vec2, Vec3};

/// How a conductor's reflectance varies with angle.
#[derive(Clone, Copy, Debug)]
pub enum ConductorFresnel {
    /// Complex index of refraction η + iκ per channel.
    Complex { eta: Rgb, k: Rgb },
    /// No angular dependence (a perfect mirror tinted by `reflectance`).
    None,
}

impl ConductorFresnel {
    #[inline]
    pub fn eval(&self, cos: f32) -> Rgb {
        match self {
            ConductorFresnel::Complex { eta, k } => fresnel::conductor(cos, *eta, *k),
            ConductorFresnel::None => Rgb::ONE,
        }
    }
}

/// A smooth metal: specular reflection weighted by the conductor Fresnel term (and a tint).
#[derive(Clone, Copy, Debug)]
pub struct Conductor {
    pub fresnel: ConductorFresnel,
    pub reflectance: Rgb,
}

impl Conductor {
    #[inline]
    pub fn sample(
        &self,
        wo: Vec3,
        _u_lobe: f32,
        _u: Vec2,
        _mode: TransportMode,
    ) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let wi = Vec3::new(-wo.x, -wo.y, wo.z);
        Some(BsdfSample {
            wi,
            f: self.reflectance * self.fresnel.eval(wo.z) / wi.z,
            pdf: 1.0,
            delta: true,
            eta: 1.0,
        })
    }
}

/// A rough metal: Cook–Torrance with the GGX distribution, height-correlated Smith masking and the conductor
/// Fresnel term, f = D G F / (4 cos θ_o cos θ_i), sampled by visible normals. Reciprocal.
#[derive(Clone, Copy, Debug)]
pub struct RoughConductor {
    pub ggx: Ggx,
    pub fresnel: ConductorFresnel,
    pub reflectance: Rgb,
}

impl RoughConductor {
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3, _mode: TransportMode) -> Rgb {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Rgb::ZERO;
        }
        let m = (wo + wi).normalize_or_zero();
        if m == Vec3::ZERO {
            return Rgb::ZERO;
        }
        let d = self.ggx.d(m);
        let g = self.ggx.g(wo, wi);
        self.reflectance * self.fresnel.eval(wo.dot(m)) * (d * g / (4.0 * wo.z * wi.z))
    }

    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3, _mode: TransportMode) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let m = (wo + wi).normalize_or_zero();
        let c = wo.dot(m);
        if m == Vec3::ZERO || c <= 0.0 {
            return 0.0;
        }
        self.ggx.pdf_visible(wo, m) / (4.0 * c)
    }

    #[inline]
    pub fn sample(
        &self,
        wo: Vec3,
        _u_lobe: f32,
        u: Vec2,
        mode: TransportMode,
    ) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let m = self.ggx.sample_visible(wo, u);
        let wi = reflect(wo, m);
        if wi.z <= 0.0 {
            return None;
        }
        BsdfSample::non_delta(wi, self.eval(wo, wi, mode), self.pdf(wo, wi, mode))
    }
}
