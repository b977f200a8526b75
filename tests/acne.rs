//! No self-intersection far from the origin: a large, finely tessellated diffuse sphere (261k triangles,
//! smooth normals) about 5·10⁴ units from the origin, where a float's spacing is 0.004, lit by one point light
//! and rendered with direct lighting only (max_depth 2), against the analytic sphere at the same place. Shadow
//! rays that hit their own surface (acne) show as dark speckles in the lit region: no pixel of the mesh there
//! may be darker than half the analytic render, and the mean over the lit region must agree within 4 standard
//! errors of block means, which must be below 0.1% of it (so acne on a fraction of a percent of the shadow
//! rays would fail). Path tracing and BDPT (whose light-tracing strategy makes its own connections).
mod common;

use common::{block_images, region_stats, settings};
use glam::{DVec3, Vec3};
use veach::camera::Camera;
use veach::geometry::{Mesh, Sphere};
use veach::integrators::IntegratorKind;
use veach::material::Material;
use veach::scene::{Scene, SceneBuilder};

const CENTER: Vec3 = Vec3::new(3.0e4, 2.0e4, -4.0e4);
const RADIUS: f32 = 100.0;
const RES: u32 = 96;
const FOV: f32 = 40.0;
const ALBEDO: f32 = 0.8;

fn eye() -> Vec3 {
    CENTER + Vec3::new(20.0, 40.0, 350.0)
}

fn light_pos() -> Vec3 {
    CENTER + Vec3::new(250.0, 300.0, 250.0)
}

fn build(mesh: bool) -> Scene {
    let mut b = SceneBuilder::new();
    let m = b.material(Material::diffuse("white", Vec3::splat(ALBEDO)));
    if mesh {
        let dropped = b.mesh(
            "tessellated sphere",
            Mesh::uv_sphere(CENTER, RADIUS, 256, 512),
            m,
            None,
        );
        assert_eq!(dropped, 0);
    } else {
        b.sphere(
            "sphere",
            Sphere {
                center: CENTER,
                radius: RADIUS,
                flip: false,
            },
            m,
            None,
        );
    }
    b.point_light(light_pos(), Vec3::splat(6.0e5));
    b.camera(Camera::new(eye(), CENTER, Vec3::Y, FOV, RES, RES, 0.0, 1.0).unwrap());
    let s = b.build().unwrap();
    if mesh {
        assert!(s.triangle_count() > 200_000);
    }
    s
}

/// Pixels whose whole footprint (corners and centre) sees the analytic sphere at points lit at more than
/// 17° above their horizon (cos > 0.3): computed here in double precision, independently of the renderer.
fn lit_region(cam: &Camera) -> Vec<bool> {
    let (c, r) = (CENTER.as_dvec3(), RADIUS as f64);
    let (e, l) = (eye().as_dvec3(), light_pos().as_dvec3());
    let lit = |rx: f32, ry: f32| -> bool {
        let ray = cam.generate_ray(glam::Vec2::new(rx, ry), glam::Vec2::ZERO);
        let d = ray.d.as_dvec3().normalize();
        let f = c - e;
        let b = f.dot(d);
        let disc = r * r - (f - b * d).length_squared();
        if disc <= 0.0 {
            return false;
        }
        let p: DVec3 = e + (b - disc.sqrt()) * d;
        let n = (p - c) / r;
        n.dot((l - p).normalize()) > 0.3
    };
    (0..RES * RES)
        .map(|i| {
            let (x, y) = ((i % RES) as f32, (i / RES) as f32);
            [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (0.5, 0.5)]
                .iter()
                .all(|&(dx, dy)| lit(x + dx, y + dy))
        })
        .collect()
}

fn check(kind: IntegratorKind, spp: u32, blocks: usize) {
    let (mesh, sphere) = (build(true), build(false));
    let region = lit_region(&sphere.camera);
    let n_lit = region.iter().filter(|&&b| b).count();
    assert!(
        n_lit > 1500,
        "only {n_lit} pixels in the lit region: the test would say little"
    );
    // independent seeds for the two scenes: their block means are independent estimates
    let m_img = block_images(&mesh, &settings(kind, spp, 2, 100), blocks);
    let s_img = block_images(&sphere, &settings(kind, spp, 2, 200_000), blocks);
    // speckles: per pixel, over all blocks
    let mean_of =
        |imgs: &[Vec<f64>], i: usize| imgs.iter().map(|im| im[i]).sum::<f64>() / imgs.len() as f64;
    let dark: Vec<usize> = (0..region.len())
        .filter(|&i| region[i] && mean_of(&m_img, i) < 0.5 * mean_of(&s_img, i))
        .collect();
    assert!(
        dark.is_empty(),
        "{kind:?}: {} of {n_lit} lit pixels of the mesh are darker than half the analytic sphere (first at \
         pixel {:?}: {:.4} vs {:.4}): self-intersection",
        dark.len(),
        dark.first().map(|&i| (i as u32 % RES, i as u32 / RES)),
        dark.first().map_or(0.0, |&i| mean_of(&m_img, i)),
        dark.first().map_or(0.0, |&i| mean_of(&s_img, i)),
    );
    let a = region_stats(&m_img, |i| region[i]);
    let b = region_stats(&s_img, |i| region[i]);
    for (name, e) in [("mesh", &a), ("analytic", &b)] {
        assert!(
            e.stderr < 1e-3 * e.mean,
            "{kind:?} {name}: standard error {:.2e} of the lit mean {:.4} is too large for a tight test",
            e.stderr,
            e.mean
        );
    }
    common::assert_agree(
        &a,
        &b,
        4.0,
        &format!("{kind:?}: mean over the lit region, mesh vs analytic sphere"),
    );
}

#[test]
fn tessellated_sphere_far_from_the_origin_has_no_acne_path() {
    check(IntegratorKind::Path, 8, 8);
}

#[test]
fn tessellated_sphere_far_from_the_origin_has_no_acne_bdpt() {
    check(IntegratorKind::Bdpt, 8, 8);
}
