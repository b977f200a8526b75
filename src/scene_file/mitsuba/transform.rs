//! Mitsuba's transform operations (Mitsuba 3 documentation, "Transformations"; `Transform4f` in
//! `include/mitsuba/core/transform.h`), in double precision. Inside `<transform>` each operation is applied
//! after the ones before it: M = op_n · … · op_1.
use glam::{DMat3, DMat4, DVec3, DVec4};

pub fn translate(v: DVec3) -> DMat4 {
    DMat4::from_translation(v)
}

pub fn scale(v: DVec3) -> DMat4 {
    DMat4::from_scale(v)
}

/// Right-handed rotation by `angle_deg` degrees about `axis` (any length but zero); `None` for a zero axis.
pub fn rotate(axis: DVec3, angle_deg: f64) -> Option<DMat4> {
    if axis == DVec3::ZERO {
        return None;
    }
    Some(DMat4::from_axis_angle(
        axis.normalize(),
        angle_deg.to_radians(),
    ))
}

/// 16 numbers (a 4×4 matrix) or 9 (its linear 3×3 part), row-major.
pub fn matrix_row_major(v: &[f64]) -> DMat4 {
    let n = if v.len() == 16 { 4 } else { 3 };
    let mut m = DMat4::IDENTITY;
    for i in 0..n {
        for j in 0..n {
            // glam is column-major: column j, row i
            m.col_mut(j)[i] = v[i * n + j];
        }
    }
    m
}

/// Mitsuba's `look_at`: the camera (or emitter) frame with +z toward `target`, +y along the part of `up`
/// perpendicular to it and +x = up × z (the image's left for a sensor), placed at `origin`. A zero `up`
/// is replaced by some perpendicular vector (as Mitsuba does). `None` if the frame is degenerate.
pub fn look_at(origin: DVec3, target: DVec3, up: DVec3) -> Option<DMat4> {
    let dir = (target - origin).normalize_or_zero();
    if dir == DVec3::ZERO {
        return None;
    }
    let up = if up == DVec3::ZERO {
        dir.any_orthonormal_vector()
    } else {
        up
    };
    let left = up.cross(dir).normalize_or_zero();
    if left == DVec3::ZERO || !left.is_finite() {
        return None;
    }
    let new_up = dir.cross(left);
    Some(DMat4::from_cols(
        left.extend(0.0),
        new_up.extend(0.0),
        dir.extend(0.0),
        DVec4::new(origin.x, origin.y, origin.z, 1.0),
    ))
}

/// True if the linear part has no scale or shear (an orthogonal matrix, possibly mirrored).
pub fn is_rigid(m: &DMat4, tol: f64) -> bool {
    let l = DMat3::from_mat4(*m);
    let d = l.transpose() * l - DMat3::IDENTITY;
    d.to_cols_array().iter().all(|x| x.abs() < tol)
}
