//! The Owen-scrambled Sobol sampler (`SamplerKind::Sobol`, src/sampling/sobol.rs):
//! (a) stratification: 2^m samples of one pixel (the first ones, or any aligned block of 2^m) put exactly one
//!     point of every draw ("slot") into every elementary interval 2^-a × 2^-(m-a) (a (0,m,2)-net), and one
//!     into every interval 2^-m of a 1D draw;
//! (b) randomization: pooled over seeds and pixels, one sample's point of one slot is uniform, and two slots
//!     of one sample are independent (chi-square on 16 × 16 cells, Šidák-corrected over this file's tests);
//! (c) unbiasedness of whole renders: the furnace converges to its analytic value and a gallery scene agrees
//!     with the independent sampler, block statistics over independent seeds;
//! (d) it pays: direct lighting at 64 spp has well below the independent sampler's variance across seeds;
//! (e) determinism across thread counts, and sample ranges that continue one sequence;
//! (f) BDPT's fixed slots (session 7): next-event estimation from the camera vertex t = 2 draws from
//!     fixed slots ([`Sampler::use_slots`]) whatever came before it, so its draws are stratified and its
//!     variance drops; every strategy still converges, and to the independent sampler's image.
mod common;

use common::blocks::{
    assert_unweighted_strategies_match_furnace, block_stats, grid_cell, region_mean,
};
use common::chi2::{chi2_survival, significance};
use common::run_veach as veach;
use common::{block_images, pixel_stats, region_stats, settings};
use veach::integrators::aux::strategy_index;
use veach::integrators::IntegratorKind;
use veach::render::{render, render_into, RenderSettings};
use veach::sampling::rng::{bdpt_next_event_slot, BDPT_NEXT_EVENT_VERTICES, SOBOL_SLOTS};
use veach::sampling::{sobol, Sampler, SamplerKind};
use veach::scene::Scene;

/// Chi-square tests in this file, each at the Šidák-corrected level (1% overall).
const CHI2_TESTS: usize = 4;

fn sobol(seed: u64, pixel: u64, index: u64, domain: u64) -> Sampler {
    Sampler::with_kind(SamplerKind::Sobol, seed, pixel, index, domain)
}

/// The 2D point of slot `slot` (earlier slots drawn as 2D, or as 1D where `one_d(slot)`).
fn point(s: &mut Sampler, slot: usize, one_d: impl Fn(usize) -> bool) -> (f32, f32) {
    for d in 0..slot {
        if one_d(d) {
            s.next_1d();
        } else {
            s.next_2d();
        }
    }
    let p = s.next_2d();
    (p.x, p.y)
}

/// Whether `points` (2^m of them) put exactly one point into each elementary interval of every shape.
fn is_02_net(points: &[(f32, f32)], m: u32) -> Result<(), String> {
    assert_eq!(points.len(), 1 << m);
    for a in 0..=m {
        let (nx, ny) = (1u64 << a, 1u64 << (m - a));
        let mut seen = vec![false; 1 << m];
        for &(x, y) in points {
            let (cx, cy) = ((x as f64 * nx as f64) as u64, (y as f64 * ny as f64) as u64);
            let c = (cy * nx + cx) as usize;
            if seen[c] {
                return Err(format!(
                    "two points in the interval ({cx}, {cy}) of shape 2^-{a} x 2^-{}",
                    m - a
                ));
            }
            seen[c] = true;
        }
    }
    Ok(())
}

#[test]
fn every_slot_is_a_02_net_for_every_power_of_two_and_aligned_block() {
    let one_d = |d: usize| d % 3 == 1;
    for (seed, pixel, domain) in [(0, 0, 0), (7, 12_345, 0), (99, 3, 1)] {
        for slot in 0..SOBOL_SLOTS as usize {
            for m in 0..=10u32 {
                for block in [0u64, 1, 5] {
                    let first = block << m;
                    let pts: Vec<(f32, f32)> = (first..first + (1 << m))
                        .map(|i| point(&mut sobol(seed, pixel, i, domain), slot, one_d))
                        .collect();
                    if let Err(e) = is_02_net(&pts, m) {
                        panic!(
                            "seed {seed} pixel {pixel} slot {slot}, samples {first}..+2^{m}: {e}"
                        );
                    }
                }
            }
        }
    }
    // the slot function itself, beyond the slots the sampler uses
    for dim in [6u32, 13, 31, 1000] {
        for m in [4u32, 9] {
            let pts: Vec<(f32, f32)> = (0..1u32 << m)
                .map(|i| {
                    let (x, y) = sobol::slot_2d(0x1234_5678_9abc_def0, i.reverse_bits(), dim);
                    (
                        (x >> 8) as f32 / 16_777_216.0,
                        (y >> 8) as f32 / 16_777_216.0,
                    )
                })
                .collect();
            is_02_net(&pts, m).unwrap_or_else(|e| panic!("slot function, dim {dim}, 2^{m}: {e}"));
        }
    }
    // draws after the stratified slots are independent, as is the independent sampler: no nets (the test
    // can fail)
    let pts: Vec<(f32, f32)> = (0..256)
        .map(|i| point(&mut sobol(7, 3, i, 0), SOBOL_SLOTS as usize, |_| false))
        .collect();
    assert!(is_02_net(&pts, 8).is_err());
    let pts: Vec<(f32, f32)> = (0..256)
        .map(|i| {
            let p = Sampler::new(7, 3, i, 0).next_2d();
            (p.x, p.y)
        })
        .collect();
    assert!(is_02_net(&pts, 8).is_err());
}

#[test]
fn one_d_slots_are_stratified() {
    for slot in 0..SOBOL_SLOTS as usize {
        for m in 0..=12u32 {
            let mut seen = vec![false; 1 << m];
            for i in 0..1u64 << m {
                let mut s = sobol(5, 77, i, 0);
                for _ in 0..slot {
                    s.next_1d();
                }
                let c = (s.next_1d() as f64 * (1u64 << m) as f64) as usize;
                assert!(!seen[c], "slot {slot}, 2^{m} samples: two in interval {c}");
                seen[c] = true;
            }
        }
    }
}

/// Chi-square p-value of counts on equal cells against uniform.
fn uniform_p(counts: &[u64]) -> f64 {
    let n: u64 = counts.iter().sum();
    let e = n as f64 / counts.len() as f64;
    let stat: f64 = counts.iter().map(|&c| (c as f64 - e).powi(2) / e).sum();
    chi2_survival(stat, (counts.len() - 1) as f64)
}

const CELLS: usize = 16;

fn cell(x: f32) -> usize {
    ((x * CELLS as f32) as usize).min(CELLS - 1)
}

#[test]
fn one_sample_is_uniform_over_seeds() {
    let alpha = significance(CHI2_TESTS);
    for (index, slot) in [(0u64, 0usize), (5, 3)] {
        let mut counts = vec![0u64; CELLS * CELLS];
        for k in 0..200_000u64 {
            let mut s = sobol(k, k % 1000, index, 0);
            let (x, y) = point(&mut s, slot, |_| false);
            counts[cell(y) * CELLS + cell(x)] += 1;
        }
        let p = uniform_p(&counts);
        assert!(
            p >= alpha,
            "sample {index}, slot {slot}: not uniform over seeds (p = {p:.2e})"
        );
    }
}

#[test]
fn two_slots_of_one_sample_are_independent() {
    // the first coordinates of slots 0 and 1, and of slots 2 (1D) and 3, of sample 3, over seeds and pixels
    let alpha = significance(CHI2_TESTS);
    let mut counts = [vec![0u64; CELLS * CELLS], vec![0u64; CELLS * CELLS]];
    for k in 0..200_000u64 {
        let mut s = sobol(k / 64, k % 64, 3, 0);
        let a = s.next_2d();
        let b = s.next_2d();
        let c = s.next_1d();
        let d = s.next_2d();
        counts[0][cell(a.x) * CELLS + cell(b.x)] += 1;
        counts[1][cell(c) * CELLS + cell(d.y)] += 1;
    }
    for (i, c) in counts.iter().enumerate() {
        let p = uniform_p(c);
        assert!(p >= alpha, "pair {i}: slots not independent (p = {p:.2e})");
    }
}

fn with_sampler(mut s: RenderSettings, kind: SamplerKind) -> RenderSettings {
    s.integrator.sampler = kind;
    s
}

#[test]
fn furnace_converges_with_sobol() {
    // the flat-shaded mesh furnace, an exact furnace (the analytic sphere has almost zero variance for the
    // path tracer, see tests/furnace.rs)
    let (rho, le, d) = (0.8f32, 1.0f32, 6u32);
    let mut scene = common::scenes::small_wide(common::scenes::furnace_mesh(rho, le, 8));
    for m in &mut scene.meshes {
        m.normals = None;
    }
    let want = le as f64 * (1.0 - (rho as f64).powi(d as i32)) / (1.0 - rho as f64);
    for (kind, spp) in [(IntegratorKind::Path, 256), (IntegratorKind::Bdpt, 64)] {
        let s = with_sampler(settings(kind, spp, d, 21), SamplerKind::Sobol);
        let images = block_images(&scene, &s, 16);
        let pixels = pixel_stats(&images);
        let tol = spp as f64 * 2f64.powi(-24) + 2f64.powi(-15);
        let what = format!("sobol furnace {kind:?}");
        common::assert_regions_match(&pixels, &vec![want; pixels.len()], 0.02, tol, &what);
        let all = region_stats(&images, |_| true);
        assert!(all.stderr < 5e-3 * want, "{what}: standard error too large");
        assert!(
            all.contains(want, 4.0),
            "{what}: {:.6} ± {:.6} vs {want:.6}",
            all.mean,
            all.stderr
        );
    }
}

#[test]
fn gallery_scene_agrees_with_the_independent_sampler() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.json");
    let (mut scene, _) = veach::scene_file::load(&path).expect("scene");
    scene.camera = scene.camera.with_resolution(16, 16).expect("resolution");
    for kind in [IntegratorKind::Path, IntegratorKind::Bdpt] {
        let base = settings(kind, 128, 8, 5);
        let a = block_images(&scene, &with_sampler(base.clone(), SamplerKind::Sobol), 12);
        let b = block_images(&scene, &with_sampler(base, SamplerKind::Independent), 12);
        // 4 × 4 cells of 4 × 4 pixels and the whole image: k from a Šidák-corrected normal quantile
        let k = 3.5;
        for c in 0..16usize {
            let keep = |i: usize| ((i % 16) / 4) + 4 * ((i / 16) / 4) == c;
            let (ra, rb) = (region_stats(&a, keep), region_stats(&b, keep));
            common::assert_agree(&ra, &rb, k, &format!("{kind:?} cell {c}"));
        }
        let (ra, rb) = (region_stats(&a, |_| true), region_stats(&b, |_| true));
        common::assert_agree_resolved(&ra, &rb, k, 0.05, &format!("{kind:?} whole image"));
    }
}

/// Variance across `seeds` seeds of the mean of each pixel, summed over the pixels.
fn summed_variance(scene: &Scene, s: &RenderSettings, seeds: usize) -> f64 {
    summed_pixel_variance(&block_images(scene, s, seeds))
}

/// The variance across images (one per seed) of each pixel, summed over the pixels.
fn summed_pixel_variance(images: &[Vec<f64>]) -> f64 {
    common::pixel_variances(images).iter().sum()
}

#[test]
fn sobol_reduces_the_variance_of_direct_lighting() {
    // a square light over a diffuse box, direct lighting only (2 segments), 64 spp: every pixel integrates
    // a smooth function of the pixel position and the light sample, where stratification pays most
    let scene = common::scenes::open_box(16, 0.3, 4.0)
        .build()
        .expect("scene");
    let base = settings(IntegratorKind::Path, 64, 2, 3);
    let ind = summed_variance(
        &scene,
        &with_sampler(base.clone(), SamplerKind::Independent),
        16,
    );
    let sob = summed_variance(&scene, &with_sampler(base, SamplerKind::Sobol), 16);
    let ratio = sob / ind;
    eprintln!("direct lighting, 64 spp: variance sobol / independent = {ratio:.4}");
    assert!(
        ratio < MAX_DIRECT_VARIANCE_RATIO,
        "sobol's variance is {ratio:.3} of independent's (want < {MAX_DIRECT_VARIANCE_RATIO})"
    );
}

/// Measured 0.027 (2026-12-19): the bound leaves a factor 5.6 of margin, and the independent sampler (1)
/// or a sampler stratifying only the pixel position would fail it.
const MAX_DIRECT_VARIANCE_RATIO: f64 = 0.15;

#[test]
fn sobol_images_do_not_depend_on_the_thread_count() {
    let scene = common::scenes::small_cornell(12, true, false);
    for kind in [IntegratorKind::Path, IntegratorKind::Bdpt] {
        let mut s = with_sampler(settings(kind, 8, 5, 9), SamplerKind::Sobol);
        s.integrator.rr_depth = 2;
        let run = |threads: usize| {
            let mut s = s.clone();
            s.threads = threads;
            render(&scene, &s).expect("render").film
        };
        let (a, b) = (run(1), run(3));
        // camera-sample sums are bitwise equal; bdpt's splats are summed in a scheduling order
        assert_eq!(
            a.sum, b.sum,
            "{kind:?}: camera sums differ with the thread count"
        );
        let mut other = s.clone();
        other.seed += 1;
        assert_ne!(
            render(&scene, &other).expect("render").film.sum,
            a.sum,
            "{kind:?}: the seed changes nothing"
        );
    }
}

#[test]
fn sample_ranges_continue_one_sequence() {
    // samples 0..8 and 8..16 rendered apart and merged are the samples 0..16 rendered at once (up to the
    // rounding of per-pass sums), so reference parts and resumed checkpoints continue the Sobol sequence
    let scene = common::scenes::small_cornell(8, false, false);
    let mut s = with_sampler(settings(IntegratorKind::Path, 16, 5, 4), SamplerKind::Sobol);
    s.pass_spp = Some(8);
    s.threads = 1;
    let whole = render(&scene, &s).expect("render").film;
    let mut parts = veach::film::Film::new(8, 8);
    for start in [0u64, 8] {
        let mut p = s.clone();
        p.spp = 8;
        p.sample_start = start;
        render_into(&scene, &p, &mut parts, |_, _| true).expect("render");
    }
    for (a, b) in whole.sum.iter().zip(&parts.sum) {
        assert!(
            (*a - *b).abs().max_element() <= 1e-9 * a.abs().max_element().max(1.0),
            "{a} vs {b}"
        );
    }
    // and a range starting elsewhere gives other samples
    let mut shifted = veach::film::Film::new(8, 8);
    let mut p = s.clone();
    p.sample_start = 16;
    render_into(&scene, &p, &mut shifted, |_, _| true).expect("render");
    assert_ne!(shifted.sum, whole.sum);
}

// ---------------------------------------------------------------------------------------------------------
// the command line: --sampler recorded, merged parts and checkpoints of another sampler refused, replay lines

fn meta(path: &std::path::Path, key: &str) -> String {
    veach::film::output::read_exr(path)
        .expect("exr")
        .meta(key)
        .unwrap_or_else(|| panic!("{}: no {key}", path.display()))
        .to_string()
}

#[test]
fn cli_records_the_sampler_and_refuses_to_mix_samplers() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/point-caustic.json");
    let sc = scene.to_str().unwrap();
    let p = |n: &str| d.join(n).to_str().unwrap().to_string();
    let part = |range: &str, sampler: &str, out: &str| {
        let o = veach(&[
            "reference",
            sc,
            "--resolution",
            "16x12",
            "--integrator",
            "path",
            "--sample-range",
            range,
            "--sampler",
            sampler,
            "-q",
            "-o",
            out,
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let (a, b, c, m) = (p("a.exr"), p("b.exr"), p("c.exr"), p("m.exr"));
    part("0..8", "sobol", &a);
    part("8..16", "sobol", &b);
    part("8..16", "independent", &c);
    assert_eq!(meta(d.join("a.exr").as_path(), "veach.sampler"), "sobol");
    assert_eq!(
        meta(d.join("c.exr").as_path(), "veach.sampler"),
        "independent"
    );
    let o = veach(&["merge", &a, &b, "-o", &m]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(meta(d.join("m.exr").as_path(), "veach.sampler"), "sobol");
    let o = veach(&["merge", &a, &c, "-o", &p("never.exr")]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("sampler") && err.contains("sobol vs independent"),
        "{err}"
    );
    assert!(!d.join("never.exr").exists());

    // a checkpoint of one sampler does not resume a render of the other
    let cp = p("cp.exr");
    std::fs::copy(&a, &cp).unwrap();
    let o = veach(&[
        "reference",
        sc,
        "--resolution",
        "16x12",
        "--integrator",
        "path",
        "--spp",
        "16",
        "--sampler",
        "independent",
        "--checkpoint",
        &cp,
        "-q",
        "-o",
        &p("x.exr"),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("checkpoint belongs to another render") && err.contains("sampler"),
        "{err}"
    );

    // render writes it into its header
    let r = p("r.exr");
    let o = veach(&[
        "render",
        sc,
        "--resolution",
        "16x12",
        "--spp",
        "4",
        "--sampler",
        "sobol",
        "-q",
        "-o",
        &r,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(meta(d.join("r.exr").as_path(), "veach.sampler"), "sobol");
}

#[test]
fn replay_lines_carry_the_sampler() {
    let dir = tempfile::tempdir().unwrap();
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/point-caustic.json");
    let out = dir.path().join("ref.exr");
    for sampler in ["sobol", "independent"] {
        let o = veach(&[
            "reference",
            scene.to_str().unwrap(),
            "--resolution",
            "16x12",
            "--integrator",
            "path",
            "--spp",
            "4",
            "--sampler",
            sampler,
            "--inject-nan",
            "sample@3,4,2",
            "-q",
            "-o",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{err}");
        let line = err
            .lines()
            .find(|l| l.contains("(replay: veach render"))
            .unwrap_or_else(|| panic!("no replay line in\n{err}"));
        let command = line
            .split_once("(replay: veach ")
            .unwrap()
            .1
            .trim_end_matches(')');
        let args: Vec<&str> = command.split_whitespace().collect();
        let r = veach(&args);
        let text = String::from_utf8_lossy(&r.stdout).into_owned();
        assert!(
            text.contains(&format!("sampler {sampler}")),
            "{sampler}: the replay ran another sampler: {command}\n{text}"
        );
        // and the sampler matters to the replayed sample
        let other = if sampler == "sobol" {
            "independent"
        } else {
            "sobol"
        };
        let mut other_args: Vec<&str> = args.clone();
        match other_args.iter().position(|a| *a == "--sampler") {
            Some(i) => other_args[i + 1] = other,
            None => other_args.extend(["--sampler", other]),
        }
        let o = veach(&other_args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let other_text = String::from_utf8_lossy(&o.stdout);
        let trace = |t: &str| t.lines().skip(1).map(str::to_string).collect::<Vec<_>>();
        assert_ne!(
            trace(&text),
            trace(&other_text),
            "{sampler}: the same sample under {other}"
        );
    }
}

// ---------------------------------------------------------------------------------------------------------
// (f) fixed slots for BDPT's next-event estimation

/// A different number of draws (0..9, 1D and 2D mixed) before the fixed slots in each sample, as BDPT's
/// camera subpaths of random length draw before their connections.
fn draw_a_varying_prefix(s: &mut Sampler, index: u64) {
    let n = sobol::lk_hash(index as u32, 0x51ed_270b) % 10;
    for d in 0..n {
        if d % 2 == 0 {
            s.next_2d();
        } else {
            s.next_1d();
        }
    }
}

#[test]
fn fixed_slots_are_stratified_whatever_was_drawn_before() {
    let slot = bdpt_next_event_slot(2).expect("t = 2 is stratified");
    for (seed, pixel) in [(0u64, 0u64), (7, 12_345)] {
        for m in 0..=10u32 {
            let (mut ones, mut twos, mut plain) = (vec![false; 1 << m], Vec::new(), Vec::new());
            for i in 0..1u64 << m {
                let mut s = sobol(seed, pixel, i, 0);
                draw_a_varying_prefix(&mut s, i);
                let mut u = sobol(seed, pixel, i, 0);
                draw_a_varying_prefix(&mut u, i);
                plain.push({
                    let p = u.next_2d();
                    (p.x, p.y)
                });
                s.use_slots(slot, 2);
                let x = s.next_1d();
                let p = s.next_2d();
                let c = (x as f64 * (1u64 << m) as f64) as usize;
                assert!(
                    !ones[c],
                    "1D slot {slot}, 2^{m} samples: two in interval {c}"
                );
                ones[c] = true;
                twos.push((p.x, p.y));
                // the same slot's point as with nothing drawn before
                let mut fresh = sobol(seed, pixel, i, 0);
                fresh.use_slots(slot, 2);
                assert_eq!((fresh.next_1d(), fresh.next_2d()), (x, p));
            }
            if let Err(e) = is_02_net(&twos, m) {
                panic!(
                    "seed {seed} pixel {pixel} 2D slot {}, 2^{m} samples: {e}",
                    slot + 1
                );
            }
            // the control: the draw after the varying prefix, without fixed slots, is no net
            if m == 8 {
                assert!(is_02_net(&plain, m).is_err());
            }
        }
    }
}

#[test]
fn fixed_slots_are_disjoint_and_a_no_op_for_the_independent_sampler() {
    // BDPT's next-event slots follow the sequential ones and do not overlap
    let slots: Vec<u32> = (0..10).filter_map(bdpt_next_event_slot).collect();
    assert_eq!(slots.len(), BDPT_NEXT_EVENT_VERTICES);
    for (i, &a) in slots.iter().enumerate() {
        assert!(a >= SOBOL_SLOTS);
        if let Some(&b) = slots.get(i + 1) {
            assert!(b >= a + 2, "runs of two slots overlap: {a}, {b}");
        }
    }
    assert_eq!(bdpt_next_event_slot(0), None);
    assert_eq!(bdpt_next_event_slot(1), None);
    // independent: the stream is the same with and without the call (images bit-identical to before)
    let (mut a, mut b) = (Sampler::new(3, 4, 5, 0), Sampler::new(3, 4, 5, 0));
    for k in 0..20 {
        if k % 5 == 2 {
            b.use_slots(SOBOL_SLOTS + k, 2);
        }
        assert_eq!(a.next_1d(), b.next_1d());
        assert_eq!(a.next_2d(), b.next_2d());
    }
    // sobol: after the run, draws come from the independent stream again (not from the following slots)
    let mut s = sobol(3, 4, 5, 0);
    s.use_slots(SOBOL_SLOTS, 1);
    s.next_1d();
    let after: Vec<f32> = (0..4).map(|_| s.next_1d()).collect();
    let mut t = sobol(3, 4, 5, 0);
    t.use_slots(SOBOL_SLOTS + 1, 4);
    let slots_after: Vec<f32> = (0..4).map(|_| t.next_1d()).collect();
    assert_ne!(after, slots_after);
}

/// Per strategy (s, t) of `which`, the variance across `seeds` seeds of each pixel's unweighted BDPT
/// strategy image C*_{s,t}, summed over the pixels.
fn strategy_variance(
    scene: &Scene,
    s: &RenderSettings,
    seeds: usize,
    which: &[(u32, u32)],
) -> Vec<f64> {
    let mut s = s.clone();
    s.integrator.aux.strategies_up_to = which.iter().map(|&(s, t)| s + t - 1).max();
    let per_seed: Vec<Vec<Vec<f64>>> = (0..seeds)
        .map(|b| {
            let mut r = s.clone();
            r.seed = s.seed.wrapping_add(b as u64 * 7919);
            let out = render(scene, &r).expect("render");
            let aux = out.aux.as_ref().expect("aux images");
            let scale = out.aux_scale() as f64;
            which
                .iter()
                .map(|&(s, t)| {
                    aux.unweighted[strategy_index(s, t)]
                        .iter()
                        .map(|p| (p.x + p.y + p.z) as f64 / 3.0 * scale)
                        .collect()
                })
                .collect()
        })
        .collect();
    (0..which.len())
        .map(|k| {
            let images: Vec<Vec<f64>> = per_seed.iter().map(|v| v[k].clone()).collect();
            summed_pixel_variance(&images)
        })
        .collect()
}

#[test]
fn sobol_reduces_the_variance_of_bdpt_next_event_estimation() {
    // the open box of the direct-lighting test, 3 segments: next-event estimation from the first camera
    // vertex, (1, 2), unweighted. Its light choice and point come from fixed slots; before session 7 they
    // came after the camera subpath and the lens points of t = 1, from the independent stream
    let scene = common::scenes::open_box(16, 0.3, 4.0)
        .build()
        .expect("scene");
    let base = settings(IntegratorKind::Bdpt, 64, 3, 3);
    let which = [(1, 2)];
    let ind = strategy_variance(
        &scene,
        &with_sampler(base.clone(), SamplerKind::Independent),
        16,
        &which,
    );
    let sob = strategy_variance(&scene, &with_sampler(base, SamplerKind::Sobol), 16, &which);
    let ratios: Vec<f64> = sob.iter().zip(&ind).map(|(o, i)| o / i).collect();
    for (&(s, t), ratio) in which.iter().zip(&ratios) {
        eprintln!("bdpt ({s},{t}) unweighted, 64 spp: variance sobol / independent = {ratio:.4}");
    }
    for ((&(s, t), ratio), bound) in which.iter().zip(&ratios).zip(MAX_NEXT_EVENT_VARIANCE_RATIO) {
        assert!(
            *ratio < bound,
            "({s},{t}): sobol's variance is {ratio:.3} of independent's (want < {bound})"
        );
    }
}

/// Bound of [`sobol_reduces_the_variance_of_bdpt_next_event_estimation`] for (1, 2): measured 0.112 with
/// the fixed slots, 0.42 without them (2026-12-20; benches/README.md, "Sobol strata for BDPT connections").
const MAX_NEXT_EVENT_VARIANCE_RATIO: [f64; 1] = [0.2];

#[test]
fn every_bdpt_strategy_agrees_with_the_independent_sampler() {
    // the small Cornell box, 16 × 16, k ≤ 4 segments, no roulette: the unweighted next-event (s = 1) and
    // light-tracing (t = 1) strategies and the per-depth images of sobol and independent renders agree within
    // 4 combined standard errors on the whole image and its quadrants. Not compared alone: the connections
    // s, t ≥ 2 (infinite variance in a box, see tests/bdpt_strategies.rs) and s = 0 (a small light hit by
    // BSDF sampling: too noisy here); their weighted sums are in the per-depth images, and each is checked
    // exactly in the furnace below
    const K: u32 = 4;
    let scene = common::scenes::small_cornell(16, false, false);
    let strategies: Vec<(u32, u32)> = (1..=K)
        .flat_map(|k| (0..=k).map(move |s| (s, k + 1 - s)))
        .filter(|&(s, t)| s == 1 || t == 1)
        .collect();
    let mut base = settings(IntegratorKind::Bdpt, 64, K, 11);
    base.integrator.aux = veach::integrators::AuxRequest {
        strategies_up_to: Some(K),
        per_depth: true,
    };
    let stats = |out: &veach::render::RenderOutput| -> Vec<f64> {
        let aux = out.aux.as_ref().expect("aux images");
        let scale = out.aux_scale();
        let images = strategies
            .iter()
            .map(|&(s, t)| &aux.unweighted[strategy_index(s, t)])
            .chain((1..=K as usize).map(|k| &aux.per_depth[k]));
        let mut v = Vec::new();
        for img in images {
            v.push(region_mean(img, 16, scale, |_, _| true));
            for q in 0..4 {
                v.push(region_mean(img, 16, scale, |x, y| {
                    grid_cell(x, y, 16, 16, 2) == q
                }));
            }
        }
        v
    };
    let a = block_stats(
        &scene,
        &with_sampler(base.clone(), SamplerKind::Sobol),
        48,
        stats,
    );
    let b = block_stats(
        &scene,
        &with_sampler(base, SamplerKind::Independent),
        48,
        stats,
    );
    let names: Vec<String> = strategies
        .iter()
        .map(|(s, t)| format!("unweighted ({s},{t})"))
        .chain((1..=K).map(|k| format!("per-depth k={k}")))
        .collect();
    for (i, (ra, rb)) in a.iter().zip(&b).enumerate() {
        let what = format!("{} region {}", names[i / 5], i % 5);
        // resolvable: a bias of 5 % of the value (15 % in a quadrant) would fail
        let sigma = (ra.stderr * ra.stderr + rb.stderr * rb.stderr).sqrt();
        let resolvable = if i % 5 == 0 { 0.05 } else { 0.15 };
        assert!(
            4.0 * sigma <= resolvable * rb.mean.abs(),
            "{what}: too few samples ({:.3e} ± {:.3e})",
            rb.mean,
            sigma
        );
        common::assert_agree(ra, rb, 4.0, &what);
    }
}

#[test]
fn every_bdpt_strategy_matches_the_analytic_furnace_with_sobol() {
    // tests/bdpt_strategies.rs's furnace identity with the Sobol sampler
    const K: u32 = 4;
    let mut s = with_sampler(
        settings(IntegratorKind::Bdpt, 128, K, 0xF1),
        SamplerKind::Sobol,
    );
    s.integrator.aux = veach::integrators::AuxRequest {
        strategies_up_to: Some(K),
        per_depth: true,
    };
    assert_unweighted_strategies_match_furnace(&s, K, 48, 4.0, "sobol furnace");
}
