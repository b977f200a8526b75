use super::{LeSample, LiSample};
use crate::math::Rgb;
use crate::sampling::warp;
use glam::{Vec2, Vec3};

/// An isotropic point light of radiant intensity `intensity` (W/sr).
#[derive(Clone, Debug)]
pub struct PointLight {
    pub position: Vec3,
    pub intensity: Rgb,
}

impl PointLight {
    #[inline]
    pub fn sample_li(&self, p_ref: Vec3) -> Option<LiSample> {
        let d = self.position - p_ref;
        let dist2 = d.length_squared();
        if dist2 == 0.0 {
            return None;
        }
        let dist = dist2.sqrt();
        Some(LiSample {
            p: self.position,
            n: Vec3::ZERO,
            wi: d / dist,
            dist,
            li: self.intensity / dist2,
            pdf: 1.0,
            delta: true,
        })
    }

    #[inline]
    pub fn sample_le(&self, u_dir: Vec2) -> Option<LeSample> {
        Some(LeSample {
            p: self.position,
            n: Vec3::ZERO,
            dir: warp::square_to_uniform_sphere(u_dir),
            le: self.intensity,
            pdf_pos: 1.0,
            pdf_dir: warp::UNIFORM_SPHERE_PDF,
            delta_pos: true,
        })
    }

    pub fn power(&self) -> Rgb {
        self.intensity * 4.0 * std::f32::consts::PI
    }
}
