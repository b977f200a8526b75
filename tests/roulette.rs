//! Russian roulette with the η² factor (pbrt-v4's `etaScale`, Mitsuba 3's `path` integrator): a camera path
//! inside glass carries 1/η² of its radiance throughput, which it regains on the way out, so the survival
//! probability min(max(β) · η², 0.95) must not end it for that factor.
//!
//! Scene: a clear glass sphere (η = 1.5, radius 0.5, at the origin) in front of a large two-sided emitter
//! of radiance 1 behind it (z = −1, albedo 0, so nothing scatters there), seen by a narrow pinhole camera
//! on the axis. The emitter is centred, so its diagonal, where the quad's two triangles meet, passes
//! through the axis, where the sphere focuses the centre pixel's rays: with the old Möller–Trumbore test
//! some of them slipped between the two triangles (the pixel rendered 0.870, not 0.923); the watertight
//! test must find every one. The centre pixel's camera rays cross the sphere through its centre
//! (incidence within 0.1° of normal), so, without roulette, a sample is 1 when the ray is refracted in and out and then reaches
//! the emitter, else 0 (reflected rays go back to the camera side, where nothing is), with
//! p ≈ T² / (1 − R²), R = ((η − 1)/(η + 1))² = 0.04, T = 0.96: the sample's second moment is p as well.
//!
//! With roulette from the first bounce, the η² factor makes every roulette's probability 0.95 (the cap):
//! the product β · η² is 1 along every path of clear glass (each refraction's weight is 1/η² or η², each
//! reflection's 1), and each division by 0.95 only raises it. A path reaching the emitter after k
//! roulettes has weight 0.95^−k with probability 0.95^k times its probability without roulette, so the
//! second moment grows by 1/0.95^k: k = 2 for the direct passage (in, out), 4 for the R² ≈ 0.2 % that
//! reflect twice inside. Hence E[X²]_rr / E[X²]_none ∈ [1/0.95², 1/0.95⁴] = [1.108, 1.228].
//!
//! Without the factor, the first roulette (inside the glass) survives with q = 1/η² = 0.444 and the second
//! with 0.95: the ratio would be 1/(0.444 · 0.95) = 2.37 (per-sample variance 18 × that without roulette).
//! The same holds for BDPT's camera subpaths (its only strategy with non-zero density for this pixel is
//! s = 0: every other connects through the sphere's delta vertices or through the black emitter).
mod common;

use common::{assert_agree, MeanStderr};
use std::path::Path;
use veach::integrators::{sample_pixel_keyed, IntegratorKind, IntegratorSettings, ThreadState};
use veach::sampling::MisHeuristic;
use veach::scene::Scene;

const SCENE: &str = r#"{
  "camera": { "position": [0, 0, 3], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov": 1.0,
              "resolution": [3, 3] },
  "materials": {
    "glass": { "type": "dielectric", "ior": 1.5 },
    "black": { "type": "diffuse", "albedo": [0, 0, 0] }
  },
  "shapes": [
    { "type": "sphere", "name": "glass sphere", "center": [0, 0, 0], "radius": 0.5, "material": "glass" },
    { "type": "quad", "name": "emitter", "corner": [-5, -5, -1], "edge_u": [10, 0, 0],
      "edge_v": [0, 10, 0], "material": "black", "emission": [1, 1, 1], "emission_two_sided": true }
  ]
}"#;

const SAMPLES: u64 = 60_000;

fn scene() -> Scene {
    veach::scene_file::load_json_str(SCENE, Path::new("roulette-glass.json"))
        .expect("scene")
        .0
}

/// Mean and second moment (as block estimates: one value per sample) of the centre pixel's samples.
fn moments(
    scene: &Scene,
    kind: IntegratorKind,
    rr_depth: u32,
    seed: u64,
) -> (MeanStderr, MeanStderr) {
    let settings = IntegratorSettings {
        kind,
        max_depth: 12,
        rr_depth,
        mis: MisHeuristic::Power,
        ..Default::default()
    };
    let mut ts = ThreadState::new(scene, &settings);
    let (mut x, mut x2) = (Vec::new(), Vec::new());
    for i in 0..SAMPLES {
        let c = sample_pixel_keyed(scene, &settings, 1, 1, seed, i, &mut ts);
        let v = ((c.x + c.y + c.z) / 3.0) as f64;
        x.push(v);
        x2.push(v * v);
    }
    (MeanStderr::of(&x), MeanStderr::of(&x2))
}

fn check(kind: IntegratorKind) {
    let scene = scene();
    let (mean_none, m2_none) = moments(&scene, kind, 1000, 1);
    let (mean_rr, m2_rr) = moments(&scene, kind, 1, 2);
    let name = kind.name();
    // the scene is what the derivation assumes: p = T² / (1 − R²) = 0.9231 at normal incidence
    let p = 0.96f64 * 0.96 / (1.0 - 0.04 * 0.04);
    assert!(
        mean_none.contains(p, 5.0),
        "{name} without roulette: mean {:.5} ± {:.5}, expected {p:.5}",
        mean_none.mean,
        mean_none.stderr
    );
    // roulette leaves the expected value alone
    assert_agree(
        &mean_rr,
        &mean_none,
        5.0,
        &format!("{name}: mean with vs without roulette"),
    );
    // and, with the η² factor, costs the second moment only the 0.95 cap's share
    let ratio = m2_rr.mean / m2_none.mean;
    let rel = (m2_rr.stderr / m2_rr.mean).hypot(m2_none.stderr / m2_none.mean);
    let (lo, hi) = (0.95f64.powi(-2), 0.95f64.powi(-4));
    eprintln!(
        "{name}: E[X²] with roulette / without = {ratio:.4} ± {:.4}",
        ratio * rel
    );
    assert!(
        ratio >= lo * (1.0 - 5.0 * rel) && ratio <= hi * (1.0 + 5.0 * rel),
        "{name}: second moment with roulette / without = {ratio:.4} (± {:.4}), expected within \
         [{lo:.3}, {hi:.3}] (2.37 if the roulette ignored η²)",
        ratio * rel
    );
}

#[test]
fn path_tracer_roulette_keeps_paths_inside_glass() {
    check(IntegratorKind::Path);
}

#[test]
fn bdpt_camera_subpath_roulette_keeps_paths_inside_glass() {
    check(IntegratorKind::Bdpt);
}
