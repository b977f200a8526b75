//! MIS weights of BDPT strategies in O(1) per connection, from partial sums accumulated once per subpath
//! (Georgiev, Křivánek, Davidovič and Slusallek 2012, "Implementing Vertex Connection and Merging", §§3–4: the
//! dVC quantities, restricted to the vertex-connection strategies of BDPT). The weights are exactly those of
//! the reference walk in [`super::mis`] (Veach 1997, §10.2.1, eq. 10.9), with all its special cases; only the
//! order of the floating-point operations differs.
//!
//! With z_0 … z_k the joined path of strategy (s, t) and h the heuristic's term (x, x² or [x > 0], each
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
//! its ratio 0, as in the walk (the strategies beyond it cannot make the path). Since h is multiplicative,
//! the factors of those terms that only depend on the stored densities are multiplied out once per vertex
//! ([`MisPrefixes::compute`]), so that a connection forms h of the densities it measures and adds.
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
    /// At t − 1 for t ≥ 2, the coefficients of the camera side's terms (see [`MisPrefixes::compute`]).
    cam_terms: Vec<[f64; 2]>,
    /// At s − 1 for s ≥ 2, the coefficients of the light side's terms.
    light_terms: Vec<[f64; 2]>,
}

impl MisPrefixes {
    pub fn with_capacity(n: usize) -> Self {
        MisPrefixes {
            cam: Vec::with_capacity(n),
            light: Vec::with_capacity(n),
            cam_terms: Vec::with_capacity(n + 1),
            light_terms: Vec::with_capacity(n + 1),
            ..Default::default()
        }
    }

    /// Accumulates the partial sums of the subpaths `light` and `cam` (endpoint first), O(length), and
    /// from them the coefficients with which a connection's own densities enter 1/w_s. Every factor of a
    /// term that does not depend on the connection is multiplied out here, once per vertex: h is
    /// multiplicative, so with r the ratios of stored densities and q those the connection measures,
    /// h(q · r · λ_i/λ_s) = h(q) · h(r · λ_i/λ_s), and a connection only forms h of its q and adds.
    ///
    /// - camera vertex t ≥ 2 (b = y_{t−1}, y = y_{t−2}): with ρ_b = 1/p_C(b), ρ_y = 1/p_C(y) (0 where
    ///   the density vanishes, the walk's rule), `cam_terms[t − 1]` = [[y not delta] h(ρ_b),
    ///   [y, y_{t−3} not delta] h(ρ_b ρ_y) + h(ρ_b ρ_y) C_{t−3}]: the terms of strategies s + 1 and
    ///   s + 2 … k, up to their factors h(p_L(b)) and h(p_L(b) p_L(y)) and h(λ_i / λ_s);
    /// - light vertex s ≥ 2 (a = x_{s−1}, x = x_{s−2}), where λ_s = p_L(z_0) for every strategy:
    ///   with ρ_a = 1/p_L(a), ρ_x = 1/p_L(x), `light_terms[s − 1]` = [[x not delta] h(ρ_a λ_{s−1}/λ_s),
    ///   [valid s − 2] h(ρ_a ρ_x λ_{s−2}/λ_s) + h(ρ_a ρ_x) A_{s−3}], up to h(p_C(a)) and
    ///   h(p_C(a) p_C(x)).
    ///
    /// The sums are clamped to the largest finite f64, so that a vanishing factor of the connection
    /// gives a vanishing term rather than 0 · ∞.
    pub fn compute(
        &mut self,
        scene: &Scene,
        light: &[Vertex],
        cam: &[Vertex],
        heuristic: MisHeuristic,
    ) {
        self.heuristic = heuristic;
        // one copy per heuristic, as for [`weight`]
        match heuristic {
            MisHeuristic::Balance => self.compute_with(scene, light, cam, |r| r),
            MisHeuristic::Power => self.compute_with(scene, light, cam, |r| r * r),
            MisHeuristic::Uniform => {
                self.compute_with(scene, light, cam, |r| MisHeuristic::Uniform.ratio_term(r))
            }
        }
    }

    /// [`Self::compute`] with the heuristic's term `h` (its [`MisHeuristic::ratio_term`]).
    #[inline(always)]
    fn compute_with(
        &mut self,
        scene: &Scene,
        light: &[Vertex],
        cam: &[Vertex],
        h: impl Fn(f64) -> f64,
    ) {
        self.cam.clear();
        self.cam_terms.clear();
        let mut c = 0.0f64;
        // ρ of the previous camera vertex
        let mut rho_prev = 0.0f64;
        for (j, y) in cam.iter().enumerate() {
            let rho = inverse(y.pdf_fwd);
            if j > 0 {
                let valid = !y.delta && !cam[j - 1].delta;
                c = h(ratio(y.pdf_rev, y.pdf_fwd)) * (c + valid as u8 as f64);
            }
            self.cam.push(c);
            // the coefficients of t = j + 1: b = y_j, and y_{j−1} before it
            let t = j + 1;
            let mut terms = [0.0; 2];
            if t >= 2 {
                let before = &cam[j - 1];
                if !before.delta {
                    terms[0] = h(rho);
                }
                if t >= 3 {
                    let both = h(rho * rho_prev);
                    let mut rest = if !before.delta && !cam[j - 2].delta {
                        both
                    } else {
                        0.0
                    };
                    if t >= 4 {
                        rest += both * self.cam[t - 3];
                    }
                    terms[1] = rest.min(f64::MAX);
                }
            }
            self.cam_terms.push(terms);
            rho_prev = rho;
        }
        self.light.clear();
        self.light_terms.clear();
        self.light_end = LightEnd::default();
        let end = if light.len() >= 2 {
            LightEnd::new(scene, &light[0], &light[1], None)
        } else {
            LightEnd::default()
        };
        let p_l0 = end.p_l0 as f64;
        if light.len() < 2 || p_l0.is_nan() || p_l0 <= 0.0 {
            // no strategy s ≥ 2 (the only users of A) exists, or every one has no density for its path
            // (`weight` returns 0 before reading A)
            self.light_end = end;
            for _ in 0..light.len() {
                self.light.push(0.0);
            }
            return;
        }
        self.light_end = end;
        let delta = |m: usize| m != 0 && light[m].delta;
        let mut a = 0.0f64;
        // ρ of the previous light vertex
        let mut rho_prev = 0.0f64;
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
            // the coefficients of s = j + 1 ≥ 2, which reads A_{s−3} = A_{j−2}, pushed before A_j
            let rho = inverse(p_light);
            let s = j + 1;
            let mut terms = [0.0; 2];
            if s >= 2 {
                if !delta(s - 2) {
                    terms[0] = h(rho * end.lambda(s - 1, 2) / p_l0);
                }
                let both = rho * rho_prev;
                let two_back = if s == 2 {
                    !end.unhittable
                } else {
                    !delta(s - 3) && !delta(s - 2)
                };
                let mut rest = if two_back {
                    h(both * end.lambda(s - 2, 2) / p_l0)
                } else {
                    0.0
                };
                if s >= 3 {
                    rest += h(both) * self.light[s - 3];
                }
                terms[1] = rest.min(f64::MAX);
            }
            a = h(l) * a + if valid { h(l * lambda) } else { 0.0 };
            self.light.push(a);
            self.light_terms.push(terms);
            rho_prev = rho;
        }
    }
}

/// 1 / p, or 0 when the density vanishes (the walk's rule for a ratio over it; also 1/∞ = 0).
#[inline]
fn inverse(p: f32) -> f64 {
    if p > 0.0 {
        1.0 / p as f64
    } else {
        0.0
    }
}

/// A density the connection measured, as a finite f64 (∞ and NaN become the largest finite f32), for
/// the products with the coefficients of [`MisPrefixes::compute`].
#[inline(always)]
fn finite(p: f32) -> f64 {
    p.min(f32::MAX) as f64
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
    // one copy per heuristic, in which h is r, r² or [r > 0] without a branch on the heuristic per term
    match heuristic {
        MisHeuristic::Balance => weight_with(scene, light, cam, pre, s, t, sampled, dirs, |r| r),
        MisHeuristic::Power => weight_with(scene, light, cam, pre, s, t, sampled, dirs, |r| r * r),
        MisHeuristic::Uniform => weight_with(scene, light, cam, pre, s, t, sampled, dirs, |r| {
            MisHeuristic::Uniform.ratio_term(r)
        }),
    }
}

/// [`weight`] with the heuristic's term `h` (its [`MisHeuristic::ratio_term`]).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn weight_with(
    scene: &Scene,
    light: &[Vertex],
    cam: &[Vertex],
    pre: &MisPrefixes,
    s: usize,
    t: usize,
    sampled: Option<&Vertex>,
    dirs: Option<&JoinDirections>,
    h: impl Fn(f64) -> f64,
) -> f32 {
    let k = s + t - 1;
    if k == 0 {
        return 1.0;
    }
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
        let [first, rest] = pre.cam_terms[t - 1];
        // h(λ_i / λ_s) of strategies s + 1 and s + 2 … k: 1 for s ≥ 2 (every λ is p_L(z_0) there);
        // (1, 1) is ruled out for lights the lens cannot see
        let (g1, g2) = if s >= 2 {
            (1.0, 1.0)
        } else {
            let lens_rule = s == 0 && k == 1 && end.lens_invisible;
            let g2 = h(end.p_l0 as f64 / own);
            let g1 = if lens_rule {
                0.0
            } else if s == 0 {
                h(end.lambda(1, k))
            } else {
                g2
            };
            (g1, g2)
        };
        let q_b = h(finite(pl_b));
        sum += q_b * (g1 * first);
        if t >= 3 {
            // p_L(z_{s+1}): generated from z_s, reached from z_{s−1} (from the light itself for s = 0)
            let y = &cam[t - 2];
            let pl_y = match (s, b_rev) {
                (0, _) => end.p_l1,
                (_, Some(pdf)) => b.convert_density_to_prev(pdf, y),
                _ => y.pdf_rev,
            };
            sum += h(finite(pl_b) * finite(pl_y)) * (g2 * rest).min(f64::MAX);
        }
    }

    // --- light side: strategies i < s, which take x_{s−1}, x_{s−2}, … from the camera side ---
    if let Some(a) = a {
        // p_C(z_{s−1}): generated from z_s (nothing generates it from a light)
        let pc_a = b_fwd.map_or(0.0, |pdf| across(b, pdf, a, join.map(|(w, d2)| (-w, d2))));
        if s == 1 {
            if !end.unhittable {
                // p_L(z_0) := 1 in the ratio: z_0's own density enters through λ_0 = 1
                sum += h(ratio(pc_a, 1.0) * end.lambda(0, k) / own);
            }
        } else {
            // p_C(z_{s−2}): generated from z_{s−1}, reached from z_s
            let x = &light[s - 2];
            let pc_x = a_rev.map_or(x.pdf_rev, |pdf| a.convert_density_to_prev(pdf, x));
            let [first, rest] = pre.light_terms[s - 1];
            sum += h(finite(pc_a)) * first + h(finite(pc_a) * finite(pc_x)) * rest;
        }
    }
    (1.0 / sum) as f32
}
