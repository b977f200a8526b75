//! All scene geometry in one acceleration structure: triangles in veach's wide BVH ([`super::wide`]: built by
//! obvhs as a binary tree, collapsed into nodes of float boxes), analytic spheres in an obvhs BVH2 over their
//! bounds. Triangles are reordered once into the leaves' slot order so a leaf is a contiguous range of them.
use super::wide::{self, BaselineTest, Kernel, NodeTest, StackEntry, TraversalRay, WideBvh};
use super::{Bounds3, Mesh, Sphere, TriangleData};
use crate::math::Ray;
use glam::{Vec3, Vec3A};
use obvhs::{
    aabb::Aabb, bvh2::Bvh2, ray::Ray as BvhRay, ray::RayHit, triangle::Triangle, BvhBuildParams,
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
    bvh: Option<WideBvh>,
    /// The node test the triangle BVH's traversal uses (available on this CPU: checked when built).
    kernel: Kernel,
    spheres: Vec<Sphere>,
    sphere_ids: Vec<u32>,
    sphere_bvh: Option<Bvh2>,
    bounds: Bounds3,
}

/// Below this many spheres a linear loop beats a tree.
const SPHERE_BVH_THRESHOLD: usize = 8;

impl Accel {
    /// Most triangles (all meshes together) one structure holds; [`Accel::new`] panics beyond it, so scene
    /// loading checks it first ([`crate::scene::SceneBuilder::build`]).
    pub const MAX_TRIANGLES: usize = wide::MAX_TRIANGLES;

    /// The structure over `meshes` and `spheres`, traversed with the fastest kernel this CPU has
    /// ([`Kernel::best`]).
    pub fn new(meshes: &[Mesh], spheres: &[Sphere]) -> Self {
        Self::with_kernel(meshes, spheres, Kernel::best())
    }

    /// The structure over `meshes` and `spheres`, traversed with `kernel` (for tests and benchmarks that
    /// compare kernels). Panics if this CPU cannot run `kernel` ([`Kernel::is_available`]).
    pub fn with_kernel(meshes: &[Mesh], spheres: &[Sphere], kernel: Kernel) -> Self {
        assert!(
            kernel.is_available(),
            "BVH kernel {kernel:?} needs CPU features this machine lacks"
        );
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
                    v1: b,
                    v2: c,
                });
                tri_ref.push((mi as u32, ti as u32));
                bvh_tris.push(Triangle {
                    v0: a.into(),
                    v1: b.into(),
                    v2: c.into(),
                });
            }
        }
        let mut build_time = Duration::ZERO;
        let bvh = if bvh_tris.is_empty() {
            None
        } else {
            let bvh = wide::build(&bvh_tris);
            // reorder to slot order
            let order = &bvh.order;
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
            kernel,
            spheres: spheres_sorted,
            sphere_ids,
            sphere_bvh,
            bounds,
        }
    }

    /// A traversal stack deep enough for the triangle BVH `bvh`: `local` (on the caller's stack, left
    /// uninitialised) unless the tree needs more than [`wide::STACK_SIZE`] entries, then `heap`, allocated
    /// here. (Not a closure taking the stack: the traversal must be compiled inside the AVX2 functions to
    /// inline their node test.)
    #[inline(always)]
    fn stack<'a>(
        bvh: &WideBvh,
        local: &'a mut [StackEntry; wide::STACK_SIZE],
        heap: &'a mut Vec<StackEntry>,
    ) -> &'a mut [StackEntry] {
        if bvh.stack_size <= wide::STACK_SIZE {
            local
        } else {
            *heap = vec![StackEntry::uninit(); bvh.stack_size];
            heap
        }
    }

    pub fn bounds(&self) -> Bounds3 {
        self.bounds
    }

    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    /// The kernel the traversal uses.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// The nearest intersection with t in (0, ray.t_max).
    #[inline]
    pub fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        #[cfg(target_arch = "x86_64")]
        if self.kernel == Kernel::Avx2 {
            // SAFETY: `kernel` is `Avx2` only if the CPU has its features (checked in `with_kernel`).
            return unsafe { self.closest_hit_avx2(ray) };
        }
        self.closest_hit_with(BaselineTest, ray)
    }

    /// [`Self::closest_hit`] compiled for AVX2 CPUs, with the AVX2 node test.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
    fn closest_hit_avx2(&self, ray: &Ray) -> Option<Hit> {
        self.closest_hit_with(wide::Avx2Test::new(), ray)
    }

    /// [`Self::any_hit`] compiled for AVX2 CPUs, with the AVX2 node test.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
    fn any_hit_avx2(&self, ray: &Ray) -> bool {
        self.any_hit_with(wide::Avx2Test::new(), ray)
    }

    #[inline(always)]
    fn closest_hit_with<K: NodeTest>(&self, kernel: K, ray: &Ray) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut t_max = ray.t_max;
        if let Some(bvh) = &self.bvh {
            let r = TraversalRay::new(ray.o, ray.d);
            let tris = &self.tris;
            // The last hit accepted is the closest: the traversal passes the shortened t_max on.
            let mut found = None;
            let (mut local, mut heap) = ([StackEntry::uninit(); wide::STACK_SIZE], Vec::new());
            let stack = Self::stack(bvh, &mut local, &mut heap);
            wide::closest(kernel, bvh, &r, t_max, stack, |first, count, t_max| {
                wide::closest_in_leaf(tris, &r.tri, first, count, t_max, &mut found)
            });
            if let Some((slot, t, b1, b2)) = found {
                let (mesh, tri) = self.tri_ref[slot as usize];
                t_max = t;
                best = Some(Hit {
                    t,
                    prim: PrimitiveRef::Triangle { mesh, tri },
                    b1,
                    b2,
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
        #[cfg(target_arch = "x86_64")]
        if self.kernel == Kernel::Avx2 {
            // SAFETY: as in `closest_hit`.
            return unsafe { self.any_hit_avx2(ray) };
        }
        self.any_hit_with(BaselineTest, ray)
    }

    #[inline(always)]
    fn any_hit_with<K: NodeTest>(&self, kernel: K, ray: &Ray) -> bool {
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
            let r = TraversalRay::new(ray.o, ray.d);
            let tris = &self.tris;
            let (mut local, mut heap) = ([StackEntry::uninit(); wide::STACK_SIZE], Vec::new());
            let stack = Self::stack(bvh, &mut local, &mut heap);
            return wide::any(kernel, bvh, &r, ray.t_max, stack, |first, count, t_max| {
                wide::any_in_leaf(tris, &r.tri, first, count, t_max)
            });
        }
        false
    }
}
