//! Rendering throughput on the bundled Cornell box (`scenes/cornell-box.json`, 64×64 instead of its
//! 512×512, the scene's max_depth of 16 segments, Russian roulette from 5):
//! - `render/path` and `render/bdpt`: camera samples per second of a whole `veach::render::render` call
//!   (4 spp per iteration, i.e. 16,384 camera samples; BDPT also traces one light subpath per sample), on
//!   1 and 2 threads. The rayon pool is built inside every call, as the CLI does (well under 1 % here).
//! - `bdpt_mis/walk` and `bdpt_mis/recursive`: the MIS weights alone (balance heuristic), over the
//!   subpaths and connections of one BDPT sample per pixel, generated before timing exactly as
//!   `bdpt::sample` makes them: the reference walk (`bdpt::weight_with_endpoint_walk`, O(k) per weight) and
//!   the renderer's O(1) weights from partial sums (`bdpt::weight_with_endpoint`, with the partial sums of
//!   each subpath pair accumulated inside the timed loop, once per sample as the renderer does). Throughput
//!   is in weights per second; the number of weights per camera sample is printed.
//! - `sample/{path,bdpt}/SCENE`: one camera sample per pixel of every gallery scene (32 pixels wide) through
//!   `integrators::sample_pixel`, without the film and the thread pool: samples per second.
//! - `bsdf/{construct,sample,eval,pdf}` and `light/sample_li`: the surface kernels at the first hits of
//!   the camera rays of every gallery scene (all their materials and lights): building the BSDF from the
//!   material (`Scene::bsdf`), sampling it, evaluating f and the density pair toward a fixed direction set,
//!   and next-event light sampling (the light choice and `Light::sample_li`, as `direct::sample_light`
//!   does). Random numbers are drawn before timing. Throughput is in calls per second.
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
use veach::bsdf::TransportMode;
use veach::geometry::SurfaceInteraction;
use veach::integrators::bdpt::vertex::Vertex;
use veach::integrators::bdpt::{self, connect, subpath, BdptBuffers};
use veach::integrators::{sample_pixel, IntegratorKind, IntegratorSettings, ThreadState};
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

/// The MIS weights of every prepared connection, summed: by the reference walk, or (`recursive`) from the
/// partial sums, accumulated once per sample as `bdpt::sample` does.
fn all_weights(
    scene: &Scene,
    settings: &IntegratorSettings,
    prepared: &mut [Prepared],
    buf: &mut BdptBuffers,
    recursive: bool,
) -> f64 {
    let mut sum = 0.0f64;
    for p in prepared.iter_mut() {
        std::mem::swap(&mut buf.cam, &mut p.cam);
        std::mem::swap(&mut buf.light, &mut p.light);
        if recursive {
            buf.prepare_mis(scene, settings.mis);
        }
        for (s, t, sampled) in p.conns.iter() {
            let w = if recursive {
                bdpt::weight_with_endpoint(scene, settings, buf, *s, *t, sampled.as_ref())
            } else {
                bdpt::weight_with_endpoint_walk(scene, settings, buf, *s, *t, sampled.as_ref())
            };
            sum += w as f64;
        }
        std::mem::swap(&mut buf.cam, &mut p.cam);
        std::mem::swap(&mut buf.light, &mut p.light);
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
    let mut buf = BdptBuffers::new(settings.max_depth);
    let mut g = c.benchmark_group(common::group_name("bdpt_mis"));
    g.throughput(Throughput::Elements(weights as u64));
    for (name, recursive) in [("walk", false), ("recursive", true)] {
        g.bench_function(name, |b| {
            b.iter(|| {
                black_box(all_weights(
                    &scene,
                    &settings,
                    &mut prepared,
                    &mut buf,
                    recursive,
                ))
            })
        });
    }
    g.finish();
}

/// The gallery scenes (`scenes/*.json` but the format example), 32 pixels wide.
fn gallery() -> Vec<(String, Scene)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .expect("scenes/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json") && !p.ends_with("example.json"))
        .collect();
    paths.sort();
    paths
        .into_iter()
        .map(|p| {
            let (mut scene, _) = veach::scene_file::load(&p).expect("load a gallery scene");
            let (w, h) = (scene.camera.width, scene.camera.height);
            let h = ((32.0 * h as f64 / w as f64).round() as u32).max(1);
            scene.camera = scene.camera.with_resolution(32, h).expect("resolution");
            (p.file_stem().unwrap().to_string_lossy().into_owned(), scene)
        })
        .collect()
}

fn bench_samples<M: Measurement>(c: &mut Criterion<M>) {
    let mut g = c.benchmark_group(common::group_name("sample"));
    for (name, scene) in gallery() {
        let (w, h) = (scene.camera.width, scene.camera.height);
        g.throughput(Throughput::Elements((w * h) as u64));
        for kind in [IntegratorKind::Path, IntegratorKind::Bdpt] {
            let settings = integrator(&scene, kind);
            let mut ts = ThreadState::new(&scene, &settings);
            let mut pass = 0u64;
            g.bench_function(BenchmarkId::new(kind.name(), &name), |b| {
                b.iter(|| {
                    let mut sum = veach::math::Rgb::ZERO;
                    for py in 0..h {
                        for px in 0..w {
                            let pixel = (py * w + px) as u64;
                            let mut sampler = Sampler::new(0, pixel, pass, 0);
                            let mut light_sampler = Sampler::new(0, pixel, pass, 1);
                            sum += sample_pixel(
                                &scene,
                                &settings,
                                px,
                                py,
                                &mut sampler,
                                &mut light_sampler,
                                &mut ts,
                            );
                        }
                    }
                    pass += 1;
                    black_box(sum)
                })
            });
        }
    }
    g.finish();
}

/// The first hit of every pixel's central camera ray in every gallery scene, with the direction back to the
/// camera.
fn first_hits() -> Vec<(usize, SurfaceInteraction, glam::Vec3)> {
    let scenes = gallery();
    let mut out = Vec::new();
    for (i, (_, scene)) in scenes.iter().enumerate() {
        for py in 0..scene.camera.height {
            for px in 0..scene.camera.width {
                let r = Vec2::new(px as f32 + 0.5, py as f32 + 0.5);
                let ray = scene.camera.generate_ray(r, Vec2::splat(0.5));
                if let Some(si) = scene.intersect(&ray) {
                    out.push((i, si, -ray.d));
                }
            }
        }
    }
    out
}

fn bench_surface<M: Measurement>(c: &mut Criterion<M>) {
    let scenes: Vec<Scene> = gallery().into_iter().map(|(_, s)| s).collect();
    let hits = first_hits();
    let n = hits.len() as u64;
    let bsdfs: Vec<_> = hits
        .iter()
        .map(|(i, si, wo)| (*i, scenes[*i].bsdf(si, *wo), *wo))
        .collect();
    let dirs: Vec<glam::Vec3> = (0..hits.len())
        .map(|k| {
            let mut s = Sampler::new(7, k as u64, 0, 0);
            veach::sampling::warp::square_to_uniform_sphere(s.next_2d())
        })
        .collect();
    // the random numbers of the sampling kernels, drawn before timing
    let uniforms: Vec<(f32, Vec2)> = (0..hits.len())
        .map(|k| {
            let mut s = Sampler::new(1, k as u64, 0, 0);
            (s.next_1d(), s.next_2d())
        })
        .collect();
    let mut g = c.benchmark_group(common::group_name("bsdf"));
    g.throughput(Throughput::Elements(n));
    g.bench_function("construct", |b| {
        b.iter(|| {
            let mut acc = 0.0f32;
            for (i, si, wo) in &hits {
                acc += scenes[*i].bsdf(si, *wo).abs_cos(*wo);
            }
            black_box(acc)
        })
    });
    g.bench_function("sample", |b| {
        let mut pass = 0u64;
        b.iter(|| {
            let mut acc = 0.0f32;
            for (k, (_, bsdf, wo)) in bsdfs.iter().enumerate() {
                let mut s = Sampler::new(1, k as u64, pass, 0);
                if let Some(bs) =
                    bsdf.sample(*wo, s.next_1d(), s.next_2d(), TransportMode::Radiance)
                {
                    acc += bs.pdf;
                }
            }
            pass += 1;
            black_box(acc)
        })
    });
    g.bench_function("eval", |b| {
        b.iter(|| {
            let mut acc = 0.0f32;
            for ((_, bsdf, wo), wi) in bsdfs.iter().zip(&dirs) {
                acc += bsdf.eval(*wo, *wi, TransportMode::Radiance).x;
            }
            black_box(acc)
        })
    });
    g.bench_function("pdf", |b| {
        b.iter(|| {
            let mut acc = 0.0f32;
            for ((_, bsdf, wo), wi) in bsdfs.iter().zip(&dirs) {
                acc += bsdf.pdf(*wo, *wi, TransportMode::Radiance).0;
            }
            black_box(acc)
        })
    });
    g.finish();
    let mut g = c.benchmark_group(common::group_name("light"));
    g.throughput(Throughput::Elements(n));
    g.bench_function("sample_li", |b| {
        // `direct::sample_light`'s two steps, on pre-drawn random numbers
        b.iter(|| {
            let mut acc = 0.0f32;
            for ((i, si, _), (u1, u2)) in hits.iter().zip(&uniforms) {
                let scene = &scenes[*i];
                if let Some((li, pmf, _)) = scene.light_sampler.sample(*u1) {
                    if let Some(ls) = scene.lights[li].sample_li(si.p, *u2) {
                        acc += pmf * ls.pdf;
                    }
                }
            }
            black_box(acc)
        })
    });
    g.finish();
}

bench_main!(bench_render, bench_mis, bench_samples, bench_surface);
