//! Ray throughput of the BVH wrapper (`veach::geometry::Accel`, veach's wide BVH built from obvhs's BVH2) on a procedurally generated
//! mesh of about one million triangles: a UV sphere with a bumpy, noise-like displacement.
//!
//! Three ray sets, all generated before timing:
//! - `camera`: one primary ray through the centre of every pixel of a 512×512 pinhole camera (coherent);
//! - `incoherent`: random origins inside the mesh bounds, uniformly random directions;
//! - `occlusion`: `any_hit` on finite segments between two random points inside the bounds (shadow rays).
//!
//! Each set runs on a rayon pool of 1 and of 2 threads, the rays split into chunks of [`CHUNK`].
//! Criterion reports rays/s (`Throughput::Elements` = rays per iteration).
//!
//! Run: `cargo bench --bench bvh` (filter with e.g. `cargo bench --bench bvh -- incoherent`); prefix
//! `VEACH_BENCH_CLOCK=cpu` to measure process CPU time instead of wall time (see benches/common).
//!
//! Driver mode, without criterion, for callgrind and side-by-side timing of two builds:
//! `VEACH_BVH_DRIVER=camera,incoherent,occlusion [VEACH_BVH_RAYS=N] [VEACH_BVH_REPEAT=R]
//! target/release/deps/bvh-HASH` traces the first N rays of each named set R times on the calling thread
//! (no rayon) and prints the kernel, the build time of the `Accel` (wall and process CPU time), then, per pass,
//! the thread's CPU time as M rays per CPU-second and a checksum of the
//! results (hit count and sum of distances, which two correct builds must agree on). The set
//! `occlusion-closest` traces closest hits (not `any_hit`) on the occlusion rays. The set `offset`
//! times only `offset_ray_origin` on the occlusion rays' origins, the shadow-ray set-up outside the BVH. Under callgrind,
//! `--collect-atstart=no --toggle-collect='bvh::driver_*'` counts only the ray kernels.
//!
//! Dump mode, for benches/embree (the same mesh and rays traced by Embree 3): `VEACH_BVH_DUMP=DIR
//! target/release/deps/bvh-HASH` writes into DIR, little-endian, `vertices.f32` (x, y, z of every mesh vertex),
//! `indices.u32` (three vertex indices per triangle), exactly as given to `Accel::new`, and `camera.rays`,
//! `incoherent.rays`, `occlusion.rays` (seven f32 per ray: origin, direction, t_max), then traces every set on
//! the calling thread and writes its checksums to `checksums.txt` (lines `SET hits N sum_t T` for closest hits,
//! `occlusion blocked N` for `any_hit`, and `occlusion-closest hits N sum_t T`, closest hits on the occlusion
//! rays).
//!
//! All modes use the traversal kernel `Accel::new` picks (AVX2 where the CPU has it); `VEACH_BVH_KERNEL=baseline`
//! forces the SSE2 baseline (the driver prints which kernel ran).
#[macro_use]
mod common;

use criterion::measurement::Measurement;
use criterion::{BenchmarkId, Criterion, Throughput};
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::hint::black_box;
use std::time::Instant;
use veach::camera::Camera;
use veach::geometry::{Accel, Mesh};
use veach::math::{offset_ray_origin, Ray};
use veach::sampling::warp::square_to_uniform_sphere;
use veach::sampling::Sampler;

/// Rays per rayon task.
const CHUNK: usize = 1024;
/// Rays per set (the camera set is 512×512).
const RAYS: usize = 512 * 512;
/// Subdivisions of the UV sphere: 2·500·1000 − 2·1000 = 998,000 triangles.
const N_THETA: u32 = 500;
const N_PHI: u32 = 1000;

/// A unit sphere displaced along its normal by a few octaves of product-of-sines "noise" (±5 %).
fn bumpy_sphere() -> Mesh {
    let mut m = Mesh::uv_sphere(Vec3::ZERO, 1.0, N_THETA, N_PHI);
    for p in &mut m.positions {
        let n = p.normalize_or_zero();
        let mut h = 0.0;
        let mut f = 3.0;
        let mut a = 0.03;
        for o in 0..4 {
            let ph = o as f32 * 1.7;
            h += a
                * (f * n.x + ph).sin()
                * (f * 1.3 * n.y + 2.0 * ph).sin()
                * (f * 0.7 * n.z - ph).sin();
            f *= 2.9;
            a *= 0.5;
        }
        *p = n * (1.0 + h);
    }
    m.normals = None;
    m
}

fn camera_rays() -> Vec<Ray> {
    let side = (RAYS as f64).sqrt() as u32;
    let cam = Camera::new(
        Vec3::new(0.0, 0.3, 3.2),
        Vec3::ZERO,
        Vec3::Y,
        40.0,
        side,
        side,
        0.0,
        1.0,
    )
    .expect("camera");
    let mut rays = Vec::with_capacity(RAYS);
    for y in 0..side {
        for x in 0..side {
            let r = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            rays.push(cam.generate_ray(r, Vec2::splat(0.5)));
        }
    }
    rays
}

fn point_in(s: &mut Sampler, lo: Vec3, hi: Vec3) -> Vec3 {
    let u = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d());
    lo + (hi - lo) * u
}

fn incoherent_rays(lo: Vec3, hi: Vec3) -> Vec<Ray> {
    let mut s = Sampler::new(1, 0, 0, 0);
    (0..RAYS)
        .map(|_| {
            let o = point_in(&mut s, lo, hi);
            let d = square_to_uniform_sphere(s.next_2d());
            Ray::new(o, d, f32::INFINITY)
        })
        .collect()
}

fn shadow_rays(lo: Vec3, hi: Vec3) -> Vec<Ray> {
    let mut s = Sampler::new(2, 0, 0, 0);
    (0..RAYS)
        .map(|_| {
            let a = point_in(&mut s, lo, hi);
            let b = point_in(&mut s, lo, hi);
            let d = b - a;
            let len = d.length();
            Ray::new(a, d / len, len)
        })
        .collect()
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("rayon pool")
}

/// Closest hits of every ray: (hit count, sum of distances), so nothing can be optimized away.
fn trace_closest(accel: &Accel, rays: &[Ray]) -> (usize, f64) {
    rays.par_chunks(CHUNK)
        .map(|c| {
            let mut n = 0usize;
            let mut t = 0.0f64;
            for r in c {
                if let Some(h) = accel.closest_hit(r) {
                    n += 1;
                    t += h.t as f64;
                }
            }
            (n, t)
        })
        .reduce(|| (0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1))
}

fn trace_any(accel: &Accel, rays: &[Ray]) -> usize {
    rays.par_chunks(CHUNK)
        .map(|c| c.iter().filter(|r| accel.any_hit(r)).count())
        .sum()
}

/// Closest hits of `rays` on the calling thread: (hit count, sum of distances).
#[inline(never)]
fn driver_closest(accel: &Accel, rays: &[Ray]) -> (usize, f64) {
    let mut n = 0usize;
    let mut t = 0.0f64;
    for r in rays {
        if let Some(h) = accel.closest_hit(r) {
            n += 1;
            t += h.t as f64;
        }
    }
    (n, t)
}

/// Blocked segments of `rays` on the calling thread.
#[inline(never)]
fn driver_any(accel: &Accel, rays: &[Ray]) -> usize {
    rays.iter().filter(|r| accel.any_hit(r)).count()
}

/// Shadow-ray origins: `offset_ray_origin` of every ray's origin along its direction (as a surface normal),
/// summed so nothing is optimized away.
#[inline(never)]
fn driver_offset(rays: &[Ray]) -> f64 {
    rays.iter()
        .map(|r| {
            let p = offset_ray_origin(r.o, r.d);
            (p.x + p.y + p.z) as f64
        })
        .sum()
}

/// CPU time of the calling thread.
fn thread_cpu_time() -> f64 {
    cpu_time(false)
}

/// CPU time of the whole process (`process`) or of the calling thread.
fn cpu_time(process: bool) -> f64 {
    #[cfg(unix)]
    {
        let id = if process {
            libc::CLOCK_PROCESS_CPUTIME_ID
        } else {
            libc::CLOCK_THREAD_CPUTIME_ID
        };
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `ts` is a valid, writable timespec and the clock id is a constant the platform defines.
        let rc = unsafe { libc::clock_gettime(id, &mut ts) };
        assert_eq!(rc, 0, "clock_gettime({id}) failed");
        ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64
    }
    #[cfg(not(unix))]
    {
        let _ = process;
        panic!("the BVH driver needs a Unix system (clock_gettime)")
    }
}

/// The driver mode described in the module documentation.
fn driver(kinds: &str) {
    let n: usize = std::env::var("VEACH_BVH_RAYS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(RAYS)
        .min(RAYS);
    let repeat: usize = std::env::var("VEACH_BVH_REPEAT")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let mesh = bumpy_sphere();
    let (t0, c0) = (Instant::now(), cpu_time(true));
    let accel = Accel::new(std::slice::from_ref(&mesh), &[]);
    let (wall, cpu) = (t0.elapsed().as_secs_f64(), cpu_time(true) - c0);
    let b = accel.bounds();
    println!("kernel: {:?}", accel.kernel());
    println!("build: {wall:.3} s ({cpu:.3} CPU-s)");
    for kind in kinds.split(',') {
        let rays = match kind {
            "camera" => camera_rays(),
            "incoherent" => incoherent_rays(b.min, b.max),
            "occlusion" | "occlusion-closest" | "offset" => shadow_rays(b.min, b.max),
            _ => panic!(
                "VEACH_BVH_DRIVER: unknown ray set {kind:?} \
                 (camera, incoherent, occlusion, occlusion-closest, offset)"
            ),
        };
        let rays = &rays[..n];
        for _ in 0..repeat {
            let t0 = thread_cpu_time();
            let check = if kind == "offset" {
                format!("sum {:.6}", driver_offset(black_box(rays)))
            } else if kind == "occlusion" {
                format!("{} blocked", driver_any(&accel, black_box(rays)))
            } else {
                let (hits, t) = driver_closest(&accel, black_box(rays));
                format!("{hits} hits, sum t {t:.6}")
            };
            let dt = thread_cpu_time() - t0;
            println!(
                "{kind}: {:.3} M rays/CPU-s ({n} rays; {check})",
                n as f64 / dt * 1e-6
            );
        }
    }
}

/// Appends the little-endian bytes of `values` to `out`.
fn put_f32s(out: &mut Vec<u8>, values: impl IntoIterator<Item = f32>) {
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// The dump mode described in the module documentation.
fn dump(dir: &str) {
    let dir = std::path::Path::new(dir);
    std::fs::create_dir_all(dir).expect("VEACH_BVH_DUMP: create the directory");
    let write = |name: &str, bytes: &[u8]| {
        std::fs::write(dir.join(name), bytes)
            .unwrap_or_else(|e| panic!("VEACH_BVH_DUMP: {name}: {e}"));
    };
    let mesh = bumpy_sphere();
    let accel = Accel::new(std::slice::from_ref(&mesh), &[]);
    let b = accel.bounds();
    let mut bytes = Vec::new();
    put_f32s(&mut bytes, mesh.positions.iter().flat_map(|p| p.to_array()));
    write("vertices.f32", &bytes);
    bytes.clear();
    for i in mesh.indices.iter().flatten() {
        bytes.extend_from_slice(&i.to_le_bytes());
    }
    write("indices.u32", &bytes);
    let mut checks = format!(
        "kernel {:?}\nvertices {}\ntriangles {}\n",
        accel.kernel(),
        mesh.positions.len(),
        mesh.indices.len()
    );
    let sets = [
        ("camera", camera_rays()),
        ("incoherent", incoherent_rays(b.min, b.max)),
        ("occlusion", shadow_rays(b.min, b.max)),
    ];
    for (name, rays) in &sets {
        bytes.clear();
        for r in rays {
            put_f32s(&mut bytes, r.o.to_array());
            put_f32s(&mut bytes, r.d.to_array());
            put_f32s(&mut bytes, [r.t_max]);
        }
        write(&format!("{name}.rays"), &bytes);
        if *name == "occlusion" {
            let blocked = driver_any(&accel, rays);
            let (hits, t) = driver_closest(&accel, rays);
            checks += &format!("{name} blocked {blocked}\n");
            checks += &format!("{name}-closest hits {hits} sum_t {t:.9}\n");
        } else {
            let (hits, t) = driver_closest(&accel, rays);
            checks += &format!("{name} hits {hits} sum_t {t:.9}\n");
        }
    }
    write("checksums.txt", checks.as_bytes());
    print!("{checks}");
    println!("dumped to {}", dir.display());
}

fn bench_bvh<M: Measurement>(c: &mut Criterion<M>) {
    if let Ok(dir) = std::env::var("VEACH_BVH_DUMP") {
        dump(&dir);
        std::process::exit(0);
    }
    if let Ok(kinds) = std::env::var("VEACH_BVH_DRIVER") {
        driver(&kinds);
        std::process::exit(0);
    }
    let mesh = bumpy_sphere();
    let t0 = Instant::now();
    let accel = Accel::new(std::slice::from_ref(&mesh), &[]);
    let build = t0.elapsed();
    let b = accel.bounds();
    eprintln!(
        "bvh: {} triangles, wide BVH built in {:.2} s, {:?} kernel; bounds {:?} .. {:?}",
        accel.triangle_count(),
        build.as_secs_f64(),
        accel.kernel(),
        b.min,
        b.max
    );
    let sets = [
        ("camera", camera_rays()),
        ("incoherent", incoherent_rays(b.min, b.max)),
    ];
    let shadow = shadow_rays(b.min, b.max);
    let pools = [(1usize, pool(1)), (2, pool(2))];

    for (name, rays) in &sets {
        let (hits, _) = pools[0].1.install(|| trace_closest(&accel, rays));
        eprintln!(
            "bvh: {name}: {} rays, {:.1} % hit",
            rays.len(),
            100.0 * hits as f64 / rays.len() as f64
        );
    }
    let blocked = pools[0].1.install(|| trace_any(&accel, &shadow));
    eprintln!(
        "bvh: occlusion: {} segments, {:.1} % blocked",
        shadow.len(),
        100.0 * blocked as f64 / shadow.len() as f64
    );

    let mut g = c.benchmark_group(common::group_name("closest_hit"));
    g.throughput(Throughput::Elements(RAYS as u64));
    for (name, rays) in &sets {
        for (threads, p) in &pools {
            g.bench_with_input(
                BenchmarkId::new(*name, format!("{threads}t")),
                rays,
                |bch, rays| bch.iter(|| p.install(|| black_box(trace_closest(&accel, rays)))),
            );
        }
    }
    g.finish();

    let mut g = c.benchmark_group(common::group_name("any_hit"));
    g.throughput(Throughput::Elements(RAYS as u64));
    for (threads, p) in &pools {
        g.bench_with_input(
            BenchmarkId::new("occlusion", format!("{threads}t")),
            &shadow,
            |bch, rays| bch.iter(|| p.install(|| black_box(trace_any(&accel, rays)))),
        );
    }
    g.finish();
}

bench_main!(bench_bvh);
