//! A fixed seed gives the same image whatever the number of threads: every sample's random stream is keyed
//! by (seed, pixel, sample index), never by the thread or the order of work. The path tracer's image is
//! bitwise identical for 1, 2 and 3 threads. BDPT and the light tracer splat light-path contributions into
//! per-thread f32 buffers summed in an order that depends on scheduling: their per-pixel camera-sample sums
//! stay bitwise identical, and their images must equal a sequential double-precision sum of the very same
//! per-sample contributions within the rounding bound of f32 accumulation, (A + T + 3) · 2⁻²⁴ relative for a
//! pixel whose buffers receive A additions over T threads. (A flat relative 1e-5 is not a rounding bound: a
//! pixel that sees the area light here receives ~25 000 nearly equal splats; with the f32 film of the first
//! version their sums differed by 2e-4 between thread counts, with per-pass f32 buffers summed into an f64
//! film by ~1e-6, and what bounds them is the count.) A different seed must change the image, or the test
//! would be vacuous.
mod common;

use glam::{DVec3, Vec3};
use veach::film::Film;
use veach::integrators::{sample_pixel, AuxRequest, IntegratorKind, ThreadState};
use veach::render::{render, RenderOutput, RenderSettings};
use veach::sampling::Sampler;
use veach::scene::Scene;

fn settings(kind: IntegratorKind, seed: u64) -> RenderSettings {
    let mut s = common::settings(kind, 16, 6, seed);
    s.integrator.rr_depth = 3; // roulette draws from the streams too
    s
}

fn run(scene: &Scene, kind: IntegratorKind, threads: usize, seed: u64) -> RenderOutput {
    let mut s = settings(kind, seed);
    s.threads = threads;
    render(scene, &s).expect("render")
}

fn bits(film: &Film) -> Vec<u32> {
    film.image()
        .iter()
        .flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
        .collect()
}

/// The bits of the film's per-pixel camera-sample sums.
fn sum_bits(film: &Film) -> Vec<u64> {
    film.sum
        .iter()
        .flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
        .collect()
}

/// A sequential reference of a splatting render: every sample taken exactly as `render` keys it (seed,
/// pixel index, sample index; stream domain 0 for the camera, 1 for the light), its splats summed in f64 per
/// pixel, with the number of f32 additions the render's buffers make there (one per splat call: per-depth
/// debug images tell how many path lengths of one sample landed on the pixel).
fn splat_reference(scene: &Scene, s: &RenderSettings) -> (Vec<DVec3>, Vec<u64>) {
    let mut integ = s.integrator.clone();
    integ.aux = AuxRequest {
        strategies_up_to: None,
        per_depth: true,
    };
    let mut ts = ThreadState::new(scene, &integ);
    let (w, h) = (scene.camera.width, scene.camera.height);
    let n = (w * h) as usize;
    let (mut sum, mut adds) = (vec![DVec3::ZERO; n], vec![0u64; n]);
    for py in 0..h {
        for px in 0..w {
            let pixel = (py * w + px) as u64;
            for k in 0..s.spp as u64 {
                let si = s.sample_start + k;
                ts.current = (px, py, si);
                let mut cam = Sampler::new(s.seed, pixel, si, 0);
                let mut light = Sampler::new(s.seed, pixel, si, 1);
                sample_pixel(scene, &integ, px, py, &mut cam, &mut light, &mut ts);
                for i in 0..n {
                    if ts.splat[i] != Vec3::ZERO {
                        sum[i] += ts.splat[i].as_dvec3();
                        ts.splat[i] = Vec3::ZERO;
                        let calls = ts
                            .aux
                            .per_depth
                            .iter()
                            .filter(|d| d[i] != Vec3::ZERO)
                            .count();
                        adds[i] += calls.max(1) as u64;
                        for d in &mut ts.aux.per_depth {
                            d[i] = Vec3::ZERO;
                        }
                    }
                }
                for d in &mut ts.aux.per_depth {
                    d[pixel as usize] = Vec3::ZERO; // camera-side records of BDPT
                }
            }
        }
    }
    (sum, adds)
}

/// Checks a splatting render against the reference: |image − (camera mean + reference splats · scale)| within
/// (A + T + 3) · 2⁻²⁴ of it per channel, where A is the pixel's number of splat additions and T the number of
/// thread buffers (all contributions are non-negative, so the f32 sum of A + T terms is within (A + T) · 2⁻²⁴
/// of the exact sum; one more rounding each for the scale, its product and the final addition). Returns the
/// largest error relative to its bound.
fn check_against_reference(
    out: &RenderOutput,
    reference: &(Vec<DVec3>, Vec<u64>),
    what: &str,
) -> f64 {
    let f = &out.film;
    let scale = f.pixel_count() as f64 / f.light_paths as f64;
    let img = f.image();
    let mut worst: f64 = 0.0;
    for (i, px) in img.iter().enumerate() {
        let cam = if f.count[i] > 0 {
            f.sum[i] / f.count[i] as f64
        } else {
            DVec3::ZERO
        };
        let want = cam + reference.0[i] * scale;
        let bound = (reference.1[i] + out.stats.threads as u64 + 3) as f64 * 2f64.powi(-24) * 1.001;
        for c in 0..3 {
            let err = (px[c] as f64 - want[c]).abs();
            assert!(
                err <= bound * want[c],
                "{what}: pixel {i} channel {c}: {} vs sequential f64 reference {} (error {:.2e} relative,                  rounding bound {bound:.2e} for {} additions)",
                px[c],
                want[c],
                err / want[c],
                reference.1[i]
            );
            if want[c] > 0.0 {
                worst = worst.max(err / (bound * want[c]));
            }
        }
    }
    worst
}

/// The largest relative difference of two images, per pixel and channel.
fn max_rel_diff(a: &Film, b: &Film) -> f64 {
    a.image()
        .iter()
        .zip(b.image())
        .flat_map(|(p, q)| (0..3).map(move |c| (p[c] as f64, q[c] as f64)))
        .map(|(x, y)| {
            let m = x.abs().max(y.abs());
            if m == 0.0 {
                0.0
            } else {
                (x - y).abs() / m
            }
        })
        .fold(0.0, f64::max)
}

fn scene() -> Scene {
    // diffuse walls, a smooth-shaded sphere, an area light and a point light
    common::scenes::small_cornell(48, true, true)
}

#[test]
fn path_tracer_is_bitwise_identical_for_any_thread_count() {
    let scene = scene();
    let one = run(&scene, IntegratorKind::Path, 1, 42);
    let reference = bits(&one.film);
    assert!(
        one.film
            .image()
            .iter()
            .filter(|p| p.max_element() > 0.0)
            .count()
            > one.film.pixel_count() / 2,
        "most pixels should receive light"
    );
    for threads in [2, 3, 2] {
        let out = run(&scene, IntegratorKind::Path, threads, 42);
        assert_eq!(out.stats.threads, threads);
        assert_eq!(out.stats.camera_samples, one.stats.camera_samples);
        assert_eq!(
            out.stats.rays, one.stats.rays,
            "{threads} threads trace other rays"
        );
        assert_eq!(out.stats.bad, one.stats.bad);
        let b = bits(&out.film);
        let differing = reference.iter().zip(&b).filter(|(x, y)| x != y).count();
        assert_eq!(
            differing, 0,
            "path tracer: {differing} pixel channels differ between 1 and {threads} threads"
        );
    }
    let other = run(&scene, IntegratorKind::Path, 2, 43);
    assert_ne!(
        bits(&other.film),
        reference,
        "the seed does not change the image"
    );
}

fn check_splatting(kind: IntegratorKind) {
    let scene = scene();
    let one = run(&scene, kind, 1, 7);
    assert!(one.stats.light_paths > 0);
    let reference = splat_reference(&scene, &settings(kind, 7));
    assert!(
        reference.1.iter().sum::<u64>() > 0,
        "{kind:?}: no splats at all"
    );
    check_against_reference(&one, &reference, &format!("{kind:?}, 1 thread"));
    for threads in [2, 3, 3] {
        let out = run(&scene, kind, threads, 7);
        assert_eq!(out.stats.light_paths, one.stats.light_paths);
        assert_eq!(
            out.stats.rays, one.stats.rays,
            "{kind:?}: {threads} threads trace other rays"
        );
        assert_eq!(out.stats.bad.count, one.stats.bad.count);
        assert_eq!(
            sum_bits(&out.film),
            sum_bits(&one.film),
            "{kind:?}: camera-sample sums differ between 1 and {threads} threads"
        );
        check_against_reference(&out, &reference, &format!("{kind:?}, {threads} threads"));
    }
    let other = run(&scene, kind, 2, 8);
    assert!(
        max_rel_diff(&other.film, &one.film) > 1e-2,
        "{kind:?}: the seed does not change the image"
    );
}

#[test]
fn bdpt_agrees_within_splat_rounding_for_any_thread_count() {
    check_splatting(IntegratorKind::Bdpt);
}

#[test]
fn light_tracer_agrees_within_splat_rounding_for_any_thread_count() {
    check_splatting(IntegratorKind::Light);
}
