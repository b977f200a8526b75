//! The render loop: passes of samples over the whole image, rows in parallel with rayon, one
//! [`ThreadState`] per worker thread (no sharing, no locks contended), deterministic results for a fixed seed
//! whatever the thread count (each sample's random stream is keyed by seed, pixel and sample index; only
//! the order of splat sums differs, within float rounding).
use crate::film::Film;
use crate::integrators::{sample_pixel, AuxImages, IntegratorSettings, ThreadState};
use crate::math::Rgb;
use crate::sampling::Sampler;
use crate::scene::Scene;
use crate::stats::{is_valid_contribution, BadSamples};
use anyhow::{anyhow, Result};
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
        }
    }
}

#[derive(Clone, Debug, Default)]
pub struct RenderStats {
    pub wall: Duration,
    pub camera_samples: u64,
    pub light_paths: u64,
    pub rays: u64,
    pub bad: BadSamples,
    pub interrupted: bool,
    pub threads: usize,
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

const ROWS_PER_TASK: u32 = 2;

/// Renders `scene`. Fails only on setup errors (thread pool).
pub fn render(scene: &Scene, settings: &RenderSettings) -> Result<RenderOutput> {
    let threads = if settings.threads == 0 {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    } else {
        settings.threads
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| anyhow!("cannot start {threads} render threads: {e}"))?;
    let (w, h) = (scene.camera.width, scene.camera.height);
    let npix = w as u64 * h as u64;
    let mut film = Film::new(w, h);
    let states: Vec<Mutex<ThreadState>> = (0..threads)
        .map(|_| Mutex::new(ThreadState::new(scene, &settings.integrator)))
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
    // aim for passes of about a million samples so progress, time limits and interruption stay responsive
    let pass_samples: u64 = if settings.time_limit.is_some() {
        1 << 16
    } else {
        1 << 20
    };
    let per_pass_target = (pass_samples / npix.max(1)).clamp(1, 1 << 16) as u32;
    while done < settings.spp {
        if cancelled() {
            interrupted = true;
            break;
        }
        let pass_start = Instant::now();
        let pass_spp = per_pass_target.min(settings.spp - done);
        let first = settings.sample_start + done as u64;
        let row_len = w as usize * ROWS_PER_TASK as usize;
        let cancel_seen = AtomicBool::new(false);
        pool.install(|| {
            film.sum
                .par_chunks_mut(row_len)
                .zip(film.sum_sq.par_chunks_mut(row_len))
                .zip(film.count.par_chunks_mut(row_len))
                .enumerate()
                .for_each(|(chunk, ((sum, sum_sq), count))| {
                    if cancelled() {
                        cancel_seen.store(true, Ordering::Relaxed);
                        return;
                    }
                    let ti = rayon::current_thread_index().unwrap_or(0) % states.len();
                    let mut ts = states[ti].lock().expect("render thread state");
                    let y0 = chunk as u32 * ROWS_PER_TASK;
                    for (i, ((s, q), c)) in sum
                        .iter_mut()
                        .zip(sum_sq.iter_mut())
                        .zip(count.iter_mut())
                        .enumerate()
                    {
                        let px = (i as u32) % w;
                        let py = y0 + (i as u32) / w;
                        let pixel_index = py as u64 * w as u64 + px as u64;
                        for k in 0..pass_spp {
                            let sample_index = first + k as u64;
                            ts.current = (px, py, sample_index);
                            let mut sampler =
                                Sampler::new(settings.seed, pixel_index, sample_index, 0);
                            let mut light_sampler =
                                Sampler::new(settings.seed, pixel_index, sample_index, 1);
                            let v = sample_pixel(
                                scene,
                                &settings.integrator,
                                px,
                                py,
                                &mut sampler,
                                &mut light_sampler,
                                &mut ts,
                            );
                            if is_valid_contribution(v) {
                                *s += v;
                                *q += v * v;
                            } else {
                                ts.bad.record(px, py, sample_index);
                            }
                            *c += 1;
                        }
                    }
                    if let (Some(p), None) = (&progress, settings.time_limit) {
                        p.inc(sum.len() as u64 * pass_spp as u64);
                    }
                });
        });
        if cancel_seen.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        done += pass_spp;
        if let Some(limit) = settings.time_limit {
            let elapsed = start.elapsed();
            let pass_time = pass_start.elapsed();
            if let Some(p) = &progress {
                p.set_position(elapsed.as_millis().min(limit.as_millis()) as u64);
            }
            if elapsed + pass_time > limit {
                break;
            }
        }
    }
    if let Some(p) = &progress {
        p.finish_and_clear();
    }
    let wall = start.elapsed();
    let mut stats = RenderStats {
        wall,
        interrupted,
        threads,
        ..Default::default()
    };
    let mut aux: Option<AuxImages> = None;
    for st in states {
        let ts = st.into_inner().expect("render thread state");
        stats.rays += ts.rays;
        stats.light_paths += ts.light_paths;
        stats.bad.merge(&ts.bad);
        if !ts.splat.is_empty() {
            film.add_splats(&ts.splat);
        }
        if ts.aux.enabled() {
            match &mut aux {
                Some(a) => a.merge(&ts.aux),
                None => aux = Some(ts.aux),
            }
        }
    }
    stats.camera_samples = film.count.iter().map(|&c| c as u64).sum();
    film.light_paths = stats.light_paths;
    Ok(RenderOutput { film, aux, stats })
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
