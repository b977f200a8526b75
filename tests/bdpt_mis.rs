//! BDPT's MIS weights form a partition of unity, on real subpaths.
//!
//! Many camera and light subpaths are traced in a test scene exactly as `bdpt::sample` traces them; every
//! connection (s, t) that yields a contribution is formed with `connect::connect`, its weight taken with
//! `bdpt::weight_with_endpoint` (as the renderer does, from the partial sums of `BdptBuffers::prepare_mis`), and the joined path rebuilt with `verify::joined_path`
//! (the resampled endpoint substituted for s = 1 / t = 1). `verify::all_weights` then recomputes, from the
//! geometry alone, the weight of every strategy that could have built that path. We check
//! - Σ_s w_s = 1 (Veach 1997, eq. 9.4 / 10.5) for the balance, power and uniform heuristics,
//! - the weight the renderer used equals the recomputed w_s of its own strategy,
//! - the densities the random walk stored (pdf_fwd, pdf_rev) equal an independent recomputation.
//!
//! One effect is not a bookkeeping error and is allowed for explicitly: the walk stores the density of the
//! direction it *sampled*, from a ray origin offset off the surface (Wächter and Binder), while `verify`
//! (and `all_weights`) recomputes it from the vertex *positions*. The two directions differ by an angle
//! |Δo| / d (~3e-5 / d in this box). The test evaluates, at every non-delta surface vertex and with that
//! vertex's own BSDF, the density pair with the walked direction (from the offset origin, with the stored
//! `wo`) against the same with geometric directions; the relative differences κ come from geometry and BSDF
//! alone, never from the stored densities, and hold for any lobe shape. Typical paths have κ ~ 1e-5 per
//! vertex; in the box's corners (d ~ 1e-3) and at grazing angles it reaches tens of percent. Each tolerance is
//! its stated constant plus 2κ (summed over the densities a weight uses; the factor 2 covers the power
//! heuristic's square). To keep the checks sharp the test asserts that fewer than 1 subpath in 20 needs the
//! allowance and that at least 4 weights in 5 are checked to 1e-3 or better. Rarely the offset moves a grazing
//! direction across a horizon, so that a density the walk sampled through is zero when recomputed: that breaks
//! `all_weights`' ratio chains (its weights then sum to 1 within each side of the vertex), so such paths are
//! counted rather than summed, and must stay below 1e-4 of all connections (4 in 4e5 seen, with rough glass).
//! (The same offsets make the renderer's own weights of one path sum to 1 only within ~κ: a negligible bias.)
//!
//! Materials: the test scene is the small Cornell box with the coarse smooth-normal sphere and a point light
//! beside the area light. Each entry of [`SPHERE_MATERIALS`] runs the whole check with that material on the
//! sphere: adding a material to the test is one line there. The first runs in full, through a pinhole and
//! through a thin lens (only a thin lens makes the t = 1 lens resampling matter); the others through a
//! pinhole at a quarter of the samples.
mod common;

use common::scenes;
use glam::{Vec2, Vec3};
use veach::bsdf::TransportMode;
use veach::camera::Camera;
use veach::integrators::bdpt::vertex::{Vertex, VertexKind};
use veach::integrators::bdpt::{self, connect, subpath, verify, BdptBuffers};
use veach::integrators::{IntegratorKind, IntegratorSettings, ThreadState};
use veach::material::Material;
use veach::math::offset_ray_origin;
use veach::sampling::{MisHeuristic, Sampler};
use veach::scene::Scene;

/// Materials put on the smooth sphere, one full check each. Add new BSDFs here (one line each).
const SPHERE_MATERIALS: &[fn() -> Material] = &[
    || Material::diffuse("white", Vec3::splat(0.7)),
    || Material::diffuse("dark", Vec3::new(0.2, 0.3, 0.1)),
    || Material::mirror("mirror", Vec3::splat(0.9)),
    || Material::dielectric("glass", 1.5, None),
    || Material::thin_dielectric("thin glass", 1.5),
    || Material::plastic("plastic", Vec3::new(0.6, 0.3, 0.2), 1.5),
    || {
        Material::conductor(
            "rough metal",
            veach::bsdf::ConductorFresnel::None,
            Some((0.3, 0.3)),
            Vec3::splat(0.9),
        )
    },
    || Material::dielectric("rough glass", 1.5, Some((0.3, 0.3))),
];

const HEURISTICS: [MisHeuristic; 3] = [
    MisHeuristic::Balance,
    MisHeuristic::Power,
    MisHeuristic::Uniform,
];

const MAX_DEPTH: u32 = 6;
/// Russian roulette from this many segments on (it changes no density, but the walk takes its branch).
const RR_DEPTH: u32 = 4;
const SAMPLES: u64 = 60_000;
/// Allowed |Σ_s w_s − 1| and relative difference between the renderer's weight and the recomputed one.
const WEIGHT_TOL: f64 = 1e-4;
/// Allowed relative difference between stored and recomputed subpath densities.
const DENSITY_TOL: f32 = 1e-3;

/// The test scene with `material` on the sphere, seen through a pinhole or a thin lens. (A pinhole's lens
/// point is the same for every strategy, so only a thin lens tests that t = 1 substitutes its resampled lens
/// point into the path.)
fn test_scene(material: Material, thin_lens: bool) -> Scene {
    let mut s = scenes::small_cornell(16, true, true);
    scenes::set_material(&mut s, "smooth sphere", material);
    if thin_lens {
        // small_cornell's camera, with an aperture focused on the sphere
        s.camera = Camera::new(
            Vec3::new(0.0, 0.0, 3.6),
            Vec3::ZERO,
            Vec3::Y,
            40.0,
            16,
            16,
            0.2,
            3.9,
        )
        .unwrap();
    }
    s
}

#[derive(Default)]
struct Tally {
    /// Connections checked, per (s, t) (index s + t·(MAX_DEPTH + 2)).
    per_strategy: Vec<u64>,
    /// Paths whose z_0 is the point light / lies on the area light.
    point_light_paths: u64,
    area_light_paths: u64,
    worst_sum_error: [f64; 3],
    worst_own_error: [f64; 3],
    worst_density_error: f32,
    density_checks: u64,
    /// Subpaths / connections (per heuristic) that differed by more than the base tolerance, within their
    /// offset bound.
    density_beyond_base: u64,
    weight_beyond_base: [u64; 3],
    /// Connections whose own-weight allowance stayed below 1e-3 (so a 0.1% error in a weight was caught).
    weight_allowance_tight: u64,
    /// Joined paths with a density that vanishes when recomputed from positions (not checked for Σ w = 1).
    degenerate: u64,
    /// Connections whose path has a vertex on the sphere (the material under test).
    sphere_paths: u64,
}

/// Relative difference of two densities (1 when exactly one of them is zero).
fn rel_density(a: f32, b: f32) -> f64 {
    let m = a.abs().max(b.abs()) as f64;
    if m == 0.0 {
        0.0
    } else {
        (a - b).abs() as f64 / m
    }
}

/// The direction the walk's ray from `v` toward point `p` had: from the offset origin it left from (the
/// light's emission ray is offset the same way; point lights and the lens are not offset).
fn walked_direction(v: &Vertex, p: Vec3) -> Vec3 {
    let d = p - v.p;
    let origin = match &v.kind {
        VertexKind::Surface { .. } => v.spawn_origin(d),
        _ if v.ng == Vec3::ZERO => v.p,
        _ => offset_ray_origin(v.p, if d.dot(v.ng) >= 0.0 { v.ng } else { -v.ng }),
    };
    (p - origin).normalize()
}

/// How much, to first order, the ray-origin offsets make the densities a walk stored differ from their
/// recomputation from vertex positions (see the module docs), evaluated with the vertex's own BSDF so that
/// any lobe shape is covered: at each non-delta surface vertex m with a successor, the BSDF density pair
/// toward m + 1 with the walked direction and the stored `wo`, against the same with geometric directions.
struct OffsetBound {
    /// For the densities at vertex m as `max_density_error` recomputes them (stored wo, geometric outgoing
    /// direction): pdf_fwd of m + 1 and pdf_rev of m − 1 (the latter matters for glossy lobes only).
    fwd: Vec<f64>,
    /// For the densities at vertex m that `all_weights` recomputes with geometric directions on both sides
    /// (pdf_fwd of m + 1 and pdf_rev of m − 1).
    full: Vec<f64>,
}

fn offset_bound(path: &[Vertex], mode: TransportMode) -> OffsetBound {
    let mut b = OffsetBound {
        fwd: vec![0.0; path.len()],
        full: vec![0.0; path.len()],
    };
    for m in 1..path.len().saturating_sub(1) {
        let v = &path[m];
        let VertexKind::Surface { bsdf, .. } = &v.kind else {
            continue;
        };
        if v.delta {
            continue;
        }
        let next = path[m + 1].p;
        let w_geo = (next - v.p).normalize();
        let wo_geo = (path[m - 1].p - v.p).normalize();
        let (f_walk, r_walk) = bsdf.pdf(v.wo, walked_direction(v, next), mode);
        let (f_stored_wo, r_stored_wo) = bsdf.pdf(v.wo, w_geo, mode);
        let (f_geo, r_geo) = bsdf.pdf(wo_geo, w_geo, mode);
        b.fwd[m] = rel_density(f_walk, f_stored_wo).max(rel_density(r_walk, r_stored_wo));
        b.full[m] = rel_density(f_walk, f_geo) + rel_density(r_walk, r_geo);
    }
    b
}

/// The same effect at a joined vertex `v` (the last of its prefix `path`, at index `m`), whose densities
/// toward its partner in direction `w` `mis::weight` evaluates with the stored `wo` and `all_weights` with
/// the geometric one.
fn connection_bound(path: &[Vertex], m: usize, w: Vec3, mode: TransportMode) -> f64 {
    let v = &path[m];
    let VertexKind::Surface { bsdf, .. } = &v.kind else {
        return 0.0;
    };
    if m == 0 {
        return 0.0;
    }
    let wo_geo = (path[m - 1].p - v.p).normalize();
    let (f_s, r_s) = bsdf.pdf(v.wo, w, mode);
    let (f_g, r_g) = bsdf.pdf(wo_geo, w, mode);
    rel_density(f_s, f_g) + rel_density(r_s, r_g)
}

/// True if, recomputed from vertex positions, some density of the joined path `z` that a walk through
/// non-delta vertices would use is zero: p_L(z_i) for i ≥ 2 (light side) or p_C(z_i) for i ≤ k − 2 (camera side).
fn recomputed_density_vanishes(scene: &Scene, z: &[Vertex]) -> bool {
    let k = z.len() - 1;
    let (light, _) = verify::split(scene, z, k).expect("z starts on a light");
    let (_, cam) = verify::split(scene, z, 0).expect("z starts on a light");
    light.iter().skip(2).any(|v| v.pdf_fwd == 0.0) || cam.iter().skip(2).any(|v| v.pdf_fwd == 0.0)
}

fn strategy_slot(s: usize, t: usize) -> usize {
    s + t * (MAX_DEPTH as usize + 2)
}

fn rel(a: f64, b: f64) -> f64 {
    let m = a.abs().max(b.abs());
    if m == 0.0 {
        0.0
    } else {
        (a - b).abs() / m
    }
}

/// Traces `SAMPLES` subpath pairs and checks every connection of each. Panics with the offending path on the
/// first violation.
fn check_scene(name: &str, scene: &Scene, seed: u64, samples: u64) -> Tally {
    let settings: Vec<IntegratorSettings> = HEURISTICS
        .iter()
        .map(|&mis| IntegratorSettings {
            kind: IntegratorKind::Bdpt,
            max_depth: MAX_DEPTH,
            rr_depth: RR_DEPTH,
            mis,
            ..Default::default()
        })
        .collect();
    let mut ts = ThreadState::new(scene, &settings[0]);
    let mut buf = BdptBuffers::new(MAX_DEPTH);
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut tally = Tally {
        per_strategy: vec![0; strategy_slot(0, MAX_DEPTH as usize + 2)],
        ..Default::default()
    };
    let sphere = scene
        .shapes
        .iter()
        .position(|sh| sh.name == "smooth sphere")
        .expect("the test scene has the sphere") as u32;
    for i in 0..samples {
        let pixel = i % (w as u64 * h as u64);
        let (px, py) = ((pixel % w as u64) as u32, (pixel / w as u64) as u32);
        let mut sampler = Sampler::new(seed, pixel, i, 0);
        let mut light_sampler = Sampler::new(seed, pixel, i, 1);
        let raster = Vec2::new(px as f32, py as f32) + sampler.next_2d();
        subpath::camera_subpath(
            scene,
            raster,
            MAX_DEPTH + 1,
            RR_DEPTH,
            &mut sampler,
            &mut buf.cam,
            &mut ts,
        );
        subpath::light_subpath(
            scene,
            MAX_DEPTH,
            RR_DEPTH,
            &mut light_sampler,
            &mut buf.light,
            &mut ts,
        );

        // the stored densities against their recomputation
        for (path, mode) in [
            (&buf.cam, TransportMode::Radiance),
            (&buf.light, TransportMode::Importance),
        ] {
            let e = verify::max_density_error(scene, path, mode);
            // max_density_error recomputes pdf_fwd from positions but pdf_rev with the stored wo
            let kappa = offset_bound(path, mode).fwd.into_iter().fold(0.0, f64::max);
            let allowed = DENSITY_TOL as f64 + 2.0 * kappa;
            assert!(
                (e as f64) < allowed,
                "{name}, sample {i}: {mode:?} subpath of {} vertices stores densities off by {e} (relative; \
                 allowed {allowed}, of which {} from ray offsets)",
                path.len(),
                2.0 * kappa
            );
            if e > DENSITY_TOL {
                tally.density_beyond_base += 1;
            }
            tally.worst_density_error = tally.worst_density_error.max(e);
            tally.density_checks += 1;
        }

        let bound_cam = offset_bound(&buf.cam, TransportMode::Radiance);
        let bound_light = offset_bound(&buf.light, TransportMode::Importance);
        for t in 1..=buf.cam.len() {
            for s in 0..=buf.light.len() {
                let k = s + t - 1;
                if k < 1 || k > MAX_DEPTH as usize {
                    continue;
                }
                let Some(conn) = connect::connect(
                    scene,
                    &buf.light,
                    &buf.cam,
                    s,
                    t,
                    &mut sampler,
                    &mut ts.rays,
                ) else {
                    continue;
                };
                let used: Vec<f32> = settings
                    .iter()
                    .map(|st| {
                        // the renderer accumulates its MIS partial sums once per subpath pair
                        buf.prepare_mis(scene, st.mis);
                        bdpt::weight_of_join(
                            scene,
                            st,
                            &buf,
                            s,
                            t,
                            conn.sampled.as_ref(),
                            conn.dirs.as_ref(),
                        )
                    })
                    .collect();
                // the joined path with the resampled endpoint in place, as weight_with_endpoint sees it
                let mut light = buf.light.clone();
                let mut cam = buf.cam.clone();
                match conn.sampled {
                    Some(v) if t == 1 => cam[0] = v,
                    Some(v) if s == 1 => light[0] = v,
                    Some(_) => panic!("({s},{t}) returned a resampled endpoint"),
                    None => {}
                }
                let z = verify::joined_path(&light, &cam, s, t);
                assert_eq!(z.len(), k + 1);
                match z[0].light_index() {
                    Some(li) if scene.lights[li as usize].is_delta_position() => {
                        tally.point_light_paths += 1
                    }
                    Some(_) => tally.area_light_paths += 1,
                    None => panic!("{name}: ({s},{t}) joined path does not start on a light"),
                }
                // the renderer's weight uses the stored densities and directions of both prefixes, all_weights
                // recomputes them from positions: each ratio p_i / p_s is a product of densities, so its relative
                // error is at most the sum of their bounds, and a power-heuristic weight's twice that
                let mut kappa = bound_light.full[..s].iter().sum::<f64>()
                    + bound_cam.full[..t].iter().sum::<f64>();
                if s >= 2 && t >= 2 {
                    let w = (cam[t - 1].p - light[s - 1].p).normalize();
                    kappa += connection_bound(&light, s - 1, w, TransportMode::Importance)
                        + connection_bound(&cam, t - 1, -w, TransportMode::Radiance);
                } else if s >= 2 {
                    // t = 1: the light vertex toward the sampled lens point
                    let w = (cam[0].p - light[s - 1].p).normalize();
                    kappa += connection_bound(&light, s - 1, w, TransportMode::Importance);
                } else if s == 1 && t >= 2 {
                    let w = (light[0].p - cam[t - 1].p).normalize();
                    kappa += connection_bound(&cam, t - 1, w, TransportMode::Radiance);
                }
                let own_allowed = WEIGHT_TOL + 2.0 * kappa;
                if own_allowed <= 1e-3 {
                    tally.weight_allowance_tight += 1;
                }
                // a density that the walk sampled through but that vanishes when recomputed from positions
                // (the ray offset moved a grazing direction across a horizon or a sidedness test) breaks
                // all_weights' ratio chains, which then split the strategies into groups that each sum to 1:
                // such paths are counted, not checked for the sum
                let degenerate = recomputed_density_vanishes(scene, &z);
                if degenerate {
                    tally.degenerate += 1;
                }
                for (hi, &heur) in HEURISTICS.iter().enumerate() {
                    let all = verify::all_weights(scene, &z, heur);
                    let sum: f64 = all.iter().flatten().map(|&x| x as f64).sum();
                    let err = (sum - 1.0).abs();
                    assert!(
                        err <= WEIGHT_TOL || degenerate,
                        "{name}, sample {i}, ({s},{t}), {heur:?}: weights {all:?} sum to {sum}"
                    );
                    let Some(own) = all[s] else {
                        panic!(
                            "{name}, sample {i}: ({s},{t}) made a contribution but all_weights says \
                             strategy {s} cannot build the path ({heur:?}: {all:?})"
                        );
                    };
                    let e = rel(used[hi] as f64, own as f64);
                    assert!(
                        e <= own_allowed,
                        "{name}, sample {i}, ({s},{t}), {heur:?}: renderer weight {} but recomputed {own} \
                         (relative difference {e}, allowed {own_allowed}; all: {all:?})",
                        used[hi]
                    );
                    if e > WEIGHT_TOL {
                        tally.weight_beyond_base[hi] += 1;
                    }
                    tally.worst_sum_error[hi] = tally.worst_sum_error[hi].max(err);
                    tally.worst_own_error[hi] = tally.worst_own_error[hi].max(e);
                }
                tally.per_strategy[strategy_slot(s, t)] += 1;
                if z.iter().any(
                    |v| matches!(&v.kind, VertexKind::Surface { shape, .. } if *shape == sphere),
                ) {
                    tally.sphere_paths += 1;
                }
            }
        }
    }
    tally
}

#[test]
fn mis_weights_sum_to_one_on_sampled_paths() {
    // the first material in full (every strategy of every length exercised), through a pinhole and a thin
    // lens; every other material through a pinhole with fewer samples, asserting enough paths touch it
    let mut runs: Vec<(Material, bool, u64)> = vec![
        (SPHERE_MATERIALS[0](), false, SAMPLES),
        (SPHERE_MATERIALS[0](), true, SAMPLES),
    ];
    runs.extend(
        SPHERE_MATERIALS[1..]
            .iter()
            .map(|make| (make(), false, SAMPLES / 4)),
    );
    for (r, (material, thin_lens, samples)) in runs.into_iter().enumerate() {
        let name = format!(
            "sphere material {:?}, {}",
            material.name,
            if thin_lens { "thin lens" } else { "pinhole" }
        );
        let scene = test_scene(material, thin_lens);
        let tally = check_scene(&name, &scene, 0x5eed + r as u64, samples);
        let connections = tally.per_strategy.iter().sum::<u64>();
        eprintln!(
            "{name}: {connections} connections ({} through the sphere), {} via the point light, {} via the \
             area light; worst |Σw − 1| {:?}, worst own-weight error {:?} (balance, power, uniform); worst \
             density error {} over {} subpaths; beyond the base tolerance (within the offset bound): {} \
             subpaths, {:?} connections; own-weight allowance below 1e-3 for {} connections; {} degenerate \
             joined paths",
            tally.sphere_paths,
            tally.point_light_paths,
            tally.area_light_paths,
            tally.worst_sum_error,
            tally.worst_own_error,
            tally.worst_density_error,
            tally.density_checks,
            tally.density_beyond_base,
            tally.weight_beyond_base,
            tally.weight_allowance_tight,
            tally.degenerate
        );
        // the check means something only if it saw many paths through the material, with both lights, and
        // (in the full runs) every strategy of every length
        assert!(
            tally.sphere_paths >= 2000,
            "{name}: too few paths touch the sphere"
        );
        assert!(tally.point_light_paths >= 1000 && tally.area_light_paths >= 1000);
        if samples == SAMPLES {
            let mut min_count = u64::MAX;
            for k in 1..=MAX_DEPTH as usize {
                for s in 0..=k {
                    let t = k + 1 - s;
                    let n = tally.per_strategy[strategy_slot(s, t)];
                    assert!(
                        n >= 10,
                        "{name}: strategy ({s},{t}) was checked only {n} times"
                    );
                    min_count = min_count.min(n);
                }
            }
            eprintln!("{name}: fewest checks of one strategy: {min_count}");
        }
        // the offset allowance must leave the checks sharp: densities beyond 1e-3 are the exception, and at
        // least 4 weights in 5 are checked to 0.1% or better
        assert!(tally.density_beyond_base * 20 < tally.density_checks);
        assert!(tally.weight_allowance_tight * 5 >= connections * 4);
        assert!(
            tally.degenerate * 10_000 <= connections,
            "{name}: {} of {connections} joined paths have a vanishing recomputed density",
            tally.degenerate
        );
    }
}

/// Largest allowed |w_recursive − w_walk| (weights lie in [0, 1]): the two compute the same sums of the
/// same f32 densities in f64, in a different order, so they differ by rounding alone (f64 sums, one f32
/// cast); a wrong term, a missed special case or a stale partial sum changes a weight by far more.
const RECURSIVE_TOL: f64 = 1e-6;

/// The scenes on which the recursive weights are compared with the walk: every gallery scene (its own
/// depth), the test scene with every sphere material (pinhole; the first also through a thin lens), and a
/// ground and sphere under a lat-long environment map with a directional sun (lights at infinity, both
/// kinds).
fn recursive_test_scenes() -> Vec<(String, Scene, u32)> {
    let mut out = Vec::new();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json") && !p.ends_with("example.json"))
        .collect();
    names.sort();
    assert!(names.len() >= 6, "gallery scenes missing: {names:?}");
    for p in names {
        let (mut scene, _) = veach::scene_file::load(&p).unwrap();
        scene.camera = scene.camera.with_resolution(16, 12).unwrap();
        let depth = scene.defaults.max_depth;
        out.push((
            p.file_stem().unwrap().to_string_lossy().into_owned(),
            scene,
            depth,
        ));
    }
    for (i, make) in SPHERE_MATERIALS.iter().enumerate() {
        let m = make();
        let name = format!("test scene, sphere {:?}", m.name);
        out.push((name, test_scene(m, false), MAX_DEPTH + 4));
        if i == 0 {
            out.push((
                "test scene, thin lens".into(),
                test_scene(make(), true),
                MAX_DEPTH + 4,
            ));
        }
    }
    let mut b = scenes::ground_and_sphere(
        0.6,
        2.5,
        Some((Vec3::new(0.3, 1.0, 0.2), 0.8)),
        4.0,
        50.0,
        16,
    );
    b.environment(
        Some(std::sync::Arc::new(scenes::procedural_sky(32, 16))),
        veach::math::Rgb::new(1.0, 0.9, 1.1),
        glam::Mat3::from_rotation_y(0.7),
    );
    b.directional_light(
        Vec3::new(0.45, 0.8, -0.3).normalize(),
        veach::math::Rgb::splat(2.0),
    );
    // looking at the sphere across the ground, with the horizon and the sky in view: the camera sees the
    // environment directly (s = 0, t = 2 on a light the lens cannot see through (1, 1))
    b.camera(
        Camera::new(
            Vec3::new(0.0, 1.2, 4.0),
            Vec3::new(0.3, 1.0, 0.2),
            Vec3::Y,
            60.0,
            16,
            12,
            0.0,
            1.0,
        )
        .unwrap(),
    );
    out.push((
        "ground and sphere, map and sun".into(),
        b.build().unwrap(),
        8,
    ));
    out
}

/// The joining direction from z_{s−1} to z_s and the direction pairs of the surface vertices among them,
/// made from the positions as `mis_recursive::weight` makes them without a connection's.
fn dirs_from_positions(a: &Vertex, b: &Vertex) -> connect::JoinDirections {
    let w = (b.p - a.p).normalize();
    let pair = |v: &Vertex, w: Vec3| match &v.kind {
        VertexKind::Surface { bsdf, .. } => bsdf.pair(v.wo, w),
        _ => None,
    };
    connect::JoinDirections {
        w,
        a: pair(a, w),
        b: pair(b, -w),
        // the joining segment is then measured from the positions too
        dist2: None,
    }
}

/// The O(1) weights the renderer uses (`mis_recursive`, from per-subpath partial sums) equal those of the
/// reference walk (`mis::weight`, O(k)) on every connection of many sampled subpath pairs, for all three
/// heuristics, in every gallery scene, with every material and with lights at infinity.
#[test]
fn recursive_weights_equal_the_walk() {
    let mut total = 0u64;
    for (name, scene, depth) in recursive_test_scenes() {
        let mut worst = 0.0f64;
        let mut paired_checks = 0u64;
        let mut count = 0u64;
        // connections with both s ≥ 4 and t ≥ 4 exercise the partial sums on both sides
        let mut deep = 0u64;
        let mut ts = ThreadState::new(
            &scene,
            &IntegratorSettings {
                kind: IntegratorKind::Bdpt,
                max_depth: depth,
                ..Default::default()
            },
        );
        let mut buf = BdptBuffers::new(depth);
        let (w, h) = (scene.camera.width, scene.camera.height);
        for i in 0..3000u64 {
            let pixel = i % (w as u64 * h as u64);
            let (px, py) = ((pixel % w as u64) as u32, (pixel / w as u64) as u32);
            let mut sampler = Sampler::new(0xfa57, pixel, i, 0);
            let mut light_sampler = Sampler::new(0xfa57, pixel, i, 1);
            let raster = Vec2::new(px as f32, py as f32) + sampler.next_2d();
            subpath::camera_subpath(
                &scene,
                raster,
                depth + 1,
                5,
                &mut sampler,
                &mut buf.cam,
                &mut ts,
            );
            subpath::light_subpath(
                &scene,
                depth,
                5,
                &mut light_sampler,
                &mut buf.light,
                &mut ts,
            );
            for &heuristic in &HEURISTICS {
                let st = IntegratorSettings {
                    kind: IntegratorKind::Bdpt,
                    max_depth: depth,
                    mis: heuristic,
                    ..Default::default()
                };
                buf.prepare_mis(&scene, heuristic);
                for t in 1..=buf.cam.len() {
                    for s in 0..=buf.light.len().max(1) {
                        let k = s + t - 1;
                        if k < 1 || k > depth as usize || (s > buf.light.len() && t < 2) {
                            continue;
                        }
                        let Some(conn) = connect::connect(
                            &scene,
                            &buf.light,
                            &buf.cam,
                            s,
                            t,
                            &mut sampler,
                            &mut ts.rays,
                        ) else {
                            continue;
                        };
                        let fast = bdpt::weight_with_endpoint(
                            &scene,
                            &st,
                            &buf,
                            s,
                            t,
                            conn.sampled.as_ref(),
                        ) as f64;
                        let walk = bdpt::weight_with_endpoint_walk(
                            &scene,
                            &st,
                            &mut buf,
                            s,
                            t,
                            conn.sampled.as_ref(),
                        ) as f64;
                        assert!(
                            (fast - walk).abs() <= RECURSIVE_TOL,
                            "{name}, sample {i}, ({s},{t}) {heuristic:?}: recursive weight {fast} but the \
                             walk gives {walk}"
                        );
                        // the densities of the joined vertices read from direction pairs (as the renderer
                        // reads them from `connect`'s) are those evaluated from the same direction, bit for
                        // bit: here the pairs are made from the positions' direction
                        let (a, b) = match (s, t, conn.sampled.as_ref()) {
                            (0, _, _) => (None, &buf.cam[t - 1]),
                            (_, 1, Some(v)) => (Some(&buf.light[s - 1]), v),
                            (1, _, Some(v)) => (Some(v), &buf.cam[t - 1]),
                            _ => (Some(&buf.light[s - 1]), &buf.cam[t - 1]),
                        };
                        let dirs = a.map(|a| dirs_from_positions(a, b));
                        let paired = bdpt::weight_of_join(
                            &scene,
                            &st,
                            &buf,
                            s,
                            t,
                            conn.sampled.as_ref(),
                            dirs.as_ref(),
                        ) as f64;
                        assert_eq!(
                            paired.to_bits(),
                            fast.to_bits(),
                            "{name}, sample {i}, ({s},{t}) {heuristic:?}: weight from direction pairs \
                             {paired} but from positions {fast}"
                        );
                        paired_checks += dirs.is_some() as u64;
                        worst = worst.max((fast - walk).abs());
                        count += 1;
                        deep += (s >= 4 && t >= 4) as u64;
                    }
                }
            }
        }
        eprintln!(
            "{name}: {count} weights compared, {deep} with s, t ≥ 4; worst difference {worst:e}"
        );
        assert!(
            paired_checks * 4 >= count,
            "{name}: only {paired_checks} of {count} weights taken from direction pairs"
        );
        assert!(count >= 3000, "{name}: only {count} weights compared");
        total += deep;
    }
    assert!(total >= 1000, "too few deep connections ({total})");
}
