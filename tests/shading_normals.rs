//! Light tracing equals path tracing on surfaces whose shading normals disagree with their geometry: a
//! coarse sphere mesh (8 facets around, 5 rows) with interpolated vertex normals, standing on a flat floor
//! whose vertex normals are tilted by a bump pattern (by up to 32°), all diffuse, lit by an area light and,
//! separately, by a point light.
//!
//! The light tracer carries importance: with shading normals its BSDF is not the path tracer's, and only
//! Veach's correction of the adjoint (thesis §5.3; `SurfaceBsdf::shading_normal_correction`, the factor
//! |wo·ns| |wi·ng| / (|wo·ng| |wi·ns|)) makes the two estimate the same image. BDPT, whose light subpaths
//! carry importance too, is compared as well.
//!
//! Regions: the pixels whose footprint lies wholly on the sphere (its left and right halves in the image),
//! wholly on the floor (by quadrant of the image), and on both. Block means (64 independent renders) of
//! the channel average, within 4 combined standard errors, after asserting those resolve a bias of 4%.
//!
//! Checked by disabling the correction locally (`shading_normal_correction` returning 1 in importance
//! mode): light vs path then differs by up to 9.6% (30σ) on the bumpy floor under the point light and by
//! 19% (50σ) on the pixels that see both the sphere and the floor under the area light; BDPT drifts too
//! (up to 7.6%, 16σ). With it, no comparison here exceeds 2.2σ. (The faceted sphere alone barely shows it:
//! its normals tilt every way, and the factor averages out over a region.)
mod common;

use common::{scenes, settings, MeanStderr};
use glam::{Vec2, Vec3};
use veach::camera::Camera;
use veach::geometry::Mesh;
use veach::integrators::IntegratorKind;
use veach::material::Material;
use veach::math::Rgb;
use veach::scene::{Scene, SceneBuilder};

const K_SIGMA: f64 = 4.0;
const RESOLVE: f64 = 0.04;
const BLOCKS: usize = 64;
const RES: u32 = 32;
const MAX_DEPTH: u32 = 4;

#[derive(Clone, Copy)]
enum Lighting {
    Area,
    Point,
}

fn scene(lighting: Lighting) -> Scene {
    let mut b = SceneBuilder::new();
    let white = b.material(Material::diffuse("white", Vec3::splat(0.75)));
    let tinted = b.material(Material::diffuse("tinted", Vec3::new(0.7, 0.5, 0.3)));
    b.mesh(
        "sphere",
        Mesh::uv_sphere(Vec3::new(0.0, -0.2, 0.0), 0.8, 5, 8),
        tinted,
        None,
    );
    b.mesh(
        "floor",
        scenes::bumpy_grid(-1.0, 3.0, 12, 0.45),
        white,
        None,
    );
    match lighting {
        Lighting::Area => {
            b.mesh(
                "light",
                Mesh::quad(
                    Vec3::new(-0.2, 1.6, -0.9),
                    Vec3::new(1.2, 0.0, 0.0),
                    Vec3::new(0.0, 0.0, 1.2),
                ),
                white,
                scenes::emission(5.0),
            );
        }
        Lighting::Point => b.point_light(Vec3::new(-0.8, 2.6, 2.0), Rgb::splat(6.0)),
    }
    b.camera(
        Camera::new(
            Vec3::new(0.3, 2.2, 3.6),
            Vec3::new(0.0, -0.6, 0.0),
            Vec3::Y,
            38.0,
            RES,
            RES,
            0.0,
            1.0,
        )
        .unwrap(),
    );
    b.build().unwrap()
}

/// Region of each pixel, by what a 4 × 4 grid of rays over the pixel (and its corners) hits first: the left
/// and right halves of the sphere in the image (0, 1), the floor by quadrant (2–5), pixels that see both
/// (6); none for pixels that see the sky or the light.
fn regions(scene: &Scene) -> Vec<Option<usize>> {
    let mut offsets: Vec<(f32, f32)> = (0..16)
        .map(|i| (((i % 4) as f32 + 0.5) / 4.0, ((i / 4) as f32 + 0.5) / 4.0))
        .collect();
    offsets.extend([
        (0.001, 0.001),
        (0.999, 0.001),
        (0.001, 0.999),
        (0.999, 0.999),
    ]);
    let mut out = Vec::new();
    for y in 0..RES {
        for x in 0..RES {
            let names: Vec<Option<&str>> = offsets
                .iter()
                .map(|(dx, dy)| {
                    let r = Vec2::new(x as f32 + dx, y as f32 + dy);
                    scene
                        .intersect(&scene.camera.generate_ray(r, Vec2::ZERO))
                        .map(|si| scene.shapes[si.shape as usize].name.as_str())
                })
                .collect();
            let (x, y) = (x as usize, y as usize);
            let half = RES as usize / 2;
            out.push(if names.iter().all(|n| *n == Some("sphere")) {
                Some(x / half)
            } else if names.iter().all(|n| *n == Some("floor")) {
                Some(2 + (y / half) * 2 + x / half)
            } else if names
                .iter()
                .all(|n| matches!(n, Some("sphere") | Some("floor")))
            {
                Some(6)
            } else {
                None
            });
        }
    }
    out
}

const REGIONS: usize = 7;

fn region_name(r: usize) -> String {
    match r {
        0 => "left half of the sphere".into(),
        1 => "right half of the sphere".into(),
        6 => "pixels on both the sphere and the floor".into(),
        q => format!("floor pixels of quadrant {}", q - 2),
    }
}

fn assert_agree_resolved(a: &MeanStderr, b: &MeanStderr, what: &str) {
    common::assert_agree_resolved(a, b, K_SIGMA, RESOLVE, what);
}

fn check(lighting: Lighting, name: &str, spp_path: u32, spp_bdpt: u32, spp_light: u32) {
    let scene = scene(lighting);
    let reg = regions(&scene);
    let n = REGIONS;
    let count: Vec<usize> = (0..n)
        .map(|r| reg.iter().filter(|&&q| q == Some(r)).count())
        .collect();
    let sphere_px: usize = count[..2].iter().sum();
    let floor_px: usize = count[2..6].iter().sum();
    assert!(
        sphere_px >= 150 && floor_px >= 150,
        "{name}: {sphere_px} sphere and {floor_px} floor pixels"
    );
    let region = |x: u32, y: u32| reg[(y * RES + x) as usize];
    let run = |kind, spp| {
        common::block_means(
            &scene,
            &settings(kind, spp, MAX_DEPTH, 11),
            BLOCKS,
            n,
            region,
        )
    };
    let path = run(IntegratorKind::Path, spp_path);
    let light = run(IntegratorKind::Light, spp_light);
    let bdpt = run(IntegratorKind::Bdpt, spp_bdpt);
    let mut compared = 0;
    for r in 0..n {
        if count[r] < 10 || path[r].mean <= 0.0 {
            continue;
        }
        compared += 1;
        let what = format!("{name}, {} ({} px)", region_name(r), count[r]);
        assert_agree_resolved(&path[r], &light[r], &format!("{what}: path vs light"));
        assert_agree_resolved(&path[r], &bdpt[r], &format!("{what}: path vs bdpt"));
        assert_agree_resolved(&bdpt[r], &light[r], &format!("{what}: bdpt vs light"));
    }
    assert!(
        compared >= 7,
        "{name}: only {compared} regions compared ({count:?} px)"
    );
}

#[test]
fn light_tracing_equals_path_tracing_on_smooth_normals_under_an_area_light() {
    check(Lighting::Area, "area light", 32, 16, 128);
}

#[test]
fn light_tracing_equals_path_tracing_on_smooth_normals_under_a_point_light() {
    check(Lighting::Point, "point light", 16, 16, 192);
}
