use glam::{Mat3, Mat4, Vec3};

/// An affine transform with its inverse transpose for normals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    pub m: Mat4,
    normal: Mat3,
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    pub const IDENTITY: Transform = Transform {
        m: Mat4::IDENTITY,
        normal: Mat3::IDENTITY,
    };

    /// Wraps a matrix; `None` if it is singular or not finite.
    pub fn new(m: Mat4) -> Option<Self> {
        let det = m.determinant();
        if !det.is_finite() || det.abs() < 1e-20 || !m.is_finite() {
            return None;
        }
        let normal = Mat3::from_mat4(m).inverse().transpose();
        Some(Transform { m, normal })
    }

    /// `self` applied after `first`.
    pub fn after(&self, first: &Transform) -> Option<Transform> {
        Transform::new(self.m * first.m)
    }

    #[inline]
    pub fn point(&self, p: Vec3) -> Vec3 {
        self.m.transform_point3(p)
    }

    #[inline]
    pub fn vector(&self, v: Vec3) -> Vec3 {
        self.m.transform_vector3(v)
    }

    /// Transforms a normal by the inverse transpose and renormalizes it.
    #[inline]
    pub fn normal(&self, n: Vec3) -> Vec3 {
        (self.normal * n).normalize_or_zero()
    }

    /// True if the transform flips handedness (negative determinant): triangle winding must then be reversed.
    pub fn flips_handedness(&self) -> bool {
        self.m.determinant() < 0.0
    }
}
