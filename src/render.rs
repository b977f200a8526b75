//! The render loop: passes of samples over the whole image, rows in parallel with rayon, one
//! [`ThreadState`] per worker thread (no sharing, no locks contended), deterministic results for a fixed seed
//! whatever the thread count (each sample's random stream is keyed by seed, pixel and sample index; only
//! the order of splat sums differs, within float rounding).
use crate::film::Film;
use crate::integrators::{sample_pixel_keyed, AuxImages, IntegratorSettings, ThreadState};
use crate::math::Rgb;
use crate::scene::Scene;
use crate::stats::{BadSampleTable, BadSamples, Estimator};
use anyhow::{anyhow, Result};
use glam::DVec3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

#[derive(Clone, Debug)]
pub struct RenderSettings {
    pub integrator: IntegratorSettings,
    /// Samples per pixel (the upper bound when a time limit is set).
    pub spp: u32,
    /// Stop starting new passes once this much wall time would be exceeded.
    pub time_limit: Option<Duration>,
    pub seed: u64,
    /// Worker threads; 0 uses every core.
    pub threads: usize,
    /// Index of the first sample (for renders split into sample ranges).
    pub sample_start: u64,
    pub progress: bool,
    /// Set from outside (Ctrl-C) to stop early; completed samples are kept.
    pub cancel: Option<Arc<AtomicBool>>,
    /// Samples per pixel in one pass (one batch of the error bars) [default: [`default_pass_spp`]].
    pub pass_spp: Option<u32>,
    /// On interruption, keep the samples of the unfinished pass in the film (a partial render), or drop them
    /// (a checkpoint, which must end on a pass boundary).
    pub keep_partial_pass: bool,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            integrator: IntegratorSettings::default(),
            spp: 16,
            time_limit: None,
            seed: 0,
            threads: 0,
            sample_start: 0,
            progress: false,
            cancel: None,
            pass_spp: None,
            keep_partial_pass: true,
        }
    }
}

#[derive(Clone, Debug, Default)]
pub struct RenderStats {
    pub wall: Duration,
    pub camera_samples: u64,
    pub light_paths: u64,
    pub rays: u64,
    /// Rejected contributions (NaN, infinite or negative), all together.
    pub bad: BadSamples,
    /// The same, by the estimator (path-tracer term, BDPT strategy, light-tracer splat) that formed them.
    pub bad_by_estimator: BadSampleTable,
    pub interrupted: bool,
    pub threads: usize,
    /// Complete passes' samples per pixel rendered by this call.
    pub samples_per_pixel: u32,
}

pub struct RenderOutput {
    pub film: Film,
    pub aux: Option<AuxImages>,
    pub stats: RenderStats,
}

impl RenderOutput {
    /// Per-strategy / per-depth images normalized like the film (÷ samples per pixel).
    pub fn aux_scale(&self) -> f32 {
        let spp = self.stats.camera_samples as f64 / self.film.pixel_count().max(1) as f64;
        if spp > 0.0 {
            (1.0 / spp) as f32
        } else {
            0.0
        }
    }
}

/// Rows of the image in one task of a pass: small, so that the threads end a pass within a fraction of a
/// millisecond of each other (one 256-pixel row at 1 spp is about 0.4 ms of path tracing), and yet far longer
/// than taking a task costs.
const ROWS_PER_TASK: u32 = 1;

/// Pixels per parallel job when gathering splats and adding a pass to the film.
const PIXELS_PER_JOB: usize = 4096;

/// A thread's state on cache lines of its own: one thread's counters (written at every ray) never share a
/// line with another thread's state.
#[repr(align(128))]
struct Padded<T>(T);

/// Adds one thread's splat buffer into the pass's (in f64) and clears it; `first` overwrites the pass's
/// buffer instead (the first thread of the gather: 0 + x = x, and a buffer of non-negative sums holds no -0).
fn gather_splats(pass: &mut [DVec3], thread: &mut [Rgb], first: bool) {
    pass.par_iter_mut()
        .zip(thread.par_iter_mut())
        .with_min_len(PIXELS_PER_JOB)
        .for_each(|(a, b)| {
            if first {
                *a = b.as_dvec3();
            } else {
                *a += b.as_dvec3();
            }
            *b = Rgb::ZERO;
        });
}

/// What the render loop reports after each pass.
pub struct PassInfo {
    /// Index of the next sample to render (one past the last complete pass).
    pub next_sample: u64,
    /// Samples per pixel done so far in this render call.
    pub done: u32,
    pub elapsed: Duration,
}

/// The number of samples per pixel in one pass (one batch of the error bars): about a million samples per
/// pass, fewer when that would leave fewer than 16 batches.
pub fn default_pass_spp(npix: u64, spp: u32, time_limited: bool) -> u32 {
    let target: u64 = if time_limited { 1 << 16 } else { 1 << 20 };
    let by_size = (target / npix.max(1)).clamp(1, 1 << 16) as u32;
    if time_limited {
        by_size
    } else {
        by_size.min((spp / 16).max(1))
    }
}

/// Bytes the render will hold at once: the film's accumulators and one pass's buffers, one splat buffer per
/// thread (splatting integrators), debug images per thread, the output images, and the scene's geometry,
/// BVH and flat triangles' shading frames. `threads` is the resolved count (not 0).
pub fn estimate_memory(scene: &Scene, integrator: &IntegratorSettings, threads: usize) -> u64 {
    let npix = scene.camera.width as u64 * scene.camera.height as u64;
    let threads = threads as u64;
    // film (`Film`): sum, splat, batch_sq (3 × 24 B) and count (4 B); pass buffers: sum (12 B), count (4 B);
    // the final image (12 B) and its PNG preview (3 B)
    let mut per_pixel: u64 = 3 * 24 + 4 + 12 + 4 + 12 + 3;
    if integrator.kind.splats() {
        // the pass's gathered splats (24 B) and each thread's own buffer (12 B)
        per_pixel += 24 + 12 * threads;
    }
    let aux = &integrator.aux;
    let images = aux.strategies_up_to.map_or(0, |k| {
        let k = k.min(integrator.max_depth) as u64;
        2 * (k * (k + 3) / 2)
    }) + if aux.per_depth {
        integrator.max_depth as u64 + 1
    } else {
        0
    };
    per_pixel += images * 12 * threads;
    let geometry = scene.triangle_count() as u64 * 160
        + scene
            .meshes
            .iter()
            .map(|m| m.positions.len() as u64 * 32)
            .sum::<u64>()
        + scene
            .flat_frames
            .iter()
            .map(|f| (f.len() * std::mem::size_of::<crate::math::Frame>()) as u64)
            .sum::<u64>();
    npix.saturating_mul(per_pixel).saturating_add(geometry)
}

/// Available memory in bytes: MemAvailable from /proc/meminfo (Linux), capped by the environment variable
/// `VEACH_MAX_MEMORY` (bytes) when set; None if neither is known.
pub fn available_memory() -> Option<u64> {
    let cap = std::env::var("VEACH_MAX_MEMORY")
        .ok()
        .and_then(|v| v.trim().parse::<u64>().ok());
    let meminfo = (|| {
        let text = std::fs::read_to_string("/proc/meminfo").ok()?;
        let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
        let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
        Some(kb * 1024)
    })();
    match (meminfo, cap) {
        (Some(a), Some(c)) => Some(a.min(c)),
        (a, c) => a.or(c),
    }
}

/// The worker threads a render uses: `threads`, or every core for 0.
pub fn resolve_threads(threads: usize) -> usize {
    if threads == 0 {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    } else {
        threads
    }
}

/// Refuses a render whose memory estimate ([`estimate_memory`]) exceeds the available memory, before
/// anything large is allocated.
pub fn check_memory(scene: &Scene, integrator: &IntegratorSettings, threads: usize) -> Result<()> {
    let threads = resolve_threads(threads);
    let need = estimate_memory(scene, integrator, threads);
    if let Some(avail) = available_memory() {
        if need > avail {
            let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
            return Err(anyhow!(
                "this render needs about {:.2} GiB ({}x{} pixels: film, per-thread buffers, debug images) but only {:.2} GiB are available: \
                 lower the resolution, the number of threads or the debug images",
                gib(need),
                scene.camera.width,
                scene.camera.height,
                gib(avail)
            ));
        }
    }
    Ok(())
}

/// Renders `scene` into a new film.
pub fn render(scene: &Scene, settings: &RenderSettings) -> Result<RenderOutput> {
    check_memory(scene, &settings.integrator, settings.threads)?;
    let mut film = Film::new(scene.camera.width, scene.camera.height);
    let (stats, aux) = render_into(scene, settings, &mut film, |_, _| true)?;
    Ok(RenderOutput { film, aux, stats })
}

/// Renders samples `settings.sample_start ..` into `film` (which may already hold earlier samples), calling
/// `on_pass` after every complete pass; rendering stops when it returns false, when `settings.spp` samples are
/// done, when the time limit would be exceeded, or on cancellation (the interrupted pass is kept in the
/// estimate, not in the error bars).
pub fn render_into(
    scene: &Scene,
    settings: &RenderSettings,
    film: &mut Film,
    mut on_pass: impl FnMut(&PassInfo, &Film) -> bool + Send,
) -> Result<(RenderStats, Option<AuxImages>)> {
    let threads = resolve_threads(settings.threads);
    check_memory(scene, &settings.integrator, threads)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| anyhow!("cannot start {threads} render threads: {e}"))?;
    let (w, h) = (scene.camera.width, scene.camera.height);
    if film.width != w || film.height != h {
        return Err(anyhow!(
            "internal error: film {}x{} for a {w}x{h} camera",
            film.width,
            film.height
        ));
    }
    let npix = w as u64 * h as u64;
    let states: Vec<Padded<Mutex<ThreadState>>> = (0..threads)
        .map(|_| Padded(Mutex::new(ThreadState::new(scene, &settings.integrator))))
        .collect();
    let start = Instant::now();
    let progress = make_progress(settings, npix);
    let cancelled = || {
        settings
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
    };
    let mut done: u32 = 0;
    let mut interrupted = false;
    let pass_target = settings
        .pass_spp
        .unwrap_or_else(|| default_pass_spp(npix, settings.spp, settings.time_limit.is_some()))
        .max(1);
    let splats = settings.integrator.kind.splats();
    let mut pass_sum = vec![Rgb::ZERO; npix as usize];
    let mut pass_count = vec![0u32; npix as usize];
    let mut pass_splat = vec![DVec3::ZERO; if splats { npix as usize } else { 0 }];
    let mut light_paths_before = 0u64;
    let mut stats = RenderStats {
        threads,
        ..Default::default()
    };
    // The whole loop runs on one of the pool's threads, which takes part in every pass: no hand-over to and
    // from the calling thread at each pass's start and end.
    pool.install(|| {
        while done < settings.spp {
            if cancelled() {
                interrupted = true;
                break;
            }
            let pass_start = Instant::now();
            let pass_spp = pass_target.min(settings.spp - done);
            let first = settings.sample_start + done as u64;
            let row_len = w as usize * ROWS_PER_TASK as usize;
            let cancel_seen = AtomicBool::new(false);
            // One task per ROWS_PER_TASK rows (`with_max_len(1)`: rayon splits down to single tasks, so
            // a thread that runs out of work takes a task from the other's half until none is left). Every
            // task writes every pixel of its rows, so the pass buffers need no clearing.
            pass_sum
                .par_chunks_mut(row_len)
                .zip(pass_count.par_chunks_mut(row_len))
                .enumerate()
                .with_max_len(1)
                .for_each(|(chunk, (sum, count))| {
                    if cancelled() {
                        cancel_seen.store(true, Ordering::Relaxed);
                        sum.fill(Rgb::ZERO);
                        count.fill(0);
                        return;
                    }
                    let ti = rayon::current_thread_index().unwrap_or(0) % states.len();
                    let mut ts = states[ti].0.lock().expect("render thread state");
                    let y0 = chunk as u32 * ROWS_PER_TASK;
                    for (i, (s, c)) in sum.iter_mut().zip(count.iter_mut()).enumerate() {
                        let px = (i as u32) % w;
                        let py = y0 + (i as u32) / w;
                        let mut acc = Rgb::ZERO;
                        for k in 0..pass_spp {
                            let sample_index = first + k as u64;
                            ts.current = (px, py, sample_index);
                            let v = sample_pixel_keyed(
                                scene,
                                &settings.integrator,
                                px,
                                py,
                                settings.seed,
                                sample_index,
                                &mut ts,
                            );
                            if let Some(v) = ts.admit(Estimator::Sample, v) {
                                acc += v;
                            }
                        }
                        *s = acc;
                        *c = pass_spp;
                    }
                    if let (Some(p), None) = (&progress, settings.time_limit) {
                        p.inc(sum.len() as u64 * pass_spp as u64);
                    }
                });
            // gather this pass's splats: the per-thread f32 buffers summed in thread order into f64, each
            // sweep over the pixels in parallel
            let mut light_paths = 0u64;
            for (t, st) in states.iter().enumerate() {
                let mut ts = st.0.lock().expect("render thread state");
                light_paths += ts.light_paths;
                if splats {
                    gather_splats(&mut pass_splat, &mut ts.splat, t == 0);
                }
            }
            let pass_light_paths = light_paths - light_paths_before;
            light_paths_before = light_paths;
            if cancel_seen.load(Ordering::Relaxed) {
                if settings.keep_partial_pass {
                    film.add_partial(&pass_sum, &pass_count, &pass_splat, pass_light_paths);
                }
                interrupted = true;
                break;
            }
            film.add_batch(&pass_sum, pass_spp, &pass_splat, pass_light_paths);
            done += pass_spp;
            let elapsed = start.elapsed();
            let info = PassInfo {
                next_sample: settings.sample_start + done as u64,
                done,
                elapsed,
            };
            if !on_pass(&info, film) {
                break;
            }
            if let Some(limit) = settings.time_limit {
                if let Some(p) = &progress {
                    p.set_position(elapsed.as_millis().min(limit.as_millis()) as u64);
                }
                if elapsed + pass_start.elapsed() > limit {
                    break;
                }
            }
        }
    });
    if let Some(p) = &progress {
        p.finish_and_clear();
    }
    stats.wall = start.elapsed();
    stats.interrupted = interrupted;
    stats.samples_per_pixel = done;
    let mut aux: Option<AuxImages> = None;
    for st in states {
        let ts = st.0.into_inner().expect("render thread state");
        stats.rays += ts.rays;
        stats.light_paths += ts.light_paths;
        stats.bad_by_estimator.merge(&ts.bad);
        if ts.aux.enabled() {
            match &mut aux {
                Some(a) => a.merge(&ts.aux),
                None => aux = Some(ts.aux),
            }
        }
    }
    stats.bad = stats.bad_by_estimator.total();
    stats.camera_samples = film.count.iter().map(|&c| c as u64).sum();
    Ok((stats, aux))
}

fn make_progress(settings: &RenderSettings, npix: u64) -> Option<indicatif::ProgressBar> {
    if !settings.progress {
        return None;
    }
    use indicatif::{ProgressBar, ProgressStyle};
    let bar = match settings.time_limit {
        Some(limit) => {
            let b = ProgressBar::new(limit.as_millis() as u64);
            b.set_style(
                ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {bar:40} time budget {percent}%  eta {eta}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            b
        }
        None => {
            let b = ProgressBar::new(npix * settings.spp as u64);
            b.set_style(
                ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {bar:40} {percent}% {per_sec} eta {eta}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            b
        }
    };
    bar.set_draw_target(indicatif::ProgressDrawTarget::stderr_with_hz(4));
    Some(bar)
}

/// Convenience for tests and tools: the final image of a render.
pub fn render_image(scene: &Scene, settings: &RenderSettings) -> Result<Vec<Rgb>> {
    Ok(render(scene, settings)?.film.image())
}
