use super::{area_pdf_li, AreaEmission, LeSample, LiSample};
use crate::math::Rgb;
use crate::sampling::area_to_solid_angle;
use crate::sampling::spherical_rectangle::{RectangleFrame, SphericalRectangle};
use glam::{Vec2, Vec3};

/// Relative tolerance of [`RectangleLight::from_triangle_pair`]: how far from a parallelogram, and from
/// perpendicular edges, two triangles may be and still be one rectangle (transforms and file round trips
/// move a vertex by a few 1e-7 of the shape's size).
const RECTANGLE_TOLERANCE: f32 = 1e-5;

/// Where the light's solid angle cannot reach this (steradians, bounded by A / d² with d the distance to
/// its nearest point) it is sampled by area. Area sampling's solid-angle density is proportional to r²/|cos θ| over the light; when the light
/// subtends a small angle this factor varies little across it, so uniform solid-angle sampling removes
/// little variance but costs its set-up. Measured on cornell-caustic (a 0.5 m light 1–2 m from what it
/// lights, Ω ≈ 0.06–0.25 sr): solid-angle sampling everywhere gave relMSE × 0.998 at equal samples for
/// +16–30 % time per sample (benches/README.md); with this bound the scene pays almost nothing, while a
/// large light close by (Ω of a steradian or more, where the variance drops 50-fold, tests/rect_light.rs)
/// keeps solid-angle sampling.
pub const SOLID_ANGLE_SAMPLING_MIN: f32 = 0.3;

/// One emitting rectangle corner + s·ex + t·ey, s, t ∈ [0, 1], with perpendicular edges ex ⟂ ey: the light
/// of an emitting quad (two triangles in the BVH). Seen from a reference point it is sampled uniformly in
/// the solid angle it subtends (Ureña, Fajardo and King 2013, [`SphericalRectangle`]), and by area where
/// that gains little (below [`SOLID_ANGLE_SAMPLING_MIN`]) or is fragile (near 2π: from nearly in its plane).
/// Emitted rays start uniformly by area, like a triangle light's. Build it with [`RectangleLight::new`] (its
/// fields are public for reading; it keeps derived data in sync with them).
#[derive(Clone, Debug)]
pub struct RectangleLight {
    pub corner: Vec3,
    pub ex: Vec3,
    pub ey: Vec3,
    /// Unit normal of the emitting side (the same rule as for a triangle light).
    pub n: Vec3,
    pub area: f32,
    pub emission: AreaEmission,
    /// Unit vectors along the edges, and the edges' lengths.
    ux: Vec3,
    uy: Vec3,
    len: Vec2,
    /// The rectangle in double precision, for the solid-angle parametrization.
    frame: RectangleFrame,
}

impl RectangleLight {
    /// The rectangle `corner + s·ex + t·ey` with unit normal `n` (±ex × ey, which picks the front side).
    /// None unless the edges are non-zero and perpendicular and `n` is normal to both (within
    /// `RECTANGLE_TOLERANCE`).
    pub fn new(corner: Vec3, ex: Vec3, ey: Vec3, n: Vec3, emission: AreaEmission) -> Option<Self> {
        let (lx, ly) = (ex.length(), ey.length());
        let area = ex.cross(ey).length();
        let tol = RECTANGLE_TOLERANCE;
        let ok = lx > 0.0
            && ly > 0.0
            && area.is_finite()
            && crate::math::is_finite3(corner)
            && ex.dot(ey).abs() <= tol * lx * ly
            && (n.length() - 1.0).abs() <= tol
            && n.dot(ex).abs() <= tol * lx
            && n.dot(ey).abs() <= tol * ly;
        ok.then_some(RectangleLight {
            corner,
            ex,
            ey,
            n,
            area,
            emission,
            ux: ex / lx,
            uy: ey / ly,
            len: Vec2::new(lx, ly),
            frame: RectangleFrame::new(corner, ex, ey),
        })
    }

    /// The rectangle that two triangles (with their unit normals, oriented as triangle lights would be)
    /// make together, if they do: they share one edge (two vertex positions, exactly), which is a diagonal
    /// of the parallelogram formed by the four vertices, that parallelogram has a right angle, and both
    /// normals point to the same side. This is how `Mesh::quad`, a box's faces and an OBJ file's fan
    /// triangulated rectangles arrive.
    pub fn from_triangle_pair(
        t0: [Vec3; 3],
        n0: Vec3,
        t1: [Vec3; 3],
        n1: Vec3,
        emission: AreaEmission,
    ) -> Option<Self> {
        if n0.dot(n1) <= 1.0 - RECTANGLE_TOLERANCE {
            return None;
        }
        // the vertex of t0 that t1 lacks; the other two are the shared diagonal
        let lone = |a: &[Vec3; 3], b: &[Vec3; 3]| -> Option<(usize, Vec3)> {
            let mut it = (0..3).filter(|&i| !b.contains(&a[i]));
            let i = it.next()?;
            it.next().is_none().then_some((i, a[i]))
        };
        let (i0, a) = lone(&t0, &t1)?;
        let (_, b) = lone(&t1, &t0)?;
        let p = t0[(i0 + 1) % 3];
        let q = t0[(i0 + 2) % 3];
        // a parallelogram: the diagonals a–b and p–q bisect each other
        let scale = (p - a).length().max((q - a).length());
        if (a + b - p - q).length() > 2.0 * RECTANGLE_TOLERANCE * scale {
            return None;
        }
        // the normal of the rectangle is the (shared) triangle normal
        RectangleLight::new(a, p - a, q - a, n0, emission)
    }

    #[inline]
    fn point(&self, st: Vec2) -> Vec3 {
        self.corner + st.x * self.ex + st.y * self.ey
    }

    /// Whether the light is sampled by solid angle from `p_ref` rather than by area: when its solid angle
    /// may reach [`SOLID_ANGLE_SAMPLING_MIN`], bounded by A / d², d the distance from `p_ref` to the nearest
    /// point of the rectangle (a few multiplications; the spherical rectangle may still decline, see
    /// [`SphericalRectangle::new`]). The choice depends on `p_ref` alone, so `sample_li` and `pdf_li`
    /// agree.
    #[inline(always)]
    pub fn samples_solid_angle(&self, p_ref: Vec3) -> bool {
        let q = p_ref - self.corner;
        let (s, t) = (q.dot(self.ux), q.dot(self.uy));
        let nearest =
            self.corner + s.clamp(0.0, self.len.x) * self.ux + t.clamp(0.0, self.len.y) * self.uy;
        self.area >= SOLID_ANGLE_SAMPLING_MIN * (p_ref - nearest).length_squared()
    }

    /// The solid-angle parametrization from `p_ref`, or None where the light is sampled by area.
    #[inline]
    fn spherical(&self, p_ref: Vec3) -> Option<SphericalRectangle> {
        if !self.samples_solid_angle(p_ref) {
            return None;
        }
        SphericalRectangle::new(&self.frame, p_ref)
    }

    #[inline]
    pub fn sample_li(&self, p_ref: Vec3, u: Vec2) -> Option<LiSample> {
        let (p, solid) = match self.spherical(p_ref) {
            Some(sr) => {
                let ab = sr.sample(u);
                let p = self.corner + ab.x * self.ux + ab.y * self.uy;
                (p, Some(sr.solid_angle()))
            }
            None => (self.point(u), None),
        };
        let inv_area = 1.0 / self.area;
        self.emission
            .li_sample(p_ref, p, self.n, |wi, dist2| match solid {
                Some(omega) => (1.0 / omega) as f32,
                None => area_to_solid_angle(inv_area, wi.dot(self.n).abs(), dist2),
            })
    }

    /// The solid-angle density of [`Self::sample_li`] from `p_ref` at the light point `p` (normal `n`):
    /// 1 / Ω where the spherical rectangle is sampled, else the area density converted to solid angle.
    #[inline]
    pub fn pdf_li(&self, p_ref: Vec3, p: Vec3, n: Vec3) -> f32 {
        let omega = self
            .samples_solid_angle(p_ref)
            .then(|| SphericalRectangle::solid_angle_of(&self.frame, p_ref))
            .flatten();
        match omega {
            Some(omega) => (1.0 / omega) as f32,
            None => area_pdf_li(self.area, p_ref, p, n),
        }
    }

    #[inline]
    pub fn sample_le(&self, u_pos: Vec2, u_dir: Vec2) -> Option<LeSample> {
        self.emission
            .sample_le_at(self.point(u_pos), self.n, self.area, u_dir)
    }

    #[inline]
    pub fn pdf_le(&self, n: Vec3, dir: Vec3) -> (f32, f32) {
        self.emission.pdf_le_at(self.area, n, dir)
    }

    pub fn power(&self) -> Rgb {
        self.emission.power(self.area)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn em() -> AreaEmission {
        AreaEmission {
            radiance: Rgb::ONE,
            two_sided: false,
        }
    }

    fn tri_normal(t: [Vec3; 3]) -> Vec3 {
        (t[1] - t[0]).cross(t[2] - t[0]).normalize()
    }

    #[test]
    fn a_quad_is_one_rectangle() {
        let m = crate::geometry::Mesh::quad(
            Vec3::new(0.1, 0.2, 0.3),
            Vec3::new(0.6, 0.0, 0.8),
            Vec3::new(0.0, 2.0, 0.0),
        );
        let (t0, t1) = (m.triangle(0), m.triangle(1));
        let r = RectangleLight::from_triangle_pair(t0, tri_normal(t0), t1, tri_normal(t1), em())
            .expect("a rectangle");
        assert!((r.area - 2.0).abs() < 1e-6);
        assert!((r.n - tri_normal(t0)).length() < 1e-6);
        // the four corners are the quad's
        let corners = [
            r.corner,
            r.corner + r.ex,
            r.corner + r.ey,
            r.corner + r.ex + r.ey,
        ];
        for p in &m.positions {
            assert!(corners.iter().any(|c| (*c - *p).length() < 1e-6), "{p}");
        }
    }

    #[test]
    fn other_pairs_are_not_rectangles() {
        // a parallelogram with a 60° angle, a trapezoid, opposite normals, and unrelated triangles
        let para = crate::geometry::Mesh::quad(Vec3::ZERO, Vec3::X, Vec3::new(0.5, 0.866, 0.0));
        let (a, b) = (para.triangle(0), para.triangle(1));
        assert!(
            RectangleLight::from_triangle_pair(a, tri_normal(a), b, tri_normal(b), em()).is_none()
        );
        let trap0 = [
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(1.5, 1.0, 0.0),
        ];
        let trap1 = [
            Vec3::ZERO,
            Vec3::new(1.5, 1.0, 0.0),
            Vec3::new(0.5, 1.0, 0.0),
        ];
        assert!(RectangleLight::from_triangle_pair(
            trap0,
            tri_normal(trap0),
            trap1,
            tri_normal(trap1),
            em()
        )
        .is_none());
        let sq = crate::geometry::Mesh::quad(Vec3::ZERO, Vec3::X, Vec3::Y);
        let (a, b) = (sq.triangle(0), sq.triangle(1));
        assert!(
            RectangleLight::from_triangle_pair(a, tri_normal(a), b, -tri_normal(b), em()).is_none()
        );
        let far = [a[0] + Vec3::Z, a[1] + Vec3::Z, a[2] + Vec3::Z];
        assert!(
            RectangleLight::from_triangle_pair(a, tri_normal(a), far, tri_normal(far), em())
                .is_none()
        );
        assert!(
            RectangleLight::from_triangle_pair(a, tri_normal(a), a, tri_normal(a), em()).is_none()
        );
    }
}
