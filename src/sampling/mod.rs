//! Random numbers, warps from the unit square with their densities (including spherical rectangles),
//! discrete distributions and MIS heuristics.

pub mod discrete;
pub mod mis;
pub mod rng;
pub mod sobol;
pub mod spherical_rectangle;
pub mod warp;

pub use discrete::{Distribution1D, Distribution2D};
pub use mis::MisHeuristic;
pub use rng::{Sampler, SamplerKind};

/// Converts a solid-angle density at `from` into an area density at the point it reaches:
/// p_A(x') = p_ω · |cos θ'| / ‖x − x'‖² (Veach 1997, eq. 8.10), where θ' is the angle at the receiving point.
#[inline]
pub fn solid_angle_to_area(pdf_solid_angle: f32, abs_cos_at_receiver: f32, dist2: f32) -> f32 {
    pdf_solid_angle * abs_cos_at_receiver / dist2
}

/// The inverse of [`solid_angle_to_area`]: p_ω = p_A · ‖x − x'‖² / |cos θ'|; zero when the cosine is zero.
#[inline]
pub fn area_to_solid_angle(pdf_area: f32, abs_cos_at_receiver: f32, dist2: f32) -> f32 {
    if abs_cos_at_receiver <= 0.0 {
        0.0
    } else {
        pdf_area * dist2 / abs_cos_at_receiver
    }
}
