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

use crate::film::Film;
use crate::math::Rgb;
use crate::sampling::{MisHeuristic, Sampler, SamplerKind};
use crate::scene::Scene;
use crate::stats::{is_valid_contribution, BadSampleTable, Estimator};
use std::sync::Arc;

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
    /// BDPT only: Russian roulette on splats (t = 1 connections), with the landing pixel's threshold κ_s ·
    /// (its camera-side mean over the completed passes) from a [`SplatGuide`] (see [`bdpt::sample`]); 0 (the
    /// default) traces every splat's ray.
    pub splat_roulette: f32,
    /// The random numbers: independent, or Owen-scrambled Sobol (see [`crate::sampling::sobol`]).
    pub sampler: SamplerKind,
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
            splat_roulette: 0.0,
            sampler: SamplerKind::Independent,
        }
    }
}

/// The stream domain of the splat roulette's uniform numbers (0 is the camera subpath's, 1 the light's): a
/// stream of its own, so that splat roulette changes no other random number of the sample.
pub const SPLAT_ROULETTE_DOMAIN: u64 = 2;

/// The thresholds of BDPT's splat roulette (see [`bdpt::sample`]), one per landing pixel, read-only during
/// a pass: τ_j = κ_s · the least, over pixel j and its 8 neighbours, of the max channel of the camera-side
/// mean over the passes completed before it (the film's `sum / count`; splats left out). The minimum keeps
/// an early firefly from setting a high threshold (with the mean alone, κ_s = 1 added 19 % relMSE on
/// cornell-caustic instead of 7 %: benches/README.md, "BDPT splat roulette, session 7"). Nothing of the
/// current pass enters, so the probability of tracing a splat is fixed before its uniform number is drawn
/// and the estimate stays unbiased; and the camera-side sums are bit-identical whatever the thread count
/// (each pixel's samples are summed by one task in sample order), so every roulette decision, and the ray
/// count, is too.
pub struct SplatGuide {
    tau: Vec<f32>,
    width: u32,
    /// The render's seed, which keys the roulette's stream with the sample's pixel and index.
    pub seed: u64,
}

impl SplatGuide {
    /// The guide of the passes in `film`, or None when it holds none or `kappa` is 0.
    pub fn from_film(film: &Film, kappa: f32, seed: u64) -> Option<Self> {
        if kappa <= 0.0 || film.batches == 0 {
            return None;
        }
        let mean: Vec<f32> = film
            .sum
            .iter()
            .zip(&film.count)
            .map(|(s, &c)| {
                if c > 0 {
                    (s.max_element() / c as f64) as f32
                } else {
                    0.0
                }
            })
            .collect();
        let (w, h) = (film.width as usize, film.height as usize);
        let tau = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                let mut m = f32::INFINITY;
                for yy in y.saturating_sub(1)..(y + 2).min(h) {
                    for xx in x.saturating_sub(1)..(x + 2).min(w) {
                        m = m.min(mean[yy * w + xx]);
                    }
                }
                kappa * m
            })
            .collect();
        Some(SplatGuide {
            tau,
            width: film.width,
            seed,
        })
    }

    /// τ of the pixel a splat at `raster` lands in (0: no roulette).
    #[inline]
    pub fn threshold(&self, raster: glam::Vec2) -> f32 {
        let x = (raster.x as u32).min(self.width - 1);
        let i = (raster.y as u32 * self.width + x) as usize;
        self.tau.get(i).copied().unwrap_or(0.0)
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
    /// The thresholds of BDPT's splat roulette, set by the render loop after each pass when
    /// [`IntegratorSettings::splat_roulette`] > 0 (None: every splat is traced).
    pub splat_guide: Option<Arc<SplatGuide>>,
    /// The splat roulette's stream of the current sample, with its (pixel, sample index) key.
    splat_stream: Option<((usize, u64), Sampler)>,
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
            splat_guide: None,
            splat_stream: None,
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

    /// The splat-roulette threshold τ of the pixel a splat at `raster` lands in: 0 (trace it) without a
    /// guide.
    #[inline(always)]
    pub fn splat_threshold(&self, raster: glam::Vec2) -> f32 {
        match &self.splat_guide {
            Some(g) => g.threshold(raster),
            None => 0.0,
        }
    }

    /// The next uniform number of the splat roulette's stream for the current sample of camera pixel
    /// `pixel` (sample index `self.current.2`): keyed by seed, pixel and sample index in the stream domain
    /// [`SPLAT_ROULETTE_DOMAIN`], so independent of every other number of the sample.
    #[inline(never)]
    pub fn splat_uniform(&mut self, pixel: usize) -> f32 {
        let key = (pixel, self.current.2);
        let seed = self.splat_guide.as_ref().map_or(0, |g| g.seed);
        match &mut self.splat_stream {
            Some((k, s)) if *k == key => s.next_1d(),
            other => {
                let mut s = Sampler::new(seed, pixel as u64, key.1, SPLAT_ROULETTE_DOMAIN);
                let x = s.next_1d();
                *other = Some((key, s));
                x
            }
        }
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
