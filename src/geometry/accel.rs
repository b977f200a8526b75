//! All scene geometry in one acceleration structure: triangles in an obvhs compressed-wide BVH (CWBVH),
//! analytic spheres in a BVH2 over their bounds. Primitive slots are reordered once into the BVH's
//! `primitive_indices` order so the traversal closure indexes triangle data directly.
use super::{intersect_triangle, Bounds3, Mesh, Sphere, TriangleData};
use crate::math::Ray;
use glam::{Vec3, Vec3A};
use obvhs::{
    aabb::Aabb, bvh2::Bvh2, cwbvh::CwBvh, ray::Ray as BvhRay, ray::RayHit, triangle::Triangle,
    BvhBuildParams,
};
use std::time::Duration;

/// Which primitive a ray hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PrimitiveRef {
    Triangle { mesh: u32, tri: u32 },
    Sphere(u32),
}

/// The closest hit along a ray: distance and barycentrics (b1, b2) for triangles.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub t: f32,
    pub prim: PrimitiveRef,
    pub b1: f32,
    pub b2: f32,
}

pub struct Accel {
    tris: Vec<TriangleData>,
    tri_ref: Vec<(u32, u32)>,
    bvh: Option<CwBvh>,
    spheres: Vec<Sphere>,
    sphere_ids: Vec<u32>,
    sphere_bvh: Option<Bvh2>,
    bounds: Bounds3,
}

/// Below this many spheres a linear loop beats a tree.
const SPHERE_BVH_THRESHOLD: usize = 8;

/// obvhs's compressed-wide-BVH node test clamps a ray's entry distance to an absolute 1e-4 (`EPSILON` in
/// `cwbvh/node.rs`; `ray.tmin` is ignored), so it skips every node a ray leaves within 1e-4 of its origin and
/// loses the hits there, whatever the scale of the scene. The triangle BVH is therefore built and traversed
/// in coordinates scaled by 2²⁰, where that clamp is 1e-10 of scene units. Scaling by a power of two is
/// exact, and the node tests are scale invariant, so traversal is otherwise unchanged: the callbacks
/// intersect the unscaled triangles and convert t exactly, so every t matches `intersect_triangle` bit for bit.
const CWBVH_SCALE: f32 = 1_048_576.0;

/// The direction handed to the CWBVH traversal, with negative zeros made positive: obvhs picks each axis's
/// near box plane by `d < 0` (false for −0) but inverts the component with `signum` (−1 for −0), so a ray
/// with a −0 component, e.g. `-Vec3::Z`, found every box behind it and hit nothing. Adding +0 maps −0 to +0
/// and leaves every other value unchanged.
#[inline]
fn cwbvh_dir(d: Vec3) -> Vec3 {
    d + Vec3::ZERO
}

impl Accel {
    pub fn new(meshes: &[Mesh], spheres: &[Sphere]) -> Self {
        let mut tris = Vec::new();
        let mut tri_ref = Vec::new();
        let mut bvh_tris = Vec::new();
        let mut bounds = Bounds3::EMPTY;
        for (mi, m) in meshes.iter().enumerate() {
            for (ti, _) in m.indices.iter().enumerate() {
                let [a, b, c] = m.triangle(ti);
                bounds.include(a);
                bounds.include(b);
                bounds.include(c);
                tris.push(TriangleData {
                    v0: a,
                    e1: b - a,
                    e2: c - a,
                });
                tri_ref.push((mi as u32, ti as u32));
                bvh_tris.push(Triangle {
                    v0: (a * CWBVH_SCALE).into(),
                    v1: (b * CWBVH_SCALE).into(),
                    v2: (c * CWBVH_SCALE).into(),
                });
            }
        }
        let mut build_time = Duration::ZERO;
        let bvh = if bvh_tris.is_empty() {
            None
        } else {
            let mut params = BvhBuildParams::medium_build();
            params.pre_split = false; // keep primitive_indices a permutation of our triangles
            let bvh =
                obvhs::cwbvh::builder::build_cwbvh_from_tris(&bvh_tris, params, &mut build_time);
            // reorder to slot order
            let order = &bvh.primitive_indices;
            tris = order.iter().map(|&i| tris[i as usize]).collect();
            tri_ref = order.iter().map(|&i| tri_ref[i as usize]).collect();
            Some(bvh)
        };
        for s in spheres {
            bounds.include(s.center - Vec3::splat(s.radius));
            bounds.include(s.center + Vec3::splat(s.radius));
        }
        let (spheres_sorted, sphere_ids, sphere_bvh) = if spheres.len() >= SPHERE_BVH_THRESHOLD {
            let aabbs: Vec<Aabb> = spheres
                .iter()
                .map(|s| Aabb {
                    min: Vec3A::from(s.center - Vec3::splat(s.radius)),
                    max: Vec3A::from(s.center + Vec3::splat(s.radius)),
                })
                .collect();
            let b = obvhs::bvh2::builder::build_bvh2(
                &aabbs,
                BvhBuildParams::medium_build(),
                &mut build_time,
            );
            let ids: Vec<u32> = b.primitive_indices.clone();
            (
                ids.iter().map(|&i| spheres[i as usize]).collect(),
                ids,
                Some(b),
            )
        } else {
            (spheres.to_vec(), (0..spheres.len() as u32).collect(), None)
        };
        Accel {
            tris,
            tri_ref,
            bvh,
            spheres: spheres_sorted,
            sphere_ids,
            sphere_bvh,
            bounds,
        }
    }

    pub fn bounds(&self) -> Bounds3 {
        self.bounds
    }

    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    /// The nearest intersection with t in (0, ray.t_max).
    #[inline]
    pub fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut t_max = ray.t_max;
        if let Some(bvh) = &self.bvh {
            let k = CWBVH_SCALE;
            let bray = BvhRay::new((ray.o * k).into(), cwbvh_dir(ray.d).into(), 0.0, t_max * k);
            let mut hit = RayHit::none();
            let tris = &self.tris;
            let mut bb = (0.0f32, 0.0f32);
            let mut slot = u32::MAX;
            bvh.ray_traverse(bray, &mut hit, |r, id| {
                match intersect_triangle(&tris[id], ray.o, ray.d, r.tmax / k) {
                    Some((t, b1, b2)) => {
                        bb = (b1, b2);
                        slot = id as u32;
                        t * k
                    }
                    None => f32::INFINITY,
                }
            });
            if slot != u32::MAX && hit.t / k < t_max {
                // `bb` belongs to the last accepted hit, which is the closest: the closure only accepts t < tmax.
                let (mesh, tri) = self.tri_ref[hit.primitive_id as usize];
                debug_assert_eq!(hit.primitive_id, slot);
                t_max = hit.t / k;
                best = Some(Hit {
                    t: t_max,
                    prim: PrimitiveRef::Triangle { mesh, tri },
                    b1: bb.0,
                    b2: bb.1,
                });
            }
        }
        if let Some(b) = &self.sphere_bvh {
            let bray = BvhRay::new(ray.o.into(), ray.d.into(), 0.0, t_max);
            let mut hit = RayHit::none();
            let sp = &self.spheres;
            b.ray_traverse(bray, &mut hit, |r, id| {
                sp[id]
                    .intersect(ray.o, ray.d, r.tmax)
                    .unwrap_or(f32::INFINITY)
            });
            if hit.t < t_max {
                best = Some(Hit {
                    t: hit.t,
                    prim: PrimitiveRef::Sphere(self.sphere_ids[hit.primitive_id as usize]),
                    b1: 0.0,
                    b2: 0.0,
                });
            }
        } else {
            for (i, s) in self.spheres.iter().enumerate() {
                if let Some(t) = s.intersect(ray.o, ray.d, t_max) {
                    t_max = t;
                    best = Some(Hit {
                        t,
                        prim: PrimitiveRef::Sphere(self.sphere_ids[i]),
                        b1: 0.0,
                        b2: 0.0,
                    });
                }
            }
        }
        best
    }

    /// True if anything lies along the ray with t in (0, ray.t_max): the shadow-ray query, which stops at the
    /// first hit found.
    #[inline]
    pub fn any_hit(&self, ray: &Ray) -> bool {
        for s in self.spheres.iter().take(if self.sphere_bvh.is_some() {
            0
        } else {
            usize::MAX
        }) {
            if s.intersect(ray.o, ray.d, ray.t_max).is_some() {
                return true;
            }
        }
        if let Some(b) = &self.sphere_bvh {
            let bray = BvhRay::new(ray.o.into(), ray.d.into(), 0.0, ray.t_max);
            let sp = &self.spheres;
            if !b.ray_traverse_miss(bray, |r, id| {
                sp[id]
                    .intersect(ray.o, ray.d, r.tmax)
                    .unwrap_or(f32::INFINITY)
            }) {
                return true;
            }
        }
        if let Some(bvh) = &self.bvh {
            let k = CWBVH_SCALE;
            let bray = BvhRay::new(
                (ray.o * k).into(),
                cwbvh_dir(ray.d).into(),
                0.0,
                ray.t_max * k,
            );
            let tris = &self.tris;
            return !bvh.ray_traverse_miss(bray, |r, id| {
                intersect_triangle(&tris[id], ray.o, ray.d, r.tmax / k)
                    .map_or(f32::INFINITY, |h| h.0 * k)
            });
        }
        false
    }
}
