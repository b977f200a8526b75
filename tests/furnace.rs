//! White furnace (test pyramid, level 2): a pinhole camera inside a closed diffuse enclosure of albedo ρ that
//! emits Le everywhere. With `max_depth` D (segments), a path of k segments sees the emission weighted by
//! ρ^(k−1), so every pixel converges to Le · (1 + ρ + … + ρ^(D−1)) = Le (1 − ρ^D) / (1 − ρ), for each of the
//! path, light and bdpt integrators. Each pixel is checked with a t-test over independent blocks (Šidák
//! corrected over the pixels), and the whole image within 4 standard errors, which must be small (< 0.5%).
mod common;

use common::{block_images, pixel_stats, region_stats, settings};
use veach::integrators::IntegratorKind;
use veach::render::RenderSettings;
use veach::scene::Scene;

const KINDS: [IntegratorKind; 3] = [
    IntegratorKind::Path,
    IntegratorKind::Light,
    IntegratorKind::Bdpt,
];

fn expected(le: f64, rho: f64, max_depth: u32) -> f64 {
    le * (1.0 - rho.powi(max_depth as i32)) / (1.0 - rho)
}

/// Samples per pixel giving each integrator a per-pixel standard error near or below 1% over [`BLOCKS`]
/// blocks on the 4 × 4 image (light tracing spreads each light path over the film, so it needs many).
fn spp(kind: IntegratorKind) -> u32 {
    match kind {
        IntegratorKind::Path => 256,
        IntegratorKind::Light => 4096,
        IntegratorKind::Bdpt => 64,
    }
}

const BLOCKS: usize = 16;

/// Floating-point floor of the comparison, relative: (a) the render sums a pixel's samples in f32 (within a
/// pass, at most `spp` of them), and every addition rounds by at most half an ulp of the running sum, so the
/// mean may be off by spp · 2⁻²⁴;
/// (b) rays leave surfaces from origins offset by 256 ulps of their coordinates (Wächter and Binder), i.e.
/// 2⁸ · 2⁻²³ = 2⁻¹⁵ relative, which perturbs every path's geometry by as much. Deviations below this are not
/// evidence of bias. They matter here because on the analytic sphere the path tracer has (almost) zero
/// variance: from a point on a sphere, area sampling has the density cos θ / π of BSDF sampling, so every
/// sample returns the exact sum up to these roundings and the t-test alone would compare rounding errors.
fn rounding(spp: u32) -> f64 {
    spp as f64 * 2f64.powi(-24) + 2f64.powi(-15)
}

/// Renders the blocks and checks every pixel and the image mean against `want`.
fn check_furnace(scene: &Scene, s: &RenderSettings, want: f64, what: &str) {
    let images = block_images(scene, s, BLOCKS);
    let pixels = pixel_stats(&images);
    let tol = rounding(s.spp);
    common::assert_regions_match(&pixels, &vec![want; pixels.len()], 0.02, tol, what);
    let all = region_stats(&images, |_| true);
    assert!(
        all.stderr < 5e-3 * want,
        "{what}: standard error {:.2e} of the image mean is too large for a meaningful test",
        all.stderr
    );
    assert!(
        all.contains(want, 4.0) || (all.mean - want).abs() <= tol * want,
        "{what}: image mean {:.6} ± {:.6} vs {want:.6} ({:.2} σ)",
        all.mean,
        all.stderr,
        (all.mean - want) / all.stderr
    );
}

#[test]
fn analytic_sphere_furnace_converges_for_every_integrator() {
    // ρ = 0.8 and D = 6: each further segment would add 7% (ρ⁶ / (1 − ρ⁶)), far beyond the error bound, so the
    // depth convention is checked too
    let (rho, le, d) = (0.8, 1.0, 6);
    let scene = common::scenes::small_wide(common::scenes::furnace(rho, le, 8));
    let want = expected(le as f64, rho as f64, d);
    for kind in KINDS {
        let s = settings(kind, spp(kind), d, 11);
        check_furnace(&scene, &s, want, &format!("furnace {kind:?}"));
    }
}

#[test]
fn furnace_with_russian_roulette_stays_unbiased() {
    // roulette from the second segment on, with a long path limit: still the exact finite sum
    let (rho, le, d) = (0.5, 2.0, 12);
    let scene = common::scenes::small_wide(common::scenes::furnace(rho, le, 8));
    let want = expected(le as f64, rho as f64, d);
    for kind in KINDS {
        let mut s = settings(kind, spp(kind), d, 23);
        s.integrator.rr_depth = 2;
        check_furnace(&scene, &s, want, &format!("furnace with roulette {kind:?}"));
    }
}

#[test]
fn mesh_furnace_converges_for_every_integrator() {
    // The triangulated enclosure without its vertex normals: a closed polyhedron shaded flat is an exact
    // furnace. (The builder oriented the emitting triangles from the winding and the inward normals, which
    // agree, so dropping the normals afterwards changes no light's orientation.)
    let (rho, le, d) = (0.7, 1.5, 5);
    let mut scene = common::scenes::small_wide(common::scenes::furnace_mesh(rho, le, 8));
    for m in &mut scene.meshes {
        m.normals = None;
    }
    let want = expected(le as f64, rho as f64, d);
    for kind in KINDS {
        let s = settings(kind, spp(kind), d, 37);
        check_furnace(&scene, &s, want, &format!("flat mesh furnace {kind:?}"));
    }
}

#[test]
fn smooth_mesh_furnace_agrees_between_integrators() {
    // With interpolated normals the enclosure is no longer an exact furnace (the shading hemisphere is cut by
    // the geometric one), but radiance (path), importance (light) and their combination (bdpt) measure the same
    // image when the adjoint BSDF carries Veach's shading-normal correction.
    let (rho, le, d) = (0.7, 1.5, 5);
    let scene = common::scenes::small_wide(common::scenes::furnace_mesh(rho, le, 8));
    let est: Vec<_> = KINDS
        .iter()
        .map(|&kind| {
            // the image mean only: a quarter of the per-pixel budget suffices
            let images = block_images(&scene, &settings(kind, spp(kind) / 4, d, 41), BLOCKS);
            let all = region_stats(&images, |_| true);
            let ideal = expected(le as f64, rho as f64, d);
            assert!(
                all.stderr < 5e-3 * ideal,
                "smooth mesh furnace {kind:?}: standard error {:.2e} too large",
                all.stderr
            );
            (kind, all)
        })
        .collect();
    for i in 0..est.len() {
        for j in i + 1..est.len() {
            common::assert_agree(
                &est[i].1,
                &est[j].1,
                4.0,
                &format!("smooth mesh furnace: {:?} vs {:?}", est[i].0, est[j].0),
            );
        }
    }
}
