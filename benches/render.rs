//! Rendering throughput on the bundled Cornell box (`scenes/cornell-box.json`, 64×64 instead of its
//! 512×512, the scene's max_depth of 16 segments, Russian roulette from 5):
//! - `render/path` and `render/bdpt`: camera samples per second of a whole `veach::render::render` call
//!   (4 spp per iteration, i.e. 16,384 camera samples; BDPT also traces one light subpath per sample), on
//!   1 and 2 threads. The rayon pool is built inside every call, as the CLI does (well under 1 % here).
//! - `bdpt_mis/weight`: `veach::integrators::bdpt::mis::weight` alone (balance heuristic), over the
//!   subpaths and connections of one BDPT sample per pixel, generated before timing exactly as
//!   `bdpt::sample` makes them (the resampled endpoint of s = 1 and t = 1 substituted as
//!   `bdpt::weight_with_endpoint` does). Throughput is in weights per second; the number of weights per
//!   camera sample is printed, so the share of BDPT time spent in MIS weights can be worked out.
//!
//! Run: `cargo bench --bench render` (filter with e.g. `cargo bench --bench render -- bdpt_mis`); prefix
//! `VEACH_BENCH_CLOCK=cpu` to measure process CPU time instead of wall time (see benches/common).
#[macro_use]
mod common;

use criterion::measurement::Measurement;
use criterion::{BenchmarkId, Criterion, Throughput};
use glam::Vec2;
use std::hint::black_box;
use std::path::Path;
use veach::integrators::bdpt::vertex::Vertex;
use veach::integrators::bdpt::{connect, mis, subpath};
use veach::integrators::{IntegratorKind, IntegratorSettings, ThreadState};
use veach::render::{render, RenderSettings};
use veach::sampling::{MisHeuristic, Sampler};
use veach::scene::Scene;

const RES: u32 = 64;
const SPP: u32 = 4;

fn cornell_box() -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.json");
    let (mut scene, warnings) = veach::scene_file::load(&path).expect("load the Cornell box");
    assert!(warnings.is_empty(), "{warnings:?}");
    scene.camera = scene.camera.with_resolution(RES, RES).expect("resolution");
    scene
}

fn integrator(scene: &Scene, kind: IntegratorKind) -> IntegratorSettings {
    IntegratorSettings {
        kind,
        max_depth: scene.defaults.max_depth,
        rr_depth: 5,
        // the CLI's defaults
        mis: match kind {
            IntegratorKind::Path => veach::integrators::path::DEFAULT_MIS,
            _ => MisHeuristic::Balance,
        },
        ..Default::default()
    }
}

fn bench_render<M: Measurement>(c: &mut Criterion<M>) {
    let scene = cornell_box();
    let mut g = c.benchmark_group(common::group_name("render"));
    g.throughput(Throughput::Elements((RES * RES * SPP) as u64));
    for (name, kind) in [
        ("path", IntegratorKind::Path),
        ("bdpt", IntegratorKind::Bdpt),
    ] {
        for threads in [1usize, 2] {
            let settings = RenderSettings {
                integrator: integrator(&scene, kind),
                spp: SPP,
                seed: 0,
                threads,
                ..Default::default()
            };
            g.bench_with_input(
                BenchmarkId::new(name, format!("{threads}t")),
                &settings,
                |b, st| {
                    b.iter(|| {
                        let out = render(&scene, st).expect("render");
                        black_box(out.stats.rays)
                    })
                },
            );
        }
    }
    g.finish();
}

/// The subpaths of one BDPT sample and the strategies (s, t) whose connection contributed, with the resampled
/// endpoint of s = 1 / t = 1.
struct Prepared {
    cam: Vec<Vertex>,
    light: Vec<Vertex>,
    conns: Vec<(usize, usize, Option<Vertex>)>,
}

/// One BDPT sample per pixel, made as `bdpt::sample` makes it (same seeds and sampler domains as a render).
fn prepare(scene: &Scene, settings: &IntegratorSettings) -> Vec<Prepared> {
    let mut ts = ThreadState::new(scene, settings);
    let (w, h) = (scene.camera.width, scene.camera.height);
    let max_depth = settings.max_depth;
    let mut out = Vec::with_capacity((w * h) as usize);
    for py in 0..h {
        for px in 0..w {
            let pixel = (py * w + px) as u64;
            let mut sampler = Sampler::new(0, pixel, 0, 0);
            let mut light_sampler = Sampler::new(0, pixel, 0, 1);
            let raster = Vec2::new(px as f32, py as f32) + sampler.next_2d();
            let mut cam = Vec::new();
            let mut light = Vec::new();
            subpath::camera_subpath(
                scene,
                raster,
                max_depth + 1,
                settings.rr_depth,
                &mut sampler,
                &mut cam,
                &mut ts,
            );
            subpath::light_subpath(
                scene,
                max_depth,
                settings.rr_depth,
                &mut light_sampler,
                &mut light,
                &mut ts,
            );
            let mut conns = Vec::new();
            for t in 1..=cam.len() {
                for s in 0..=light.len() {
                    let k = s + t - 1;
                    if k < 1 || k > max_depth as usize {
                        continue;
                    }
                    if let Some(conn) =
                        connect::connect(scene, &light, &cam, s, t, &mut sampler, &mut ts.rays)
                    {
                        conns.push((s, t, conn.sampled));
                    }
                }
            }
            out.push(Prepared { cam, light, conns });
        }
    }
    out
}

/// The MIS weights of every prepared connection, summed.
fn all_weights(
    scene: &Scene,
    heuristic: MisHeuristic,
    prepared: &mut [Prepared],
    scratch: &mut mis::MisScratch,
) -> f64 {
    let mut sum = 0.0f64;
    for p in prepared.iter_mut() {
        let Prepared { cam, light, conns } = p;
        for (s, t, sampled) in conns.iter() {
            let (s, t) = (*s, *t);
            let w = match sampled {
                Some(v) if t == 1 => {
                    let saved = std::mem::replace(&mut cam[0], *v);
                    let w = mis::weight(scene, light, cam, s, t, heuristic, scratch);
                    cam[0] = saved;
                    w
                }
                Some(v) if s == 1 => {
                    let pushed = light.is_empty();
                    if pushed {
                        light.push(*v);
                    }
                    let saved = std::mem::replace(&mut light[0], *v);
                    let w = mis::weight(scene, light, cam, s, t, heuristic, scratch);
                    light[0] = saved;
                    if pushed {
                        light.pop();
                    }
                    w
                }
                _ => mis::weight(scene, light, cam, s, t, heuristic, scratch),
            };
            sum += w as f64;
        }
    }
    sum
}

fn bench_mis<M: Measurement>(c: &mut Criterion<M>) {
    let scene = cornell_box();
    let settings = integrator(&scene, IntegratorKind::Bdpt);
    let mut prepared = prepare(&scene, &settings);
    let samples = prepared.len();
    let weights: usize = prepared.iter().map(|p| p.conns.len()).sum();
    let cam_v: usize = prepared.iter().map(|p| p.cam.len()).sum();
    let light_v: usize = prepared.iter().map(|p| p.light.len()).sum();
    eprintln!(
        "bdpt_mis: {samples} camera samples, {weights} weights ({:.1} per sample); \
         mean subpath vertices: camera {:.2}, light {:.2}",
        weights as f64 / samples as f64,
        cam_v as f64 / samples as f64,
        light_v as f64 / samples as f64
    );
    let mut scratch = mis::MisScratch::default();
    let mut g = c.benchmark_group(common::group_name("bdpt_mis"));
    g.throughput(Throughput::Elements(weights as u64));
    g.bench_function("weight", |b| {
        b.iter(|| {
            black_box(all_weights(
                &scene,
                settings.mis,
                &mut prepared,
                &mut scratch,
            ))
        })
    });
    g.finish();
}

bench_main!(bench_render, bench_mis);
