//! Path tracing, light tracing and BDPT agree on scenes with specular and glossy transport, in a small open
//! box lit by a ceiling light (max. 6 segments):
//! - a smooth glass sphere and a mirror sphere (caustics on the floor and walls, mirror images);
//! - a rough (GGX) gold sphere, a rough glass sphere and a plastic sphere (a diffuse base under a smooth
//!   coat).
//!
//! Regions: the pixels whose whole footprint lies on one sphere (one region per sphere), the rest by cell
//! of a 3 × 3 grid. Path vs BDPT on every pixel. The light tracer joins light paths to the lens only at
//! non-delta vertices, so it cannot produce what the camera sees through a specular surface: it is
//! compared (with path and BDPT, from the same renders) on the pixels whose footprint sees no delta lobe
//! first (not the smooth spheres, not the plastic's coat), away from their silhouettes: a 4 × 4 grid of
//! rays and the corners per pixel, and the 8 neighbours of any pixel that touches such a surface are
//! excluded too. That leaves the walls (with the caustics), the rough gold and the rough glass.
//!
//! Every comparison is of block means (64 independent renders) of the channel average, within 4 combined
//! standard errors, after asserting those resolve a bias of 5%. Checked by breaking importance transport
//! locally: 8% more from the rough conductor in importance mode fails at 15σ (rough gold, path vs light),
//! 5% less transmission through smooth glass at 7σ (the caustic region, path vs light).
mod common;

use common::{settings, MeanStderr};
use glam::{Vec2, Vec3};
use veach::bsdf::ConductorFresnel;
use veach::geometry::Sphere;
use veach::integrators::IntegratorKind;
use veach::material::{Material, MaterialKind};
use veach::math::Rgb;
use veach::scene::Scene;

const K_SIGMA: f64 = 4.0;
const RESOLVE: f64 = 0.05;
const BLOCKS: usize = 64;
const RES: u32 = 32;
const GRID: u32 = 3;
const MAX_DEPTH: u32 = 6;

fn sphere(center: Vec3, radius: f32) -> Sphere {
    Sphere {
        center,
        radius,
        flip: false,
    }
}

fn glass_and_mirror() -> Scene {
    let mut b = common::scenes::open_box(RES, 0.55, 3.5);
    let glass = b.material(Material::dielectric("glass", 1.5, None));
    let mirror = b.material(Material::mirror("mirror", Rgb::splat(0.9)));
    b.sphere(
        "glass sphere",
        sphere(Vec3::new(-0.42, -0.62, 0.05), 0.38),
        glass,
        None,
    );
    b.sphere(
        "mirror sphere",
        sphere(Vec3::new(0.45, -0.65, -0.4), 0.35),
        mirror,
        None,
    );
    b.build().unwrap()
}

fn glossy() -> Scene {
    let mut b = common::scenes::open_box(RES, 0.55, 3.5);
    let gold = b.material(Material::conductor(
        "rough gold",
        ConductorFresnel::Complex {
            eta: Rgb::new(0.143, 0.374, 1.442),
            k: Rgb::new(3.983, 2.385, 1.603),
        },
        Some((0.3, 0.3)),
        Rgb::ONE,
    ));
    let frosted = b.material(Material::dielectric("rough glass", 1.5, Some((0.35, 0.35))));
    let plastic = b.material(Material::plastic("plastic", Rgb::new(0.2, 0.35, 0.7), 1.5));
    b.sphere(
        "rough gold sphere",
        sphere(Vec3::new(0.45, -0.6, -0.3), 0.4),
        gold,
        None,
    );
    b.sphere(
        "rough glass sphere",
        sphere(Vec3::new(-0.45, -0.62, 0.05), 0.38),
        frosted,
        None,
    );
    b.sphere(
        "plastic sphere",
        sphere(Vec3::new(0.05, 0.2, -0.5), 0.36),
        plastic,
        None,
    );
    b.build().unwrap()
}

/// True if a material can scatter through a Dirac delta lobe (what the light tracer cannot connect through).
fn has_delta_lobe(m: &Material) -> bool {
    match &m.kind {
        MaterialKind::Diffuse { .. } => false,
        MaterialKind::Dielectric { roughness, .. } | MaterialKind::Conductor { roughness, .. } => {
            roughness.is_none()
        }
        MaterialKind::ThinDielectric { .. } | MaterialKind::Plastic { .. } => true,
    }
}

/// Per pixel: the shape that every ray of a 4 × 4 grid over the pixel (and its corners) hits first, if they
/// all hit the same one, and whether any of them hits a surface with a delta lobe (or nothing).
fn footprints(scene: &Scene) -> (Vec<Option<u32>>, Vec<bool>) {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut offsets: Vec<(f32, f32)> = (0..16)
        .map(|i| (((i % 4) as f32 + 0.5) / 4.0, ((i / 4) as f32 + 0.5) / 4.0))
        .collect();
    offsets.extend([
        (0.001, 0.001),
        (0.999, 0.001),
        (0.001, 0.999),
        (0.999, 0.999),
    ]);
    let mut shape = Vec::with_capacity((w * h) as usize);
    let mut delta = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let hits: Vec<Option<u32>> = offsets
                .iter()
                .map(|(dx, dy)| {
                    let r = Vec2::new(x as f32 + dx, y as f32 + dy);
                    scene
                        .intersect(&scene.camera.generate_ray(r, Vec2::ZERO))
                        .map(|si| si.shape)
                })
                .collect();
            delta.push(hits.iter().any(|h| match h {
                None => true,
                Some(s) => {
                    has_delta_lobe(&scene.materials[scene.shapes[*s as usize].material as usize])
                }
            }));
            shape.push(if hits.iter().all(|h| *h == hits[0]) {
                hits[0]
            } else {
                None
            });
        }
    }
    (shape, delta)
}

/// Pixels the light tracer can be compared on: neither they nor any of their 8 neighbours see a delta lobe
/// (or nothing) with any ray of their footprint.
fn light_comparable(delta: &[bool], w: u32, h: u32) -> Vec<bool> {
    (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as i64, (i / w) as i64);
            (-1..=1).all(|dy| {
                (-1..=1).all(|dx| {
                    let (nx, ny) = (x + dx, y + dy);
                    nx < 0
                        || ny < 0
                        || nx >= w as i64
                        || ny >= h as i64
                        || !delta[(ny * w as i64 + nx) as usize]
                })
            })
        })
        .collect()
}

/// Regions: the pixels whose whole footprint lies on one of the spheres (one region per sphere, after the
/// grid), and the rest by cell of a `GRID` × `GRID` grid.
struct Regions {
    of_pixel: Vec<usize>,
    names: Vec<String>,
}

fn regions(scene: &Scene, shape: &[Option<u32>]) -> Regions {
    let mut names: Vec<String> = (0..GRID * GRID).map(|c| format!("grid cell {c}")).collect();
    let mut object_region = std::collections::HashMap::new();
    for (i, s) in scene.shapes.iter().enumerate() {
        if s.name.ends_with("sphere") {
            object_region.insert(i as u32, names.len());
            names.push(s.name.clone());
        }
    }
    let of_pixel = (0..RES * RES)
        .map(|i| {
            shape[i as usize]
                .and_then(|s| object_region.get(&s).copied())
                .unwrap_or_else(|| cell(i % RES, i / RES))
        })
        .collect();
    Regions { of_pixel, names }
}

fn cell(x: u32, y: u32) -> usize {
    ((y * GRID / RES) * GRID + x * GRID / RES) as usize
}

fn assert_agree_resolved(a: &MeanStderr, b: &MeanStderr, what: &str) {
    common::assert_agree_resolved(a, b, K_SIGMA, RESOLVE, what);
}

/// Renders the three estimators and compares them: path vs BDPT on every region, all three on the pixels
/// of each region that the light tracer can see (if there are at least 8).
fn check(scene: &Scene, name: &str, spp_path: u32, spp_bdpt: u32, spp_light: u32, seed: u64) {
    let (shape, delta) = footprints(scene);
    let mask = light_comparable(&delta, RES, RES);
    let reg = regions(scene, &shape);
    let n = reg.names.len();
    let n_masked = mask.iter().filter(|&&m| m).count();
    assert!(
        n_masked >= (RES * RES / 3) as usize,
        "{name}: only {n_masked} pixels to compare the light tracer on"
    );
    let count = |masked_only: bool| -> Vec<usize> {
        (0..n)
            .map(|r| {
                (0..(RES * RES) as usize)
                    .filter(|&i| reg.of_pixel[i] == r && (mask[i] || !masked_only))
                    .count()
            })
            .collect()
    };
    let (count_all, count_masked) = (count(false), count(true));
    // per block: the region means over every pixel, and over the pixels the light tracer sees
    let means = |kind, spp| -> (Vec<MeanStderr>, Vec<MeanStderr>) {
        let mut all: Vec<Vec<f64>> = vec![Vec::new(); n];
        let mut seen: Vec<Vec<f64>> = vec![Vec::new(); n];
        for b in 0..BLOCKS {
            let s = settings(kind, spp, MAX_DEPTH, seed.wrapping_add(b as u64 * 7919));
            let img = veach::render::render(scene, &s).unwrap().film.image();
            let (mut sum_all, mut sum_seen) = (vec![0.0f64; n], vec![0.0f64; n]);
            for (i, p) in img.iter().enumerate() {
                let v = (p.x + p.y + p.z) as f64 / 3.0;
                sum_all[reg.of_pixel[i]] += v;
                if mask[i] {
                    sum_seen[reg.of_pixel[i]] += v;
                }
            }
            for r in 0..n {
                all[r].push(sum_all[r] / count_all[r].max(1) as f64);
                seen[r].push(sum_seen[r] / count_masked[r].max(1) as f64);
            }
        }
        (
            all.iter().map(|v| MeanStderr::of(v)).collect(),
            seen.iter().map(|v| MeanStderr::of(v)).collect(),
        )
    };
    let (path, path_m) = means(IntegratorKind::Path, spp_path);
    let (bdpt, bdpt_m) = means(IntegratorKind::Bdpt, spp_bdpt);
    let (_, light) = means(IntegratorKind::Light, spp_light);
    // every pixel: path vs BDPT
    for r in 0..n {
        if count_all[r] == 0 {
            continue;
        }
        let what = format!(
            "{name}, {} ({} px): path vs bdpt",
            reg.names[r], count_all[r]
        );
        assert_agree_resolved(&path[r], &bdpt[r], &what);
    }
    // the pixels the light tracer sees: all three
    let mut compared = Vec::new();
    for r in 0..n {
        if count_masked[r] < 8 {
            continue;
        }
        compared.push(reg.names[r].clone());
        let what = format!(
            "{name}, {} ({} px the light tracer sees)",
            reg.names[r], count_masked[r]
        );
        assert_agree_resolved(&path_m[r], &light[r], &format!("{what}: path vs light"));
        assert_agree_resolved(&bdpt_m[r], &light[r], &format!("{what}: bdpt vs light"));
        assert_agree_resolved(&path_m[r], &bdpt_m[r], &format!("{what}: path vs bdpt"));
    }
    assert!(
        compared.len() >= 5,
        "{name}: light tracer compared on {compared:?} only"
    );
}

#[test]
fn glass_and_mirror_spheres_agree() {
    check(&glass_and_mirror(), "glass and mirror", 64, 32, 48, 1);
}

#[test]
fn rough_conductor_rough_glass_and_plastic_agree() {
    check(
        &glossy(),
        "rough gold, rough glass, plastic",
        32,
        16,
        128,
        2,
    );
}
