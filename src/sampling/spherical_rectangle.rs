//! Uniform sampling of the solid angle a planar rectangle subtends at a point: the area-preserving
//! parametrization of spherical rectangles of Ureña, Fajardo and King, "An Area-Preserving Parametrization
//! for Spherical Rectangles" (EGSR 2013), §3 (set-up, eqs. 1–4) and Algorithm 1 (sampling).
//!
//! The arithmetic is in double precision: the solid angle is a difference of angle sums near 2π and the
//! inversion divides small quantities, both of which lose most of single precision's digits for the small
//! and the grazing rectangles. Callers still fall back to area sampling where even that is fragile (see
//! [`SphericalRectangle::new`]).
use glam::{DVec3, Vec2, Vec3};
use std::f64::consts::PI;

/// Below this solid angle (sr) the rectangle is sampled by area instead: the spherical rectangle's angle
/// sums cancel to few digits there, and area sampling is already nearly uniform in solid angle. pbrt-v4
/// makes the same choice for its rectangular bilinear patches (`MinSphericalSampleArea`, 1e-4 there).
pub const MIN_SOLID_ANGLE: f64 = 1e-4;
/// Above this solid angle (sr; the hemisphere is 2π ≈ 6.283) the reference point lies nearly in the
/// rectangle's plane over the rectangle, where the inversion divides vanishing quantities; pbrt-v4 uses the
/// same bound for spherical triangles (`MaxSphericalSampleArea`).
pub const MAX_SOLID_ANGLE: f64 = 6.22;

/// A rectangle corner + s·ex + t·ey (s, t ∈ [0, 1], ex ⟂ ey) as its corner, unit edge directions and edge
/// lengths, in double precision: what [`SphericalRectangle::new`] needs, computed once per light.
#[derive(Clone, Copy, Debug)]
pub struct RectangleFrame {
    corner: DVec3,
    x: DVec3,
    y: DVec3,
    z: DVec3,
    len_x: f64,
    len_y: f64,
}

impl RectangleFrame {
    /// The frame of the rectangle `corner + s·ex + t·ey`; the edges must be non-zero and perpendicular.
    pub fn new(corner: Vec3, ex: Vec3, ey: Vec3) -> Self {
        let (ex, ey) = (ex.as_dvec3(), ey.as_dvec3());
        let (len_x, len_y) = (ex.length(), ey.length());
        let (x, y) = (ex / len_x, ey / len_y);
        RectangleFrame {
            corner: corner.as_dvec3(),
            x,
            y,
            z: x.cross(y).normalize(),
            len_x,
            len_y,
        }
    }
}

/// The rectangle of a [`RectangleFrame`] seen from a point `o`, in the local frame of Ureña et al. §3:
/// origin at `o`, axes x = ex/|ex|, y = ey/|ey| and z ⟂ both, oriented so that the rectangle lies at
/// z = z0 < 0, spanning [x0, x1] × [y0, y1].
#[derive(Clone, Copy, Debug)]
pub struct SphericalRectangle {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    z0: f64,
    /// z-components of the unit normals of the first and third edge planes (eq. 3's b0, b1).
    b0: f64,
    b1: f64,
    /// cos k and sin k, k = 2π − γ2 − γ3 the constant of eq. 4.
    cos_k: f64,
    sin_k: f64,
    /// The solid angle.
    solid_angle: f64,
}

/// A rotation by the angle atan2(s, c), as the unnormalized pair (c, s).
type Rotation = (f64, f64);

/// The product of two rotations: the angles add.
#[inline]
fn rotate((c1, s1): Rotation, (c2, s2): Rotation) -> Rotation {
    (c1 * c2 - s1 * s2, s1 * c2 + c1 * s2)
}

/// The rectangle's extent in the local frame of [`SphericalRectangle`], seen from a point.
struct Corners {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    z0: f64,
}

impl Corners {
    #[inline]
    fn new(rect: &RectangleFrame, o: Vec3) -> Self {
        let d = rect.corner - o.as_dvec3();
        let (x0, y0) = (d.dot(rect.x), d.dot(rect.y));
        // the sign of z does not matter: the rectangle is put at negative z
        let z0 = -d.dot(rect.z).abs();
        Corners {
            x0,
            x1: x0 + rect.len_x,
            y0,
            y1: y0 + rect.len_y,
            z0,
        }
    }

    /// The solid angle Ω (eq. 1: Ω = γ0 + γ1 + γ2 + γ3 − 2π) if it lies in [`MIN_SOLID_ANGLE`],
    /// [`MAX_SOLID_ANGLE`], with the rotation by γ2 + γ3 (unnormalized) that the sampling's constant k
    /// needs.
    ///
    /// The edge planes through o (eq. 2) have the normals n0 ∝ (0, z0, −y0), n1 ∝ (−z0, 0, x1),
    /// n2 ∝ (0, −z0, y1), n3 ∝ (z0, 0, −x0), and the interior angle γ between consecutive ones (eq. 3)
    /// has cos γ = −n_a · n_b and sin γ = |n_a × n_b|. With these normals both take a closed form: at the
    /// corner (x_i, y_j), cos γ ∝ ±x_i y_j and sin γ ∝ |z0| r_ij, r_ij the corner's distance from o (the
    /// common factor |n_a||n_b| cancels in atan2). The four angles are added as a product of rotations
    /// and Ω taken by one atan2: the sum lies in (2π, 4π), so its angle modulo 2π, in [0, 2π), is Ω. Four
    /// square roots and one atan2 instead of four normalizations and four acos, with no loss of precision
    /// near γ = 0 or π. (In the plane of the rectangle, z0 = 0, every sine vanishes and the product of
    /// the cosines is a square: Ω = 0, declined.)
    #[inline]
    fn solid_angle(&self) -> Option<(Rotation, f64)> {
        let Corners { x0, x1, y0, y1, z0 } = *self;
        let h = -z0;
        let z2 = z0 * z0;
        let r = |x: f64, y: f64| (x * x + y * y + z2).sqrt();
        let r01 = rotate((x1 * y0, h * r(x1, y0)), (-x1 * y1, h * r(x1, y1)));
        let r23 = rotate((x0 * y1, h * r(x0, y1)), (-x0 * y0, h * r(x0, y0)));
        let (c, s) = rotate(r01, r23);
        let g = s.atan2(c);
        let solid_angle = if g < 0.0 { g + 2.0 * PI } else { g };
        (MIN_SOLID_ANGLE..=MAX_SOLID_ANGLE)
            .contains(&solid_angle)
            .then_some((r23, solid_angle))
    }
}

impl SphericalRectangle {
    /// Sets up the spherical rectangle of `rect` seen from `o`. None when its solid angle is outside
    /// [`MIN_SOLID_ANGLE`], [`MAX_SOLID_ANGLE`] (so that callers fall back to area sampling: far, tiny or
    /// edge-on rectangles, and points nearly in the rectangle's plane, where the solid angle tends to 0
    /// beside the rectangle and to 2π over it) or not finite.
    #[inline]
    pub fn new(rect: &RectangleFrame, o: Vec3) -> Option<Self> {
        let c = Corners::new(rect, o);
        let (r23, solid_angle) = c.solid_angle()?;
        // k = 2π − (γ2 + γ3): its cosine and sine are those of the rotation r23, the second negated
        let inv = 1.0 / (r23.0 * r23.0 + r23.1 * r23.1).sqrt();
        let z2 = c.z0 * c.z0;
        Some(SphericalRectangle {
            x0: c.x0,
            x1: c.x1,
            y0: c.y0,
            y1: c.y1,
            z0: c.z0,
            b0: -c.y0 / (z2 + c.y0 * c.y0).sqrt(),
            b1: c.y1 / (z2 + c.y1 * c.y1).sqrt(),
            cos_k: r23.0 * inv,
            sin_k: -r23.1 * inv,
            solid_angle,
        })
    }

    /// The solid angle of `rect` seen from `o`, where [`Self::new`] would accept it (the same value as
    /// its [`Self::solid_angle`], bit for bit), without the rest of the set-up: for densities.
    #[inline]
    pub fn solid_angle_of(rect: &RectangleFrame, o: Vec3) -> Option<f64> {
        Corners::new(rect, o).solid_angle().map(|(_, omega)| omega)
    }

    /// The solid angle (sr): the density of [`Self::sample`] is its inverse.
    #[inline]
    pub fn solid_angle(&self) -> f64 {
        self.solid_angle
    }

    /// Ureña et al., Algorithm 1: maps `u` ∈ [0, 1)² to a point of the rectangle, uniformly distributed in
    /// the solid angle seen from the reference point. Returns the point's distances from the corner along
    /// the two edges, in [0, |ex|] × [0, |ey|] (the point is corner + a·ex/|ex| + b·ey/|ey|: no division).
    #[inline]
    pub fn sample(&self, u: Vec2) -> Vec2 {
        let (u, v) = (u.x as f64, u.y as f64);
        // the sub-rectangle [x0, xu] × [y0, y1] has solid angle u·Ω: eq. 4 solved for its edge's angle
        // au = u·Ω + k, whose sine and cosine follow from those of u·Ω by the angle-addition formulas
        let (su, cu) = (u * self.solid_angle).sin_cos();
        let s = su * self.cos_k + cu * self.sin_k;
        let c = cu * self.cos_k - su * self.sin_k;
        // cos γ_u of the paper, written without the division by sin(au) (so au = π gives no 0 · ∞):
        // fu = (cos au · b0 − b1) / sin au, cu = sign(fu) / sqrt(fu² + b0²)
        let num = c * self.b0 - self.b1;
        let den = (num * num + self.b0 * self.b0 * s * s).sqrt();
        let cu = if den > 0.0 {
            (if num > 0.0 { 1.0 } else { -1.0 } * s / den).clamp(-1.0, 1.0)
        } else {
            0.0
        };
        let xu = if cu * cu < 1.0 {
            (-(cu * self.z0) / (1.0 - cu * cu).sqrt()).clamp(self.x0, self.x1)
        } else if cu > 0.0 {
            self.x0
        } else {
            self.x1
        };
        // then y uniformly in the projected height h = y / sqrt(d² + y²) along the segment at xu
        let d2 = xu * xu + self.z0 * self.z0;
        let h0 = self.y0 / (d2 + self.y0 * self.y0).sqrt();
        let h1 = self.y1 / (d2 + self.y1 * self.y1).sqrt();
        let hv = h0 + v * (h1 - h0);
        let hv2 = hv * hv;
        let yv = if hv2 < 1.0 - 1e-12 {
            (hv * d2.sqrt() / (1.0 - hv2).sqrt()).clamp(self.y0, self.y1)
        } else {
            self.y1
        };
        Vec2::new((xu - self.x0) as f32, (yv - self.y0) as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The solid angle of a rectangle seen from a point on the normal through one of its corners, at
    /// height h, with sides a and b: Ω = atan(ab / (h sqrt(a² + b² + h²))) (the classical closed form).
    fn corner_solid_angle(a: f64, b: f64, h: f64) -> f64 {
        (a * b / (h * (a * a + b * b + h * h).sqrt())).atan()
    }

    #[test]
    fn solid_angle_matches_the_closed_form() {
        for (a, b, h) in [
            (1.0, 1.0, 1.0),
            (0.5, 2.0, 0.3),
            (3.0, 0.2, 4.0),
            (1.0, 1.0, 0.05),
        ] {
            let rect = RectangleFrame::new(
                Vec3::ZERO,
                Vec3::new(a as f32, 0.0, 0.0),
                Vec3::new(0.0, b as f32, 0.0),
            );
            let sr = SphericalRectangle::new(&rect, Vec3::new(0.0, 0.0, h as f32)).unwrap();
            let want = corner_solid_angle(a, b, h);
            assert!(
                (sr.solid_angle() - want).abs() < 1e-6 * want,
                "{a} × {b} at {h}: {} vs {want}",
                sr.solid_angle()
            );
        }
    }

    #[test]
    fn falls_back_in_the_plane_and_far_away() {
        let rect = RectangleFrame::new(Vec3::ZERO, Vec3::X, Vec3::Y);
        // in the plane beside the rectangle (Ω = 0), over it (Ω → 2π), and far away (Ω ≈ 1e-6)
        assert!(SphericalRectangle::new(&rect, Vec3::new(2.0, 0.5, 0.0)).is_none());
        assert!(SphericalRectangle::new(&rect, Vec3::new(0.5, 0.5, 1e-4)).is_none());
        assert!(SphericalRectangle::new(&rect, Vec3::new(0.0, 0.0, 1000.0)).is_none());
        assert!(SphericalRectangle::new(&rect, Vec3::new(0.5, 0.5, 1.0)).is_some());
    }

    #[test]
    fn the_corners_of_the_unit_square_map_to_the_corners() {
        // u = (0, ·) is the edge x = x0 and u = (1, ·) the edge x = x1; v = 0 / 1 are y0 / y1
        let rect = RectangleFrame::new(
            Vec3::new(-0.3, -0.2, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 0.7, 0.0),
        );
        let sr = SphericalRectangle::new(&rect, Vec3::new(0.1, 0.4, 0.8)).unwrap();
        for (u, want) in [
            (Vec2::new(0.0, 0.0), Vec2::new(0.0, 0.0)),
            (Vec2::new(1.0, 0.0), Vec2::new(1.0, 0.0)),
            (Vec2::new(0.0, 1.0), Vec2::new(0.0, 0.7)),
            (Vec2::new(1.0, 1.0), Vec2::new(1.0, 0.7)),
        ] {
            let st = sr.sample(u);
            assert!((st - want).length() < 1e-5, "{u} ↦ {st}, expected {want}");
        }
    }
}
