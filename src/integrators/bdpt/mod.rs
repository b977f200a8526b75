//! Bidirectional path tracing (Veach and Guibas 1994; Veach 1997, ch. 10; Lafortune and Willems 1993).
//! Each sample traces one camera subpath and one light subpath and joins every pair of prefixes (s, t),
//! weighting each strategy with MIS over area-measure densities.
//!
//! - [`vertex`]: subpath vertices with their forward and reverse densities;
//! - [`subpath`]: the random walk shared by both directions;
//! - [`connect`]: the unweighted contribution of one (s, t);
//! - [`mis`]: the weight of a strategy among all that could make the same path (the reference walk);
//! - [`mis_recursive`]: the same weights in O(1) per connection from per-subpath partial sums (used to render);
//! - [`verify`]: recomputes stored densities from scratch (tests and debugging).

pub mod connect;
pub mod mis;
pub mod mis_recursive;
pub mod subpath;
pub mod verify;
pub mod vertex;

use super::{IntegratorSettings, ThreadState};
use crate::math::Rgb;
use crate::sampling::{rng, Sampler};
use crate::scene::Scene;
use crate::stats::Estimator;
use glam::Vec2;
use vertex::Vertex;

/// Subpath buffers and MIS scratch of one thread, reused for every sample.
#[derive(Default)]
pub struct BdptBuffers {
    pub cam: Vec<Vertex>,
    pub light: Vec<Vertex>,
    /// Scratch of the reference walk ([`weight_with_endpoint_walk`]).
    pub mis: mis::MisScratch,
    /// Partial sums of `cam` and `light` for [`weight_with_endpoint`]: see [`BdptBuffers::prepare_mis`].
    pub prefixes: mis_recursive::MisPrefixes,
}

impl BdptBuffers {
    pub fn new(max_depth: u32) -> Self {
        let n = max_depth as usize + 2;
        BdptBuffers {
            cam: Vec::with_capacity(n),
            light: Vec::with_capacity(n),
            mis: mis::MisScratch {
                entries: Vec::with_capacity(2 * n),
            },
            prefixes: mis_recursive::MisPrefixes::with_capacity(n),
        }
    }

    /// Accumulates the MIS partial sums of the current subpaths for `heuristic`: call it once both subpaths
    /// are complete, before [`weight_with_endpoint`].
    pub fn prepare_mis(&mut self, scene: &Scene, heuristic: crate::sampling::MisHeuristic) {
        self.prefixes
            .compute(scene, &self.light, &self.cam, heuristic);
    }
}

/// The MIS weight of (s, t), with the resampled endpoint (if any) standing for cam[0] (t = 1: the lens point)
/// or light[0] (s = 1, t ≥ 2: the next-event light point), in O(1) from the partial sums that
/// [`BdptBuffers::prepare_mis`] accumulated for these subpaths and `settings.mis`. The densities of the
/// joined vertices are evaluated from their positions; [`weight_of_join`] takes them from the connection.
#[inline]
pub fn weight_with_endpoint(
    scene: &Scene,
    settings: &IntegratorSettings,
    buf: &BdptBuffers,
    s: usize,
    t: usize,
    sampled: Option<&Vertex>,
) -> f32 {
    weight_of_join(scene, settings, buf, s, t, sampled, None)
}

/// [`weight_with_endpoint`] with the joining direction and BSDF pairs `dirs` of the connection (its
/// [`connect::Connection::dirs`]), whose change of frame the densities then share with the evaluation of f
/// (what the renderer calls).
#[inline]
pub fn weight_of_join(
    scene: &Scene,
    settings: &IntegratorSettings,
    buf: &BdptBuffers,
    s: usize,
    t: usize,
    sampled: Option<&Vertex>,
    dirs: Option<&connect::JoinDirections>,
) -> f32 {
    mis_recursive::weight(
        scene,
        &buf.light,
        &buf.cam,
        &buf.prefixes,
        s,
        t,
        sampled,
        dirs,
        settings.mis,
    )
}

/// The same weight as [`weight_with_endpoint`] by the reference walk of [`mis::weight`] (O(k) per
/// connection), with the resampled endpoint substituted for cam[0] / light[0]: tests compare the two.
pub fn weight_with_endpoint_walk(
    scene: &Scene,
    settings: &IntegratorSettings,
    buf: &mut BdptBuffers,
    s: usize,
    t: usize,
    sampled: Option<&Vertex>,
) -> f32 {
    let BdptBuffers {
        cam, light, mis, ..
    } = buf;
    match sampled {
        Some(v) if t == 1 => {
            let saved = std::mem::replace(&mut cam[0], *v);
            let w = mis::weight(scene, light, cam, s, t, settings.mis, mis);
            cam[0] = saved;
            w
        }
        Some(v) if s == 1 => {
            let pushed = light.is_empty();
            if pushed {
                light.push(*v);
            }
            let saved = std::mem::replace(&mut light[0], *v);
            let w = mis::weight(scene, light, cam, s, t, settings.mis, mis);
            light[0] = saved;
            if pushed {
                light.pop();
            }
            w
        }
        _ => mis::weight(scene, light, cam, s, t, settings.mis, mis),
    }
}

/// The default of [`IntegratorSettings::connection_roulette`]: κ = 0.2 (benches/README.md, "BDPT connections
/// by Russian roulette": 1–3 % more variance for 6–10 % fewer instructions per sample on cornell-caustic,
/// veach-bidir and cornell-box).
pub const CONNECTION_ROULETTE: f32 = 0.2;

/// One BDPT sample of pixel (px, py): returns the camera-side estimate; t = 1 contributions are splatted.
///
/// **Russian roulette on connections** (an efficiency-driven choice in the sense of Veach 1997, §10.4.1):
/// many connections of the camera vertices t ≥ 2 add a tiny weighted contribution w · C*_{s,t}, yet each
/// costs a shadow ray. With τ = κ · max(L), L the sample's (camera-side) estimate accumulated from the
/// connections before this one and κ = [`IntegratorSettings::connection_roulette`], a connection whose
/// unoccluded weighted contribution c (its largest channel) is below τ traces its ray only with probability
/// q = c / τ and counts w · C*_{s,t} / q if it arrives. q depends only on what is known before the ray and
/// its uniform number (the subpaths, the resampled endpoints, the earlier connections), so each term keeps
/// its expected value and every strategy still converges to its image; the weights are untouched. The
/// uniform numbers come from the light subpath's stream, finished by then, so that the camera side draws
/// the same numbers with and without roulette. Splats (t = 1), which land in other pixels, and renders
/// recording the per-strategy images (whose unweighted images would carry τ / w) trace every ray.
pub fn sample(
    scene: &Scene,
    settings: &IntegratorSettings,
    px: u32,
    py: u32,
    sampler: &mut Sampler,
    light_sampler: &mut Sampler,
    ts: &mut ThreadState,
) -> Rgb {
    let raster = Vec2::new(px as f32, py as f32) + sampler.next_2d();
    let pixel = (py * scene.camera.width + px) as usize;
    let max_depth = settings.max_depth;
    let mut buf = std::mem::take(&mut ts.bdpt);
    subpath::camera_subpath(
        scene,
        raster,
        max_depth + 1,
        settings.rr_depth,
        sampler,
        &mut buf.cam,
        ts,
    );
    subpath::light_subpath(
        scene,
        max_depth,
        settings.rr_depth,
        light_sampler,
        &mut buf.light,
        ts,
    );
    ts.light_paths += 1;
    buf.prepare_mis(scene, settings.mis);
    if ts.trace.is_some() {
        trace_subpath(ts, "camera", &buf.cam);
        trace_subpath(ts, "light", &buf.light);
    }
    let record = ts.aux.enabled();
    // the resampled endpoint of s = 1 and t = 1, overwritten by each connection that resamples one
    let mut endpoint = Vertex::camera(glam::Vec3::ZERO, glam::Vec3::ZERO, Rgb::ZERO, 0.0);
    // and the joining direction and BSDF pairs of each connection, for its MIS weight
    let mut dirs = connect::JoinDirections::NONE;
    let mut shadow = connect::ShadowRay::NONE;
    let kappa = if settings.aux.strategies_up_to.is_some() {
        0.0
    } else {
        settings.connection_roulette
    };
    let mut l = Rgb::ZERO;
    for t in 1..=buf.cam.len() {
        // s = 1 with t ≥ 2 resamples its light point (next-event estimation): it needs no light subpath, and
        // must not be skipped when emission sampling failed (e.g. drew a direction of zero radiance)
        let s_max = if t >= 2 {
            // a camera vertex that scattered through a delta lobe joins nothing (`connect` would refuse
            // every s ≥ 1 before drawing a sample): only its own emission (s = 0) remains
            if buf.cam[t - 1].is_connectible() {
                buf.light.len().max(1)
            } else {
                0
            }
        } else {
            buf.light.len()
        };
        // paths of k = s + t − 1 segments, 1 ≤ k ≤ max_depth; hide_emitters: none of one segment (the
        // camera sees an emitter directly)
        let k_min: usize = if settings.hide_emitters { 2 } else { 1 };
        let s_min = (k_min + 1).saturating_sub(t);
        let s_max = s_max.min((max_depth as usize + 1).saturating_sub(t));
        // next-event estimation (s = 1, the only camera-stream draws of these t) from the first camera
        // vertices draws from fixed Sobol slots, stratified whatever the camera subpath's length (a no-op
        // for the independent sampler)
        if let Some(slot) = rng::bdpt_next_event_slot(t) {
            sampler.use_slots(slot, 2);
        }
        for s in s_min..=s_max {
            let k = s + t - 1;
            let Some((conn, traced)) = connect::connect_deferred(
                scene,
                &buf.light,
                &buf.cam,
                s,
                t,
                sampler,
                &mut endpoint,
                &mut dirs,
                &mut shadow,
            ) else {
                continue;
            };
            // roulette (see above) needs the weight before the ray; otherwise the ray comes first, so that
            // a blocked connection costs no weight
            let tau = if t >= 2 { kappa * l.max_element() } else { 0.0 };
            let roulette = traced && tau > 0.0;
            if traced && !roulette {
                ts.rays += 1;
                if !shadow.unoccluded(scene) {
                    continue;
                }
            }
            // w ≤ 1, so q = max(w · C*) / τ ≤ max(C*) / τ (rounding is monotone): when the unweighted
            // contribution is already below τ, the roulette's uniform number is drawn before the weight (it
            // is drawn in exactly the cases it would be drawn after), and one at or above that bound rejects
            // the connection whatever its weight, which is then not computed
            let mut u = None;
            if roulette {
                let c_max = conn.c.max_element();
                if c_max < tau {
                    let x = light_sampler.next_1d();
                    if x >= c_max / tau {
                        continue;
                    }
                    u = Some(x);
                }
            }
            let sampled = conn.resampled.then_some(&endpoint);
            let w = weight_of_join(
                scene,
                settings,
                &buf,
                s,
                t,
                sampled,
                conn.has_dirs.then_some(&dirs),
            );
            let mut q = 1.0f32;
            if roulette {
                let m = (conn.c * w).max_element();
                if m < tau {
                    q = m / tau;
                    if u.unwrap_or_else(|| light_sampler.next_1d()) >= q {
                        continue;
                    }
                }
                ts.rays += 1;
                if !shadow.unoccluded(scene) {
                    continue;
                }
            }
            let c = if q < 1.0 { conn.c * w / q } else { conn.c * w };
            ts.trace(|| {
                let to = conn
                    .raster
                    .map_or(String::new(), |r| format!(" splat at raster {r:.2}"));
                let rr = if q < 1.0 {
                    format!(" (roulette: traced with probability {q:.4})")
                } else {
                    String::new()
                };
                format!(
                    "(s={s}, t={t}) k={k}: unweighted {:.5} MIS weight {w:.5} -> {c:.5}{to}{rr}",
                    conn.c
                )
            });
            let estimator = Estimator::Strategy {
                s: s as u32,
                t: t as u32,
            };
            match conn.raster {
                Some(r) => {
                    if ts.splat(estimator, r, c) && record {
                        let i = ts.pixel_index(r);
                        ts.aux.record_strategy(s as u32, t as u32, i, conn.c / q, w);
                    }
                }
                None => {
                    let Some(c) = ts.admit(estimator, c) else {
                        continue;
                    };
                    l += c;
                    if record {
                        ts.aux
                            .record_strategy(s as u32, t as u32, pixel, conn.c / q, w);
                    }
                }
            }
        }
    }
    ts.bdpt = buf;
    l
}

fn trace_subpath(ts: &mut ThreadState, name: &str, path: &[Vertex]) {
    for (i, v) in path.iter().enumerate() {
        let kind = match &v.kind {
            vertex::VertexKind::Camera => "lens".to_string(),
            vertex::VertexKind::Light { light } => format!(
                "light {light}{}",
                if v.infinite { " (at infinity)" } else { "" }
            ),
            vertex::VertexKind::Surface { shape, .. } => format!("surface of shape {shape}"),
        };
        ts.trace(|| {
            format!(
                "{name}[{i}] {kind}: p={:.5} ng={:.4} beta={:.5} pdf_fwd={:.5e} pdf_rev={:.5e} delta={}",
                v.p, v.ng, v.beta, v.pdf_fwd, v.pdf_rev, v.delta
            )
        });
    }
}
