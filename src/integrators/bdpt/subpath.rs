//! Subpath generation: one random walk for both directions (pbrt-v4's `RandomWalk`), taking the transport
//! mode as argument. Camera subpaths carry radiance estimates (the BSDF is sampled), light subpaths carry
//! importance (the adjoint BSDF is sampled, with Veach's shading-normal factor applied by [`SurfaceBsdf`](crate::bsdf::SurfaceBsdf)).
use super::vertex::{Vertex, DELTA_DENSITY};
use crate::bsdf::TransportMode;
use crate::integrators::roulette::{self, EtaScale};
use crate::integrators::ThreadState;
use crate::math::{Ray, Rgb};
use crate::sampling::Sampler;
use crate::scene::Scene;
use glam::Vec2;

/// Extends `path` (which holds the endpoint) by at most `max_new` surface vertices along `ray`.
/// `pdf_dir` is the solid-angle density of `ray.d` at the endpoint. With `delta_only` the walk ends at the
/// first vertex whose sampled lobe is not a Dirac delta (that vertex is kept): the specular chains of
/// [`super::SPECULAR_SPLITS`].
#[allow(clippy::too_many_arguments)]
pub fn random_walk(
    scene: &Scene,
    mut ray: Ray,
    mut beta: Rgb,
    pdf_dir: f32,
    max_new: u32,
    rr_depth: u32,
    mode: TransportMode,
    sampler: &mut Sampler,
    path: &mut Vec<Vertex>,
    ts: &mut ThreadState,
    delta_only: bool,
) {
    if max_new == 0 {
        return;
    }
    let mut pdf_fwd = pdf_dir;
    let mut fwd_is_delta = false;
    let mut bounces = 0u32;
    // η² of the refractions so far (radiance walks only), for the roulette (see [`roulette`])
    let mut eta_scale = EtaScale::ONE;
    loop {
        ts.rays += 1;
        let Some(si) = scene.intersect(&ray) else {
            // a camera path escaping the scene reaches the environment: an endpoint on a light at infinity
            // (found by the s = 0 strategy), its density a solid-angle density
            if mode == TransportMode::Radiance {
                if let Some(env) = scene.environment {
                    let prev = path.last().expect("walk starts from an endpoint");
                    let p_far = scene.scene_sphere.far_point(prev.p, ray.d);
                    let pdf = if fwd_is_delta { DELTA_DENSITY } else { pdf_fwd };
                    path.push(Vertex::infinite_light(env, p_far, ray.d, beta, pdf));
                }
            }
            break;
        };
        let wo = -ray.d;
        // a specular chain ends at a surface without delta lobes: kept only if it emits (the chain's s = 0),
        // and not scattered (no numbers drawn: whether a split traces its chain changes no other draw)
        let chain_ends = delta_only
            && !scene.materials[scene.shapes[si.shape as usize].material as usize].has_delta_lobe();
        if chain_ends && si.light.is_none() {
            break;
        }
        let bsdf = scene.bsdf(&si, wo);
        let mut v = Vertex::surface(&si, bsdf, wo, beta);
        let prev = path.last().expect("walk starts from an endpoint");
        // the segment's geometry is measured once, for this density and for the reverse one below (and the
        // MIS weights, which convert across it again)
        let fwd = v.measure_from(prev, pdf_fwd);
        v.pdf_fwd = if fwd_is_delta { DELTA_DENSITY } else { fwd };
        path.push(v);
        bounces += 1;
        if bounces >= max_new || chain_ends {
            break;
        }
        let u_lobe = sampler.next_1d();
        let Some(bs) = bsdf.sample(wo, u_lobe, sampler.next_2d(), mode) else {
            break;
        };
        if delta_only && !bs.delta {
            break;
        }
        beta *= bs.weight;
        eta_scale = eta_scale.after(bs.eta, mode);
        let n = path.len();
        // the density of the previous vertex seen from this one, for the reverse walk
        let rev = if bs.delta {
            DELTA_DENSITY
        } else {
            path[n - 1].convert_density_to_prev(bs.pdf_rev, &path[n - 2])
        };
        path[n - 2].pdf_rev = rev;
        path[n - 1].delta = bs.delta;
        pdf_fwd = bs.pdf;
        fwd_is_delta = bs.delta;
        if bounces >= rr_depth {
            let q = roulette::survival_probability(beta, eta_scale);
            if sampler.next_1d() >= q {
                break;
            }
            beta /= q;
        }
        if beta == Rgb::ZERO {
            break;
        }
        ray = Ray::new(si.spawn_origin(bs.wi), bs.wi, f32::INFINITY);
    }
}

/// Camera subpath y0 y1 … for raster position `raster`: at most `max_vertices` vertices.
pub fn camera_subpath(
    scene: &Scene,
    raster: Vec2,
    max_vertices: u32,
    rr_depth: u32,
    sampler: &mut Sampler,
    path: &mut Vec<Vertex>,
    ts: &mut ThreadState,
) {
    path.clear();
    let cam = &scene.camera;
    let ray = cam.generate_ray(raster, sampler.next_2d());
    let (pdf_pos, pdf_dir) = cam.pdf_we(ray.o, ray.d);
    if pdf_dir <= 0.0 {
        return;
    }
    // W_e cos / (p_pos p_dir) = 1 for this camera's own sampling
    path.push(Vertex::camera(ray.o, cam.frame.n, Rgb::ONE, pdf_pos));
    random_walk(
        scene,
        ray,
        Rgb::ONE,
        pdf_dir,
        max_vertices.saturating_sub(1),
        rr_depth,
        TransportMode::Radiance,
        sampler,
        path,
        ts,
        false,
    );
}

/// Light subpath x0 x1 …: a light picked by power, x0 by its position density, the first direction by its
/// emission density; at most `max_vertices` vertices.
pub fn light_subpath(
    scene: &Scene,
    max_vertices: u32,
    rr_depth: u32,
    sampler: &mut Sampler,
    path: &mut Vec<Vertex>,
    ts: &mut ThreadState,
) {
    path.clear();
    if max_vertices == 0 {
        return;
    }
    let u = sampler.next_1d();
    let u_pos = sampler.next_2d();
    let u_dir = sampler.next_2d();
    let Some((li, pmf, _)) = scene.light_sampler.sample(u) else {
        return;
    };
    let light = &scene.lights[li];
    let Some(le) = light.sample_le(u_pos, u_dir) else {
        return;
    };
    let pdf_pos = pmf * le.pdf_pos;
    if pdf_pos <= 0.0 || le.pdf_dir <= 0.0 || le.le == Rgb::ZERO {
        return;
    }
    let beta0 = Rgb::splat(1.0 / pdf_pos);
    // lights at infinity: the endpoint is a direction; the walk's first density is the disk's, projected
    let (x0, first_density) = if light.is_infinite() {
        (
            Vertex::infinite_light(li as u32, le.p, -le.dir, beta0, pmf * le.pdf_dir),
            le.pdf_pos,
        )
    } else {
        (
            Vertex::light(li as u32, le.p, le.n, beta0, pdf_pos),
            le.pdf_dir,
        )
    };
    let cos = x0.abs_cos(le.dir);
    let beta = le.le * cos / (pdf_pos * le.pdf_dir);
    path.push(x0);
    let o = if le.n == glam::Vec3::ZERO {
        le.p
    } else {
        crate::math::offset_ray_origin(le.p, if le.dir.dot(le.n) >= 0.0 { le.n } else { -le.n })
    };
    let ray = Ray::new(o, le.dir, f32::INFINITY);
    random_walk(
        scene,
        ray,
        beta,
        first_density,
        max_vertices - 1,
        rr_depth,
        TransportMode::Importance,
        sampler,
        path,
        ts,
        false,
    );
}
