//! Russian roulette on BDPT's splats (`IntegratorSettings::splat_roulette`, see `bdpt::sample`): a splat
//! whose weighted contribution c is below τ, the landing pixel's threshold from the passes completed before
//! the current one (`SplatGuide`), traces its ray with probability q = c / τ and counts c / q.
//!
//! 1. Unbiased: paired blocks, each seed rendered with κ_s = 0 and an aggressive κ_s; the roulette's
//!    numbers come from a stream of their own, so both renders draw the same camera and light numbers and
//!    the per-block difference of region means is the roulette's own noise (mean zero if unbiased).
//! 2. Deterministic: the guide comes from the camera-side sums, bit-identical whatever the thread count, so
//!    1 and 2 threads trace the same rays; a render continued from a film (a resumed checkpoint) equals the
//!    uninterrupted one.
//! 3. Off (κ_s = 0, or renders recording per-strategy images) is the plain estimator, bit for bit.

mod common;

use common::blocks::{grid_cell, region_mean};
use common::{scenes, settings, MeanStderr};
use veach::film::Film;
use veach::integrators::{sample_pixel_keyed, AuxRequest, IntegratorKind, ThreadState};
use veach::math::Rgb;
use veach::render::{render, render_into, RenderOutput, RenderSettings};
use veach::stats::Estimator;

const K_MAX: u32 = 4;
const RES: u32 = 16;
const BLOCKS: usize = 48;
const SPP: u32 = 96;
const PASS: u32 = 4;
const QUADS: u32 = 2;
const K_SIGMA: f64 = 4.0;
const AGGRESSIVE: f32 = 8.0;
/// The smallest relative bias each comparison must be able to see.
const RESOLVE: f64 = 0.02;

fn render_settings(kappa_s: f32, seed: u64) -> RenderSettings {
    let mut s = settings(IntegratorKind::Bdpt, SPP, K_MAX, seed);
    s.integrator.splat_roulette = kappa_s;
    s.integrator.aux = AuxRequest {
        strategies_up_to: None,
        per_depth: true,
    };
    s.pass_spp = Some(PASS);
    // one thread: the splats add up in the same order in both renders of a pair
    s.threads = 1;
    s
}

/// Film region means (whole image, quadrants) and the per-depth images' whole-image means, and the rays.
fn stats(out: &RenderOutput) -> (Vec<f64>, u64) {
    let img = out.film.image();
    let mut v = vec![region_mean(&img, RES, 1.0, |_, _| true)];
    for q in 0..(QUADS * QUADS) as usize {
        v.push(region_mean(&img, RES, 1.0, |x, y| {
            grid_cell(x, y, RES, RES, QUADS) == q
        }));
    }
    let aux = out.aux.as_ref().expect("per-depth images");
    for k in 1..=K_MAX {
        v.push(region_mean(
            &aux.per_depth[k as usize],
            RES,
            out.aux_scale(),
            |_, _| true,
        ));
    }
    (v, out.stats.rays)
}

#[test]
fn splat_roulette_leaves_the_image_and_every_depth_unbiased() {
    // an area light and a point light, diffuse walls
    let scene = scenes::small_cornell(RES, false, true);
    let mut diffs: Vec<Vec<f64>> = Vec::new();
    let mut plain: Vec<Vec<f64>> = Vec::new();
    let (mut rays_plain, mut rays_rr) = (0u64, 0u64);
    for b in 0..BLOCKS {
        let seed = 0x5A + b as u64 * 7919;
        let (a, ra) = stats(&render(&scene, &render_settings(0.0, seed)).expect("render"));
        let (r, rr) = stats(&render(&scene, &render_settings(AGGRESSIVE, seed)).expect("render"));
        rays_plain += ra;
        rays_rr += rr;
        if diffs.is_empty() {
            diffs = vec![Vec::new(); a.len()];
            plain = vec![Vec::new(); a.len()];
        }
        for (i, (x, y)) in a.iter().zip(&r).enumerate() {
            diffs[i].push(y - x);
            plain[i].push(*x);
        }
    }
    // the roulette must have rolled away a good share of the rays for the comparison to test anything
    assert!(
        (rays_rr as f64) < 0.9 * rays_plain as f64,
        "splat roulette traced {rays_rr} rays against {rays_plain} without it"
    );
    let names = (0..=(QUADS * QUADS))
        .map(|q| format!("film, region {q} (0: whole image, then quadrants)"))
        .chain((1..=K_MAX).map(|k| format!("depth {k}, whole image")));
    for (i, what) in names.enumerate() {
        let d = MeanStderr::of(&diffs[i]);
        let value = MeanStderr::of(&plain[i]).mean;
        assert!(
            K_SIGMA * d.stderr <= RESOLVE * value.abs(),
            "{what}: the roulette's noise {:.3e} cannot resolve {RESOLVE} of {value:.4e}",
            d.stderr
        );
        assert!(
            d.mean.abs() <= K_SIGMA * d.stderr,
            "{what}: with splat roulette − without = {:.3e} ± {:.3e} ({:.2} σ) of {value:.4e}",
            d.mean,
            d.stderr,
            d.mean.abs() / d.stderr
        );
        eprintln!(
            "{what}: {:+.2} σ, 4σ = {:.4} of the value",
            d.mean / d.stderr,
            K_SIGMA * d.stderr / value.abs()
        );
    }
}

fn sum_bits(film: &Film) -> Vec<u64> {
    film.sum
        .iter()
        .flat_map(|p| p.to_array().map(f64::to_bits))
        .collect()
}

fn max_rel_diff(a: &[glam::Vec3], b: &[glam::Vec3]) -> f64 {
    a.iter()
        .zip(b)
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

/// The guide is read from the camera-side sums of completed passes, which each pixel's task sums alone in
/// sample order: every roulette decision, hence the ray count and the camera sums, is the same bit for bit
/// with 1 and 2 threads, and the images differ only by the splat buffers' f32 rounding. A render continued
/// from the film of its first passes (what resuming a checkpoint does) takes the same decisions as one
/// render of all passes.
#[test]
fn splat_roulette_is_the_same_whatever_the_threads_and_when_resumed() {
    let scene = scenes::small_cornell(24, true, true);
    let run = |threads: usize, start: u64, spp: u32, film: &mut Film| {
        let mut s = settings(IntegratorKind::Bdpt, spp, 6, 11);
        s.integrator.splat_roulette = 1.0;
        s.threads = threads;
        s.sample_start = start;
        s.pass_spp = Some(2);
        render_into(&scene, &s, film, |_, _| true)
            .expect("render")
            .0
    };
    let film = || Film::new(24, 24);
    let mut one = film();
    let r1 = run(1, 0, 16, &mut one);
    let mut plain = film();
    let mut s = settings(IntegratorKind::Bdpt, 16, 6, 11);
    s.pass_spp = Some(2);
    s.threads = 1;
    let r0 = render_into(&scene, &s, &mut plain, |_, _| true)
        .expect("render")
        .0;
    assert!(
        r1.rays < r0.rays,
        "splat roulette on: {} rays, off: {} (no splat was rolled)",
        r1.rays,
        r0.rays
    );
    for threads in [2, 2] {
        let mut f = film();
        let r = run(threads, 0, 16, &mut f);
        assert_eq!(r.rays, r1.rays, "{threads} threads trace other rays");
        assert_eq!(
            sum_bits(&f),
            sum_bits(&one),
            "camera sums differ between 1 and {threads} threads"
        );
        let d = max_rel_diff(&f.image(), &one.image());
        assert!(
            d <= 1e-5,
            "images of 1 and {threads} threads differ by {d:.3e} (relative)"
        );
    }
    // 6 samples, then 10 more into the same film
    let mut resumed = film();
    let ra = run(1, 0, 6, &mut resumed);
    let rb = run(2, 6, 10, &mut resumed);
    assert_eq!(
        ra.rays + rb.rays,
        r1.rays,
        "the resumed render traces other rays"
    );
    assert_eq!(
        sum_bits(&resumed),
        sum_bits(&one),
        "resumed camera sums differ"
    );
    let d = max_rel_diff(&resumed.image(), &one.image());
    assert!(d <= 1e-5, "the resumed image differs by {d:.3e} (relative)");
}

/// κ_s = 0 is the estimator without splat roulette: the render (1 thread) equals, bit for bit, the film
/// built here pass by pass from the plain per-sample function with no guide, as the render loop adds
/// them; and renders recording per-strategy images (whose unweighted images would carry τ / w) ignore κ_s.
#[test]
fn splat_roulette_off_is_the_plain_estimator_bit_for_bit() {
    let scene = scenes::small_cornell(RES, true, true);
    let (w, h) = (RES, RES);
    let n = (w * h) as usize;
    let (spp, pass) = (8u32, 2u32);
    let mut s = settings(IntegratorKind::Bdpt, spp, 6, 3);
    s.threads = 1;
    s.pass_spp = Some(pass);
    let out = render(&scene, &s).expect("render");

    let mut film = Film::new(w, h);
    let mut ts = ThreadState::new(&scene, &s.integrator);
    let mut light_paths = 0;
    for p in 0..spp / pass {
        let mut sum = vec![Rgb::ZERO; n];
        for py in 0..h {
            for px in 0..w {
                let mut acc = Rgb::ZERO;
                for k in 0..pass {
                    let si = (p * pass + k) as u64;
                    ts.current = (px, py, si);
                    let v = sample_pixel_keyed(&scene, &s.integrator, px, py, s.seed, si, &mut ts);
                    if let Some(v) = ts.admit(Estimator::Sample, v) {
                        acc += v;
                    }
                }
                sum[(py * w + px) as usize] = acc;
            }
        }
        let splat: Vec<glam::DVec3> = ts.splat.iter().map(|c| c.as_dvec3()).collect();
        ts.splat.fill(Rgb::ZERO);
        film.add_batch(&sum, pass, &splat, ts.light_paths - light_paths);
        light_paths = ts.light_paths;
    }
    assert_eq!(out.stats.rays, ts.rays, "rays");
    let bits = |f: &Film| {
        f.sum
            .iter()
            .chain(&f.splat)
            .chain(&f.batch_sq)
            .flat_map(|p| p.to_array().map(f64::to_bits))
            .collect::<Vec<_>>()
    };
    assert!(
        bits(&out.film) == bits(&film),
        "κ_s = 0 is not the plain estimator"
    );

    // per-strategy images: κ_s changes nothing
    let strategies = |kappa_s: f32| {
        let mut st = s.clone();
        st.integrator.splat_roulette = kappa_s;
        st.integrator.aux.strategies_up_to = Some(K_MAX);
        let o = render(&scene, &st).expect("render");
        (o.film.image(), o.stats.rays)
    };
    let (a, ra) = strategies(0.0);
    let (b, rb) = strategies(AGGRESSIVE);
    assert_eq!(ra, rb, "ray counts differ");
    assert!(a == b, "images differ");
}
