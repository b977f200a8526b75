//! Cheap checks of a scene before it is rendered, for warnings about scenes that are valid but probably not
//! what was meant:
//! - [`camera_inside`]: the camera sits inside a closed shape (every probe ray from it hits the inner side
//!   of the same shape);
//! - [`light_reaches_camera`]: a tiny bidirectional render (every strategy (s, t), so light that arrives
//!   only through specular chains, e.g. caustics seen directly, counts as well) finds some light path from
//!   an emitter to the camera.
use super::{bdpt, IntegratorKind, IntegratorSettings, ThreadState};
use crate::math::Ray;
use crate::sampling::{MisHeuristic, Sampler};
use crate::scene::Scene;
use glam::Vec3;

/// Directions of the inside test: the 26 neighbours of a cube cell (axes, face and body diagonals).
fn probe_directions() -> impl Iterator<Item = Vec3> {
    (-1..=1)
        .flat_map(|x| (-1..=1).flat_map(move |y| (-1..=1).map(move |z| (x, y, z))))
        .filter(|&d| d != (0, 0, 0))
        .map(|(x, y, z)| Vec3::new(x as f32, y as f32, z as f32).normalize())
}

/// The name of the shape the camera is inside, if every one of 26 rays from the lens centre hits the inner
/// side (the side its geometric normal points away from) of that same shape. An enclosure whose normals
/// face inward (a sphere with `flip_normals`, a room of quads facing in) is not reported.
pub fn camera_inside(scene: &Scene) -> Option<String> {
    let o = scene.camera.position;
    let mut shape = None;
    for d in probe_directions() {
        let si = scene.intersect(&Ray::new(o, d, f32::INFINITY))?;
        if si.ng.dot(d) <= 0.0 {
            return None;
        }
        match shape {
            None => shape = Some(si.shape),
            Some(s) if s != si.shape => return None,
            _ => {}
        }
    }
    shape.map(|s| scene.shapes[s as usize].name.clone())
}

/// Probe image size (pixels across) and samples per pixel of [`light_reaches_camera`].
pub const PROBE_WIDTH: u32 = 32;
pub const PROBE_SPP: u32 = 2;

/// Whether a probe of `PROBE_WIDTH` × (proportional height) pixels × `PROBE_SPP` bidirectional samples, with
/// paths of up to `max_depth` segments, finds any light reaching the camera. `scene.camera` should have the
/// probe's resolution (the caller swaps it in: the splat buffer is one image). Deterministic (seed 0).
pub fn light_reaches_camera(scene: &Scene, max_depth: u32) -> bool {
    let settings = IntegratorSettings {
        kind: IntegratorKind::Bdpt,
        max_depth,
        rr_depth: 5,
        mis: MisHeuristic::Balance,
        ..Default::default()
    };
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut ts = ThreadState::new(scene, &settings);
    for py in 0..h {
        for px in 0..w {
            let pixel = py as u64 * w as u64 + px as u64;
            for s in 0..PROBE_SPP as u64 {
                ts.current = (px, py, s);
                let mut sampler = Sampler::new(0, pixel, s, 0);
                let mut light_sampler = Sampler::new(0, pixel, s, 1);
                let v = bdpt::sample(
                    scene,
                    &settings,
                    px,
                    py,
                    &mut sampler,
                    &mut light_sampler,
                    &mut ts,
                );
                if v.max_element() > 0.0 {
                    return true;
                }
            }
        }
        if ts.splat.iter().any(|p| p.max_element() > 0.0) {
            return true;
        }
    }
    false
}
