use super::{LeSample, LiSample};
use crate::math::{Frame, Rgb};
use crate::sampling::warp;
use glam::{Vec2, Vec3};

/// A spot light: a point emitting `intensity` (W/sr) inside a cone around `frame.n`, full strength within
/// `cos_falloff_start` and fading to zero at `cos_cutoff`, by [`SpotFalloff`].
#[derive(Clone, Debug)]
pub struct SpotLight {
    pub position: Vec3,
    pub frame: Frame,
    pub intensity: Rgb,
    pub cos_cutoff: f32,
    pub cos_falloff_start: f32,
    pub falloff: SpotFalloff,
}

/// How a spot light fades between the edge of its core and its cutoff.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SpotFalloff {
    /// A smoothstep in cos θ (pbrt-v4 §12.1.2); veach's JSON spot lights.
    #[default]
    SmoothstepCos,
    /// Linear in the angle θ, from 1 at the core's edge to 0 at the cutoff (Mitsuba 3's `spot`,
    /// `src/emitters/spot.cpp`).
    LinearAngle,
}

impl SpotLight {
    /// `cutoff_deg`: half-angle of the cone; `beam_deg` (≤ cutoff): half-angle of the full-strength core.
    pub fn new(
        position: Vec3,
        direction: Vec3,
        intensity: Rgb,
        cutoff_deg: f32,
        beam_deg: f32,
    ) -> Self {
        SpotLight {
            position,
            frame: Frame::from_normal(direction.normalize()),
            intensity,
            cos_cutoff: cutoff_deg.to_radians().cos(),
            cos_falloff_start: beam_deg.min(cutoff_deg).to_radians().cos(),
            falloff: SpotFalloff::SmoothstepCos,
        }
    }

    /// The same cone with another falloff profile.
    pub fn with_falloff(mut self, falloff: SpotFalloff) -> Self {
        self.falloff = falloff;
        self
    }

    /// The angular profile at direction `w` (world, leaving the light), in [0, 1].
    #[inline]
    pub fn falloff(&self, w: Vec3) -> f32 {
        let c = w.dot(self.frame.n);
        if c <= self.cos_cutoff {
            return 0.0;
        }
        if c >= self.cos_falloff_start {
            return 1.0;
        }
        match self.falloff {
            SpotFalloff::SmoothstepCos => {
                let t = (c - self.cos_cutoff) / (self.cos_falloff_start - self.cos_cutoff);
                t * t * (3.0 - 2.0 * t)
            }
            SpotFalloff::LinearAngle => {
                let (cut, start) = (self.cos_cutoff.acos(), self.cos_falloff_start.acos());
                ((cut - c.min(1.0).acos()) / (cut - start)).clamp(0.0, 1.0)
            }
        }
    }

    /// Radiant intensity toward `w`.
    #[inline]
    pub fn intensity_toward(&self, w: Vec3) -> Rgb {
        self.intensity * self.falloff(w)
    }

    #[inline]
    pub fn sample_li(&self, p_ref: Vec3) -> Option<LiSample> {
        let d = self.position - p_ref;
        let dist2 = d.length_squared();
        if dist2 == 0.0 {
            return None;
        }
        let dist = dist2.sqrt();
        let wi = d / dist;
        let li = self.intensity_toward(-wi) / dist2;
        Some(LiSample {
            p: self.position,
            n: Vec3::ZERO,
            wi,
            dist,
            li,
            pdf: 1.0,
            delta: true,
        })
    }

    #[inline]
    pub fn sample_le(&self, u_dir: Vec2) -> Option<LeSample> {
        let local = warp::square_to_uniform_cone(u_dir, self.cos_cutoff);
        let dir = self.frame.to_world(local);
        Some(LeSample {
            p: self.position,
            n: Vec3::ZERO,
            dir,
            le: self.intensity_toward(dir),
            pdf_pos: 1.0,
            pdf_dir: warp::uniform_cone_pdf(self.cos_cutoff),
            delta_pos: true,
        })
    }

    #[inline]
    pub fn pdf_dir(&self, dir: Vec3) -> f32 {
        if dir.dot(self.frame.n) > self.cos_cutoff {
            warp::uniform_cone_pdf(self.cos_cutoff)
        } else {
            0.0
        }
    }

    /// ∫ I(ω) dω. Smoothstep in cos θ: I · 2π ((1 − cos_start) + (cos_start − cos_cutoff) / 2). Linear in θ
    /// from the core's edge β to the cutoff c: I · 2π ((1 − cos β) + ∫_β^c (c − θ)/(c − β) sin θ dθ), the
    /// integral being ((c − β) cos β + sin β − sin c) / (c − β) (by parts).
    pub fn power(&self) -> Rgb {
        let band = match self.falloff {
            SpotFalloff::SmoothstepCos => 0.5 * (self.cos_falloff_start - self.cos_cutoff),
            SpotFalloff::LinearAngle => {
                let (c, b) = (
                    self.cos_cutoff.acos() as f64,
                    self.cos_falloff_start.acos() as f64,
                );
                if c - b < 1e-9 {
                    0.0
                } else {
                    (((c - b) * b.cos() + b.sin() - c.sin()) / (c - b)) as f32
                }
            }
        };
        self.intensity * (2.0 * std::f32::consts::PI * ((1.0 - self.cos_falloff_start) + band))
    }
}
