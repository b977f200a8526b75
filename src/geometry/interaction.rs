use crate::math::Frame;
use glam::{Vec2, Vec3};

/// Where a ray met a surface: the point, its geometric normal `ng` (oriented by the shape: winding for
/// triangles, outward for spheres, or flipped to agree with interpolated shading normals), the shading frame
/// (z = shading normal), surface coordinates and what sits there.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceInteraction {
    pub p: Vec3,
    pub ng: Vec3,
    pub shading: Frame,
    /// Surface coordinates: interpolated from a mesh's uvs (else the barycentric (b1, b2)); on a sphere
    /// its spherical coordinates ([`crate::geometry::Sphere::uv`]) where the material reads them
    /// ([`crate::material::Material::reads_uv`]), else zero.
    pub uv: Vec2,
    /// Index of the shape hit (its material, emission, …).
    pub shape: u32,
    /// Index of the area light at this point, if the shape emits.
    pub light: Option<u32>,
    /// Distance along the ray that found it.
    pub t: f32,
}

impl SurfaceInteraction {
    /// The origin of a ray leaving this point in direction `d`: offset off the surface on `d`'s side.
    #[inline]
    pub fn spawn_origin(&self, d: Vec3) -> Vec3 {
        let n = if d.dot(self.ng) >= 0.0 {
            self.ng
        } else {
            -self.ng
        };
        crate::math::offset_ray_origin(self.p, n)
    }
}
