//! Russian roulette (Arvo & Kirk 1990): after `rr_depth` segments a walk continues with probability q and
//! divides its throughput by q, which leaves every expected value unchanged. q follows the throughput, so
//! paths that can carry little are ended more often.
//!
//! A refraction from index η_i into η_t scales radiance by (η_i/η_t)² (Veach 1997, §5.2), so a camera path
//! inside glass carries a throughput about 1/η² = 0.44 (η = 1.5) of what it carries again once it leaves.
//! Playing the roulette on that throughput ends such paths for a factor they lose on the way out anyway.
//! Like pbrt-v4 (`PathIntegrator::Li`: `rrBeta = beta * etaScale`, `etaScale *= Sqr(bs->eta)`) and
//! Mitsuba 3 (`path` integrator: q = min(max(throughput) · η², 0.95), `eta *= bsdf_sample.eta`), the
//! probability here uses the throughput with the accumulated η² put back: [`EtaScale`]. Only radiance
//! transport carries the 1/η² factor; importance (light subpaths) does not, so there the scale stays 1.
//!
//! The survival probabilities never enter MIS densities (they divide the throughput only), so the choice
//! of q changes the variance and the cost, not the estimate.
use crate::bsdf::TransportMode;
use crate::math::Rgb;

/// The largest survival probability: even a bright path is ended now and then, so that walks stay finite
/// in closed, non-absorbing scenes (Mitsuba 3's and pbrt-v3's 0.95).
pub const MAX_SURVIVAL: f32 = 0.95;

/// The product of η² over the refractions of a radiance walk so far: the factor by which its throughput
/// was lowered by (η_i/η_t)² scalings (pbrt-v4's `etaScale`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EtaScale(pub f32);

impl EtaScale {
    pub const ONE: EtaScale = EtaScale(1.0);

    /// After a BSDF sample with relative index `eta` ([`crate::bsdf::BsdfSample::eta`], 1 unless it
    /// refracted): radiance transport gains η², importance transport nothing.
    #[inline]
    pub fn after(self, eta: f32, mode: TransportMode) -> EtaScale {
        match mode {
            TransportMode::Radiance => EtaScale(self.0 * (eta * eta)),
            TransportMode::Importance => self,
        }
    }
}

/// The probability of continuing a walk of throughput `beta`: min(max(beta) · η², 0.95).
#[inline]
pub fn survival_probability(beta: Rgb, eta_scale: EtaScale) -> f32 {
    (beta.max_element() * eta_scale.0).min(MAX_SURVIVAL)
}
