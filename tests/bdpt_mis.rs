//! BDPT's MIS weights form a partition of unity, on real subpaths.
//!
//! Many camera and light subpaths are traced in a test scene exactly as `bdpt::sample` traces them; every
//! connection (s, t) that yields a contribution is formed with `connect::connect`, its weight taken with
//! `bdpt::weight_with_endpoint` (as the renderer does), and the joined path rebuilt with `verify::joined_path`
//! (the resampled endpoint substituted for s = 1 / t = 1). `verify::all_weights` then recomputes, from the
//! geometry alone, the weight of every strategy that could have built that path. We check
//! - Σ_s w_s = 1 (Veach 1997, eq. 9.4 / 10.5) for the balance, power and uniform heuristics,
//! - the weight the renderer used equals the recomputed w_s of its own strategy,
//! - the densities the random walk stored (pdf_fwd, pdf_rev) equal an independent recomputation.
//!
//! One effect is not a bookkeeping error and is allowed for explicitly: the walk stores the density of the
//! direction it *sampled*, from a ray origin offset off the surface (Wächter and Binder), while `verify`
//! (and `all_weights`) recomputes it from the vertex *positions*. The two directions differ by an angle
//! |Δo| / d, so a cosine-based density at either end of a segment of length d differs by at most
//! κ = |Δo| / (d · |cos θ|) (relative, to first order; θ at that end's shading normal). κ is computed here
//! from the geometry alone, never from the stored densities. Typical paths have κ ~ 1e-5 per vertex; in the
//! box's corners (d ~ 1e-3, |Δo| ~ 3e-5) and at grazing angles it reaches tens of percent. Each tolerance is
//! its stated constant plus 2κ (summed over the densities a weight uses; the factor 2 covers the power
//! heuristic's square; measured density errors stay within 1.02 κ). To keep the checks sharp the test also
//! asserts that fewer than 1 subpath in 20 needs the allowance and that at least 4 weights in 5 are checked to
//! 1e-3 or better. A glossy lobe varies faster with direction than a cosine: when one is added, scale κ by
//! its sharpness (d ln p / dθ) or expect the bound to be exceeded on corner paths. (The same offset makes the
//! renderer's own weights of one path sum to 1 only within ~κ: a negligible bias.)
//!
//! Materials: the test scene is the small Cornell box with the coarse smooth-normal sphere and a point light
//! beside the area light. Each entry of [`SPHERE_MATERIALS`] runs the whole check with that material on the
//! sphere, once through a pinhole and once through a thin lens (only a thin lens makes the t = 1 lens
//! resampling matter): adding a glossy or specular material to the test is one line there.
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
}

/// First-order bounds, per vertex m of a subpath, on how far the stored densities may differ from a
/// recomputation from vertex positions because the walk's rays left from offset origins (see the module docs):
/// `fwd[m]` for pdf_fwd of vertex m (the direction's cosine at its predecessor, if that is a surface) and
/// `rev[m]` for the densities that use vertex m's stored `wo` (its cosine there: pdf_rev of vertex m − 1, and
/// the BSDF at m when m is joined). Zero where no offset was applied (pinhole, point light).
struct OffsetBound {
    fwd: Vec<f64>,
    rev: Vec<f64>,
}

fn offset_bound(path: &[Vertex]) -> OffsetBound {
    let mut b = OffsetBound {
        fwd: vec![0.0; path.len()],
        rev: vec![0.0; path.len()],
    };
    for m in 1..path.len() {
        let (prev, cur) = (&path[m - 1], &path[m]);
        let d = cur.p - prev.p;
        let dist = d.length();
        let w = d / dist;
        // the origin the walk's ray left from (the light's emission ray is offset the same way)
        let origin = match &prev.kind {
            VertexKind::Surface { si, .. } => si.spawn_origin(d),
            _ if prev.ng == Vec3::ZERO => prev.p,
            _ => offset_ray_origin(
                prev.p,
                if w.dot(prev.ng) >= 0.0 {
                    prev.ng
                } else {
                    -prev.ng
                },
            ),
        };
        let angle = ((origin - prev.p).length() / dist) as f64;
        if let VertexKind::Surface { bsdf, .. } = &prev.kind {
            b.fwd[m] = angle / bsdf.abs_cos(w) as f64;
        }
        if let VertexKind::Surface { bsdf, .. } = &cur.kind {
            b.rev[m] = angle / bsdf.abs_cos(w) as f64;
        }
    }
    b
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
fn check_scene(name: &str, scene: &Scene, seed: u64) -> Tally {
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
    for i in 0..SAMPLES {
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
            let kappa = offset_bound(path).fwd.into_iter().fold(0.0, f64::max);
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

        let (bound_cam, bound_light) = (offset_bound(&buf.cam), offset_bound(&buf.light));
        let prefix_bound =
            |b: &OffsetBound, n: usize| b.fwd[..n].iter().chain(&b.rev[..n]).sum::<f64>();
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
                        bdpt::weight_with_endpoint(scene, st, &mut buf, s, t, conn.sampled.as_ref())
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
                let kappa = prefix_bound(&bound_light, s) + prefix_bound(&bound_cam, t);
                let own_allowed = WEIGHT_TOL + 2.0 * kappa;
                if own_allowed <= 1e-3 {
                    tally.weight_allowance_tight += 1;
                }
                for (hi, &heur) in HEURISTICS.iter().enumerate() {
                    let all = verify::all_weights(scene, &z, heur);
                    let sum: f64 = all.iter().flatten().map(|&x| x as f64).sum();
                    let err = (sum - 1.0).abs();
                    assert!(
                        err <= WEIGHT_TOL,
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
            }
        }
    }
    tally
}

#[test]
fn mis_weights_sum_to_one_on_sampled_paths() {
    for (m, make) in SPHERE_MATERIALS.iter().enumerate() {
        for thin_lens in [false, true] {
            let material = make();
            let name = format!(
                "sphere material {:?}, {}",
                material.name,
                if thin_lens { "thin lens" } else { "pinhole" }
            );
            let scene = test_scene(material, thin_lens);
            let tally = check_scene(&name, &scene, 0x5eed + 2 * m as u64 + thin_lens as u64);
            eprintln!(
            "{name}: {} connections, {} via the point light, {} via the area light; worst |Σw − 1| \
             {:?}, worst own-weight error {:?} (balance, power, uniform); worst density error {} over {} subpaths; \
             beyond the base tolerance (within the offset bound): {} subpaths, {:?} connections; own-weight \
             allowance below 1e-3 for {} connections",
            tally.per_strategy.iter().sum::<u64>(),
            tally.point_light_paths,
            tally.area_light_paths,
            tally.worst_sum_error,
            tally.worst_own_error,
            tally.worst_density_error,
            tally.density_checks,
            tally.density_beyond_base,
            tally.weight_beyond_base,
            tally.weight_allowance_tight
        );
            // the check means something only if every strategy of every length was exercised, with both lights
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
            assert!(tally.point_light_paths >= 1000 && tally.area_light_paths >= 1000);
            // the offset allowance must leave the checks sharp: densities beyond 1e-3 are the exception, and almost
            // at least 4 weights in 5 are checked to 0.1% or better
            let connections = tally.per_strategy.iter().sum::<u64>();
            assert!(tally.density_beyond_base * 20 < tally.density_checks);
            assert!(tally.weight_allowance_tight * 5 >= connections * 4);
        }
    }
}
