//! Russian roulette on BDPT's connections (`IntegratorSettings::connection_roulette`, see `bdpt::sample`)
//! leaves the expected value of every term unchanged: a connection traced with probability q counts its
//! contribution / q, and q depends on nothing the ray or its uniform number decides.
//!
//! The check is paired: each block renders the same seed without roulette (κ = 0) and with an aggressive one
//! (κ = 8: after the first contribution of a sample, nearly every connection of t ≥ 2 is rolled), and the
//! camera side draws the same numbers in both (the roulette's come from the light subpath's stream). So the
//! per-block difference of two region means is the roulette's own noise, of mean zero if it is unbiased, and
//! its standard error is small enough to see a bias of 2 % of the region's value. Compared: the film (whole
//! image and quadrants) and the whole image of BDPT's per-depth images k = 1 … K_MAX, which split the
//! estimate by path length (k = 1 has no roulette: its difference is exactly 0).

mod common;

use common::blocks::{grid_cell, region_mean};
use common::run_veach as veach;
use common::{scenes, settings, MeanStderr};
use veach::integrators::{AuxRequest, IntegratorKind};
use veach::render::{render, RenderOutput, RenderSettings};

const K_MAX: u32 = 4;
const RES: u32 = 16;
const BLOCKS: usize = 48;
const SPP: u32 = 96;
const QUADS: u32 = 2;
const K_SIGMA: f64 = 4.0;
const AGGRESSIVE: f32 = 8.0;
/// The smallest relative bias each comparison must be able to see.
const RESOLVE: f64 = 0.02;

fn region_means(img: &[glam::Vec3], scale: f32) -> Vec<f64> {
    let mut v = vec![region_mean(img, RES, scale, |_, _| true)];
    for q in 0..(QUADS * QUADS) as usize {
        v.push(region_mean(img, RES, scale, |x, y| {
            grid_cell(x, y, RES, RES, QUADS) == q
        }));
    }
    v
}

fn render_settings(kappa: f32, seed: u64) -> RenderSettings {
    let mut s = settings(IntegratorKind::Bdpt, SPP, K_MAX, seed);
    s.integrator.connection_roulette = kappa;
    s.integrator.aux = AuxRequest {
        strategies_up_to: None,
        per_depth: true,
    };
    // one thread: the splats add up in the same order in both renders of a pair
    s.threads = 1;
    s
}

/// Film region means (whole image, quadrants) and the per-depth images' whole-image means of one render,
/// and its ray count.
fn stats(out: &RenderOutput) -> (Vec<f64>, u64) {
    let mut v = region_means(&out.film.image(), 1.0);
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
fn connection_roulette_leaves_the_image_and_every_depth_unbiased() {
    // an area light and a point light (next-event estimation of both kinds), diffuse walls
    let scene = scenes::small_cornell(RES, false, true);
    let mut diffs: Vec<Vec<f64>> = Vec::new();
    let mut plain: Vec<Vec<f64>> = Vec::new();
    let (mut rays_plain, mut rays_rr) = (0u64, 0u64);
    for b in 0..BLOCKS {
        let seed = 0xC0 + b as u64 * 7919;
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
        (rays_rr as f64) < 0.85 * rays_plain as f64,
        "roulette traced {rays_rr} rays against {rays_plain} without it"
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
            "{what}: with roulette − without = {:.3e} ± {:.3e} ({:.2} σ) of {value:.4e}",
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

/// Renders that record the per-strategy images trace every connection (their unweighted images would carry
/// τ / w): the roulette setting then changes nothing, bit for bit.
#[test]
fn per_strategy_renders_trace_every_connection() {
    let scene = scenes::small_cornell(RES, false, true);
    let run = |kappa: f32| {
        let mut s = render_settings(kappa, 7);
        s.threads = 1;
        s.integrator.aux.strategies_up_to = Some(K_MAX);
        let out = render(&scene, &s).expect("render");
        (out.film.image(), out.stats.rays)
    };
    let (a, ra) = run(0.0);
    let (b, rb) = run(AGGRESSIVE);
    assert_eq!(ra, rb, "ray counts differ");
    assert!(a == b, "images differ");
}

/// `--connection-roulette` reaches the renderer (κ = 0 and the default give other images from one seed),
/// is recorded in the EXR header, and a bad value is an error naming the flag, with no output written.
#[test]
fn the_command_line_sets_and_records_kappa() {
    let dir = tempfile::tempdir().unwrap();
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.json");
    let sc = scene.to_str().unwrap();
    let out = |name: &str| dir.path().join(name);
    let run = |extra: &[&str], o: &std::path::Path| {
        let mut args = vec![
            "render",
            sc,
            "--integrator",
            "bdpt",
            "--resolution",
            "24x24",
            "--spp",
            "4",
            "--threads",
            "1",
            "-q",
            "-o",
            o.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        veach(&args)
    };
    let read = |p: &std::path::Path| veach::film::output::read_exr(p).expect("exr");
    for (extra, name) in [
        (&[][..], "default.exr"),
        (&["--connection-roulette", "0"][..], "zero.exr"),
    ] {
        let o = run(extra, &out(name));
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let (a, b) = (read(&out("default.exr")), read(&out("zero.exr")));
    assert_eq!(a.meta("veach.connection_roulette"), Some("0.2"));
    assert_eq!(b.meta("veach.connection_roulette"), Some("0"));
    assert_ne!(
        a.layer(""),
        b.layer(""),
        "the roulette changed no pixel: the flag does not reach the renderer"
    );
    let o = run(&["--connection-roulette=-1"], &out("never.exr"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("--connection-roulette"), "{err}");
    assert!(!out("never.exr").exists());
}
