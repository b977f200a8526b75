//! Scattering functions. A [`Bsdf`] is a closed set of BxDFs evaluated in a local shading frame (z = shading
//! normal); [`SurfaceBsdf`] places one at a surface point, in world space, and applies the corrections that
//! shading normals need in each [`TransportMode`].
//!
//! Conventions, shared by every variant:
//! - `wo` points toward the previous vertex of the walk (the viewer for camera paths, the light for light
//!   paths), `wi` toward the next; both away from the surface.
//! - `eval` returns f_s(wo, wi) **without** the cosine factor.
//! - `pdf` is the solid-angle density of sampling `wi` given `wo`; swapping the arguments gives the reverse
//!   density that BDPT needs.
//! - `sample` returns `f`, the pdf, and whether the sampled lobe is a Dirac delta; for a delta lobe `pdf` is the
//!   discrete probability of choosing it and `f` is scaled so that `f · |cos θ_i| / pdf` is the sample weight.

mod conductor;
mod dielectric;
mod diffuse;
pub mod fresnel;
pub mod microfacet;
mod plastic;
mod rough_dielectric;

pub use conductor::{Conductor, ConductorFresnel, RoughConductor};
pub use dielectric::{Dielectric, ThinDielectric};
pub use diffuse::Diffuse;
pub use microfacet::Ggx;
pub use plastic::Plastic;
pub use rough_dielectric::RoughDielectric;

use crate::math::{Frame, Rgb};
use glam::{Vec2, Vec3};

/// Which quantity a walk carries (Veach 1997, §3.7.5): radiance from the lights (camera subpaths sample the
/// BSDF), or importance from the sensor (light subpaths sample its adjoint).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TransportMode {
    Radiance,
    Importance,
}

/// A sampled direction in the local frame.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    pub wi: Vec3,
    pub f: Rgb,
    pub pdf: f32,
    pub delta: bool,
    /// η_t / η_i across the interface if `wi` was sampled by refraction, else 1 (reflection, thin slabs,
    /// BSDFs that do not refract): in radiance transport such an `f` carries the factor 1/η² (Veach 1997,
    /// §5.2). pbrt-v4's `BSDFSample::eta` and Mitsuba 3's `BSDFSample3f::eta`; walks use it to play
    /// Russian roulette on the throughput without that factor ([`crate::integrators::roulette`]).
    pub eta: f32,
}

impl BsdfSample {
    /// A sample of a non-delta lobe, or None when its density is zero or not finite (such a sample cannot
    /// be weighted by f · cos / pdf).
    #[inline]
    pub fn non_delta(wi: Vec3, f: Rgb, pdf: f32) -> Option<Self> {
        (pdf > 0.0 && pdf.is_finite()).then_some(BsdfSample {
            wi,
            f,
            pdf,
            delta: false,
            eta: 1.0,
        })
    }

    /// The same sample with [`Self::eta`] set (a refraction).
    #[inline]
    pub fn refracted(self, eta: f32) -> Self {
        BsdfSample { eta, ..self }
    }
}

/// The closed set of BxDFs (static dispatch; one file per variant).
#[derive(Clone, Copy, Debug)]
pub enum Bsdf {
    Diffuse(Diffuse),
    Dielectric(Dielectric),
    ThinDielectric(ThinDielectric),
    Conductor(Conductor),
    RoughConductor(RoughConductor),
    RoughDielectric(RoughDielectric),
    Plastic(Plastic),
}

impl Bsdf {
    /// f_s(wo, wi) of the non-delta lobes (delta lobes evaluate to zero for any pair of directions).
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        match self {
            Bsdf::Diffuse(b) => b.eval(wo, wi, mode),
            Bsdf::Dielectric(_) | Bsdf::ThinDielectric(_) | Bsdf::Conductor(_) => Rgb::ZERO,
            Bsdf::RoughConductor(b) => b.eval(wo, wi, mode),
            Bsdf::RoughDielectric(b) => b.eval(wo, wi, mode),
            Bsdf::Plastic(b) => b.eval(wo, wi, mode),
        }
    }

    /// Solid-angle density of sampling `wi` through the non-delta lobes (including the probability of
    /// choosing them).
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> f32 {
        match self {
            Bsdf::Diffuse(b) => b.pdf(wo, wi, mode),
            Bsdf::Dielectric(_) | Bsdf::ThinDielectric(_) | Bsdf::Conductor(_) => 0.0,
            Bsdf::RoughConductor(b) => b.pdf(wo, wi, mode),
            Bsdf::RoughDielectric(b) => b.pdf(wo, wi, mode),
            Bsdf::Plastic(b) => b.pdf(wo, wi, mode),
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
        match self {
            Bsdf::Diffuse(b) => b.sample(wo, u_lobe, u, mode),
            Bsdf::Dielectric(b) => b.sample(wo, u_lobe, u, mode),
            Bsdf::ThinDielectric(b) => b.sample(wo, u_lobe, u, mode),
            Bsdf::Conductor(b) => b.sample(wo, u_lobe, u, mode),
            Bsdf::RoughConductor(b) => b.sample(wo, u_lobe, u, mode),
            Bsdf::RoughDielectric(b) => b.sample(wo, u_lobe, u, mode),
            Bsdf::Plastic(b) => b.sample(wo, u_lobe, u, mode),
        }
    }

    /// True if every lobe is a Dirac delta (a perfect mirror or smooth glass): such a vertex cannot be
    /// connected to, and its densities do not enter MIS sums.
    #[inline]
    pub fn is_delta(&self) -> bool {
        matches!(
            self,
            Bsdf::Dielectric(_) | Bsdf::ThinDielectric(_) | Bsdf::Conductor(_)
        )
    }

    /// True if the BSDF can transmit (light passes to the other side of the surface).
    #[inline]
    pub fn transmits(&self) -> bool {
        matches!(
            self,
            Bsdf::Dielectric(_) | Bsdf::ThinDielectric(_) | Bsdf::RoughDielectric(_)
        )
    }
}

/// A BSDF at a surface point, in world space.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceBsdf {
    pub bsdf: Bsdf,
    /// Shading frame; for two-sided materials already flipped to the side of the incoming direction.
    pub frame: Frame,
    /// Geometric normal.
    pub ng: Vec3,
}

/// Two directions at a surface point, in world space and in the shading frame, checked for light leaks:
/// made by [`SurfaceBsdf::pair`] for evaluating f and the density of one pair without repeating the change
/// of frame.
#[derive(Clone, Copy, Debug)]
pub struct DirectionPair {
    wo: Vec3,
    wi: Vec3,
    wo_l: Vec3,
    wi_l: Vec3,
}

/// A sampled direction in world space, with the reverse density for BDPT.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceSample {
    pub wi: Vec3,
    /// f_s(wo, wi), including the adjoint shading-normal factor in importance transport.
    pub f: Rgb,
    /// Solid-angle density of `wi` given `wo`.
    pub pdf: f32,
    /// Solid-angle density of `wo` given `wi` (the reverse walk).
    pub pdf_rev: f32,
    pub delta: bool,
    /// f · |cos θ_i (shading)| / pdf: the factor the path throughput gains.
    pub weight: Rgb,
    /// η_t / η_i of a refraction, else 1 ([`BsdfSample::eta`]).
    pub eta: f32,
}

impl SurfaceBsdf {
    /// `wo` is the direction toward the previous vertex; a two-sided material flips its shading frame to wo's
    /// side (both normals, so the geometric and shading sides still agree).
    pub fn new(bsdf: Bsdf, mut frame: Frame, mut ng: Vec3, wo: Vec3, two_sided: bool) -> Self {
        if two_sided && wo.dot(ng) < 0.0 {
            frame = Frame {
                s: frame.s,
                t: -frame.t,
                n: -frame.n,
            };
            ng = -ng;
        }
        SurfaceBsdf { bsdf, frame, ng }
    }

    /// Veach's correction for the adjoint BSDF with shading normals (thesis §5.3, eq. 5.18): in importance
    /// transport the throughput gains |wo·ns| |wi·ng| / (|wo·ng| |wi·ns|). One in radiance transport.
    #[inline(always)]
    pub fn shading_normal_correction(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> f32 {
        match mode {
            TransportMode::Radiance => 1.0,
            TransportMode::Importance => {
                let num = wo.dot(self.frame.n).abs() * wi.dot(self.ng).abs();
                let den = wo.dot(self.ng).abs() * wi.dot(self.frame.n).abs();
                if den == 0.0 {
                    0.0
                } else {
                    num / den
                }
            }
        }
    }

    /// The local-frame directions, or None when either direction lies on different sides of the geometric and
    /// the shading surface in a way that would leak light (the shading frame says reflection while the geometry
    /// says transmission or vice versa).
    #[inline]
    fn local_pair(&self, wo: Vec3, wi: Vec3) -> Option<(Vec3, Vec3)> {
        let wo_l = self.frame.to_local(wo);
        let wi_l = self.frame.to_local(wi);
        let geo_reflect = wo.dot(self.ng) * wi.dot(self.ng) > 0.0;
        let shading_reflect = wo_l.z * wi_l.z > 0.0;
        if geo_reflect != shading_reflect {
            return None;
        }
        Some((wo_l, wi_l))
    }

    /// The pair (wo, wi) prepared for [`Self::eval_pair`] and [`Self::pdf_pair`], which then share its change
    /// to the local frame; None where [`Self::eval`] and [`Self::pdf`] are zero for it (a pair that would
    /// leak light).
    #[inline]
    pub fn pair(&self, wo: Vec3, wi: Vec3) -> Option<DirectionPair> {
        let (wo_l, wi_l) = self.local_pair(wo, wi)?;
        Some(DirectionPair { wo, wi, wo_l, wi_l })
    }

    /// [`Self::eval`] of a prepared pair.
    #[inline]
    pub fn eval_pair(&self, p: &DirectionPair, mode: TransportMode) -> Rgb {
        self.bsdf.eval(p.wo_l, p.wi_l, mode) * self.shading_normal_correction(p.wo, p.wi, mode)
    }

    /// The forward density of [`Self::pdf`] (wi given wo) of a prepared pair.
    #[inline]
    pub fn pdf_pair(&self, p: &DirectionPair, mode: TransportMode) -> f32 {
        self.bsdf.pdf(p.wo_l, p.wi_l, mode)
    }

    /// The forward and reverse densities of [`Self::pdf`] (wi given wo, wo given wi) of a prepared pair.
    #[inline]
    pub fn pdfs_pair(&self, p: &DirectionPair, mode: TransportMode) -> (f32, f32) {
        (
            self.bsdf.pdf(p.wo_l, p.wi_l, mode),
            self.bsdf.pdf(p.wi_l, p.wo_l, mode.adjoint()),
        )
    }

    /// f_s(wo, wi) in world space, without the cosine, with the adjoint correction in importance transport.
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        self.pair(wo, wi)
            .map_or(Rgb::ZERO, |p| self.eval_pair(&p, mode))
    }

    /// Forward and reverse solid-angle densities (wi given wo, wo given wi).
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> (f32, f32) {
        self.pair(wo, wi)
            .map_or((0.0, 0.0), |p| self.pdfs_pair(&p, mode))
    }

    /// Samples wi given wo.
    #[inline]
    pub fn sample(
        &self,
        wo: Vec3,
        u_lobe: f32,
        u: Vec2,
        mode: TransportMode,
    ) -> Option<SurfaceSample> {
        self.sample_with::<true>(wo, u_lobe, u, mode)
    }

    /// [`Self::sample`] without the reverse density, for walks that never need it (the path tracer): the
    /// sample is the same, but `pdf_rev` is NaN, so that a use by mistake shows as rejected samples.
    #[inline]
    pub fn sample_forward(
        &self,
        wo: Vec3,
        u_lobe: f32,
        u: Vec2,
        mode: TransportMode,
    ) -> Option<SurfaceSample> {
        self.sample_with::<false>(wo, u_lobe, u, mode)
    }

    #[inline(always)]
    fn sample_with<const REVERSE: bool>(
        &self,
        wo: Vec3,
        u_lobe: f32,
        u: Vec2,
        mode: TransportMode,
    ) -> Option<SurfaceSample> {
        let wo_l = self.frame.to_local(wo);
        if wo_l.z == 0.0 || wo.dot(self.ng) == 0.0 {
            return None;
        }
        let s = self.bsdf.sample(wo_l, u_lobe, u, mode)?;
        if s.pdf <= 0.0 || !s.pdf.is_finite() || s.wi.z == 0.0 {
            return None;
        }
        let wi = self.frame.to_world(s.wi);
        let geo_reflect = wo.dot(self.ng) * wi.dot(self.ng) > 0.0;
        if geo_reflect != (wo_l.z * s.wi.z > 0.0) {
            return None;
        }
        let f = s.f * self.shading_normal_correction(wo, wi, mode);
        let pdf_rev = if !REVERSE {
            f32::NAN
        } else if s.delta {
            s.pdf
        } else {
            self.bsdf.pdf(s.wi, wo_l, mode.adjoint())
        };
        Some(SurfaceSample {
            wi,
            f,
            pdf: s.pdf,
            pdf_rev,
            delta: s.delta,
            weight: f * s.wi.z.abs() / s.pdf,
            eta: s.eta,
        })
    }

    #[inline]
    pub fn is_delta(&self) -> bool {
        self.bsdf.is_delta()
    }

    /// |cos| between a direction and the shading normal.
    #[inline]
    pub fn abs_cos(&self, w: Vec3) -> f32 {
        w.dot(self.frame.n).abs()
    }
}

impl TransportMode {
    /// The other mode: the reverse walk of a radiance path carries importance and vice versa.
    #[inline]
    pub fn adjoint(self) -> TransportMode {
        match self {
            TransportMode::Radiance => TransportMode::Importance,
            TransportMode::Importance => TransportMode::Radiance,
        }
    }
}
