//! The scene: geometry and its acceleration structure, materials, lights and the camera. Built once, then
//! shared read-only by all render threads.

mod builder;

pub use builder::SceneBuilder;

use crate::bsdf::SurfaceBsdf;
use crate::camera::Camera;
use crate::geometry::{Accel, Bounds3, Hit, Mesh, PrimitiveRef, Sphere, SurfaceInteraction};
use crate::light::{AreaEmission, Light, LightSampler, SceneSphere};
use crate::material::Material;
use crate::math::{offset_ray_origin, Frame, Ray};
use glam::{Vec2, Vec3};

/// What a shape is made of.
#[derive(Clone, Debug)]
pub struct Shape {
    pub geometry: ShapeGeometry,
    pub material: u32,
    pub emission: Option<AreaEmission>,
    /// For emitters: the light index of the first primitive. Triangle i of a mesh is light
    /// `first_light + i / triangles_per_light`.
    pub first_light: u32,
    /// 2 when the emitting mesh became rectangle lights, one per pair of triangles (2k, 2k + 1); else 1
    /// (see [`SceneBuilder::build`]).
    pub triangles_per_light: u32,
    pub name: String,
}

#[derive(Clone, Copy, Debug)]
pub enum ShapeGeometry {
    Mesh(u32),
    Sphere(u32),
}

/// Render settings a scene file may carry as defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderDefaults {
    pub integrator: String,
    pub spp: u32,
    pub max_depth: u32,
    pub seed: u64,
    /// Russian roulette starts once a path has this many segments.
    pub rr_depth: u32,
    /// Drop paths of one segment (emitters and the environment seen directly; Mitsuba's `hide_emitters`).
    pub hide_emitters: bool,
}

impl Default for RenderDefaults {
    fn default() -> Self {
        RenderDefaults {
            integrator: "path".into(),
            spp: 64,
            max_depth: 16,
            seed: 0,
            rr_depth: 5,
            hide_emitters: false,
        }
    }
}

/// The fraction of directions around a vertex covered by specular shapes at which it makes all its
/// specular splits ([`Scene::split_count`]): 5 %, a sphere of radius r seen from 2.2 r.
pub const SPLIT_COVERAGE: f32 = 0.05;

/// The most specular shapes [`Scene::split_count`] looks at one by one; with more, it sees one bounding
/// sphere around them all (so every point near any of them makes all its splits).
pub const MAX_SPECULAR_SPHERES: usize = 16;

pub struct Scene {
    pub meshes: Vec<Mesh>,
    /// Shape index of each mesh / sphere.
    pub mesh_shape: Vec<u32>,
    pub spheres: Vec<Sphere>,
    pub sphere_shape: Vec<u32>,
    pub shapes: Vec<Shape>,
    pub materials: Vec<Material>,
    pub lights: Vec<Light>,
    pub light_sampler: LightSampler,
    /// The environment light (radiance from every direction rays escape to), if any.
    pub environment: Option<u32>,
    /// Bounding sphere of the geometry (for lights at infinity).
    pub scene_sphere: SceneSphere,
    pub camera: Camera,
    pub defaults: RenderDefaults,
    pub accel: Accel,
    /// The shading frame of every triangle of each mesh that has no vertex normals (`flat_frames[mesh][tri]`;
    /// empty for meshes with normals): constant over such a triangle, so [`Scene::interaction`] reads it
    /// instead of normalizing a cross product and a tangent at every hit. Its normal is the geometric
    /// normal. Made by [`SceneBuilder::build`] with [`triangle_shading`], bit for bit what
    /// `interaction` would compute.
    pub flat_frames: Vec<Vec<Frame>>,
    /// Bounding spheres (centre, radius) of the shapes whose material has a delta lobe, for the number of
    /// specular splits at a vertex ([`Scene::split_count`]).
    pub specular_spheres: Vec<(Vec3, f32)>,
    /// The share of the light sampler's probability (by power) on lights of finite extent that rays can
    /// hit (area lights): the only ends specular splits look for.
    pub area_light_share: f32,
    /// Where the scene came from (for metadata).
    pub source: String,
    /// Problems found while building (the scene still renders).
    pub warnings: Vec<String>,
}

impl Scene {
    /// Closest surface along the ray, as a full interaction record.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceInteraction> {
        // the hit is read where `closest_hit` left it: moving it out of the Option first copies it with
        // wider loads than the traversal's stores, which stalls store-to-load forwarding
        let hit = self.accel.closest_hit(ray);
        hit.as_ref().map(|hit| self.interaction(ray, hit))
    }

    /// True if nothing blocks the ray on (0, t_max).
    #[inline]
    pub fn unoccluded(&self, ray: &Ray) -> bool {
        !self.accel.any_hit(ray)
    }

    /// Mutual visibility of two points, each offset off its surface toward the other (`n` zero for points that
    /// lie on no surface: point lights, a pinhole).
    #[inline]
    pub fn visible(&self, p0: Vec3, n0: Vec3, p1: Vec3, n1: Vec3) -> bool {
        let d = p1 - p0;
        let o = if n0 != Vec3::ZERO {
            offset_ray_origin(p0, if d.dot(n0) >= 0.0 { n0 } else { -n0 })
        } else {
            p0
        };
        let target = if n1 != Vec3::ZERO {
            offset_ray_origin(p1, if d.dot(n1) <= 0.0 { n1 } else { -n1 })
        } else {
            p1
        };
        // The segment o → target as a ray of unnormalized direction, t in (0, 1 − 10⁻⁶): the same points as
        // the unit direction with t up to (1 − 10⁻⁶)·distance, without the square root and the divisions
        // (the triangle, sphere and box tests take any direction).
        let dd = target - o;
        let dist2 = dd.length_squared();
        if dist2 == 0.0 || !dist2.is_finite() {
            return dist2 == 0.0;
        }
        self.unoccluded(&Ray::new(o, dd, 1.0 - 1e-6))
    }

    /// Builds the interaction record of a hit.
    pub fn interaction(&self, ray: &Ray, hit: &Hit) -> SurfaceInteraction {
        match hit.prim {
            PrimitiveRef::Triangle { mesh, tri } => {
                let m = &self.meshes[mesh as usize];
                let [a, b, c] = m.triangle(tri as usize);
                let (b1, b2) = (hit.b1, hit.b2);
                let b0 = 1.0 - b1 - b2;
                let p = b0 * a + b1 * b + b2 * c;
                let uv = match &m.uvs {
                    Some(uv) => {
                        let idx = m.indices[tri as usize];
                        b0 * uv[idx[0] as usize]
                            + b1 * uv[idx[1] as usize]
                            + b2 * uv[idx[2] as usize]
                    }
                    None => Vec2::new(b1, b2),
                };
                // flat triangles: the frame made at build (checked again for normals added since)
                let flat = match &m.normals {
                    None => self
                        .flat_frames
                        .get(mesh as usize)
                        .and_then(|f| f.get(tri as usize)),
                    Some(_) => None,
                };
                let (ng, shading) = match flat {
                    Some(f) => (f.n, *f),
                    None => triangle_shading(m, tri as usize, (b0, b1, b2)),
                };
                let shape_id = self.mesh_shape[mesh as usize];
                let shape = &self.shapes[shape_id as usize];
                SurfaceInteraction {
                    p,
                    ng,
                    shading,
                    uv,
                    shape: shape_id,
                    light: shape
                        .emission
                        .map(|_| shape.first_light + tri / shape.triangles_per_light),
                    t: hit.t,
                }
            }
            PrimitiveRef::Sphere(i) => {
                let s = &self.spheres[i as usize];
                let p = s.reproject(ray.at(hit.t));
                let ng = s.normal_at(p);
                let shape_id = self.sphere_shape[i as usize];
                let shape = &self.shapes[shape_id as usize];
                // the spherical coordinates only where the material reads them (see `SurfaceInteraction::uv`)
                let uv = if self.materials[shape.material as usize].reads_uv() {
                    s.uv(p)
                } else {
                    Vec2::ZERO
                };
                SurfaceInteraction {
                    p,
                    ng,
                    shading: Frame::from_normal_tangent(ng, s.dpdu(p)),
                    uv,
                    shape: shape_id,
                    light: shape.emission.map(|_| shape.first_light),
                    t: hit.t,
                }
            }
        }
    }

    /// The BSDF at an interaction seen from direction `wo`.
    #[inline]
    pub fn bsdf(&self, si: &SurfaceInteraction, wo: Vec3) -> SurfaceBsdf {
        let mat = &self.materials[self.shapes[si.shape as usize].material as usize];
        SurfaceBsdf::new(mat.bsdf(si), si.shading, si.ng, wo, mat.two_sided)
    }

    /// How many specular splits (BDPT's [`crate::integrators::bdpt::SPECULAR_SPLITS`]) a vertex at `p`
    /// makes, of at most `n_max`: n_max · min(1, a · c / [`SPLIT_COVERAGE`]) rounded, where c is the
    /// fraction of all directions around `p` that the bounding spheres of specular shapes cover (a sphere of
    /// radius r at distance d covers (1 − √(1 − r²/d²)) / 2; one containing `p` covers everything) and a is
    /// [`Scene::area_light_share`] (splits end only on area lights: none in a scene lit by point,
    /// directional or environment lights). A function of the position only, so the MIS weights can
    /// recompute it for any path.
    #[inline]
    pub fn split_count(&self, p: Vec3, n_max: u32) -> u32 {
        if n_max == 0 || self.area_light_share <= 0.0 {
            return 0;
        }
        let mut c = 0.0f32;
        for &(centre, r) in &self.specular_spheres {
            let d2 = (centre - p).length_squared();
            let q = r * r / d2;
            c += if q >= 1.0 {
                1.0
            } else {
                0.5 * q / (1.0 + (1.0 - q).sqrt())
            };
        }
        ((n_max as f32 * (self.area_light_share * c / SPLIT_COVERAGE).min(1.0)).round() as u32)
            .min(n_max)
    }

    /// Whether the ray from `o` along the unit direction `d` meets one of [`Scene::specular_spheres`]
    /// ahead of it. If not, its first hit has no delta lobe: a specular split's first segment
    /// (BDPT's [`crate::integrators::bdpt::SPECULAR_SPLITS`]) is then known to end its chain without
    /// tracing it. Conservative: each radius is padded by 10⁻⁴ of the sphere's size and distance, far
    /// beyond the test's rounding, so a ray that grazes a sphere counts as meeting it.
    #[inline]
    pub fn may_meet_specular(&self, o: Vec3, d: Vec3) -> bool {
        debug_assert!(
            (d.length_squared() - 1.0).abs() < 1e-3,
            "not a unit direction: {d}"
        );
        self.specular_spheres.iter().any(|&(c, r)| {
            let v = c - o;
            let v2 = v.length_squared();
            let pad = r + 1e-4 * (r + v2.sqrt());
            let pad2 = pad * pad;
            if v2 <= pad2 {
                return true;
            }
            let b = v.dot(d);
            b > 0.0 && (v - b * d).length_squared() <= pad2
        })
    }

    /// Recomputes [`Scene::specular_spheres`] from the shapes and their materials (after a material
    /// changed).
    pub fn refresh_specular_spheres(&mut self) {
        let spheres = self
            .spheres
            .iter()
            .zip(&self.sphere_shape)
            .map(|(s, &shape)| (shape, s.center, s.radius));
        let meshes = self.meshes.iter().zip(&self.mesh_shape).map(|(m, &shape)| {
            let mut b = Bounds3::EMPTY;
            for &p in &m.positions {
                b.include(p);
            }
            let (c, r) = b.bounding_sphere();
            (shape, c, r)
        });
        let (shapes, materials) = (&self.shapes, &self.materials);
        let all: Vec<(Vec3, f32)> = spheres
            .chain(meshes)
            .filter(|&(shape, _, _)| {
                materials[shapes[shape as usize].material as usize].has_delta_lobe()
            })
            .map(|(_, c, r)| (c, r))
            .collect();
        self.area_light_share = (0..self.lights.len())
            .filter(|&i| {
                let l = &self.lights[i];
                !l.is_infinite() && !l.is_delta_position() && !l.is_delta_direction()
            })
            .map(|i| self.light_sampler.pmf(i))
            .sum();
        // beyond a few, one sphere around them all: `split_count` stays cheap (it runs at camera vertices)
        self.specular_spheres = if all.len() > MAX_SPECULAR_SPHERES {
            let mut b = Bounds3::EMPTY;
            for &(c, r) in &all {
                b.include(c - Vec3::splat(r));
                b.include(c + Vec3::splat(r));
            }
            vec![b.bounding_sphere()]
        } else {
            all
        };
    }

    pub fn bounds(&self) -> Bounds3 {
        self.accel.bounds()
    }

    pub fn triangle_count(&self) -> usize {
        self.accel.triangle_count()
    }
}

/// The geometric normal of triangle `tri` of `m` (from the winding, flipped to agree with the vertex normals
/// if there are any) and its shading frame at barycentric coordinates `(b0, b1, b2)`: around the
/// interpolated vertex normal (the geometric one where that is zero or faces away), with its first axis
/// along ∂p/∂u where the mesh has uvs (pbrt-v4 §6.5.3), for anisotropy. Without vertex normals the frame
/// is the same all over the triangle ([`Scene::flat_frames`]).
pub fn triangle_shading(m: &Mesh, tri: usize, (b0, b1, b2): (f32, f32, f32)) -> (Vec3, Frame) {
    let idx = m.indices[tri];
    let [a, b, c] = m.triangle(tri);
    let mut ng = (b - a).cross(c - a).normalize();
    let mut ns = ng;
    if let Some(normals) = &m.normals {
        let (n0, n1, n2) = (
            normals[idx[0] as usize],
            normals[idx[1] as usize],
            normals[idx[2] as usize],
        );
        if ng.dot(n0 + n1 + n2) < 0.0 {
            ng = -ng;
        }
        let n = (b0 * n0 + b1 * n1 + b2 * n2).normalize_or_zero();
        // a zero or back-facing interpolated normal falls back to the geometric one
        ns = if n.dot(ng) > 0.0 { n } else { ng };
    }
    let dpdu = match &m.uvs {
        Some(uv) => {
            let (t0, t1, t2) = (
                uv[idx[0] as usize],
                uv[idx[1] as usize],
                uv[idx[2] as usize],
            );
            // ∂p/∂u from the triangle's uv parameterization (pbrt-v4 §6.5.3), for anisotropy
            let (d02, d12) = (t0 - t2, t1 - t2);
            let det = d02.x * d12.y - d02.y * d12.x;
            if det.abs() > 1e-12 {
                (d12.y * (a - c) - d02.y * (b - c)) / det
            } else {
                Vec3::ZERO
            }
        }
        None => Vec3::ZERO,
    };
    let frame = if dpdu == Vec3::ZERO {
        Frame::from_normal(ns)
    } else {
        Frame::from_normal_tangent(ns, dpdu)
    };
    (ng, frame)
}
