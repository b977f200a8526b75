//! Joining a light prefix x0 … x_{s−1} and a camera prefix y0 … y_{t−1} into one path (Veach 1997, §10.2;
//! eq. 10.8): the unweighted contribution C*_{s,t} = α^L_s · c_{s,t} · α^E_t, with
//! c_{s,t} = f(x_{s−2} → x_{s−1} → y_{t−1}) G(x_{s−1} ↔ y_{t−1}) f(x_{s−1} → y_{t−1} → y_{t−2}).
//! s = 0 reads the emission where the camera path landed; s = 1 resamples the light endpoint by next-event
//! estimation; t = 1 resamples the lens point and splats to the pixel the light vertex projects to.
use super::mis::next_event_area_density;
use super::vertex::{Vertex, VertexKind};
use crate::bsdf::{DirectionPair, TransportMode};
use crate::integrators::direct;
use crate::math::Rgb;
use crate::sampling::Sampler;
use crate::scene::Scene;
use glam::{Vec2, Vec3};

/// The result of one connection: the unweighted contribution, the resampled endpoint (if s = 1 or t = 1)
/// that replaces `light[0]` / `cam[0]` for the MIS weight, and for t = 1 the raster position to splat to.
pub struct Connection {
    pub c: Rgb,
    pub sampled: Option<Vertex>,
    pub raster: Option<Vec2>,
    /// The joining direction and the BSDF pairs the contribution was evaluated with (s ≥ 1).
    pub dirs: Option<JoinDirections>,
}

/// The direction a connection joined its two vertices along, and the direction pairs (in the local shading
/// frames) with which it evaluated f at each surface end: the MIS weight evaluates the densities of the
/// same pairs (Veach 1997, eq. 10.9), so it takes them from here instead of changing frames again.
#[derive(Clone, Copy, Debug)]
pub struct JoinDirections {
    /// Unit direction from the light-side vertex z_{s−1} to the camera-side vertex z_s.
    pub w: Vec3,
    /// (wo, w) at z_{s−1} if it is a surface vertex (importance transport).
    pub a: Option<DirectionPair>,
    /// (wo, −w) at z_s if it is a surface vertex (radiance transport).
    pub b: Option<DirectionPair>,
    /// s, t ≥ 2: |d|² of the joining segment d = z_s − z_{s−1} (`w` = d / |d|), so that the MIS weight
    /// converts the densities across it without measuring it again. None for s = 1 and t = 1.
    pub dist2: Option<f32>,
}

impl JoinDirections {
    /// A placeholder for a buffer [`connect_join`] writes to.
    pub const NONE: JoinDirections = JoinDirections {
        w: Vec3::ZERO,
        a: None,
        b: None,
        dist2: None,
    };
}

/// f at `v` toward `w` in `mode`, with the prepared direction pair if `v` is a surface vertex (see
/// [`Vertex::f`]).
#[inline(always)]
fn f_with_pair(
    scene: &Scene,
    v: &Vertex,
    w: Vec3,
    mode: TransportMode,
) -> (Rgb, Option<DirectionPair>) {
    match &v.kind {
        VertexKind::Surface { bsdf, .. } => match bsdf.pair(v.wo, w) {
            Some(p) => (bsdf.eval_pair(&p, mode), Some(p)),
            None => (Rgb::ZERO, None),
        },
        _ => (v.f(scene, w, mode), None),
    }
}

/// [`connect_into`]'s result: the endpoint it resampled, if any, is in its `endpoint` argument.
#[derive(Clone, Copy, Debug)]
pub struct Joined {
    pub c: Rgb,
    /// s = 1 or t = 1: `endpoint` holds the resampled light point or lens point.
    pub resampled: bool,
    pub raster: Option<Vec2>,
    /// s ≥ 1: [`connect_join`]'s `dirs` argument holds what the MIS weight can reuse of the evaluation of f.
    pub has_dirs: bool,
}

/// The shadow ray a connection made by [`connect_deferred`] still has to trace: the segment between two
/// points, each with its geometric normal (zero at a point light or the lens) for the ray offsets.
#[derive(Clone, Copy, Debug)]
pub struct ShadowRay {
    pub p0: Vec3,
    pub n0: Vec3,
    pub p1: Vec3,
    pub n1: Vec3,
}

impl ShadowRay {
    /// A placeholder for a buffer [`connect_deferred`] writes to.
    pub const NONE: ShadowRay = ShadowRay {
        p0: Vec3::ZERO,
        n0: Vec3::ZERO,
        p1: Vec3::ZERO,
        n1: Vec3::ZERO,
    };

    /// True if nothing blocks the segment ([`Scene::visible`]).
    #[inline]
    pub fn unoccluded(&self, scene: &Scene) -> bool {
        scene.visible(self.p0, self.n0, self.p1, self.n1)
    }
}

/// Connects strategy (s, t). Returns None when the strategy contributes nothing for these subpaths.
/// (The renderer calls [`connect_into`], which leaves the resampled endpoint in a buffer of the caller's.)
pub fn connect(
    scene: &Scene,
    light: &[Vertex],
    cam: &[Vertex],
    s: usize,
    t: usize,
    sampler: &mut Sampler,
    rays: &mut u64,
) -> Option<Connection> {
    let mut endpoint = Vertex::camera(glam::Vec3::ZERO, glam::Vec3::ZERO, Rgb::ZERO, 0.0);
    let mut dirs = JoinDirections::NONE;
    let j = connect_join(
        scene,
        light,
        cam,
        s,
        t,
        sampler,
        rays,
        &mut endpoint,
        &mut dirs,
    )?;
    Some(Connection {
        c: j.c,
        sampled: j.resampled.then_some(endpoint),
        raster: j.raster,
        dirs: j.has_dirs.then_some(dirs),
    })
}

/// Connects strategy (s, t) as [`connect`] does, writing the resampled endpoint (s = 1 or t = 1) to
/// `endpoint` instead of returning it, so that no vertex is moved through the return value. Inlined into
/// its callers' loops over (s, t): as a call it cost 3 % of a BDPT sample's instructions (callgrind,
/// benches/README.md), mostly spilling and restoring registers around it.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn connect_into(
    scene: &Scene,
    light: &[Vertex],
    cam: &[Vertex],
    s: usize,
    t: usize,
    sampler: &mut Sampler,
    rays: &mut u64,
    endpoint: &mut Vertex,
) -> Option<Joined> {
    let mut dirs = JoinDirections::NONE;
    connect_join(scene, light, cam, s, t, sampler, rays, endpoint, &mut dirs)
}

/// [`connect_into`], also writing the joining direction and BSDF pairs (s ≥ 1, see [`Joined::has_dirs`])
/// to `dirs`: like the endpoint, they are left in the caller's buffer rather than moved through the result
/// (as an `Option<JoinDirections>` inside the returned `Joined`, moving them cost about 3 % of a BDPT
/// sample's instructions, benches/README.md).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn connect_join(
    scene: &Scene,
    light: &[Vertex],
    cam: &[Vertex],
    s: usize,
    t: usize,
    sampler: &mut Sampler,
    rays: &mut u64,
    endpoint: &mut Vertex,
    dirs: &mut JoinDirections,
) -> Option<Joined> {
    let mut shadow = ShadowRay::NONE;
    let (joined, traced) = connect_deferred(
        scene,
        light,
        cam,
        s,
        t,
        sampler,
        endpoint,
        dirs,
        &mut shadow,
    )?;
    if traced {
        *rays += 1;
        if !shadow.unoccluded(scene) {
            return None;
        }
    }
    Some(joined)
}

/// [`connect_join`] without its shadow ray: the contribution the connection makes if its two ends see each
/// other, and (second value true) the segment to test in `shadow`, so that the caller can decide whether to
/// trace it (Russian roulette on connections, see [`super::sample`]). s = 0 traces nothing (false).
/// Every exact rejection (f = 0, a zero contribution) comes before the ray.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn connect_deferred(
    scene: &Scene,
    light: &[Vertex],
    cam: &[Vertex],
    s: usize,
    t: usize,
    sampler: &mut Sampler,
    endpoint: &mut Vertex,
    dirs: &mut JoinDirections,
    shadow: &mut ShadowRay,
) -> Option<(Joined, bool)> {
    if s == 0 {
        // the camera path itself reached an emitter
        let b = &cam[t - 1];
        let le = match &b.kind {
            VertexKind::Surface { light, .. } => scene.lights[(*light)? as usize].le(b.ng, b.wo),
            VertexKind::Light { light } if b.infinite => {
                scene.lights[*light as usize].radiance_from(b.w_env())
            }
            _ => return None,
        };
        let c = b.beta * le;
        return (c != Rgb::ZERO).then_some((
            Joined {
                c,
                resampled: false,
                raster: None,
                has_dirs: false,
            },
            false,
        ));
    }
    if t == 1 {
        // a light vertex seen by the lens
        let a = &light[s - 1];
        if !a.is_connectible() {
            return None;
        }
        // (1, 1): the light's own point seen by the lens, only for lights the camera could see
        if s == 1
            && a.light_index()
                .is_some_and(|l| !scene.lights[l as usize].visible_to_lens())
        {
            return None;
        }
        let cs = scene.camera.sample_wi(a.p, sampler.next_2d())?;
        let (f_a, pair_a) = f_with_pair(scene, a, cs.wi, TransportMode::Importance);
        if f_a == Rgb::ZERO {
            return None;
        }
        // W_e / p_ω(lens seen from a) = W_e · cos_lens · A_lens / d²
        let c = a.beta * f_a * a.abs_cos(cs.wi) * (cs.importance / cs.pdf);
        if c == Rgb::ZERO {
            return None;
        }
        *endpoint = Vertex::camera(
            cs.p_lens,
            scene.camera.frame.n,
            Rgb::splat(scene.camera.lens_area()),
            1.0 / scene.camera.lens_area(),
        );
        *dirs = JoinDirections {
            w: cs.wi,
            a: pair_a,
            b: None,
            dist2: None,
        };
        *shadow = ShadowRay {
            p0: a.p,
            n0: a.ng,
            p1: cs.p_lens,
            n1: Vec3::ZERO,
        };
        return Some((
            Joined {
                c,
                resampled: true,
                raster: Some(cs.raster),
                has_dirs: true,
            },
            true,
        ));
    }
    let b = &cam[t - 1];
    if !b.is_connectible() {
        return None;
    }
    if s == 1 {
        // next-event estimation from the camera vertex
        let ds = direct::sample_light(scene, b.p, sampler)?;
        let (f_b, pair_b) = f_with_pair(scene, b, ds.ls.wi, TransportMode::Radiance);
        if f_b == Rgb::ZERO {
            return None;
        }
        let c = b.beta * f_b * b.abs_cos(ds.ls.wi) * ds.ls.li / ds.pdf();
        if c == Rgb::ZERO {
            return None;
        }
        let light = &scene.lights[ds.light as usize];
        *endpoint = if light.is_infinite() {
            Vertex::infinite_light(ds.light, ds.ls.p, ds.ls.wi, Rgb::ZERO, 0.0)
        } else {
            let mut x0 = Vertex::light(ds.light, ds.ls.p, ds.ls.n, Rgb::ZERO, 0.0);
            // its forward density: how next-event estimation from b picked it, in area measure (the MIS
            // weight's p_D(z_0), which it need not evaluate again); left 0 for point lights, whose
            // p_D is their position density
            if !light.is_delta_position() {
                x0.pdf_fwd = next_event_area_density(ds.pmf, ds.ls.pdf, &x0, b);
            }
            x0
        };
        *dirs = JoinDirections {
            w: -ds.ls.wi,
            a: None,
            b: pair_b,
            dist2: None,
        };
        // as `direct::unoccluded` traces it
        *shadow = ShadowRay {
            p0: b.p,
            n0: b.ng,
            p1: ds.ls.p,
            n1: ds.ls.n,
        };
        return Some((
            Joined {
                c,
                resampled: true,
                raster: None,
                has_dirs: true,
            },
            true,
        ));
    }
    // s, t ≥ 2: a visibility ray between the two ends and the generalized geometry term
    let a = &light[s - 1];
    if !a.is_connectible() {
        return None;
    }
    let d = b.p - a.p;
    let dist2 = d.length_squared();
    if dist2 == 0.0 {
        return None;
    }
    let w = d / dist2.sqrt();
    let (f_a, pair_a) = f_with_pair(scene, a, w, TransportMode::Importance);
    if f_a == Rgb::ZERO {
        return None;
    }
    let (f_b, pair_b) = f_with_pair(scene, b, -w, TransportMode::Radiance);
    if f_b == Rgb::ZERO {
        return None;
    }
    let g = a.abs_cos(w) * b.abs_cos(w) / dist2;
    let c = a.beta * f_a * g * f_b * b.beta;
    if c == Rgb::ZERO {
        return None;
    }
    *dirs = JoinDirections {
        w,
        a: pair_a,
        b: pair_b,
        dist2: Some(dist2),
    };
    *shadow = ShadowRay {
        p0: a.p,
        n0: a.ng,
        p1: b.p,
        n1: b.ng,
    };
    Some((
        Joined {
            c,
            resampled: false,
            raster: None,
            has_dirs: true,
        },
        true,
    ))
}
