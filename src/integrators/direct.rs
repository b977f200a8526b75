//! Next-event estimation, shared by the path tracer and BDPT's s = 1 strategy: pick a light in proportion to
//! power, sample a point on it seen from the reference point, test visibility.
use crate::light::LiSample;
use crate::sampling::Sampler;
use crate::scene::Scene;
use glam::Vec3;

/// A sampled light point with the light's index and selection probability.
#[derive(Clone, Copy, Debug)]
pub struct DirectSample {
    pub light: u32,
    pub pmf: f32,
    pub ls: LiSample,
}

impl DirectSample {
    /// The solid-angle density of this sample at the reference point, including the light choice.
    #[inline]
    pub fn pdf(&self) -> f32 {
        self.pmf * self.ls.pdf
    }
}

/// Samples a light point for reference point `p`. Visibility is not tested (see [`unoccluded`]).
#[inline]
pub fn sample_light(scene: &Scene, p: Vec3, sampler: &mut Sampler) -> Option<DirectSample> {
    let u = sampler.next_1d();
    let u2 = sampler.next_2d();
    let (li, pmf) = scene.light_sampler.pick(u)?;
    let ls = scene.lights[li].sample_li(p, u2)?;
    if ls.pdf <= 0.0 || ls.li == Vec3::ZERO {
        return None;
    }
    Some(DirectSample {
        light: li as u32,
        pmf,
        ls,
    })
}

/// Whether the sampled light point is visible from `p` (with geometric normal `ng` for the ray offset).
#[inline]
pub fn unoccluded(scene: &Scene, p: Vec3, ng: Vec3, ds: &DirectSample) -> bool {
    scene.visible(p, ng, ds.ls.p, ds.ls.n)
}

/// The solid-angle density with which next-event estimation from `p_ref` would pick the point `p` (normal
/// `n`) on light `light`: for MIS when a BSDF-sampled ray lands on an emitter.
#[inline]
pub fn pdf_light(scene: &Scene, light: u32, p_ref: Vec3, p: Vec3, n: Vec3) -> f32 {
    scene.light_sampler.pmf(light as usize) * scene.lights[light as usize].pdf_li(p_ref, p, n)
}
