//! Linear algebra helpers on top of glam: orthonormal frames, rays, affine transforms.

mod frame;
mod ray;
mod transform;

pub use frame::Frame;
pub use ray::{offset_ray_origin, Ray};
pub use transform::Transform;

/// Colours are linear RGB triples.
pub type Rgb = glam::Vec3;

/// Rec. 709 luminance of a linear RGB colour.
#[inline]
pub fn luminance(c: Rgb) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// True if every component is finite.
#[inline]
pub fn is_finite3(v: glam::Vec3) -> bool {
    v.x.is_finite() && v.y.is_finite() && v.z.is_finite()
}
