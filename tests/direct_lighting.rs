//! Direct lighting from a point light (test pyramid, level 2): a point light of intensity I at height h over
//! a diffuse plane of albedo ρ, seen by a pinhole camera looking straight down. With `max_depth` 2 (camera →
//! plane → light) a plane point at horizontal distance d reflects L = ρ/π · I cos θ / r² = ρ I h / (π r³),
//! r² = d² + h². Each pixel's expected value is L averaged over its footprint on the plane (the box filter of
//! the path tracer and the raster area of the light tracer's splats both weight the footprint uniformly);
//! path, bdpt and light must match it pixel by pixel (t-test over blocks, Šidák corrected over the pixels)
//! and over the whole image (4 σ, with σ below 0.5%).
mod common;

use common::{block_images, pixel_stats, region_stats, settings};
use std::f64::consts::PI;
use veach::integrators::IntegratorKind;

const RHO: f32 = 0.6;
const INTENSITY: f32 = 5.0;
/// The light's height; the camera sits below it, so the point light itself is never in view (a light tracer
/// would see it directly, a path tracer never).
const H: f32 = 2.0;
const CAM_H: f32 = 1.5;
const RES: u32 = 6;
const FOV: f32 = 90.0;
const BLOCKS: usize = 16;

fn radiance(x: f64, y: f64) -> f64 {
    let (rho, i, h) = (RHO as f64, INTENSITY as f64, H as f64);
    let r2 = x * x + y * y + h * h;
    rho * i * h / (PI * r2 * r2.sqrt())
}

/// The mean of L over the footprint of pixel (px, py). The camera looks down −z with +x to the right and +y
/// up, so raster (rx, ry) sees the plane point ((2 rx / W − 1), (1 − 2 ry / H)) · tan(fov/2) · cam_h. Midpoint
/// rule on 256² sub-cells: L is smooth, so the error is O(256⁻²) ≈ 1e-5 relative, far below the noise.
fn expected_pixel(px: u32, py: u32) -> f64 {
    let scale = (FOV as f64 * 0.5).to_radians().tan() * CAM_H as f64;
    let n = 256;
    let mut sum = 0.0;
    for i in 0..n {
        let rx = px as f64 + (i as f64 + 0.5) / n as f64;
        let x = (2.0 * rx / RES as f64 - 1.0) * scale;
        for j in 0..n {
            let ry = py as f64 + (j as f64 + 0.5) / n as f64;
            let y = (1.0 - 2.0 * ry / RES as f64) * scale;
            sum += radiance(x, y);
        }
    }
    sum / (n * n) as f64
}

fn check(kind: IntegratorKind, spp: u32, seed: u64) {
    let scene = common::scenes::point_over_plane(RHO, INTENSITY, H, CAM_H, RES, FOV);
    let images = block_images(&scene, &settings(kind, spp, 2, seed), BLOCKS);
    let want: Vec<f64> = (0..RES * RES)
        .map(|i| expected_pixel(i % RES, i / RES))
        .collect();
    let what = format!("point light over a plane, {kind:?}");
    // a wrong falloff or cosine would show as a trend from the centre to the corners (L varies by 3× here)
    assert!(want[0] < 0.5 * want[(RES / 2 * RES + RES / 2) as usize]);
    common::assert_regions_match(&pixel_stats(&images), &want, 0.02, 0.0, &what);
    let all = region_stats(&images, |_| true);
    let mean_want = want.iter().sum::<f64>() / want.len() as f64;
    assert!(
        all.stderr < 5e-3 * mean_want,
        "{what}: standard error {:.2e} of the image mean too large",
        all.stderr
    );
    assert!(
        all.contains(mean_want, 4.0),
        "{what}: image mean {:.6} ± {:.6} vs {mean_want:.6} ({:.2} σ)",
        all.mean,
        all.stderr,
        (all.mean - mean_want) / all.stderr
    );
}

#[test]
fn path_tracer_matches_the_analytic_direct_lighting() {
    check(IntegratorKind::Path, 1024, 5);
}

#[test]
fn bdpt_matches_the_analytic_direct_lighting() {
    check(IntegratorKind::Bdpt, 1024, 6);
}

#[test]
fn light_tracer_matches_the_analytic_direct_lighting() {
    // each light path lands on one pixel at most (12% of them reach the film): many are needed
    check(IntegratorKind::Light, 16384, 7);
}
