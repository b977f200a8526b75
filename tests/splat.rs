//! Splat accounting: light-tracing contributions (t = 1) are splatted to the pixel the light vertex projects
//! to and normalized by the number of light paths per pixel (`Film::image`). Checked where t = 1 is the only
//! way the light tracer sees anything, against the path tracer and against analytic values:
//! - a diffuse plane under a point light (which no camera can see): pure (2, 1) splats, per region, vs the
//!   path tracer's next-event estimate and vs ρ/π · I cos θ / r² integrated over each pixel;
//! - the same plane lit by a small one-sided quad light outside the field of view: (2, 1) splats vs the path
//!   tracer and vs Lambert's polygon formula for the irradiance;
//! - max_depth = 1 with an area light filling part of the view: (1, 1) splats vs the path tracer's directly
//!   visible emitter, which is exactly Le at every pixel the light covers fully.
//!
//! Block means per region (4×4 grid, whole image, covered / boundary pixels) within 4 standard errors, each
//! comparison first asserting that 4σ is below a stated fraction of the value.
mod common;

use common::blocks::{block_stats, grid_cell, region_mean};
use common::{assert_agree, scenes, settings, MeanStderr};
use glam::{Vec2, Vec3};
use veach::camera::Camera;
use veach::geometry::Mesh;
use veach::integrators::IntegratorKind;
use veach::light::AreaEmission;
use veach::material::Material;
use veach::render::RenderOutput;
use veach::scene::{Scene, SceneBuilder};

const K_SIGMA: f64 = 4.0;
const BLOCKS: usize = 48;
const RES: u32 = 16;
const GRID: u32 = 4;

/// Region masks: the whole image, then the cells of a GRID × GRID grid.
fn grid_regions(w: u32, h: u32) -> Vec<(String, Vec<bool>)> {
    let mut r = vec![("whole image".to_string(), vec![true; (w * h) as usize])];
    for c in 0..(GRID * GRID) as usize {
        r.push((
            format!("cell {c}"),
            (0..w * h)
                .map(|i| grid_cell(i % w, i / w, w, h, GRID) == c)
                .collect(),
        ));
    }
    r
}

fn estimate(
    scene: &Scene,
    kind: IntegratorKind,
    spp: u32,
    max_depth: u32,
    seed: u64,
    regions: &[(String, Vec<bool>)],
) -> Vec<MeanStderr> {
    let w = scene.camera.width;
    block_stats(
        scene,
        &settings(kind, spp, max_depth, seed),
        BLOCKS,
        |out: &RenderOutput| {
            let img = out.film.image();
            regions
                .iter()
                .map(|(_, m)| region_mean(&img, w, 1.0, |x, y| m[(y * w + x) as usize]))
                .collect()
        },
    )
}

/// Region means of an analytic image.
fn exact_regions(img: &[f64], regions: &[(String, Vec<bool>)]) -> Vec<MeanStderr> {
    regions
        .iter()
        .map(|(_, m)| {
            let (s, n) = img
                .iter()
                .zip(m)
                .filter(|(_, &inside)| inside)
                .fold((0.0, 0usize), |(s, n), (v, _)| (s + v, n + 1));
            MeanStderr {
                mean: s / n as f64,
                stderr: 0.0,
                n: 0,
            }
        })
        .collect()
}

/// Asserts agreement within K_SIGMA (plus `floor` · |b|, for the quadrature error of analytic references),
/// after asserting that K_SIGMA·σ ≤ `resolvable` · |b|.
fn check(a: &MeanStderr, b: &MeanStderr, resolvable: f64, floor: f64, what: &str) {
    let sigma = (a.stderr * a.stderr + b.stderr * b.stderr).sqrt();
    assert!(
        K_SIGMA * sigma <= resolvable * b.mean.abs(),
        "{what}: {K_SIGMA}σ = {:.3e} exceeds {resolvable} of {:.4e}: too few samples for a meaningful test",
        K_SIGMA * sigma,
        b.mean
    );
    if floor == 0.0 {
        assert_agree(a, b, K_SIGMA, what);
    } else {
        let allowed = K_SIGMA * sigma + floor * b.mean.abs();
        assert!(
            (a.mean - b.mean).abs() <= allowed,
            "{what}: {:.6} ± {:.6} vs {:.6} ± {:.6} differ by {:.3e} (allowed {allowed:.3e})",
            a.mean,
            a.stderr,
            b.mean,
            b.stderr,
            (a.mean - b.mean).abs()
        );
    }
}

/// The pixel averages of `radiance(x)` over the plane z = 0 as the camera sees it: `sub` × `sub` midpoint
/// quadrature over each pixel (pinhole camera; rays that miss the plane count zero).
fn plane_image(cam: &Camera, sub: u32, radiance: impl Fn(Vec3) -> f64) -> Vec<f64> {
    let (w, h) = (cam.width, cam.height);
    (0..w * h)
        .map(|i| {
            let (px, py) = ((i % w) as f32, (i / w) as f32);
            let mut sum = 0.0;
            for a in 0..sub {
                for b in 0..sub {
                    let r = Vec2::new(
                        px + (a as f32 + 0.5) / sub as f32,
                        py + (b as f32 + 0.5) / sub as f32,
                    );
                    let ray = cam.generate_ray(r, Vec2::splat(0.5));
                    if ray.d.z < 0.0 {
                        sum += radiance(ray.o - ray.d * (ray.o.z / ray.d.z));
                    }
                }
            }
            sum / (sub * sub) as f64
        })
        .collect()
}

/// Compares the light tracer and the path tracer with each other and with an analytic image, per region.
fn light_path_analytic(scene: &Scene, analytic: &[f64], label: &str, spp: [u32; 2], seed: u64) {
    let regions = grid_regions(RES, RES);
    let exact = exact_regions(analytic, &regions);
    let light = estimate(scene, IntegratorKind::Light, spp[0], 2, seed, &regions);
    let path = estimate(scene, IntegratorKind::Path, spp[1], 2, seed + 1, &regions);
    for (i, (name, _)) in regions.iter().enumerate() {
        eprintln!(
            "{label}, {name}: light {:.5} ± {:.5}, path {:.5} ± {:.5}, analytic {:.5}",
            light[i].mean, light[i].stderr, path[i].mean, path[i].stderr, exact[i].mean
        );
    }
    for (i, (name, _)) in regions.iter().enumerate() {
        let resolvable = if i == 0 { 0.01 } else { 0.04 };
        // 8×8 midpoint quadrature of a smooth function over a pixel: relative error well below 1e-4
        let quad = 1e-4;
        check(
            &light[i],
            &exact[i],
            resolvable,
            quad,
            &format!("{label}, {name}: light tracer vs analytic"),
        );
        check(
            &path[i],
            &exact[i],
            resolvable,
            quad,
            &format!("{label}, {name}: path tracer vs analytic"),
        );
        check(
            &light[i],
            &path[i],
            resolvable,
            0.0,
            &format!("{label}, {name}: light tracer vs path tracer"),
        );
    }
}

#[test]
fn point_light_over_a_plane_is_splatted_right() {
    let (rho, intensity, h) = (0.5f32, 4.0f32, 1.0f32);
    let scene = scenes::point_over_plane(rho, intensity, h, 3.0, RES, 60.0);
    // L = ρ/π · I cos θ / r², cos θ = h / r
    let analytic = plane_image(&scene.camera, 8, |x| {
        let r2 = (x.x * x.x + x.y * x.y + h * h) as f64;
        rho as f64 / std::f64::consts::PI * intensity as f64 * h as f64 / (r2 * r2.sqrt())
    });
    light_path_analytic(
        &scene,
        &analytic,
        "point light over a plane",
        [192, 16],
        0x51,
    );
}

/// Irradiance at `x` (surface normal `n`) from a uniformly emitting polygon of radiance `le` facing it
/// (Lambert's formula: E = le/2 · Σ_i Θ_i n·ĝ_i, Θ_i the angle subtended by edge i, ĝ_i the normal of the
/// plane through x and that edge).
fn polygon_irradiance(x: Vec3, n: Vec3, poly: &[Vec3], le: f64) -> f64 {
    let mut sum = 0.0f64;
    for i in 0..poly.len() {
        let a = (poly[i] - x).as_dvec3().normalize();
        let b = (poly[(i + 1) % poly.len()] - x).as_dvec3().normalize();
        let theta = a.dot(b).clamp(-1.0, 1.0).acos();
        sum += theta * a.cross(b).normalize().dot(n.as_dvec3());
    }
    0.5 * le * sum.abs()
}

#[test]
fn hidden_area_light_over_a_plane_is_splatted_right() {
    let (rho, le) = (0.5f32, 20.0f32);
    // a 0.4 × 0.4 quad at height 1, beside the field of view, emitting downward only
    let corner = Vec3::new(1.6, -0.2, 1.0);
    let (eu, ev) = (Vec3::new(0.0, 0.4, 0.0), Vec3::new(0.4, 0.0, 0.0));
    let mut b = SceneBuilder::new();
    let m = b.material(Material::diffuse("plane", Vec3::splat(rho)));
    b.mesh(
        "plane",
        Mesh::quad(
            Vec3::new(-50.0, -50.0, 0.0),
            Vec3::new(100.0, 0.0, 0.0),
            Vec3::new(0.0, 100.0, 0.0),
        ),
        m,
        None,
    );
    let black = b.material(Material::diffuse("black", Vec3::ZERO));
    assert!(eu.cross(ev).z < 0.0, "the light must face down");
    b.mesh(
        "light",
        Mesh::quad(corner, eu, ev),
        black,
        Some(AreaEmission {
            radiance: Vec3::splat(le),
            two_sided: false,
        }),
    );
    let cam = Camera::new(
        Vec3::new(0.0, 0.0, 3.0),
        Vec3::ZERO,
        Vec3::Y,
        50.0,
        RES,
        RES,
        0.0,
        1.0,
    )
    .unwrap();
    // the light lies outside the view: every corner projects off the film
    for p in [corner, corner + eu, corner + ev, corner + eu + ev] {
        assert!(cam
            .raster(cam.position, (p - cam.position).normalize())
            .is_none());
    }
    b.camera(cam);
    let scene = b.build().unwrap();
    let poly = [corner, corner + eu, corner + eu + ev, corner + ev];
    let analytic = plane_image(&scene.camera, 8, |x| {
        rho as f64 / std::f64::consts::PI * polygon_irradiance(x, Vec3::Z, &poly, le as f64)
    });
    // 960 light paths per pixel: 4 light-tracer standard errors in the dimmest cell must stay under 4 % of
    // its value (at 640 it sat at the limit and crossed it when the rectangle light drew its points anew)
    light_path_analytic(&scene, &analytic, "hidden area light", [960, 16], 0x52);
}

#[test]
fn directly_seen_area_light_is_splatted_right() {
    // max_depth 1: only the emitter seen directly. A 1 × 1 quad light facing the camera, on black.
    let le = 3.0f32;
    let mut b = SceneBuilder::new();
    let black = b.material(Material::diffuse("black", Vec3::ZERO));
    let (corner, eu, ev) = (
        Vec3::new(-0.5, -0.3, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
    );
    b.mesh(
        "light",
        Mesh::quad(corner, eu, ev),
        black,
        Some(AreaEmission {
            radiance: Vec3::splat(le),
            two_sided: false,
        }),
    );
    let cam = Camera::new(
        Vec3::new(0.1, 0.0, 2.5),
        Vec3::new(0.1, 0.0, 0.0),
        Vec3::Y,
        40.0,
        RES,
        RES,
        0.0,
        1.0,
    )
    .unwrap();
    b.camera(cam.clone());
    let scene = b.build().unwrap();

    // pixels fully inside the light's image, and pixels it covers partly
    let raster = |p: Vec3| {
        cam.raster(cam.position, (p - cam.position).normalize())
            .unwrap()
    };
    let (r0, r1) = (raster(corner), raster(corner + eu + ev));
    let (lo, hi) = (r0.min(r1), r0.max(r1));
    let covered = |x: u32, y: u32| {
        x as f32 >= lo.x && x as f32 + 1.0 <= hi.x && y as f32 >= lo.y && y as f32 + 1.0 <= hi.y
    };
    let touched = |x: u32, y: u32| {
        (x as f32 + 1.0) > lo.x && (x as f32) < hi.x && (y as f32 + 1.0) > lo.y && (y as f32) < hi.y
    };
    let mask = |f: &dyn Fn(u32, u32) -> bool| -> Vec<bool> {
        (0..RES * RES).map(|i| f(i % RES, i / RES)).collect()
    };
    let regions = vec![
        ("fully covered".to_string(), mask(&covered)),
        (
            "partly covered".to_string(),
            mask(&|x, y| touched(x, y) && !covered(x, y)),
        ),
        ("whole image".to_string(), vec![true; (RES * RES) as usize]),
    ];
    let n_covered = regions[0].1.iter().filter(|&&c| c).count();
    assert!(n_covered >= 20, "only {n_covered} pixels fully covered");
    assert!(regions[1].1.iter().any(|&c| c));

    let light = estimate(&scene, IntegratorKind::Light, 64, 1, 0x61, &regions);
    let path = estimate(&scene, IntegratorKind::Path, 256, 1, 0x62, &regions);
    for (i, (name, _)) in regions.iter().enumerate() {
        eprintln!(
            "directly seen light, {name}: light {:.5} ± {:.5}, path {:.5} ± {:.5}",
            light[i].mean, light[i].stderr, path[i].mean, path[i].stderr
        );
    }
    // the path tracer sees exactly Le at every fully covered pixel
    assert!(
        (path[0].mean - le as f64).abs() < 1e-5 * le as f64 && path[0].stderr < 1e-6,
        "path tracer at fully covered pixels: {:?}, expected Le = {le}",
        path[0]
    );
    let exact_le = MeanStderr {
        mean: le as f64,
        stderr: 0.0,
        n: 0,
    };
    check(
        &light[0],
        &exact_le,
        0.01,
        0.0,
        "directly seen light, fully covered pixels: light tracer vs Le",
    );
    for i in 1..regions.len() {
        check(
            &light[i],
            &path[i],
            0.02,
            0.0,
            &format!("directly seen light, {}: light vs path", regions[i].0),
        );
    }
}
