//! BDPT's specular splits ([`veach::integrators::bdpt::SPECULAR_SPLITS`]): extra s = 0 walks through
//! specular chains, weighted with unequal sample counts. They must leave every image's expectation alone
//! (against BDPT without splits and against the path tracer), keep the unweighted s = 0 estimate unbiased,
//! and lower the variance of caustics that only s = 0 and t = 1 can make.
mod common;

use common::scenes::open_box;
use common::{assert_agree_resolved, block_images, pixel_variances, region_stats, settings};
use glam::Vec3;
use veach::geometry::Sphere;
use veach::integrators::IntegratorKind;
use veach::material::Material;
use veach::render::RenderSettings;
use veach::scene::{Scene, SceneBuilder};

/// An open box lit by a small ceiling light, with a glass sphere standing on the floor (its caustic lies on
/// the floor, seen directly and through the sphere) and a mirror sphere (its reflection of the light
/// lands on the walls).
fn caustic_box(res: u32) -> Scene {
    caustic_box_builder(res).build().unwrap()
}

/// [`caustic_box`] before it is built, for tests that add shapes.
fn caustic_box_builder(res: u32) -> SceneBuilder {
    let mut b = open_box(res, 0.2, 12.0);
    let glass = b.material(Material::dielectric("glass", 1.5, None));
    let mirror = b.material(Material::mirror("mirror", Vec3::splat(0.9)));
    b.sphere(
        "glass",
        Sphere {
            center: Vec3::new(0.35, -0.6, 0.2),
            radius: 0.4,
            flip: false,
        },
        glass,
        None,
    );
    b.sphere(
        "mirror",
        Sphere {
            center: Vec3::new(-0.45, -0.65, -0.4),
            radius: 0.35,
            flip: false,
        },
        mirror,
        None,
    );
    b
}

fn with_splits(mut s: RenderSettings, n: u32) -> RenderSettings {
    s.integrator.specular_splits = n;
    s
}

/// The block images of `base` with `n` splits.
fn split_blocks(scene: &Scene, base: &RenderSettings, n: u32, blocks: usize) -> Vec<Vec<f64>> {
    block_images(scene, &with_splits(base.clone(), n), blocks)
}

/// The whole image, its four quadrants and the floor's band under the glass sphere, as block estimates.
fn regions(images: &[Vec<f64>], res: u32) -> Vec<common::MeanStderr> {
    let mut out = vec![region_stats(images, |_| true)];
    for q in 0..4u32 {
        out.push(region_stats(images, |i| {
            let (x, y) = (i as u32 % res, i as u32 / res);
            (x >= res / 2) as u32 + 2 * (y >= res / 2) as u32 == q
        }));
    }
    out.push(region_stats(images, |i| {
        let (x, y) = (i as u32 % res, i as u32 / res);
        x >= res / 2 && y >= 3 * res / 4
    }));
    out
}

#[test]
fn splits_leave_bdpt_unbiased_and_agree_with_the_path_tracer() {
    let res = 24;
    let scene = caustic_box(res);
    let blocks = 16;
    let base = settings(IntegratorKind::Bdpt, 64, 8, 21);
    let off = regions(&split_blocks(&scene, &base, 0, blocks), res);
    let on = regions(&split_blocks(&scene, &base, 4, blocks), res);
    let path = regions(
        &block_images(&scene, &settings(IntegratorKind::Path, 512, 8, 21), blocks),
        res,
    );
    for (r, ((a, b), c)) in on.iter().zip(&off).zip(&path).enumerate() {
        // 4 σ over 12 comparisons; a 7 % bias would be seen
        assert_agree_resolved(a, b, 4.0, 0.07, &format!("splits vs none, region {r}"));
        assert_agree_resolved(a, c, 4.0, 0.07, &format!("splits vs path, region {r}"));
    }
}

/// The power heuristic's weights with unequal counts, and a split count other than the default.
#[test]
fn splits_stay_unbiased_under_the_power_heuristic() {
    let res = 24;
    let scene = caustic_box(res);
    let blocks = 16;
    let mut base = settings(IntegratorKind::Bdpt, 128, 8, 41);
    base.integrator.mis = veach::sampling::MisHeuristic::Power;
    let off = regions(&split_blocks(&scene, &base, 0, blocks), res);
    let on = regions(&split_blocks(&scene, &base, 7, blocks), res);
    for (r, (a, b)) in on.iter().zip(&off).enumerate() {
        assert_agree_resolved(a, b, 4.0, 0.07, &format!("power heuristic, region {r}"));
    }
}

/// Mean over the floor band of the per-pixel variance of one block's estimate.
fn band_variance(images: &[Vec<f64>], res: u32) -> f64 {
    let v = pixel_variances(images);
    let band: Vec<f64> = v
        .iter()
        .enumerate()
        .filter(|(i, _)| (*i as u32 % res) >= res / 2 && (*i as u32 / res) >= 3 * res / 4)
        .map(|(_, &x)| x)
        .collect();
    band.iter().sum::<f64>() / band.len() as f64
}

#[test]
fn splits_lower_the_caustics_variance() {
    let res = 24;
    let scene = caustic_box(res);
    let blocks = 16;
    let base = settings(IntegratorKind::Bdpt, 16, 8, 61);
    let v_off = band_variance(&split_blocks(&scene, &base, 0, blocks), res);
    let v_on = band_variance(&split_blocks(&scene, &base, 4, blocks), res);
    let ratio = v_on / v_off;
    eprintln!("floor band per-pixel variance, 4 splits / none: {ratio:.3}");
    assert!(
        ratio < SPLIT_VARIANCE_BOUND,
        "4 splits did not lower the caustic's variance enough: {ratio:.3}"
    );
}

/// Bound on the floor band's variance ratio in [`splits_lower_the_caustics_variance`] (measured 0.43;
/// see benches/README.md, "Session 8: specular splits").
const SPLIT_VARIANCE_BOUND: f64 = 0.8;

/// On a path only s = 0 and t = 1 make, the count-corrected weights still sum to one, and equal the
/// multi-sample heuristic's n_0 p_0 / (n_0 p_0 + p_1) (balance) for any density ratio.
#[test]
fn count_corrected_weights_partition_unity() {
    use veach::integrators::bdpt::split_count_weight;
    use veach::sampling::MisHeuristic;
    for heur in [
        MisHeuristic::Balance,
        MisHeuristic::Power,
        MisHeuristic::Uniform,
    ] {
        for splits in [1u32, 4, 7] {
            for r in [1e-3f64, 0.1, 0.5, 1.0, 2.0, 10.0, 1e3] {
                // r = p_1 / p_0; one-sample weights
                let t = heur.ratio_term(r);
                let (w0, w1) = ((1.0 / (1.0 + t)) as f32, (t / (1.0 + t)) as f32);
                let a = split_count_weight(w0, true, splits, heur) as f64;
                let b = split_count_weight(w1, false, splits, heur) as f64;
                assert!(
                    (a + b - 1.0).abs() < 1e-5,
                    "{heur:?} n={splits} r={r}: {a} + {b}"
                );
                let n = splits as f64 + 1.0;
                let expect = match heur {
                    MisHeuristic::Balance => n / (n + r),
                    MisHeuristic::Power => n * n / (n * n + r * r),
                    MisHeuristic::Uniform => 0.5,
                };
                assert!(
                    (a - expect).abs() < 1e-5,
                    "{heur:?} n={splits} r={r}: {a} vs {expect}"
                );
            }
        }
    }
}

/// Which paths the splits also make: lens, delta*, one non-delta vertex D, delta+, emitter (s = 0); emitter,
/// delta+, D seen by the lens (t = 1).
#[test]
fn split_class_is_exactly_the_specular_chains() {
    use veach::integrators::bdpt::{split_class, vertex::Vertex};
    let v = |delta: bool| {
        let mut x = Vertex::camera(Vec3::ZERO, Vec3::Z, Vec3::ONE, 1.0);
        x.delta = delta;
        x
    };
    // camera subpaths: [lens, inner..., emitter]
    let path = |inner: &[bool]| -> Vec<Vertex> {
        let mut p = vec![v(false)];
        p.extend(inner.iter().map(|&d| v(d)));
        p.push(v(false));
        p
    };
    let yes = [
        &[false, true][..],
        &[true, false, true],
        &[true, true, false, true, true],
    ];
    let no = [
        &[false][..],
        &[true],
        &[false, false, true],
        &[true, false],
        &[false, true, false, true],
        &[true, true],
    ];
    for inner in yes {
        let p = path(inner);
        assert!(
            split_class(&[], &p, 0, p.len()),
            "{inner:?} should be a split path"
        );
    }
    for inner in no {
        let p = path(inner);
        assert!(
            !split_class(&[], &p, 0, p.len()),
            "{inner:?} is no split path"
        );
    }
    // light subpaths: [emitter, inner..., D]; t = 1
    let light = |inner: &[bool]| -> Vec<Vertex> {
        let mut p = vec![v(false)];
        p.extend(inner.iter().map(|&d| v(d)));
        p.push(v(false));
        p
    };
    assert!(split_class(&light(&[true]), &[], 3, 1));
    assert!(split_class(&light(&[true, true]), &[], 4, 1));
    assert!(!split_class(&light(&[]), &[], 2, 1));
    assert!(!split_class(&light(&[true, false]), &[], 4, 1));
    // other strategies never
    let p = path(&[false, true]);
    assert!(!split_class(&light(&[true]), &p, 3, 2));
}

/// The number of splits follows the specular shapes' coverage of a vertex's surroundings: all of them at
/// 5 % (a sphere of radius r seen from 2.2 r), none far away, all inside a bounding sphere, none without
/// specular shapes.
#[test]
fn split_count_follows_the_specular_coverage() {
    let scene = caustic_box(8);
    // the glass sphere: centre (0.35, -0.6, 0.2), radius 0.4; the mirror's is far from these points
    let c = Vec3::new(0.35, -0.6, 0.2);
    let at = |d: f32| c + Vec3::new(0.0, 0.0, d);
    assert_eq!(scene.split_count(at(0.2), 4), 4, "inside");
    assert_eq!(scene.split_count(at(0.8), 4), 4, "from 2 r: coverage 6.7 %");
    let far = scene.split_count(Vec3::new(0.9, 0.9, 0.9), 4);
    assert!(far < 4, "far corner: {far}");
    assert_eq!(scene.split_count(at(0.8), 0), 0, "splits off");
    let mut plain = caustic_box(8);
    common::scenes::set_material(
        &mut plain,
        "glass",
        Material::diffuse("white", Vec3::splat(0.5)),
    );
    common::scenes::set_material(
        &mut plain,
        "mirror",
        Material::diffuse("white", Vec3::splat(0.5)),
    );
    assert_eq!(plain.split_count(at(0.8), 4), 0, "no specular shapes");
    // the same glass sphere lit only by a point light: no split could ever reach it
    let mut b = common::scenes::ground_and_sphere(0.5, 1.0, Some((c, 0.4)), 3.0, 40.0, 8);
    b.point_light(Vec3::new(0.0, 2.0, 0.0), Vec3::splat(5.0));
    let mut point_lit = b.build().unwrap();
    common::scenes::set_material(
        &mut point_lit,
        "sphere",
        Material::dielectric("glass", 1.5, None),
    );
    assert_eq!(point_lit.area_light_share, 0.0);
    assert_eq!(point_lit.split_count(at(0.2), 4), 0, "point light only");
    // a vertex behind a specular chain splits SPLITS_BEHIND_CHAINS times as often, for the splits and the
    // weights alike (both take the count from `splits_at_vertex`)
    use veach::integrators::bdpt::{split_count_of, vertex::Vertex, SPLITS_BEHIND_CHAINS};
    let v = |p: Vec3, delta: bool| {
        let mut x = Vertex::camera(p, Vec3::Z, Vec3::ONE, 1.0);
        x.delta = delta;
        x
    };
    let (lens, d, s, l) = (
        Vec3::new(0.0, 0.0, 3.0),
        at(0.8),
        c,
        Vec3::new(0.0, 1.0, 0.0),
    );
    let behind = [
        v(lens, false),
        v(s, true),
        v(d, false),
        v(s, true),
        v(l, false),
    ];
    let seen = [v(lens, false), v(d, false), v(s, true), v(l, false)];
    let light = [v(l, false), v(s, true), v(d, false)];
    let most = 4 * SPLITS_BEHIND_CHAINS;
    assert_eq!(split_count_of(&scene, &[], &behind, 0, 5, 4), most);
    assert_eq!(split_count_of(&scene, &[], &seen, 0, 4, 4), 4);
    assert_eq!(split_count_of(&scene, &light, &seen[..1], 3, 1, 4), 4);
    assert_eq!(
        scene.split_count(d, most),
        most,
        "the coverage at d allows them all"
    );
}

/// The first segment of a split is not traced when it meets no specular shape's bounding sphere
/// ([`Scene::may_meet_specular`]): that test must hold for every ray whose first hit has a delta lobe. Rays
/// from random points are followed along their line through up to 8 surfaces, so that origins lie inside
/// the bounds, just outside a sphere they leave, and anywhere else; and the scenes hold analytic spheres, a
/// mesh, and more specular shapes than one bounding sphere each (the merged sphere). The bounds must also
/// reject most rays that pass the shapes by.
#[test]
fn specular_bounds_contain_every_specular_hit() {
    let mut b = caustic_box_builder(8);
    let plastic = b.material(Material::plastic("plastic", Vec3::splat(0.5), 1.5));
    b.mesh(
        "water",
        common::scenes::bumpy_grid(0.3, 0.3, 6, 0.3),
        plastic,
        None,
    );
    let few = b.build().unwrap();
    assert_eq!(few.specular_spheres.len(), 3);
    // 27 small glass spheres: more than MAX_SPECULAR_SPHERES, so one sphere bounds them all
    let mut b = open_box(8, 0.2, 12.0);
    let glass = b.material(Material::dielectric("glass", 1.5, None));
    for i in 0..27 {
        let c = Vec3::new((i % 3) as f32, ((i / 3) % 3) as f32, (i / 9) as f32) * 0.3 - 0.3;
        b.sphere(
            &format!("bead{i}"),
            Sphere {
                center: c,
                radius: 0.08,
                flip: false,
            },
            glass,
            None,
        );
    }
    let many = b.build().unwrap();
    assert_eq!(many.specular_spheres.len(), 1);
    for (name, scene) in [("three shapes", &few), ("merged bound", &many)] {
        let (specular, rejected, others) = count_bounds(scene);
        assert!(
            specular > 10_000,
            "{name}: only {specular} segments hit specular shapes"
        );
        let share = rejected as f64 / others as f64;
        eprintln!(
            "{name}: segments missing the specular shapes that the bounds reject: {share:.3}"
        );
        assert!(
            share > 0.3,
            "{name}: the bounds reject only {share:.3} of the other segments"
        );
    }
}

/// Follows random lines through `scene`, asserting the bounds contain every segment whose first hit is
/// specular; returns (such segments, other segments the bounds reject, other segments).
fn count_bounds(scene: &Scene) -> (u32, u32, u32) {
    use veach::math::Ray;
    use veach::sampling::{warp, Sampler};
    let mut rng = Sampler::new(7, 0, 0, 0);
    let (mut specular, mut rejected, mut others) = (0, 0, 0);
    for _ in 0..100_000 {
        let u = rng.next_2d();
        let mut o = Vec3::new(2.0 * u.x - 1.0, 2.0 * u.y - 1.0, 2.0 * rng.next_1d() - 1.0) * 0.99;
        let d = warp::square_to_uniform_sphere(rng.next_2d());
        for _ in 0..8 {
            let Some(si) = scene.intersect(&Ray::new(o, d, f32::INFINITY)) else {
                break;
            };
            let material = &scene.materials[scene.shapes[si.shape as usize].material as usize];
            if material.has_delta_lobe() {
                specular += 1;
                assert!(
                    scene.may_meet_specular(o, d),
                    "a segment from {o} along {d} hits specular shape {} the bounds miss",
                    scene.shapes[si.shape as usize].name
                );
            } else {
                others += 1;
                rejected += !scene.may_meet_specular(o, d) as u32;
            }
            // on along the same line, from just past the surface
            o = si.p + d * 1e-3;
        }
    }
    (specular, rejected, others)
}

/// Vertices seen through a specular chain make [`veach::integrators::bdpt::SPLITS_BEHIND_CHAINS`] times as
/// many splits. Over the pixels that see the glass sphere, whose light arrives through such vertices, BDPT
/// must still agree with the path tracer (run long, so that its error is small). A gross-error check: it
/// resolves 5 %, while a count that differs between the splits and the camera walk's own sample biases
/// these pixels by only ~2 % (the caustic seen through the sphere is a small part of their light); the count
/// rule itself is checked exactly in [`split_count_follows_the_specular_coverage`].
#[test]
fn splits_behind_chains_agree_with_the_path_tracer_through_the_glass() {
    use common::blocks::shape_mask;
    let res = 24;
    let scene = caustic_box(res);
    let glass = shape_mask(&scene, "glass");
    let blocks = 16;
    let region = |images: &[Vec<f64>]| region_stats(images, |i| glass[i]);
    let bdpt = region(&block_images(
        &scene,
        &settings(IntegratorKind::Bdpt, 128, 8, 81),
        blocks,
    ));
    let path = region(&block_images(
        &scene,
        &settings(IntegratorKind::Path, 1024, 8, 81),
        blocks,
    ));
    eprintln!(
        "through the glass: bdpt {:.5} ± {:.5}, path {:.5} ± {:.5}",
        bdpt.mean, bdpt.stderr, path.mean, path.stderr
    );
    assert_agree_resolved(&bdpt, &path, 4.0, 0.05, "through the glass, bdpt vs path");
}

/// The splits a vertex makes must be the count every weight divides by ([`split_count_of`], checked for
/// behind-chain vertices in [`split_count_follows_the_specular_coverage`]): replayed samples of pixels of
/// cornell-caustic that see the glass sphere print, for each vertex that splits, its position and how many
/// splits it made, which must be `splits_at_vertex` of that position and camera index (4 × 4 behind the
/// sphere, 4 seen directly, both scaled by the coverage).
///
/// [`split_count_of`]: veach::integrators::bdpt::split_count_of
#[test]
fn split_walks_make_the_count_the_weights_use() {
    use veach::integrators::bdpt::splits_at_vertex;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-caustic.json");
    let (scene, _) = veach::scene_file::load(&path).unwrap();
    let scene_path = path.to_str().unwrap();
    let (mut behind, mut seen) = (0, 0);
    // pixels on the glass sphere's image (centre about (173, 198)) and beside it
    for (px, sample) in [("173,198", 0..24), ("150,230", 0..24), ("190,215", 0..24)] {
        for s in sample {
            let out = common::run_veach(&[
                "render",
                scene_path,
                "--integrator",
                "bdpt",
                "--pixel",
                px,
                "--sample",
                &s.to_string(),
            ]);
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            let text = String::from_utf8_lossy(&out.stdout).into_owned()
                + &String::from_utf8_lossy(&out.stderr);
            // camera[j] ... p=[x, y, z]
            let position = |j: usize| -> Vec3 {
                let line = text
                    .lines()
                    .find(|l| l.trim_start().starts_with(&format!("camera[{j}] ")))
                    .unwrap_or_else(|| panic!("no camera[{j}] in the trace:\n{text}"));
                let p = &line[line.find("p=[").unwrap() + 3..];
                let v: Vec<f32> = p[..p.find(']').unwrap()]
                    .split(',')
                    .map(|x| x.trim().parse().unwrap())
                    .collect();
                Vec3::new(v[0], v[1], v[2])
            };
            for line in text.lines().filter(|l| l.contains("specular splits: ")) {
                let rest = &line[line.find("specular splits: ").unwrap() + 17..];
                let mut words = rest.split_whitespace();
                let n: u32 = words.next().unwrap().parse().unwrap();
                let j: usize = words.last().unwrap().parse().unwrap();
                let expect = splits_at_vertex(&scene, position(j), j, 4);
                assert_eq!(
                    n, expect,
                    "pixel {px} sample {s}: camera vertex {j} made {n} splits"
                );
                if j >= 2 {
                    behind += 1;
                } else {
                    seen += 1;
                }
            }
        }
    }
    eprintln!("splitting vertices: {behind} behind chains, {seen} seen directly");
    assert!(
        behind >= 5 && seen >= 5,
        "splitting vertices: {behind} behind chains, {seen} seen directly"
    );
}
