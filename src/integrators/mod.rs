//! Light-transport estimators over one shared scene, BSDF, light and sampling code base:
//! - [`path`]: unidirectional path tracing with next-event estimation and MIS;
//! - [`light_tracer`]: light subpaths connected to the camera (BDPT's t = 1 strategy alone);
//! - [`bdpt`]: bidirectional path tracing, every (s, t) strategy weighted by MIS.
//!
//! **Depth convention** (one for every integrator): `max_depth` is the largest number of path *segments*
//! (Mitsuba's convention): 1 shows emitters seen directly, 2 adds direct lighting, and so on. A path of k
//! segments has k + 1 vertices, built by BDPT in k + 1 ways: (s, t) with s + t = k + 1, t ≥ 1 (the lens cannot
//! be hit, so t = 0 is never used).

pub mod aux;
pub mod bdpt;
pub mod direct;
pub mod light_tracer;
pub mod path;
pub mod probe;
pub mod roulette;

pub use aux::{AuxImages, AuxRequest};

use crate::math::Rgb;
use crate::sampling::{MisHeuristic, Sampler, SamplerKind};
use crate::scene::Scene;
use crate::stats::{is_valid_contribution, BadSampleTable, Estimator};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IntegratorKind {
    Path,
    Light,
    Bdpt,
}

impl IntegratorKind {
    pub fn name(self) -> &'static str {
        match self {
            IntegratorKind::Path => "path",
            IntegratorKind::Light => "light",
            IntegratorKind::Bdpt => "bdpt",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "path" => Some(IntegratorKind::Path),
            "light" => Some(IntegratorKind::Light),
            "bdpt" => Some(IntegratorKind::Bdpt),
            _ => None,
        }
    }

    /// True if the estimator splats light-path contributions to the film (t = 1 connections).
    pub fn splats(self) -> bool {
        !matches!(self, IntegratorKind::Path)
    }
}

/// The largest `max_depth` accepted (path segments): subpath buffers and MIS scratch grow with it.
pub const MAX_DEPTH_LIMIT: u32 = 1024;

/// Parameters of the estimator itself.
#[derive(Clone, Debug)]
pub struct IntegratorSettings {
    pub kind: IntegratorKind,
    /// Largest number of path segments (see the module docs).
    pub max_depth: u32,
    /// Russian roulette starts once a (sub)path has this many segments.
    pub rr_depth: u32,
    pub mis: MisHeuristic,
    pub aux: AuxRequest,
    /// Testing and debugging only: make one estimator's contribution NaN in one sample, to check that bad
    /// samples are rejected, charged to the right estimator and replayable.
    pub inject_nan: Option<InjectedNan>,
    /// Leave out paths of one segment: emitters (and the environment) seen directly by the camera, as
    /// Mitsuba's `hide_emitters`. Reflections of emitters are kept.
    pub hide_emitters: bool,
    /// BDPT only: Russian roulette on the shadow rays of connections from camera vertices t ≥ 2, as a
    /// fraction κ of the sample's estimate so far (see [`bdpt::sample`]); 0 traces every ray.
    pub connection_roulette: f32,
    /// The random numbers: independent, or Owen-scrambled Sobol (see [`crate::sampling::sobol`]).
    pub sampler: SamplerKind,
    /// BDPT only: extra walks through specular chains from a camera subpath's first non-delta vertices, for
    /// the paths only s = 0 and t = 1 can make (see [`bdpt::SPECULAR_SPLITS`]); 0 makes none.
    pub specular_splits: u32,
}

/// Where [`IntegratorSettings::inject_nan`] replaces a contribution by NaN.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InjectedNan {
    pub estimator: Estimator,
    pub pixel: (u32, u32),
    pub sample: u64,
}

impl Default for IntegratorSettings {
    fn default() -> Self {
        IntegratorSettings {
            kind: IntegratorKind::Path,
            max_depth: 16,
            rr_depth: 5,
            mis: MisHeuristic::Balance,
            aux: AuxRequest::default(),
            inject_nan: None,
            hide_emitters: false,
            connection_roulette: bdpt::CONNECTION_ROULETTE,
            sampler: SamplerKind::Independent,
            specular_splits: bdpt::SPECULAR_SPLITS,
        }
    }
}

/// Everything one render thread owns: counters, its splat buffer, debug images and subpath buffers, reused
/// from sample to sample so the hot loop never allocates.
pub struct ThreadState {
    pub rays: u64,
    pub light_paths: u64,
    /// Rejected contributions, by the estimator that formed them.
    pub bad: BadSampleTable,
    pub splat: Vec<Rgb>,
    pub aux: AuxImages,
    pub bdpt: bdpt::BdptBuffers,
    width: u32,
    /// (x, y, sample index) of the sample being taken, for bad-sample reports.
    pub current: (u32, u32, u64),
    /// When set, integrators describe every vertex, density and weight of the sample here (debug replay of
    /// one sample: `veach render --pixel X,Y --sample I`).
    pub trace: Option<Vec<String>>,
    inject_nan: Option<InjectedNan>,
}

impl ThreadState {
    pub fn new(scene: &Scene, settings: &IntegratorSettings) -> Self {
        let (w, h) = (scene.camera.width, scene.camera.height);
        let splat = if settings.kind.splats() {
            vec![Rgb::ZERO; w as usize * h as usize]
        } else {
            Vec::new()
        };
        ThreadState {
            rays: 0,
            light_paths: 0,
            bad: BadSampleTable::default(),
            splat,
            aux: AuxImages::new(&settings.aux, w, h, settings.max_depth),
            bdpt: bdpt::BdptBuffers::new(settings.max_depth),
            width: w,
            current: (0, 0, 0),
            trace: None,
            inject_nan: settings.inject_nan,
        }
    }

    /// The contribution `c` of estimator `e` to the current sample if it may enter the film (finite and
    /// non-negative in every channel); otherwise None, and the sample is counted against `e`.
    ///
    /// Called for every term of every sample, so the common case (no injected NaN, a valid value) is a few
    /// compares inlined at the caller; injection and rejection are out of line.
    #[inline]
    pub fn admit(&mut self, e: Estimator, c: Rgb) -> Option<Rgb> {
        if self.inject_nan.is_none() && is_valid_contribution(c) {
            return Some(c);
        }
        self.admit_slow(e, c)
    }

    /// [`Self::admit`] with an injected NaN possible or an invalid value.
    #[cold]
    #[inline(never)]
    fn admit_slow(&mut self, e: Estimator, c: Rgb) -> Option<Rgb> {
        let c = match self.inject_nan {
            Some(f) if f.estimator == e && (f.pixel.0, f.pixel.1, f.sample) == self.current => {
                Rgb::splat(f32::NAN)
            }
            _ => c,
        };
        if is_valid_contribution(c) {
            return Some(c);
        }
        let (x, y, s) = self.current;
        self.bad.record(e, x, y, s);
        self.trace(|| {
            format!(
                "  REJECTED {}: {c:.5} is not finite and non-negative",
                e.describe()
            )
        });
        None
    }

    /// Adds a light-tracing contribution of estimator `e` at a raster position, rejecting (and counting)
    /// invalid values.
    #[inline]
    pub fn splat(&mut self, e: Estimator, raster: glam::Vec2, c: Rgb) -> bool {
        let Some(c) = self.admit(e, c) else {
            return false;
        };
        let x = (raster.x as u32).min(self.width - 1);
        let y = raster.y as u32;
        let i = (y * self.width + x) as usize;
        if let Some(p) = self.splat.get_mut(i) {
            *p += c;
        }
        true
    }

    /// Appends a line to the trace, if tracing (the closure runs only then).
    #[inline]
    pub fn trace(&mut self, line: impl FnOnce() -> String) {
        if let Some(t) = &mut self.trace {
            t.push(line());
        }
    }

    /// Pixel index of a raster position.
    #[inline]
    pub fn pixel_index(&self, raster: glam::Vec2) -> usize {
        ((raster.y as u32) * self.width + (raster.x as u32).min(self.width - 1)) as usize
    }
}

/// One camera sample of pixel (x, y): returns the estimate for that pixel; splats go to the thread state.
pub fn sample_pixel(
    scene: &Scene,
    settings: &IntegratorSettings,
    px: u32,
    py: u32,
    sampler: &mut Sampler,
    light_sampler: &mut Sampler,
    ts: &mut ThreadState,
) -> Rgb {
    match settings.kind {
        IntegratorKind::Path => path::sample(scene, settings, px, py, sampler, ts),
        IntegratorKind::Light => {
            light_tracer::sample(scene, settings, light_sampler, ts);
            Rgb::ZERO
        }
        IntegratorKind::Bdpt => bdpt::sample(scene, settings, px, py, sampler, light_sampler, ts),
    }
}

/// Sample `sample_index` of pixel (px, py) under `seed`, with its random streams keyed as the render loop
/// keys them (see [`Sampler::with_kind`]), of the kind `settings.sampler`: the camera stream is domain 0,
/// the light subpath's domain 1. The path tracer has no light subpath, so its second stream is not built.
/// Same result as [`sample_pixel`] with those two streams.
#[inline(always)]
pub fn sample_pixel_keyed(
    scene: &Scene,
    settings: &IntegratorSettings,
    px: u32,
    py: u32,
    seed: u64,
    sample_index: u64,
    ts: &mut ThreadState,
) -> Rgb {
    let pixel_index = py as u64 * scene.camera.width as u64 + px as u64;
    let mut sampler = Sampler::with_kind(settings.sampler, seed, pixel_index, sample_index, 0);
    if settings.kind == IntegratorKind::Path {
        return path::sample(scene, settings, px, py, &mut sampler, ts);
    }
    let mut light_sampler =
        Sampler::with_kind(settings.sampler, seed, pixel_index, sample_index, 1);
    sample_pixel(
        scene,
        settings,
        px,
        py,
        &mut sampler,
        &mut light_sampler,
        ts,
    )
}
