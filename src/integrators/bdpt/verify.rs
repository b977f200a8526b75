//! Independent recomputation of BDPT densities, for tests and debugging: rebuild the subpaths of any split
//! of a joined path from the geometry alone, and compare with what the random walk stored.
use super::mis;
use super::vertex::{Vertex, VertexKind, DELTA_DENSITY};
use crate::bsdf::TransportMode;
use crate::sampling::MisHeuristic;
use crate::scene::Scene;

/// The joined path z_0 … z_k of strategy (s, t): light prefix then the camera prefix reversed.
/// The joined vertices scatter toward each other through non-delta lobes, so their `delta` flags (which
/// describe how their own walks continued) are cleared.
pub fn joined_path(light: &[Vertex], cam: &[Vertex], s: usize, t: usize) -> Vec<Vertex> {
    let mut z: Vec<Vertex> = light[..s].to_vec();
    z.extend(cam[..t].iter().rev().copied());
    if s >= 1 {
        z[s - 1].delta = false;
    }
    z[s].delta = false;
    z
}

fn as_light_endpoint(v: &Vertex) -> Option<Vertex> {
    let li = v.light_index()?;
    Some(Vertex {
        infinite: v.infinite,
        ..Vertex::light(li, v.p, v.ng, v.beta, 0.0)
    })
}

/// Re-derives a surface vertex as seen from a subpath arriving from `from`.
fn reoriented(scene: &Scene, v: &Vertex, from: &Vertex) -> Vertex {
    match &v.kind {
        VertexKind::Surface { bsdf, shape, light } => {
            let wo = (from.p - v.p).normalize();
            // the material's BSDF does not depend on wo; only a two-sided material's frame follows wo's side
            // (`SurfaceBsdf::new` flips it back if the stored one was flipped)
            let mat = &scene.materials[scene.shapes[*shape as usize].material as usize];
            let bsdf =
                crate::bsdf::SurfaceBsdf::new(bsdf.bsdf, bsdf.frame, bsdf.ng, wo, mat.two_sided);
            // keep the per-sample delta flag: it says which lobe the path took here, which the geometry
            // alone cannot tell
            Vertex {
                kind: VertexKind::Surface {
                    bsdf,
                    shape: *shape,
                    light: *light,
                },
                wo,
                pdf_fwd: 0.0,
                pdf_rev: 0.0,
                ..*v
            }
        }
        _ => *v,
    }
}

/// Recomputes forward and reverse densities along a subpath `path` (endpoint first) in the given mode, the way
/// the random walk defines them; the endpoint's own position density and the first surface vertex's are the
/// endpoint's business and left as they are.
fn recompute(scene: &Scene, path: &mut [Vertex], mode: TransportMode) {
    let n = path.len();
    for m in 2..n {
        let (prev, cur) = (path[m - 1], path[m]);
        let VertexKind::Surface { bsdf, .. } = &prev.kind else {
            continue;
        };
        let w = (cur.p - prev.p).normalize();
        path[m].pdf_fwd = if prev.delta {
            DELTA_DENSITY
        } else {
            prev.convert_density(bsdf.pdf(prev.wo, w, mode).0, &cur)
        };
    }
    for m in 0..n.saturating_sub(2) {
        let (mid, next) = (path[m + 1], path[m + 2]);
        let VertexKind::Surface { bsdf, .. } = &mid.kind else {
            continue;
        };
        let w_next = (next.p - mid.p).normalize();
        path[m].pdf_rev = if mid.delta {
            DELTA_DENSITY
        } else {
            mid.convert_density(bsdf.pdf(w_next, mid.wo, mode.adjoint()).0, &path[m])
        };
    }
    if n >= 2 {
        let (e, first) = (path[0], path[1]);
        let w = (first.p - e.p).normalize();
        path[1].pdf_fwd = match &e.kind {
            VertexKind::Camera => e.convert_density(scene.camera.pdf_we(e.p, w).1, &first),
            VertexKind::Light { .. } => super::vertex::light_emission_density(scene, &e, &first),
            VertexKind::Surface { .. } => first.pdf_fwd,
        };
    }
}

/// Splits the joined path `z` (z_0 on a light, z_k on the lens) into the subpaths strategy `s` would have
/// built, with every density recomputed.
pub fn split(scene: &Scene, z: &[Vertex], s: usize) -> Option<(Vec<Vertex>, Vec<Vertex>)> {
    let k = z.len() - 1;
    let mut light: Vec<Vertex> = Vec::with_capacity(s);
    for i in 0..s {
        let v = if i == 0 {
            as_light_endpoint(&z[0])?
        } else {
            reoriented(scene, &z[i], &z[i - 1])
        };
        light.push(v);
    }
    let mut cam: Vec<Vertex> = Vec::with_capacity(k + 1 - s);
    for i in (s..=k).rev() {
        let v = if i == k {
            z[k]
        } else {
            reoriented(scene, &z[i], &z[i + 1])
        };
        cam.push(v);
    }
    recompute(scene, &mut light, TransportMode::Importance);
    recompute(scene, &mut cam, TransportMode::Radiance);
    Some((light, cam))
}

/// The MIS weights of every strategy that can build the joined path `z` (None for those that cannot:
/// connections through specular vertices, s = 0 to a point light), for the default estimator (with
/// [`super::SPECULAR_SPLITS`]). Their sum is one.
pub fn all_weights(scene: &Scene, z: &[Vertex], heuristic: MisHeuristic) -> Vec<Option<f32>> {
    all_weights_with_splits(scene, z, heuristic, super::SPECULAR_SPLITS)
}

/// [`all_weights`] with at most `splits` specular splits per vertex (s = 0's count on the paths they make).
pub fn all_weights_with_splits(
    scene: &Scene,
    z: &[Vertex],
    heuristic: MisHeuristic,
    splits: u32,
) -> Vec<Option<f32>> {
    let k = z.len() - 1;
    let mut scratch = mis::MisScratch::default();
    let z0_point = matches!(&z[0].kind, VertexKind::Light { light } if scene.lights[*light as usize].is_delta_position());
    (0..=k)
        .map(|s| {
            let t = k + 1 - s;
            // z_0 is an endpoint (never specular as such), z_k the lens
            let left_delta = s >= 2 && z[s - 1].delta;
            let right_delta = s >= 1 && s < k && z[s].delta;
            let lens_invisible = matches!(&z[0].kind, VertexKind::Light { light } if !scene.lights[*light as usize].visible_to_lens());
            if (s == 0 && z0_point) || (s == 1 && k == 1 && lens_invisible) || left_delta || right_delta {
                return None;
            }
            let (light, cam) = split(scene, z, s)?;
            let w = mis::weight(scene, &light, &cam, s, t, heuristic, &mut scratch);
            Some(super::split_corrected_weight(
                scene, w, &light, &cam, s, t, splits, heuristic,
            ))
        })
        .collect()
}

/// Largest relative difference between the densities a walk stored and their recomputation.
pub fn max_density_error(scene: &Scene, path: &[Vertex], mode: TransportMode) -> f32 {
    let mut re = path.to_vec();
    recompute(scene, &mut re, mode);
    let mut worst = 0.0f32;
    for (i, (a, b)) in path.iter().zip(&re).enumerate() {
        let rel = |x: f32, y: f32| (x - y).abs() / x.abs().max(y.abs()).max(1e-30);
        if i >= 2 {
            worst = worst.max(rel(a.pdf_fwd, b.pdf_fwd));
        }
        // the walk leaves pdf_rev unset (0) where it stopped before sampling further
        if i + 2 < path.len() && a.pdf_rev != 0.0 {
            worst = worst.max(rel(a.pdf_rev, b.pdf_rev));
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use crate::bsdf::{Bsdf, Diffuse, SurfaceBsdf};
    use crate::math::{Frame, Rgb};
    use glam::Vec3;

    /// `reoriented` rebuilds a surface vertex's BSDF for a new `wo` from the stored (possibly flipped) one
    /// instead of from the hit record: for a two-sided material that must equal the BSDF built from the
    /// hit record's own frame, from either side and whichever side the stored one was flipped to.
    #[test]
    fn reorienting_a_stored_bsdf_equals_building_it_from_the_hit_record() {
        let ng = Vec3::new(0.3, 0.2, 1.0).normalize();
        let frame = Frame::from_normal(ng);
        let bsdf = Bsdf::Diffuse(Diffuse {
            albedo: Rgb::splat(0.5),
        });
        let above = Vec3::new(0.1, -0.4, 0.9).normalize();
        let below = Vec3::new(-0.2, 0.3, -0.8).normalize();
        assert!(above.dot(ng) > 0.0 && below.dot(ng) < 0.0);
        for stored_wo in [above, below] {
            let stored = SurfaceBsdf::new(bsdf, frame, ng, stored_wo, true);
            for wo in [above, below] {
                let fresh = SurfaceBsdf::new(bsdf, frame, ng, wo, true);
                let re = SurfaceBsdf::new(stored.bsdf, stored.frame, stored.ng, wo, true);
                assert_eq!(
                    (re.frame.s, re.frame.t, re.frame.n, re.ng),
                    (fresh.frame.s, fresh.frame.t, fresh.frame.n, fresh.ng),
                    "stored from {stored_wo}, seen from {wo}"
                );
            }
        }
    }
}
