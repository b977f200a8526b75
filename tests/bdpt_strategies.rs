//! Every BDPT strategy is unbiased on its own (Veach 1997, §10.2; the estimator identities of the test
//! pyramid): for each path length k (segments) and each (s, t) with s + t = k + 1, t ≥ 1, the *unweighted*
//! single-strategy image C*_{s,t} estimates the same k-segment term of the Neumann series as the path tracer's
//! per-depth image. And MIS recombines them: Σ_s of the weighted strategy images is BDPT's per-depth image
//! (an identity, per pixel), which in turn matches the path tracer's.
//!
//! Scene: the small diffuse Cornell box (area light, no point light), 16×16 pixels, max_depth 4, no Russian
//! roulette. Strategy kinds: s = 0 reaches the light by BSDF sampling of camera paths only; s = 1 is next-event
//! estimation; (s, 1) are light-tracing splats, (1, 1) the light seen directly. Every comparison is of block
//! means (whole image, and the four quadrants) within 4 combined standard errors, and each comparison first
//! asserts that its standard error is small against the value, so that a bias of a few percent would fail
//! (4% of any strategy on the whole image, 1-2% of most).
//!
//! The unweighted connection strategies (s, t ≥ 2) have infinite variance in a box (the geometry term
//! diverges where the two joined vertices meet at an edge: P(C > x) ~ x^(-3/2)), so their block means are
//! skewed low and their standard errors are estimated low. Over 24 seeds × 4 such strategies at a quarter of
//! this test's samples the largest deviation seen was 3.05σ, so 4σ holds; a bias of a percent still fails.
//! The second test checks every strategy exactly, without heavy tails, in the analytic furnace.
mod common;

use common::blocks::{
    assert_unweighted_strategies_match_furnace, block_stats, grid_cell, region_mean,
};
use common::{assert_agree, scenes, settings, MeanStderr};
use veach::integrators::aux::strategy_index;
use veach::integrators::{AuxRequest, IntegratorKind};
use veach::render::{RenderOutput, RenderSettings};

const K_MAX: u32 = 4;
const RES: u32 = 16;
/// Many small blocks rather than a few large ones: the same cost, and the standard error estimated from 95
/// degrees of freedom, so that 4σ means what it says over the ~90 comparisons below.
const BLOCKS: usize = 96;
const SPP: u32 = 160;
/// Regions compared: the whole image and the 2×2 quadrants.
const QUADS: u32 = 2;
const REGIONS: usize = 1 + (QUADS * QUADS) as usize;
const K_SIGMA: f64 = 4.0;

fn region_means(img: &[glam::Vec3], scale: f32) -> Vec<f64> {
    let mut v = vec![region_mean(img, RES, scale, |_, _| true)];
    for q in 0..(QUADS * QUADS) as usize {
        v.push(region_mean(img, RES, scale, |x, y| {
            grid_cell(x, y, RES, RES, QUADS) == q
        }));
    }
    v
}

fn render_settings(kind: IntegratorKind, spp: u32, seed: u64) -> RenderSettings {
    let mut s = settings(kind, spp, K_MAX, seed);
    s.integrator.aux = AuxRequest {
        strategies_up_to: Some(K_MAX),
        per_depth: true,
    };
    s
}

/// Asserts agreement within K_SIGMA, after asserting the comparison can see a bias of `resolvable` (relative).
fn check(a: &MeanStderr, b: &MeanStderr, resolvable: f64, what: &str) {
    let sigma = (a.stderr * a.stderr + b.stderr * b.stderr).sqrt();
    assert!(
        K_SIGMA * sigma <= resolvable * b.mean.abs(),
        "{what}: {K_SIGMA}σ = {:.3e} is more than {resolvable} of the value {:.4e}: too few samples",
        K_SIGMA * sigma,
        b.mean
    );
    assert_agree(a, b, K_SIGMA, what);
}

#[test]
fn every_unweighted_strategy_matches_the_path_tracer_per_length() {
    let scene = scenes::small_cornell(RES, false, false);
    let strategies: Vec<(u32, u32)> = (1..=K_MAX)
        .flat_map(|k| (0..=k).map(move |s| (s, k + 1 - s)))
        .collect();

    // BDPT: per block, for every strategy its unweighted and weighted region means, then per depth k the
    // BDPT per-depth image; and the largest per-pixel violation of Σ_s weighted = per-depth.
    let identity_err = std::cell::Cell::new(0.0f64);
    let bdpt = block_stats(
        &scene,
        &render_settings(IntegratorKind::Bdpt, SPP, 0xB0),
        BLOCKS,
        |out: &RenderOutput| {
            let aux = out.aux.as_ref().expect("aux images");
            let sc = out.aux_scale();
            let mut v = Vec::new();
            for &(s, t) in &strategies {
                v.extend(region_means(&aux.unweighted[strategy_index(s, t)], sc));
            }
            for &(s, t) in &strategies {
                v.extend(region_means(&aux.strategies[strategy_index(s, t)], sc));
            }
            for k in 1..=K_MAX {
                v.extend(region_means(&aux.per_depth[k as usize], sc));
                for p in 0..(RES * RES) as usize {
                    let sum: glam::Vec3 = (0..=k)
                        .map(|s| aux.strategies[strategy_index(s, k + 1 - s)][p])
                        .sum();
                    let d = aux.per_depth[k as usize][p];
                    let err =
                        ((sum - d).abs().max_element() / d.abs().max_element().max(1e-6)) as f64;
                    identity_err.set(identity_err.get().max(err));
                }
            }
            v
        },
    );
    let path = block_stats(
        &scene,
        &render_settings(IntegratorKind::Path, SPP, 0xA0),
        BLOCKS,
        |out: &RenderOutput| {
            let aux = out.aux.as_ref().expect("aux images");
            (1..=K_MAX)
                .flat_map(|k| region_means(&aux.per_depth[k as usize], out.aux_scale()))
                .collect()
        },
    );
    assert!(
        identity_err.get() < 1e-4,
        "Σ_s of the weighted strategy images differs from BDPT's per-depth image by {} (relative, worst pixel)",
        identity_err.get()
    );

    let n = strategies.len() * REGIONS;
    let unweighted = &bdpt[..n];
    let weighted = &bdpt[n..2 * n];
    let bdpt_depth = &bdpt[2 * n..];
    let path_depth = |k: u32, r: usize| &path[(k as usize - 1) * REGIONS + r];

    for (i, &(s, t)) in strategies.iter().enumerate() {
        let (u, p) = (&unweighted[i * REGIONS], path_depth(s + t - 1, 0));
        eprintln!(
            "({s},{t}), whole image: unweighted {:.5} ± {:.5} ({:.2}%), weighted {:.5}; path {:.5} ± {:.5}",
            u.mean,
            u.stderr,
            100.0 * u.stderr / u.mean,
            weighted[i * REGIONS].mean,
            p.mean,
            p.stderr,
        );
    }
    for (i, &(s, t)) in strategies.iter().enumerate() {
        let k = s + t - 1;
        for r in 0..REGIONS {
            // the whole image must resolve a 4% bias, the quadrants 10%; most strategies do far better, the
            // noisiest is s = 0 at k = 4 (σ ≈ 0.75% of the value: the camera path must hit the small light)
            let resolvable = if r == 0 { 0.04 } else { 0.10 };
            check(
                &unweighted[i * REGIONS + r],
                path_depth(k, r),
                resolvable,
                &format!("unweighted ({s},{t}) vs path, k = {k}, region {r}"),
            );
        }
    }
    for k in 1..=K_MAX {
        for r in 0..REGIONS {
            check(
                &bdpt_depth[(k as usize - 1) * REGIONS + r],
                path_depth(k, r),
                // k = 1 is the light seen directly: its noise is the light's pixel coverage
                if r == 0 { 0.02 } else { 0.05 },
                &format!("BDPT per-depth vs path per-depth, k = {k}, region {r}"),
            );
        }
    }
}

/// The same identity without the heavy tails: inside a sphere the geometry term between two of its points is
/// constant (cos θ cos θ' / d² = 1 / 4R²), so every connection strategy is nearly noiseless, and in the white
/// furnace (albedo ρ, emission le) the k-segment term is exactly le · ρ^(k−1). Every unweighted strategy must
/// hit it, within 4σ plus a float allowance (1e-4 relative: these estimators are noiseless to ~1e-6, and f32
/// arithmetic along a path is not).
#[test]
fn every_unweighted_strategy_matches_the_analytic_furnace_per_length() {
    assert_unweighted_strategies_match_furnace(
        &render_settings(IntegratorKind::Bdpt, 128, 0xF0),
        K_MAX,
        64,
        K_SIGMA,
        "furnace",
    );
}
