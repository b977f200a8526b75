//! Three integrators, one answer: the path tracer (s = 0, 1), the light tracer (t = 1 only) and BDPT (every
//! strategy, MIS-weighted with each heuristic: balance, power, uniform) estimate the same image. Checked
//! against the analytic white furnace (an analytic sphere, and a triangle mesh with smoothed normals), and
//! against each other on the small Cornell box with its coarse smooth-normal sphere, lit by the area light
//! alone and by the area and a point light.
//!
//! Light tracing carries importance, so on the smooth-normal sphere it is right only with Veach's correction
//! of the adjoint BSDF for shading normals (thesis §5.3, `SurfaceBsdf::shading_normal_correction`): the
//! region of pixels that see the sphere is compared separately. Checked by disabling the correction locally:
//! the light tracer then falls 4.5% below the path tracer on the sphere (8.6σ with the area light alone;
//! the area-light test fails first on the quadrant holding the sphere at 6σ, the area + point light test on
//! the sphere at 5σ). The furnace cannot see it: its radiance is nearly uniform, so the missing factor
//! averages out there.
//!
//! Every comparison is of block means of the channel average, per region (whole image, the 2×2 quadrants,
//! the sphere), within 4 combined standard errors; each first asserts that 4σ is below a stated fraction of
//! the value, so that the test can see a bias of that size.
mod common;

use common::blocks::{block_stats, grid_cell, region_mean, shape_mask};
use common::{assert_agree, scenes, settings, MeanStderr};
use veach::integrators::IntegratorKind;
use veach::render::RenderOutput;
use veach::sampling::MisHeuristic;
use veach::scene::Scene;

const K_SIGMA: f64 = 4.0;
/// Many small blocks rather than a few large ones: the same cost, and standard errors estimated from 63
/// degrees of freedom, so that 4σ means what it says over the ~70 comparisons of this file.
const BLOCKS: usize = 64;

/// A named set of pixels.
struct Region {
    name: String,
    mask: Vec<bool>,
}

/// The whole image, its 2×2 quadrants, and (if the scene has it) the pixels that see the smooth sphere.
fn regions(scene: &Scene) -> Vec<Region> {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut r = vec![Region {
        name: "whole image".into(),
        mask: vec![true; (w * h) as usize],
    }];
    for q in 0..4 {
        r.push(Region {
            name: format!("quadrant {q}"),
            mask: (0..w * h)
                .map(|i| grid_cell(i % w, i / w, w, h, 2) == q)
                .collect(),
        });
    }
    if scene.shapes.iter().any(|s| s.name == "smooth sphere") {
        let mask = shape_mask(scene, "smooth sphere");
        assert!(mask.iter().filter(|&&m| m).count() >= 8);
        r.push(Region {
            name: "smooth sphere".into(),
            mask,
        });
    }
    r
}

/// Block estimates of every region's mean for one integrator.
fn estimate(
    scene: &Scene,
    kind: IntegratorKind,
    mis: MisHeuristic,
    spp: u32,
    max_depth: u32,
    seed: u64,
    regions: &[Region],
) -> Vec<MeanStderr> {
    let mut s = settings(kind, spp, max_depth, seed);
    s.integrator.mis = mis;
    let w = scene.camera.width;
    block_stats(scene, &s, BLOCKS, |out: &RenderOutput| {
        let img = out.film.image();
        regions
            .iter()
            .map(|r| region_mean(&img, w, 1.0, |x, y| r.mask[(y * w + x) as usize]))
            .collect()
    })
}

/// Allowed systematic difference from an analytic value, relative: f32 arithmetic along the path (ray
/// offsets, intersection rounding, film sums). The path tracer in the furnace is nearly noiseless (σ ~ 1e-6
/// relative) and lands 9e-6 below the analytic value.
const FLOAT_FLOOR: f64 = 1e-4;

/// Asserts agreement within K_SIGMA after asserting that K_SIGMA·σ ≤ `resolvable` · |reference|.
fn check(a: &MeanStderr, b: &MeanStderr, resolvable: f64, what: &str) {
    let sigma = (a.stderr * a.stderr + b.stderr * b.stderr).sqrt();
    assert!(
        K_SIGMA * sigma <= resolvable * b.mean.abs(),
        "{what}: {K_SIGMA}σ = {:.3e} exceeds {resolvable} of {:.4e}: too few samples for a meaningful test",
        K_SIGMA * sigma,
        b.mean
    );
    assert_agree(a, b, K_SIGMA, what);
}

/// The largest angle between a vertex normal and the face normal of a triangle using it, over a mesh: the
/// interpolated shading normal deviates from the geometric one by at most this much.
fn max_normal_deviation(scene: &Scene) -> f64 {
    let mut worst = 0.0f64;
    for m in &scene.meshes {
        let Some(normals) = &m.normals else { continue };
        for (t, idx) in m.indices.iter().enumerate() {
            let [a, b, c] = m.triangle(t);
            let mut ng = (b - a).cross(c - a).normalize();
            let n: Vec<glam::Vec3> = idx.iter().map(|&i| normals[i as usize]).collect();
            if ng.dot(n[0] + n[1] + n[2]) < 0.0 {
                ng = -ng;
            }
            for v in n {
                worst = worst.max((v.dot(ng).clamp(-1.0, 1.0) as f64).acos());
            }
        }
    }
    worst
}

#[test]
fn every_integrator_matches_the_analytic_furnace() {
    let (rho, le, depth) = (0.5f32, 1.0f32, 5u32);
    let (r, l) = (rho as f64, le as f64);
    // L = le · Σ_{j < depth} ρ^j for paths of at most `depth` segments
    let expected = l * (1.0 - r.powi(depth as i32)) / (1.0 - r);
    let kinds = [
        (IntegratorKind::Path, 16),
        (IntegratorKind::Light, 320),
        (IntegratorKind::Bdpt, 8),
    ];
    let whole = [Region {
        name: "whole image".into(),
        mask: vec![true; 64],
    }];
    let furnace = |name: &str, scene: &Scene, seed: u64| -> Vec<MeanStderr> {
        kinds
            .iter()
            .map(|&(kind, spp)| {
                let e = estimate(scene, kind, MisHeuristic::Balance, spp, depth, seed, &whole)[0];
                eprintln!(
                    "furnace, {name}, {kind:?}: {:.5} ± {:.5} (analytic {expected:.5})",
                    e.mean, e.stderr
                );
                assert!(
                    K_SIGMA * e.stderr <= 0.01 * expected,
                    "furnace, {name}, {kind:?}: 4σ = {:.2e} is over 1% of the value: too few samples",
                    K_SIGMA * e.stderr
                );
                e
            })
            .collect()
    };

    // an analytic sphere: exact
    let est = furnace("analytic sphere", &scenes::furnace(rho, le, 8), 11);
    for (e, (kind, _)) in est.iter().zip(kinds) {
        let allowed = K_SIGMA * e.stderr + FLOAT_FLOOR * expected;
        assert!(
            (e.mean - expected).abs() <= allowed,
            "furnace, analytic sphere, {kind:?}: {:.6} ± {:.6} is off the analytic {expected:.6} by {:.3e} \
             (allowed {allowed:.3e})",
            e.mean,
            e.stderr,
            e.mean - expected
        );
    }

    // a mesh with smoothed normals: light transport with shading normals is not energy conserving. Where the
    // shading normal is δ off the geometric one, a lune of directions (on either side: wo or wi) gets no
    // reflection, costing at most (1 − cos δ)/2 of the cosine-weighted reflection for wi and as much again
    // for wo (Veach 1997 §5.3); so each bounce reflects at least ρ(1 − ε), ε = 1 − cos δ_max, and
    // L ≥ le Σ_{j<D} (ρ(1 − ε))^j. The three integrators must agree with each other exactly (light tracing
    // only with the shading-normal correction), and lie in that interval.
    let mesh = scenes::furnace_mesh(rho, le, 8);
    let eps = 1.0 - max_normal_deviation(&mesh).cos();
    let rl = r * (1.0 - eps);
    let lower = l * (1.0 - rl.powi(depth as i32)) / (1.0 - rl);
    eprintln!(
        "furnace mesh: δ_max = {:.4} rad, ε = {eps:.2e}, L in [{lower:.5}, {expected:.5}]",
        max_normal_deviation(&mesh)
    );
    assert!(
        expected - lower < 0.01 * expected,
        "the mesh is too coarse for this bound"
    );
    let est = furnace("mesh sphere, smooth normals", &mesh, 12);
    for (e, (kind, _)) in est.iter().zip(kinds) {
        let slack = K_SIGMA * e.stderr + FLOAT_FLOOR * expected;
        assert!(
            e.mean >= lower - slack && e.mean <= expected + slack,
            "furnace, mesh sphere, {kind:?}: {:.6} ± {:.6} outside [{lower:.6}, {expected:.6}] ± {slack:.2e}",
            e.mean,
            e.stderr
        );
    }
    for (a, b) in [(1, 0), (2, 0), (1, 2)] {
        assert_agree(
            &est[a],
            &est[b],
            K_SIGMA,
            &format!("furnace, mesh sphere: {:?} vs {:?}", kinds[a].0, kinds[b].0),
        );
    }
}

/// Path, light and BDPT on one scene, per region; the light tracer on the sphere tests the shading-normal
/// correction.
fn three_agree(scene: &Scene, label: &str, spp: [u32; 3], seed: u64) {
    let depth = 5;
    let regions = regions(scene);
    let kinds = [
        IntegratorKind::Path,
        IntegratorKind::Light,
        IntegratorKind::Bdpt,
    ];
    let est: Vec<Vec<MeanStderr>> = kinds
        .iter()
        .zip(spp)
        .map(|(&k, n)| estimate(scene, k, MisHeuristic::Balance, n, depth, seed, &regions))
        .collect();
    for (r, reg) in regions.iter().enumerate() {
        eprintln!(
            "{label}, {}: path {:.5} ± {:.5}, light {:.5} ± {:.5}, bdpt {:.5} ± {:.5}",
            reg.name,
            est[0][r].mean,
            est[0][r].stderr,
            est[1][r].mean,
            est[1][r].stderr,
            est[2][r].mean,
            est[2][r].stderr
        );
    }
    for (r, reg) in regions.iter().enumerate() {
        let resolvable = if r == 0 { 0.02 } else { 0.05 };
        for (a, b) in [(1, 0), (2, 0), (1, 2)] {
            check(
                &est[a][r],
                &est[b][r],
                resolvable,
                &format!("{label}, {}: {:?} vs {:?}", reg.name, kinds[a], kinds[b]),
            );
        }
    }
}

#[test]
fn path_light_and_bdpt_agree_with_an_area_light() {
    three_agree(
        &scenes::small_cornell(16, true, false),
        "cornell, area light",
        [64, 64, 32],
        21,
    );
}

#[test]
fn path_light_and_bdpt_agree_with_area_and_point_lights() {
    three_agree(
        &scenes::small_cornell(16, true, true),
        "cornell, area + point light",
        [64, 64, 32],
        31,
    );
}

#[test]
fn bdpt_is_unbiased_with_every_heuristic() {
    let scene = scenes::small_cornell(16, true, true);
    let regions = regions(&scene);
    let depth = 5;
    let path = estimate(
        &scene,
        IntegratorKind::Path,
        MisHeuristic::Power,
        64,
        depth,
        41,
        &regions,
    );
    for (h, seed) in [(MisHeuristic::Power, 42), (MisHeuristic::Uniform, 43)] {
        let bdpt = estimate(&scene, IntegratorKind::Bdpt, h, 32, depth, seed, &regions);
        for (r, reg) in regions.iter().enumerate() {
            eprintln!(
                "bdpt --mis {}, {}: {:.5} ± {:.5}, path {:.5} ± {:.5}",
                h.name(),
                reg.name,
                bdpt[r].mean,
                bdpt[r].stderr,
                path[r].mean,
                path[r].stderr
            );
            check(
                &bdpt[r],
                &path[r],
                if r == 0 { 0.02 } else { 0.05 },
                &format!("bdpt --mis {} vs path, {}", h.name(), reg.name),
            );
        }
    }
}
