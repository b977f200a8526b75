use super::{BsdfSample, TransportMode};
use crate::math::Rgb;
use crate::sampling::warp::{square_to_cosine_hemisphere, square_to_cosine_hemisphere_pdf};
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

/// Lambertian reflection, f = ρ/π on the side of the normal; sampled by the cosine-weighted hemisphere.
/// Symmetric, so the same in both transport modes.
#[derive(Clone, Copy, Debug)]
pub struct Diffuse {
    pub albedo: Rgb,
}

impl Diffuse {
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3, _mode: TransportMode) -> Rgb {
        if wo.z > 0.0 && wi.z > 0.0 {
            self.albedo * FRAC_1_PI
        } else {
            Rgb::ZERO
        }
    }

    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3, _mode: TransportMode) -> f32 {
        if wo.z > 0.0 {
            square_to_cosine_hemisphere_pdf(wi)
        } else {
            0.0
        }
    }

    #[inline]
    pub fn sample(
        &self,
        wo: Vec3,
        _u_lobe: f32,
        u: Vec2,
        _mode: TransportMode,
    ) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let wi = square_to_cosine_hemisphere(u);
        BsdfSample::non_delta(
            wi,
            self.albedo * FRAC_1_PI,
            square_to_cosine_hemisphere_pdf(wi),
        )
    }
}
