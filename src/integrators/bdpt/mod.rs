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
use crate::bsdf::TransportMode;
use crate::math::{Ray, Rgb};
use crate::sampling::{rng, Sampler};
use crate::scene::Scene;
use crate::stats::Estimator;
use glam::{Vec2, Vec3};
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
    /// The camera subpath of one specular split ([`SPECULAR_SPLITS`]): a prefix of `cam`, then its chain.
    pub split: Vec<Vertex>,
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
            split: Vec::with_capacity(n),
        }
    }

    /// Accumulates the MIS partial sums of the current subpaths for `heuristic`: call it once both subpaths
    /// are complete, before [`weight_with_endpoint`].
    pub fn prepare_mis(&mut self, scene: &Scene, heuristic: crate::sampling::MisHeuristic) {
        self.prefixes
            .compute(scene, &self.light, &self.cam, heuristic);
    }
}

/// The MIS weight of (s, t), with the resampled endpoint (if any) standing for `cam[0]` (t = 1: the lens point)
/// or `light[0]` (s = 1, t ≥ 2: the next-event light point), in O(1) from the partial sums that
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
    let w = mis_recursive::weight(
        scene,
        &buf.light,
        &buf.cam,
        &buf.prefixes,
        s,
        t,
        sampled,
        dirs,
        settings.mis,
    );
    split_corrected_weight(
        scene,
        w,
        &buf.light,
        &buf.cam,
        s,
        t,
        settings.specular_splits,
        settings.mis,
    )
}

/// The same weight as [`weight_with_endpoint`] by the reference walk of [`mis::weight`] (O(k) per
/// connection), with the resampled endpoint substituted for `cam[0]` / `light[0]`: tests compare the two.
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
    let w = match sampled {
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
    };
    split_corrected_weight(
        scene,
        w,
        light,
        cam,
        s,
        t,
        settings.specular_splits,
        settings.mis,
    )
}

/// The default of [`IntegratorSettings::specular_splits`].
///
/// **Specular splits.** Some paths only two strategies can make: E S* D S+ L, a camera chain through
/// specular (delta) vertices S to the first diffuse or glossy vertex D, then a specular chain to an emitter
/// of finite extent (a caustic seen directly or through glass). Every connection there joins a delta vertex, so only s = 0
/// (the camera subpath hits the emitter) and, when D is the camera's first vertex, t = 1 (light tracing)
/// have a density; in the anchor scene's caustic s = 0 carries most of their weight, a rare event per
/// sample. At every camera vertex D whose predecessors on the subpath all scattered through delta lobes,
/// BDPT traces N more walks that sample D's BSDF and then follow delta lobes only (`split_walks`), and
/// counts the emitters they reach after at least one delta vertex. N is at most this constant (or
/// `--specular-splits`; [`SPLITS_BEHIND_CHAINS`] times as many at a D seen through a specular chain), fewer
/// where specular shapes cover little of D's surroundings ([`Scene::split_count`], a function of D's
/// position, so every weight can recompute it: [`splits_at_vertex`]). A split's first segment that meets
/// no specular shape's bounding sphere is not traced ([`Scene::may_meet_specular`]). s = 0 then
/// makes such paths with n_0 = N + 1 samples per camera sample, and the weights are Veach's multi-sample
/// balance (or power) heuristic with unequal sample counts (1997, §9.2): each s = 0 sample adds
/// f / (n_0 p_0 + p_{t=1}), t = 1 adds f / (n_0 p_0 + p_{t=1}) (powers of n p for the power heuristic). Everything else keeps
/// n = 1: a split that leaves the chain (reaches a non-delta vertex, or scatters D through a delta lobe)
/// adds nothing.
pub const SPECULAR_SPLITS: u32 = 4;

/// True if the path that (s, t) joins is one that specular splits also make (see [`SPECULAR_SPLITS`]):
/// among its inner vertices exactly one, D, scattered through a non-delta lobe, at least one delta vertex
/// lies between D and the emitter, and every vertex between the lens and D is delta. Only s = 0 and t = 1
/// (with D the camera's first vertex) can make such a path.
#[inline]
pub fn split_class(light: &[Vertex], cam: &[Vertex], s: usize, t: usize) -> bool {
    split_vertex(light, cam, s, t).is_some()
}

/// D of a path [`split_class`] accepts, with its index on the camera subpath that splits at it (1 when
/// the lens sees it directly: always so for t = 1).
#[inline]
pub fn split_vertex<'a>(
    light: &'a [Vertex],
    cam: &'a [Vertex],
    s: usize,
    t: usize,
) -> Option<(&'a Vertex, usize)> {
    if s == 0 {
        // lens, (delta)*, D, (delta)+, emitter of finite extent
        if t < 4 || cam[t - 1].infinite {
            return None;
        }
        let inner = &cam[1..t - 1];
        let mut non_delta = inner.iter().enumerate().filter(|(_, v)| !v.delta);
        match (non_delta.next(), non_delta.next()) {
            (Some((d, v)), None) if d + 1 < inner.len() => Some((v, d + 1)),
            _ => None,
        }
    } else if t == 1 {
        // emitter of finite extent, (delta)+, D joined to the lens
        (s >= 3 && !light[0].infinite && light[1..s - 1].iter().all(|v| v.delta))
            .then(|| (&light[s - 1], 1))
    } else {
        None
    }
}

/// n_0 − 1, the specular splits D made ([`splits_at_vertex`] with at most `splits` per vertex the lens
/// sees directly), for a path [`split_class`] accepts (0 for any other).
#[inline]
pub fn split_count_of(
    scene: &Scene,
    light: &[Vertex],
    cam: &[Vertex],
    s: usize,
    t: usize,
    splits: u32,
) -> u32 {
    if splits == 0 {
        return 0;
    }
    split_vertex(light, cam, s, t).map_or(0, |(d, j)| splits_at_vertex(scene, d.p, j, splits))
}

/// How many more splits a vertex D seen through a specular chain makes (see [`splits_at_vertex`]).
pub const SPLITS_BEHIND_CHAINS: u32 = 4;

/// The specular splits a camera vertex D = `cam[j]` at `d` makes, when every vertex between it and the lens is
/// delta, of at most `splits` per vertex the lens sees directly (j = 1): [`Scene::split_count`] of at most
/// `splits`, or of [`SPLITS_BEHIND_CHAINS`] times as many when D lies behind a specular chain (j ≥ 2). Paths
/// through such a D are made by s = 0 alone (t = 1 would join a delta vertex), so their weights stay one
/// whatever the count. Camera paths reach such a D through glass, a mirror or a plastic's coat: in the
/// anchor scene only the pixels that see the two spheres (+3 % instructions per sample); behind a window
/// that fills the frame every vertex would split 4 × as often (not measured). The split walks and every
/// weight take the count from here.
#[inline]
pub fn splits_at_vertex(scene: &Scene, d: Vec3, j: usize, splits: u32) -> u32 {
    let most = if j >= 2 {
        splits.saturating_mul(SPLITS_BEHIND_CHAINS)
    } else {
        splits
    };
    scene.split_count(d, most)
}

/// The weight `w` of (s, t) computed with one sample per strategy, turned into the weight with n_0 =
/// N + 1 samples of s = 0 where the path is one specular splits also make ([`split_class`], N its
/// [`split_count_of`] for at most `splits`): there only s = 0 and t = 1 have densities, so 1 / w − 1 is the
/// other one's term T(p_other / p_own) of the heuristic, and T is a power (T(n r) = T(n) T(r)); see
/// [`split_count_weight`]. The renderer's weights and [`verify::all_weights`] both go through it.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn split_corrected_weight(
    scene: &Scene,
    w: f32,
    light: &[Vertex],
    cam: &[Vertex],
    s: usize,
    t: usize,
    splits: u32,
    heuristic: crate::sampling::MisHeuristic,
) -> f32 {
    match split_count_of(scene, light, cam, s, t, splits) {
        0 => w,
        n => split_count_weight(w, s == 0, n, heuristic),
    }
}

/// The weight of s = 0 (`s_is_zero`) or t = 1 on a path only they can make, from its one-sample-per-strategy
/// weight `w`, when s = 0 has `splits` + 1 samples: with T the heuristic's term and 1 / w − 1 = T(p_other /
/// p_own), s = 0 gets 1 / (1 + (1 / w − 1) / T(n_0)) and t = 1 gets 1 / (1 + (1 / w − 1) · T(n_0)); the two
/// still sum to one.
#[inline]
pub fn split_count_weight(
    w: f32,
    s_is_zero: bool,
    splits: u32,
    heuristic: crate::sampling::MisHeuristic,
) -> f32 {
    if w <= 0.0 {
        return w;
    }
    let n0 = heuristic.ratio_term(splits as f64 + 1.0);
    let other = 1.0 / w as f64 - 1.0;
    let w = if s_is_zero {
        1.0 / (1.0 + other / n0)
    } else {
        1.0 / (1.0 + other * n0)
    };
    w as f32
}

/// The specular splits of one sample ([`SPECULAR_SPLITS`]), after its connections: their weighted
/// contributions to the pixel (each already divided by n_0), drawn from the light subpath's stream (done
/// with by then, so the rest of the sample draws the same numbers with and without splits).
fn split_walks(
    scene: &Scene,
    settings: &IntegratorSettings,
    buf: &mut BdptBuffers,
    sampler: &mut Sampler,
    ts: &mut ThreadState,
    pixel: usize,
) -> Rgb {
    let record = ts.aux.enabled();
    let mut endpoint = Vertex::camera(glam::Vec3::ZERO, glam::Vec3::ZERO, Rgb::ZERO, 0.0);
    let mut dirs = connect::JoinDirections::NONE;
    let mut shadow = connect::ShadowRay::NONE;
    let mut l = Rgb::ZERO;
    for j in 1..buf.cam.len() {
        let d = buf.cam[j];
        let vertex::VertexKind::Surface { bsdf, .. } = &d.kind else {
            break;
        };
        let n = if bsdf.is_delta() {
            0
        } else {
            splits_at_vertex(scene, d.p, j, settings.specular_splits)
        };
        let n0 = (n + 1) as f32;
        if n > 0 {
            ts.trace(|| format!("specular splits: {n} from camera vertex {j}"));
            // the prefix up to D, copied once; each split truncates back to it
            buf.split.clear();
            buf.split.extend_from_slice(&buf.cam[..=j]);
            for split in 0..n {
                let u_lobe = sampler.next_1d();
                let Some(bs) =
                    bsdf.sample(d.wo, u_lobe, sampler.next_2d(), TransportMode::Radiance)
                else {
                    continue;
                };
                if bs.delta {
                    continue;
                }
                let side = if d.ng.dot(bs.wi) >= 0.0 { d.ng } else { -d.ng };
                let ray = Ray::new(
                    crate::math::offset_ray_origin(d.p, side),
                    bs.wi,
                    f32::INFINITY,
                );
                // a first segment that meets no specular shape's bounding sphere ends the chain at its
                // first hit, with nothing to count: not traced (the same sample, for less work)
                if !scene.may_meet_specular(ray.o, ray.d) {
                    continue;
                }
                buf.split.truncate(j + 1);
                // D's predecessor seen from D along the split's direction, as the walk sets it; D's own
                // reverse density is set again by the walk's next vertex
                let rev = buf.split[j].convert_density_to_prev(bs.pdf_rev, &buf.split[j - 1]);
                buf.split[j - 1].pdf_rev = rev;
                buf.split[j].pdf_rev = d.pdf_rev;
                buf.split[j].delta = false;
                subpath::random_walk(
                    scene,
                    ray,
                    d.beta * bs.weight,
                    bs.pdf,
                    (settings.max_depth as usize + 1).saturating_sub(j + 1) as u32,
                    settings.rr_depth,
                    TransportMode::Radiance,
                    sampler,
                    &mut buf.split,
                    ts,
                    true,
                );
                // emitters of finite extent after at least one delta vertex past D
                for t in (j + 3)..=buf.split.len() {
                    if buf.split[t - 1].infinite {
                        continue;
                    }
                    let Some((conn, _)) = connect::connect_deferred(
                        scene,
                        &[],
                        &buf.split,
                        0,
                        t,
                        sampler,
                        &mut endpoint,
                        &mut dirs,
                        &mut shadow,
                    ) else {
                        continue;
                    };
                    let w = mis::weight(scene, &[], &buf.split, 0, t, settings.mis, &mut buf.mis);
                    let w = split_count_weight(w, true, n, settings.mis);
                    let unweighted = conn.c / n0;
                    ts.trace(|| {
                        format!(
                            "specular split {} of {n} from camera vertex {j}: (s=0, t={t}) unweighted {:.5} MIS weight {w:.5} -> {:.5}",
                            split + 1,
                            unweighted,
                            unweighted * w
                        )
                    });
                    let estimator = Estimator::Strategy { s: 0, t: t as u32 };
                    if let Some(c) = ts.admit(estimator, unweighted * w) {
                        l += c;
                        if record {
                            ts.aux.record_strategy(0, t as u32, pixel, unweighted, w);
                        }
                    }
                }
            }
        }
        if !d.delta {
            break;
        }
    }
    l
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
            // s = 0 shares the paths that specular splits make with them: one of n_0 samples
            let unweighted = match s {
                0 => match split_count_of(
                    scene,
                    &buf.light,
                    &buf.cam,
                    0,
                    t,
                    settings.specular_splits,
                ) {
                    0 => conn.c,
                    n => conn.c / (n + 1) as f32,
                },
                _ => conn.c,
            };
            let c = if q < 1.0 {
                unweighted * w / q
            } else {
                unweighted * w
            };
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
                        ts.aux
                            .record_strategy(s as u32, t as u32, i, unweighted / q, w);
                    }
                }
                None => {
                    let Some(c) = ts.admit(estimator, c) else {
                        continue;
                    };
                    l += c;
                    if record {
                        ts.aux
                            .record_strategy(s as u32, t as u32, pixel, unweighted / q, w);
                    }
                }
            }
        }
    }
    if settings.specular_splits > 0 {
        l += split_walks(scene, settings, &mut buf, light_sampler, ts, pixel);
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
