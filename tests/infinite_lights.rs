//! Lights at infinity through the three estimators: the path tracer (next-event estimation and escaped rays,
//! MIS), the light tracer (emission from the bounding disk, splatted through the lens) and BDPT (the
//! environment as a directional endpoint, every strategy MIS-weighted) agree, per region of pixels, on
//! - a diffuse ground quad under a constant environment, a directional light and a lat-long map, where the
//!   answer is also known: a point of a flat ground sees exactly the upper hemisphere, so its radiance is
//!   ρ L under a constant L, ρ/π · E cos θ under a directional light, and ρ/π ∫_{H+} L cos θ dω under a map
//!   (that integral by quadrature of the light's own radiance);
//! - a diffuse sphere alone under a constant environment (convex, so again ρ L on every pixel it fills);
//! - a sphere above the ground (shadows and interreflection), under each of the three lights.
//!
//! The light tracer cannot see what the camera sees at infinity, so it is compared only on pixels whose
//! whole footprint (corners and centre) lands on one surface; path and BDPT are also compared on the sky
//! and on silhouette pixels. BDPT's per-strategy weighted images (`AuxRequest`) must sum to its image.
//!
//! Every comparison is of block means (independent renders with different seeds) of the channel average,
//! within 4 combined standard errors, after asserting the errors are small enough for that to matter.
mod common;

use common::{settings, MeanStderr};
use glam::{Mat3, Vec2, Vec3};
use std::f64::consts::PI;
use std::sync::Arc;
use veach::integrators::{AuxRequest, IntegratorKind};
use veach::math::Rgb;
use veach::render::render;
use veach::scene::{Scene, SceneBuilder};

const K_SIGMA: f64 = 4.0;
const RES: u32 = 16;
const RHO: f32 = 0.6;
const SKY: Rgb = Rgb::new(0.8, 1.0, 1.3);
const SUN_E: Rgb = Rgb::new(3.0, 2.6, 2.0);

fn sun_dir() -> Vec3 {
    Vec3::new(0.45, 0.8, -0.3).normalize()
}

fn map_rotation() -> Mat3 {
    Mat3::from_rotation_y(0.9) * Mat3::from_rotation_z(0.25)
}

fn sky_map() -> Arc<veach::texture::Image> {
    Arc::new(common::scenes::procedural_sky(32, 16))
}

/// A map that is black but for a 2 × 2-texel sun: its bilinear radiance reaches half a texel into the black
/// texels around the sun, which emission sampling must therefore cover.
fn sun_only_map() -> Arc<veach::texture::Image> {
    let (w, h) = (32u32, 16u32);
    let mut pixels = vec![Rgb::ZERO; (w * h) as usize];
    for y in 4..6 {
        for x in 19..21 {
            pixels[(y * w + x) as usize] = Rgb::new(60.0, 50.0, 35.0);
        }
    }
    Arc::new(veach::texture::Image {
        width: w,
        height: h,
        pixels,
    })
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Lighting {
    Constant,
    Directional,
    Map,
    SunOnlyMap,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Geometry {
    Ground,
    Sphere,
    GroundAndSphere,
}

fn build(geometry: Geometry, lighting: Lighting) -> Scene {
    let mut b: SceneBuilder = match geometry {
        Geometry::Ground => common::scenes::ground_and_sphere(RHO, 2.5, None, 4.0, 50.0, RES),
        Geometry::Sphere => common::scenes::ground_and_sphere(
            RHO,
            0.0,
            Some((Vec3::new(0.0, 1.0, 0.0), 1.0)),
            4.0,
            50.0,
            RES,
        ),
        Geometry::GroundAndSphere => common::scenes::ground_and_sphere(
            RHO,
            2.5,
            Some((Vec3::new(0.3, 1.0, 0.2), 0.8)),
            4.0,
            50.0,
            RES,
        ),
    };
    match lighting {
        Lighting::Constant => b.environment(None, SKY, Mat3::IDENTITY),
        Lighting::Directional => b.directional_light(sun_dir(), SUN_E),
        Lighting::Map => b.environment(Some(sky_map()), Rgb::new(1.0, 0.9, 1.1), map_rotation()),
        Lighting::SunOnlyMap => b.environment(Some(sun_only_map()), Rgb::ONE, map_rotation()),
    }
    b.build().unwrap()
}

/// What the whole footprint of a pixel (its four corners and its centre) sees first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Class {
    Ground,
    Sphere,
    Sky,
    Mixed,
}

fn classify(scene: &Scene) -> Vec<Class> {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut out = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let mut seen = Vec::new();
            for (dx, dy) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (0.5, 0.5)] {
                // just inside the pixel, so a corner ray belongs to it
                let r = Vec2::new(x as f32 + 0.001 + 0.998 * dx, y as f32 + 0.001 + 0.998 * dy);
                let ray = scene.camera.generate_ray(r, Vec2::ZERO);
                seen.push(match scene.intersect(&ray) {
                    None => Class::Sky,
                    Some(si) => match scene.shapes[si.shape as usize].name.as_str() {
                        "ground" => Class::Ground,
                        "sphere" => Class::Sphere,
                        other => panic!("unexpected shape {other}"),
                    },
                });
            }
            out.push(if seen.iter().all(|c| *c == seen[0]) {
                seen[0]
            } else {
                Class::Mixed
            });
        }
    }
    out
}

/// Regions: the ground pixels of each 2 × 2 quadrant of the image (0–3), the sphere (4), the sky (5), and
/// pixels whose footprint sees more than one of them (6).
fn region_of(classes: &[Class], res: u32) -> impl Fn(u32, u32) -> Option<usize> + '_ {
    move |x, y| {
        Some(match classes[(y * res + x) as usize] {
            Class::Ground => (2 * y / res) as usize * 2 + (2 * x / res) as usize,
            Class::Sphere => 4,
            Class::Sky => 5,
            Class::Mixed => 6,
        })
    }
}

const REGIONS: usize = 7;
const SPHERE: usize = 4;
const SKY_REGION: usize = 5;

fn region_name(r: usize) -> String {
    match r {
        0..=3 => format!("ground pixels of quadrant {r}"),
        4 => "sphere pixels".into(),
        5 => "sky pixels".into(),
        _ => "silhouette pixels".into(),
    }
}

struct Estimates {
    path: Vec<MeanStderr>,
    light: Vec<MeanStderr>,
    bdpt: Vec<MeanStderr>,
    /// Pixels per region.
    count: Vec<usize>,
    classes: Vec<Class>,
}

/// Independent renders per estimate: many small blocks rather than a few large ones (the same cost), so
/// that standard errors come with 63 degrees of freedom and 4σ means what it says over the ~100
/// comparisons of this file (with 16 blocks a 4σ excursion has odds of 1e-3 each).
const BLOCKS: usize = 64;
/// Samples per pixel of each block: the light tracer's samples are cheaper and spread over the image.
const SPP_CAMERA: u32 = 32;
const SPP_LIGHT: u32 = 256;

fn scene_has_map(scene: &Scene) -> bool {
    scene.environment.is_some_and(|i| {
        matches!(&scene.lights[i as usize], veach::light::Light::Environment(l) if l.map.is_some())
    })
}

fn estimate(scene: &Scene, max_depth: u32, seed: u64) -> Estimates {
    let classes = classify(scene);
    let mut count = vec![0usize; REGIONS];
    let region = region_of(&classes, RES);
    for y in 0..RES {
        for x in 0..RES {
            count[region(x, y).unwrap()] += 1;
        }
    }
    let run = |kind, spp| {
        common::block_means(
            scene,
            &settings(kind, spp, max_depth, seed),
            BLOCKS,
            REGIONS,
            region_of(&classes, RES),
        )
    };
    Estimates {
        path: run(IntegratorKind::Path, SPP_CAMERA),
        // under the map most of the flux comes from the sun, and the shadowed ground and the sphere's far
        // side get few light paths: three times as many
        light: run(
            IntegratorKind::Light,
            if scene_has_map(scene) {
                3 * SPP_LIGHT
            } else {
                SPP_LIGHT
            },
        ),
        bdpt: run(IntegratorKind::Bdpt, SPP_CAMERA),
        count,
        classes: classes.clone(),
    }
}

/// 4σ must be below this fraction of the value, so that a comparison resolves a bias of that size.
const RESOLVE: f64 = 0.05;

fn assert_resolves(m: &MeanStderr, what: &str) {
    assert!(
        K_SIGMA * m.stderr <= RESOLVE * m.mean.abs(),
        "{what}: {:.5} ± {:.5} is too noisy for the comparison to matter",
        m.mean,
        m.stderr
    );
}

/// `assert_agree` after checking that the combined error resolves a bias of `RESOLVE`.
fn assert_agree_resolved(a: &MeanStderr, b: &MeanStderr, what: &str) {
    common::assert_agree_resolved(a, b, K_SIGMA, RESOLVE, what);
}

/// |mean − expected| ≤ 4σ, with a floor of f32 rounding (some estimators here have zero variance).
fn assert_expected(m: &MeanStderr, expected: f64, what: &str) {
    assert!(
        (m.mean - expected).abs() <= K_SIGMA * m.stderr + 1e-5 * expected.abs(),
        "{what}: {:.6} ± {:.6}, expected {expected:.6} ({:.2} σ)",
        m.mean,
        m.stderr,
        (m.mean - expected).abs() / m.stderr
    );
}

/// Path, light and BDPT agree on every surface region; path and BDPT also on the sky and silhouettes.
/// Returns how many surface regions were compared.
fn check_agreement(e: &Estimates, what: &str) -> usize {
    let mut surface = 0;
    for r in 0..REGIONS {
        if e.count[r] == 0 {
            continue;
        }
        let name = format!("{what}, {}", region_name(r));
        assert_agree_resolved(&e.path[r], &e.bdpt[r], &format!("{name}: path vs bdpt"));
        if r <= SPHERE {
            surface += 1;
            assert_agree_resolved(&e.path[r], &e.light[r], &format!("{name}: path vs light"));
            assert_agree_resolved(&e.bdpt[r], &e.light[r], &format!("{name}: bdpt vs light"));
        }
    }
    surface
}

/// BDPT's weighted per-strategy images sum to its image, pixel by pixel.
fn check_strategy_sum(scene: &Scene, max_depth: u32, spp: u32) {
    let mut s = settings(IntegratorKind::Bdpt, spp, max_depth, 99);
    s.integrator.aux = AuxRequest {
        strategies_up_to: Some(max_depth),
        per_depth: false,
    };
    let out = render(scene, &s).unwrap();
    assert_eq!(out.stats.bad.count, 0, "rejected samples");
    let img = out.film.image();
    let aux = out.aux.as_ref().expect("strategy images");
    let scale = out.aux_scale();
    assert!(!aux.strategies.is_empty());
    let mut nonzero_strategies = 0;
    for st in &aux.strategies {
        if st.iter().any(|p| p.max_element() > 0.0) {
            nonzero_strategies += 1;
        }
    }
    assert!(
        nonzero_strategies >= 3,
        "only {nonzero_strategies} strategies contribute"
    );
    for (i, p) in img.iter().enumerate() {
        let sum: Rgb = aux.strategies.iter().map(|st| st[i]).sum::<Rgb>() * scale;
        assert!(
            (sum - *p).abs().max_element() <= 1e-4 * p.max_element().max(1e-3),
            "pixel {i}: strategies sum to {sum}, the image is {p}"
        );
    }
}

fn mean3(c: Rgb) -> f64 {
    (c.x as f64 + c.y as f64 + c.z as f64) / 3.0
}

// ---------------------------------------------------------------- constant environment

#[test]
fn ground_under_constant_environment_is_rho_l() {
    let scene = build(Geometry::Ground, Lighting::Constant);
    let e = estimate(&scene, 3, 1);
    assert!(e.classes.iter().all(|c| *c == Class::Ground));
    let expected = RHO as f64 * mean3(SKY);
    for r in 0..4 {
        for (m, est) in [(&e.path, "path"), (&e.light, "light"), (&e.bdpt, "bdpt")] {
            assert_resolves(&m[r], est);
            assert_expected(&m[r], expected, &format!("{est}, quadrant {r}"));
        }
    }
    assert_eq!(check_agreement(&e, "ground, constant environment"), 4);
}

#[test]
fn sphere_under_constant_environment_is_rho_l() {
    let scene = build(Geometry::Sphere, Lighting::Constant);
    let e = estimate(&scene, 3, 2);
    let expected = RHO as f64 * mean3(SKY);
    let checked = e.count[SPHERE];
    assert!(checked >= 40, "only {checked} pixels see the sphere alone");
    for (m, est) in [(&e.path, "path"), (&e.light, "light"), (&e.bdpt, "bdpt")] {
        assert_resolves(&m[SPHERE], est);
        assert_expected(&m[SPHERE], expected, &format!("{est}, sphere pixels"));
    }
    // the sky itself, seen directly (path and BDPT only): L exactly
    assert!(e.count[SKY_REGION] >= 40);
    assert_expected(&e.path[SKY_REGION], mean3(SKY), "path, sky");
    assert_expected(&e.bdpt[SKY_REGION], mean3(SKY), "bdpt, sky");
    check_agreement(&e, "sphere, constant environment");
}

#[test]
fn ground_and_sphere_under_constant_environment_agree() {
    let scene = build(Geometry::GroundAndSphere, Lighting::Constant);
    let e = estimate(&scene, 5, 3);
    assert!(check_agreement(&e, "ground and sphere, constant environment") >= 5);
    check_strategy_sum(&scene, 5, 4);
}

// ---------------------------------------------------------------- directional light

#[test]
fn ground_under_directional_light_is_rho_over_pi_e_cos() {
    let scene = build(Geometry::Ground, Lighting::Directional);
    let e = estimate(&scene, 3, 4);
    let expected = RHO as f64 / PI * mean3(SUN_E) * sun_dir().y as f64;
    for r in 0..4 {
        for (m, est) in [(&e.path, "path"), (&e.light, "light"), (&e.bdpt, "bdpt")] {
            assert_resolves(&m[r], est);
            assert_expected(&m[r], expected, &format!("{est}, quadrant {r}"));
        }
    }
    check_agreement(&e, "ground, directional light");
}

#[test]
fn ground_and_sphere_under_directional_light_agree() {
    let scene = build(Geometry::GroundAndSphere, Lighting::Directional);
    let e = estimate(&scene, 5, 5);
    assert!(check_agreement(&e, "ground and sphere, directional light") >= 5);
    check_strategy_sum(&scene, 5, 4);
}

// ---------------------------------------------------------------- environment map

/// ρ/π ∫_{ω·y > 0} L(ω) (ω·y) dω by the midpoint rule in (cos θ, φ) about +y.
fn ground_radiance_under(scene: &Scene) -> f64 {
    let env = &scene.lights[scene.environment.unwrap() as usize];
    let n = 1024;
    let (dc, dp) = (1.0 / n as f64, PI / n as f64);
    let mut sum = 0.0;
    for i in 0..n {
        let c = (i as f64 + 0.5) * dc;
        let s = (1.0 - c * c).sqrt();
        for j in 0..2 * n {
            let phi = (j as f64 + 0.5) * dp;
            let w = glam::DVec3::new(s * phi.cos(), c, s * phi.sin()).as_vec3();
            sum += mean3(env.radiance_from(w)) * c;
        }
    }
    RHO as f64 / PI * sum * dc * dp
}

#[test]
fn ground_under_environment_map_matches_quadrature() {
    let scene = build(Geometry::Ground, Lighting::Map);
    let expected = ground_radiance_under(&scene);
    let e = estimate(&scene, 3, 6);
    for r in 0..4 {
        for (m, est) in [(&e.path, "path"), (&e.light, "light"), (&e.bdpt, "bdpt")] {
            assert_resolves(&m[r], est);
            assert_expected(&m[r], expected, &format!("{est}, quadrant {r}"));
        }
    }
    check_agreement(&e, "ground, environment map");
}

#[test]
fn ground_under_a_sun_only_map_matches_quadrature() {
    let scene = build(Geometry::Ground, Lighting::SunOnlyMap);
    let expected = ground_radiance_under(&scene);
    assert!(expected > 0.1);
    let e = estimate(&scene, 3, 8);
    for r in 0..4 {
        eprintln!(
            "q{r}: path {:?} light {:?} bdpt {:?}",
            e.path[r], e.light[r], e.bdpt[r]
        );
    }
    for r in 0..4 {
        for (m, est) in [(&e.path, "path"), (&e.light, "light"), (&e.bdpt, "bdpt")] {
            assert_resolves(&m[r], est);
            assert_expected(&m[r], expected, &format!("{est}, quadrant {r}"));
        }
    }
    check_agreement(&e, "ground, sun-only map");
}

#[test]
fn ground_and_sphere_under_environment_map_agree() {
    let scene = build(Geometry::GroundAndSphere, Lighting::Map);
    let e = estimate(&scene, 5, 7);
    assert!(check_agreement(&e, "ground and sphere, environment map") >= 5);
    check_strategy_sum(&scene, 5, 4);
}
