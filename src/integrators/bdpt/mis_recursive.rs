//! MIS weights of BDPT strategies in O(1) per connection, from partial sums accumulated once per subpath
//! (Georgiev, Křivánek, Davidovič and Slusallek 2012, "Implementing Vertex Connection and Merging", §§3–4: the
//! dVC quantities, restricted to the vertex-connection strategies of BDPT). The weights are exactly those of
//! the reference walk in [`super::mis`] (Veach 1997, §10.2.1, eq. 10.9), with all its special cases; only the
//! order of the floating-point operations differs.
//!
//! With z_0 … z_k the joined path of strategy (s, t) and h the heuristic's term (x, x² or \[x > 0\], each
//! multiplicative: h(ab) = h(a) h(b) for a, b ≥ 0), the reference walk sums
//!
//!   1/w_s = 1 + Σ_{i>s} [valid i] h(Π_{m=s}^{i−1} p_L(z_m)/p_C(z_m) · λ_i/λ_s)
//!             + Σ_{i<s} [valid i] h(Π_{m=i}^{s−1} p_C(z_m)/p_L(z_m) · λ_i/λ_s),
//!
//! λ_i being z_0's light-side density under strategy i (p_D for i = 1, p_L(z_0) for i ≥ 2, 1 for i = 0).
//! The connection changes only the densities of the two joined vertices and of their predecessors
//! (z_{s−2} … z_{s+1}); every factor farther out is a ratio of densities the random walk stored, the same
//! for every s. So each subpath keeps, per vertex j, the sum of the terms of all strategies that replace
//! its vertices 1 … j (camera) or 0 … j (light) by vertices of the other subpath:
//!
//!   camera, y_j:  C_j = h(R_j) (C_{j−1} + [y_j, y_{j−1} not delta]),   R_j = pdf_rev(y_j) / pdf_fwd(y_j), C_0 = 0;
//!   light, x_j:   A_j = h(L_j) A_{j−1} + [valid j] h(L_j λ_j / p_L(x_0)), L_j = pdf_rev(x_j) / p_L(x_j),  A_{−1} = 0,
//!
//! (with p_L(x_0) := 1 and p_L(x_1) the emission density toward x_1, as the walk uses them), and a
//! connection adds the two nearest terms on each side explicitly, with its own densities, plus
//! h(modified ratios) · C_{t−3} and h(modified ratios) · A_{s−3}. A density of 0 in a denominator makes
//! its ratio 0, as in the walk (the strategies beyond it cannot make the path).
use super::connect::JoinDirections;
use super::mis::light_endpoint_densities_given;
use super::vertex::{Vertex, VertexKind};
use crate::bsdf::TransportMode;
use crate::sampling::MisHeuristic;
use crate::scene::Scene;

/// z_0's densities as the walk uses them: p_L(z_0), p_D(z_0), p_L(z_1) (see [`light_endpoint_densities`]),
/// and whether z_0 can be hit (strategy i = 0) and seen by the lens through strategy (1, 1).
#[derive(Clone, Copy, Debug, Default)]
struct LightEnd {
    p_l0: f32,
    p_d0: f32,
    p_l1: f32,
    unhittable: bool,
    lens_invisible: bool,
}

impl LightEnd {
    /// `p_d0`: p_D(z_0) if known (see [`light_endpoint_densities_given`]).
    fn new(scene: &Scene, z0: &Vertex, z1: &Vertex, p_d0: Option<f32>) -> Self {
        let (p_l0, p_d0, p_l1) = light_endpoint_densities_given(scene, z0, z1, p_d0);
        let (unhittable, lens_invisible) = match &z0.kind {
            VertexKind::Light { light } => {
                let l = &scene.lights[*light as usize];
                (
                    l.is_delta_position() || l.is_delta_direction(),
                    !l.visible_to_lens(),
                )
            }
            _ => (false, false),
        };
        LightEnd {
            p_l0,
            p_d0,
            p_l1,
            unhittable,
            lens_invisible,
        }
    }

    /// λ_i: z_0's light-side density under strategy i of a path of k segments.
    #[inline]
    fn lambda(&self, i: usize, k: usize) -> f64 {
        match i {
            0 => 1.0,
            1 if k >= 2 => self.p_d0 as f64,
            _ => self.p_l0 as f64,
        }
    }
}

/// num / den, or 0 when the denominator vanishes (the walk's rule).
#[inline]
fn ratio(num: f32, den: f32) -> f64 {
    if den > 0.0 {
        num as f64 / den as f64
    } else {
        0.0
    }
}

/// A density leaving `from` toward `to` across the joining segment, in area measure at `to`: with the
/// segment's unit direction from `from` to `to` and squared length if `connect` measured them.
#[inline(always)]
fn across(from: &Vertex, pdf: f32, to: &Vertex, segment: Option<(glam::Vec3, f32)>) -> f32 {
    match segment {
        Some((w, dist2)) => from.convert_density_along(pdf, to, w, dist2),
        None => from.convert_density(pdf, to),
    }
}

/// The partial sums of one camera and one light subpath, for one heuristic.
#[derive(Default)]
pub struct MisPrefixes {
    heuristic: MisHeuristic,
    /// C_j of camera vertex j.
    cam: Vec<f64>,
    /// A_j of light vertex j.
    light: Vec<f64>,
    /// The light subpath's x_0 seen from x_1 (used by every s ≥ 2).
    light_end: LightEnd,
}

impl MisPrefixes {
    pub fn with_capacity(n: usize) -> Self {
        MisPrefixes {
            cam: Vec::with_capacity(n),
            light: Vec::with_capacity(n),
            ..Default::default()
        }
    }

    /// Accumulates the partial sums of the subpaths `light` and `cam` (endpoint first), O(length).
    pub fn compute(
        &mut self,
        scene: &Scene,
        light: &[Vertex],
        cam: &[Vertex],
        heuristic: MisHeuristic,
    ) {
        self.heuristic = heuristic;
        let h = |x: f64| heuristic.ratio_term(x);
        self.cam.clear();
        let mut c = 0.0f64;
        for (j, y) in cam.iter().enumerate() {
            if j > 0 {
                let valid = !y.delta && !cam[j - 1].delta;
                c = h(ratio(y.pdf_rev, y.pdf_fwd)) * (c + valid as u8 as f64);
            }
            self.cam.push(c);
        }
        self.light.clear();
        self.light_end = LightEnd::default();
        if light.len() < 2 {
            // no strategy s ≥ 2 (the only users of A) exists
            self.light.resize(light.len(), 0.0);
            return;
        }
        let end = LightEnd::new(scene, &light[0], &light[1], None);
        self.light_end = end;
        let p_l0 = end.p_l0 as f64;
        if p_l0.is_nan() || p_l0 <= 0.0 {
            // every s ≥ 2 has no density for its path: `weight` returns 0 before reading A
            self.light.resize(light.len(), 0.0);
            return;
        }
        let delta = |m: usize| m != 0 && light[m].delta;
        let mut a = 0.0f64;
        for (j, x) in light.iter().enumerate() {
            let p_light = match j {
                0 => 1.0,
                1 => end.p_l1,
                _ => x.pdf_fwd,
            };
            let l = ratio(x.pdf_rev, p_light);
            // strategies s ≥ 2 only read A_{s−3}, so k ≥ 2 for every λ here
            let lambda = end.lambda(j, 2) / p_l0;
            let valid = if j == 0 {
                !end.unhittable
            } else {
                !delta(j - 1) && !delta(j)
            };
            a = h(l) * a + if valid { h(l * lambda) } else { 0.0 };
            self.light.push(a);
        }
    }
}

/// The MIS weight of strategy (s, t) for the path made of `light[..s]` and `cam[..t]`, with the resampled
/// endpoint `sampled` (the lens point for t = 1, the next-event light point for s = 1) in place of
/// `cam[0]` / `light[0]`. `pre` must hold the partial sums of exactly these subpaths for `heuristic`.
/// `dirs`, if given, is the direction and the BSDF pairs with which the connection evaluated f: the four
/// densities it changes are then read from those pairs (None: from the vertices' positions), and for
/// s, t ≥ 2 they are converted to area measure across the joining segment as `connect` measured it
/// (`dirs.w`, `dirs.dist2`: bit for bit what the positions give).
/// Inlined into `bdpt::sample`'s loop over (s, t), its one caller in rendering (see
/// [`super::connect::connect_into`]).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn weight(
    scene: &Scene,
    light: &[Vertex],
    cam: &[Vertex],
    pre: &MisPrefixes,
    s: usize,
    t: usize,
    sampled: Option<&Vertex>,
    dirs: Option<&JoinDirections>,
    heuristic: MisHeuristic,
) -> f32 {
    assert!(
        pre.heuristic == heuristic && pre.cam.len() == cam.len() && pre.light.len() == light.len(),
        "MIS partial sums not computed for these subpaths"
    );
    let k = s + t - 1;
    if k == 0 {
        return 1.0;
    }
    let h = |x: f64| heuristic.ratio_term(x);
    // the joined vertices: a = z_{s−1} (light side), b = z_s (camera side)
    // (s = 1 may have no light subpath at all: next-event estimation does not need one)
    let b = match sampled {
        Some(v) if t == 1 => v,
        _ => &cam[t - 1],
    };
    let a = match (s, sampled) {
        (0, _) => None,
        (1, Some(v)) if t >= 2 => Some(v),
        _ => Some(&light[s - 1]),
    };
    if s == 0 && b.light_index().is_none() {
        return 0.0;
    }
    let end = match s {
        0 => LightEnd::new(scene, b, &cam[t - 2], None),
        1 => {
            let a = a.expect("s = 1");
            let p_d0 = if k == 1 {
                // (1, 1) and the strategies that make its path (i = 0, 2) never pick z_0 by next-event
                // estimation: λ reads no p_D
                Some(0.0)
            } else {
                // a next-event endpoint made by `connect` carries p_D(z_0) as its forward density
                (sampled.is_some() && a.pdf_fwd > 0.0).then_some(a.pdf_fwd)
            };
            LightEnd::new(scene, a, b, p_d0)
        }
        _ => pre.light_end,
    };
    let own = end.lambda(s, k);
    if own.is_nan() || own <= 0.0 {
        // the strategy that made the path had no density for it (only by rounding): it gets none of it
        return 0.0;
    }
    let w_ab = match (a, dirs) {
        (Some(_), Some(d)) => Some(d.w),
        _ => a.map(|a| (b.p - a.p).normalize()),
    };
    // the joining segment as `connect` measured it (s, t ≥ 2: w_ab = d / |d| for d = z_s − z_{s−1}), for
    // converting the densities across it without measuring it again
    let join = match (w_ab, dirs.and_then(|d| d.dist2)) {
        (Some(w), Some(dist2)) if s >= 2 && t >= 2 => Some((w, dist2)),
        _ => None,
    };
    // The four densities the connection changes, two BSDF evaluations: `SurfaceBsdf::pdf` returns the
    // density of the reverse direction in the adjoint mode with the forward one, so a's call in importance
    // mode gives p_L(z_s) and p_C(z_{s−2}), b's call in radiance mode p_C(z_{s−1}) and p_L(z_{s+1}) (the walk
    // of `mis::weight` makes four calls for the same four numbers).
    let (a_fwd, a_rev) = match (a, w_ab) {
        (Some(a), Some(w)) if s >= 2 => match &a.kind {
            VertexKind::Surface { bsdf, .. } => {
                let (f, r) = match dirs.and_then(|d| d.a.as_ref()) {
                    Some(pair) => bsdf.pdfs_pair(pair, TransportMode::Importance),
                    None => bsdf.pdf(a.wo, w, TransportMode::Importance),
                };
                (Some(f), Some(r))
            }
            _ => (None, None),
        },
        _ => (None, None),
    };
    let (b_fwd, b_rev) = match (&b.kind, w_ab) {
        (VertexKind::Surface { bsdf, .. }, Some(w)) => {
            let (f, r) = match dirs.and_then(|d| d.b.as_ref()) {
                Some(pair) => bsdf.pdfs_pair(pair, TransportMode::Radiance),
                None => bsdf.pdf(b.wo, -w, TransportMode::Radiance),
            };
            (Some(f), Some(r))
        }
        (VertexKind::Camera, Some(w)) => (Some(scene.camera.pdf_we(b.p, -w).1), None),
        _ => (None, None),
    };
    let mut sum = 1.0f64;

    // --- camera side: strategies i > s, which take y_{t−1}, y_{t−2}, … from the light side ---
    if t >= 2 {
        // p_L(z_s): z_s generated from z_{s−1}
        let pl_b = match (s, a, a_fwd) {
            (0, _, _) => 1.0, // z_0's own density enters through λ
            (1, _, _) => end.p_l1,
            (_, Some(a), Some(pdf)) => across(a, pdf, b, join),
            _ => b.pdf_rev,
        };
        let r1 = ratio(pl_b, b.pdf_fwd);
        // strategy s + 1: z_s's delta flag is cleared by the connection; (1, 1) is ruled out for lights
        // the lens cannot see
        let lens_rule = s == 0 && k == 1 && end.lens_invisible;
        if !lens_rule && !cam[t - 2].delta {
            sum += h(r1 * end.lambda(s + 1, k) / own);
        }
        if t >= 3 {
            // p_L(z_{s+1}): generated from z_s, reached from z_{s−1} (from the light itself for s = 0)
            let y = &cam[t - 2];
            let pl_y = match (s, b_rev) {
                (0, _) => end.p_l1,
                (_, Some(pdf)) => b.convert_density_to_prev(pdf, y),
                _ => y.pdf_rev,
            };
            let r12 = r1 * ratio(pl_y, y.pdf_fwd);
            if !y.delta && !cam[t - 3].delta {
                sum += h(r12 * end.lambda(s + 2, k) / own);
            }
            if t >= 4 {
                // strategies s + 3 … k: every λ is p_L(z_0)
                sum += h(r12 * end.p_l0 as f64 / own) * pre.cam[t - 3];
            }
        }
    }

    // --- light side: strategies i < s, which take x_{s−1}, x_{s−2}, … from the camera side ---
    if let Some(a) = a {
        // p_C(z_{s−1}): generated from z_s (nothing generates it from a light)
        let pc_a = b_fwd.map_or(0.0, |pdf| across(b, pdf, a, join.map(|(w, d2)| (-w, d2))));
        let p_light = |m: usize| match m {
            0 => 1.0,
            1 => end.p_l1,
            _ => light[m].pdf_fwd,
        };
        let delta = |m: usize| m != 0 && light[m].delta;
        let l1 = ratio(pc_a, p_light(s - 1));
        if s == 1 {
            if !end.unhittable {
                sum += h(l1 * end.lambda(0, k) / own);
            }
        } else {
            // p_C(z_{s−2}): generated from z_{s−1}, reached from z_s
            let x = &light[s - 2];
            let pc_x = a_rev.map_or(x.pdf_rev, |pdf| a.convert_density_to_prev(pdf, x));
            if !delta(s - 2) {
                sum += h(l1 * end.lambda(s - 1, k) / own);
            }
            let l12 = l1 * ratio(pc_x, p_light(s - 2));
            let valid = if s == 2 {
                !end.unhittable
            } else {
                !delta(s - 3) && !delta(s - 2)
            };
            if valid {
                sum += h(l12 * end.lambda(s - 2, k) / own);
            }
            if s >= 3 {
                // A carries λ_i / p_L(z_0) = λ_i / own already
                sum += h(l12) * pre.light[s - 3];
            }
        }
    }
    (1.0 / sum) as f32
}
