//! Pieces both scene formats (JSON, Mitsuba XML) build scenes with.
use crate::geometry::Sphere;
use crate::math::Transform;
use glam::Vec3;

/// The sphere `xf(center + radius · S²)`, if `xf` is a similarity (rotation, uniform scale, translation,
/// possibly mirrored): its centre is transformed and its radius multiplied by the scale.
pub fn transformed_sphere(
    xf: &Transform,
    center: Vec3,
    radius: f32,
    flip: bool,
) -> Result<Sphere, &'static str> {
    let c = xf.point(center);
    let (ex, ey, ez) = (xf.vector(Vec3::X), xf.vector(Vec3::Y), xf.vector(Vec3::Z));
    let (sx, sy, sz) = (ex.length(), ey.length(), ez.length());
    // all three image axes mutually perpendicular (no shear)
    let ortho = ex.dot(ey).abs() < 1e-4 * sx * sy
        && ex.dot(ez).abs() < 1e-4 * sx * sz
        && ey.dot(ez).abs() < 1e-4 * sy * sz;
    if (sx - sy).abs() > 1e-4 * sx || (sx - sz).abs() > 1e-4 * sx || !ortho {
        return Err(
            "a sphere's transform must be a similarity (rotation, uniform scale, translation)",
        );
    }
    Ok(Sphere {
        center: c,
        radius: radius * sx,
        flip,
    })
}
