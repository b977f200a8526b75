//! MIS weights of BDPT strategies (Veach 1997, §10.2.1), from a scratch array: the (p_light, p_camera, delta)
//! triple of each vertex of the joined path is copied, the few entries the connection changes are
//! overwritten, and the ratios p_i / p_s are walked outward from the strategy s that made the path.
//!
//! With z_0 … z_k the joined path (z_0 on the light, z_k on the lens), strategy i builds z_0 … z_{i−1} from
//! the light and z_i … z_k from the camera, so p_i = Π_{m<i} p_L(z_m) · Π_{m≥i} p_C(z_m) and
//! p_{i+1} / p_i = p_L(z_i) / p_C(z_i) (eq. 10.9). One refinement: strategy i = 1 picks z_0 by next-event
//! estimation from z_1 (density p_D), not by the emission density p_L(z_0) of strategies i ≥ 2, so its
//! density is scaled by p_D / p_L(z_0). Strategy i is impossible when z_{i−1} or z_i is specular, when i = 0
//! and z_0 is a point light, and for t = 0 (i = k + 1: the lens cannot be hit).
use super::vertex::{Vertex, VertexKind};
use crate::bsdf::TransportMode;
use crate::sampling::MisHeuristic;
use crate::scene::Scene;
use glam::Vec3;

/// The densities of one vertex of the joined path, from the light side and from the camera side.
#[derive(Clone, Copy, Debug, Default)]
pub struct MisEntry {
    pub p_light: f32,
    pub p_camera: f32,
    pub delta: bool,
}

/// Per-thread scratch space for the weights.
#[derive(Default)]
pub struct MisScratch {
    pub entries: Vec<MisEntry>,
}

/// Densities of the light endpoint z_0 (on light `light`, normal `n0`) as seen by z_1:
/// (p_L(z_0) = pmf · p_pos, p_D(z_0) = pmf · next-event density at z_1 converted to area at z_0,
///  p_L(z_1) = emission density toward z_1, in area measure at z_1).
pub fn light_endpoint_densities(scene: &Scene, z0: &Vertex, z1: &Vertex) -> (f32, f32, f32) {
    light_endpoint_densities_given(scene, z0, z1, None)
}

/// [`light_endpoint_densities`], taking p_D(z_0) as given when the caller has it (`p_d0`: the next-event
/// sample that placed z_0 on a light of finite extent, see [`next_event_area_density`]) instead of
/// evaluating the light's next-event density again.
#[inline]
pub fn light_endpoint_densities_given(
    scene: &Scene,
    z0: &Vertex,
    z1: &Vertex,
    p_d0: Option<f32>,
) -> (f32, f32, f32) {
    let light_index = z0.light_index().expect("z0 lies on a light");
    let light = &scene.lights[light_index as usize];
    let pmf = scene.light_sampler.pmf(light_index as usize);
    if z0.infinite {
        let p_l1 = super::vertex::light_emission_density(scene, z0, z1);
        // the endpoint is a direction: emission and next-event estimation both pick it by the light's
        // directional density (1 for a directional light)
        let p = pmf
            * if light.is_delta_direction() {
                1.0
            } else {
                light.pdf_li(z1.p, z1.p + z0.w_env(), Vec3::ZERO)
            };
        return (p, p, p_l1);
    }
    // p_L(z_1) as `light_emission_density` computes it; a finite light's position density does not depend
    // on the direction, so the same call gives p_pos
    let (pdf_pos, pdf_dir) = light.pdf_le(z0.ng, (z1.p - z0.p).normalize());
    let p_l1 = z0.convert_density(pdf_dir, z1);
    let p_l0 = pmf * pdf_pos;
    let p_d0 = if light.is_delta_position() {
        p_l0
    } else if let Some(p) = p_d0 {
        p
    } else {
        next_event_area_density(pmf, light.pdf_li(z1.p, z0.p, z0.ng), z0, z1)
    };
    (p_l0, p_d0, p_l1)
}

/// p_D(z_0): the density with which next-event estimation from z_1 picks z_0 on a light of finite extent,
/// in area measure at z_0, from its solid-angle density `pdf_solid` at z_1 and the light's choice
/// probability `pmf`: pmf · p_ω · |cos θ_0| / d² (Veach 1997, eq. 8.10's conversion).
#[inline]
pub fn next_event_area_density(pmf: f32, pdf_solid: f32, z0: &Vertex, z1: &Vertex) -> f32 {
    let d = z1.p - z0.p;
    let dist2 = d.length_squared();
    let w = d / dist2.sqrt();
    pmf * pdf_solid * w.dot(z0.ng).abs() / dist2
}

/// The MIS weight of strategy (s, t) for the path made of `light[..s]` and `cam[..t]` (their last vertices
/// being the ones joined). For s = 1 and t = 1 the resampled endpoint has already replaced `light[0]` /
/// `cam[0]` in the slices passed here.
pub fn weight(
    scene: &Scene,
    light: &[Vertex],
    cam: &[Vertex],
    s: usize,
    t: usize,
    heuristic: MisHeuristic,
    scratch: &mut MisScratch,
) -> f32 {
    let k = s + t - 1;
    if k == 0 {
        return 1.0;
    }
    let e = &mut scratch.entries;
    e.clear();
    for v in &light[..s] {
        e.push(MisEntry {
            p_light: v.pdf_fwd,
            p_camera: v.pdf_rev,
            delta: v.delta,
        });
    }
    for v in cam[..t].iter().rev() {
        e.push(MisEntry {
            p_light: v.pdf_rev,
            p_camera: v.pdf_fwd,
            delta: v.delta,
        });
    }
    let z = |i: usize| -> &Vertex {
        if i < s {
            &light[i]
        } else {
            &cam[k - i]
        }
    };
    // --- the densities the connection changes ---
    let b = z(s); // camera-side end (t ≥ 1 always)
    if s >= 1 {
        let a = z(s - 1);
        let w_ab = (b.p - a.p).normalize();
        // p_C(a): a generated from b
        e[s - 1].p_camera = match &b.kind {
            VertexKind::Camera => b.convert_density(scene.camera.pdf_we(b.p, -w_ab).1, a),
            VertexKind::Surface { bsdf, .. } => {
                b.convert_density(bsdf.pdf(b.wo, -w_ab, TransportMode::Radiance).0, a)
            }
            VertexKind::Light { .. } => 0.0,
        };
        // p_C(a.prev): generated from a, reached from b
        if s >= 2 {
            if let VertexKind::Surface { bsdf, .. } = &a.kind {
                let pdf = bsdf.pdf(w_ab, a.wo, TransportMode::Radiance).0;
                e[s - 2].p_camera = a.convert_density(pdf, z(s - 2));
            }
        }
        // p_L(b): b generated from a
        if s >= 2 {
            if let VertexKind::Surface { bsdf, .. } = &a.kind {
                e[s].p_light =
                    a.convert_density(bsdf.pdf(a.wo, w_ab, TransportMode::Importance).0, b);
            }
        }
        // p_L(b.prev): generated from b, reached from a
        if t >= 2 {
            if let VertexKind::Surface { bsdf, .. } = &b.kind {
                let pdf = bsdf.pdf(-w_ab, b.wo, TransportMode::Importance).0;
                e[s + 1].p_light = b.convert_density(pdf, z(s + 1));
            }
        }
    } else if b.light_index().is_none() {
        // s = 0: b = z_0 must lie on an emitter; p_L(z_0) and p_L(z_1) come below
        return 0.0;
    }
    // the joined vertices scatter toward each other through non-delta lobes, whatever their walks did next
    if s >= 1 {
        e[s - 1].delta = false;
    }
    e[s].delta = false;
    // --- the light endpoint: emission vs. next-event densities ---
    let (p_l0, p_d0, p_l1) = light_endpoint_densities(scene, z(0), z(1));
    // z_0's own light density enters per strategy (`light0` below), not through the chain
    e[0].p_light = 1.0;
    e[1].p_light = p_l1;
    e[0].delta = false; // a point light is connectible; its delta position rules out i = 0 below
    let (z0_unhittable, z0_lens_invisible) = match &z(0).kind {
        VertexKind::Light { light } => {
            let l = &scene.lights[*light as usize];
            (
                l.is_delta_position() || l.is_delta_direction(),
                !l.visible_to_lens(),
            )
        }
        _ => (false, false),
    };

    // z_0's light-side density differs between strategies: p_D(z_0) for i = 1 (k ≥ 2), p_L(z_0) for i ≥ 2 (and
    // for (1, 1), which joins the light subpath's own x0 to the lens), none for i = 0. Either may be zero
    // where the other is not (an environment direction emission never samples): it is kept out of the
    // chain of ratios and applied per strategy, so that no strategy's density is 0 · (p_D / 0).
    let light0 = |i: usize| -> f64 {
        match i {
            0 => 1.0,
            1 if k >= 2 => p_d0 as f64,
            _ => p_l0 as f64,
        }
    };
    let valid = |i: usize| -> bool {
        if i == 0 {
            !z0_unhittable && !e[0].delta
        } else if i == 1 && k == 1 && z0_lens_invisible {
            false // (1, 1) is not used for lights at a point or at infinity (see Light::visible_to_lens)
        } else {
            !e[i - 1].delta && !e[i].delta
        }
    };
    let own = light0(s);
    if own.is_nan() || own <= 0.0 {
        // the strategy that made the path had no density for it (only by rounding): it gets none of it
        return 0.0;
    }
    let mut sum = 1.0f64;
    // toward more light vertices: q_{i+1} / q_i = p_L(z_i) / p_C(z_i)
    let mut r = 1.0f64;
    #[allow(clippy::needless_range_loop)]
    for i in s..k {
        let den = e[i].p_camera as f64;
        r = if den > 0.0 {
            r * e[i].p_light as f64 / den
        } else {
            0.0
        };
        if valid(i + 1) {
            sum += heuristic.ratio_term(r * light0(i + 1) / own);
        }
    }
    // toward fewer light vertices: q_{i−1} / q_i = p_C(z_{i−1}) / p_L(z_{i−1})
    let mut r = 1.0f64;
    for i in (1..=s).rev() {
        let den = e[i - 1].p_light as f64;
        r = if den > 0.0 {
            r * e[i - 1].p_camera as f64 / den
        } else {
            0.0
        };
        if valid(i - 1) {
            sum += heuristic.ratio_term(r * light0(i - 1) / own);
        }
    }
    (1.0 / sum) as f32
}
