//! Shapes, their intersection, the BVH over all of them, and the record of a ray hit.

mod accel;
mod interaction;
mod mesh;
mod sphere;
mod wide;

pub use accel::{Accel, Hit, PrimitiveRef};
pub use interaction::SurfaceInteraction;
pub use mesh::{
    intersect_triangle, intersect_triangle_watertight, Mesh, TriangleData, WatertightRay,
};
pub use sphere::Sphere;
pub use wide::Kernel;

/// The largest coordinate magnitude a scene may use (after transforms), in scene units. Single precision
/// overflows near 3.4e38: a triangle's squared area, |e1 × e2|², grows as the fourth power of its edges and
/// overflows for edges near 4e9 (its area and normal, and the degenerate-triangle test, become infinite or
/// NaN); the watertight triangle test's scaled distance T = U·Az + V·Bz + W·Cz grows as the third power; the BVH's slab tests multiply offsets
/// up to 2e9 by inverse directions clamped at 1e20 (`wide::MAX_INV_DIR`), 2e29. A bound of 1e9 (edges of at most 2e9, squared areas below 1.6e37) leaves a margin for each; at 1e9
/// adjacent floats are already 64 units apart.
pub const MAX_COORDINATE: f32 = 1e9;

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
