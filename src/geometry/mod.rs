//! Shapes, their intersection, the BVH over all of them, and the record of a ray hit.

mod accel;
mod cwbvh;
mod interaction;
mod mesh;
mod sphere;

pub use accel::{Accel, Hit, PrimitiveRef};
pub use interaction::SurfaceInteraction;
pub use mesh::{intersect_triangle, Mesh, TriangleData};
pub use sphere::Sphere;

/// Axis-aligned bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds3 {
    pub min: glam::Vec3,
    pub max: glam::Vec3,
}

impl Bounds3 {
    pub const EMPTY: Bounds3 = Bounds3 {
        min: glam::Vec3::splat(f32::INFINITY),
        max: glam::Vec3::splat(f32::NEG_INFINITY),
    };

    pub fn include(&mut self, p: glam::Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    pub fn union(&self, o: &Bounds3) -> Bounds3 {
        Bounds3 {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x
    }

    /// Centre and radius of a sphere enclosing the bounds.
    pub fn bounding_sphere(&self) -> (glam::Vec3, f32) {
        if self.is_empty() {
            return (glam::Vec3::ZERO, 0.0);
        }
        let c = 0.5 * (self.min + self.max);
        (c, (self.max - c).length())
    }
}
