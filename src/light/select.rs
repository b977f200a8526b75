use super::Light;
use crate::math::luminance;
use crate::sampling::Distribution1D;

/// Picks a light with probability proportional to its emitted power (luminance of its flux). The same
/// distribution serves next-event estimation and the origins of light subpaths, so BDPT's densities for the
/// light endpoint agree between strategies.
#[derive(Clone, Debug, Default)]
pub struct LightSampler {
    dist: Distribution1D,
}

impl LightSampler {
    pub fn new(lights: &[Light]) -> Self {
        let w: Vec<f32> = lights
            .iter()
            .map(|l| {
                let p = luminance(l.power());
                if p.is_finite() && p > 0.0 {
                    p
                } else {
                    0.0
                }
            })
            .collect();
        LightSampler {
            dist: Distribution1D::new(&w),
        }
    }

    /// (light index, its probability, `u` remapped for reuse).
    #[inline]
    pub fn sample(&self, u: f32) -> Option<(usize, f32, f32)> {
        self.dist.sample(u)
    }

    /// (light index, its probability): [`Self::sample`] without the remapped `u`.
    #[inline]
    pub fn pick(&self, u: f32) -> Option<(usize, f32)> {
        self.dist.pick(u)
    }

    #[inline]
    pub fn pmf(&self, light: usize) -> f32 {
        self.dist.pmf(light)
    }

    pub fn is_empty(&self) -> bool {
        self.dist.is_empty()
    }

    /// Total luminance of emitted power.
    pub fn total_power(&self) -> f64 {
        self.dist.total()
    }
}
