use super::{AreaEmission, LeSample, LiSample};
use crate::math::Rgb;
use crate::sampling::{area_to_solid_angle, warp::square_to_uniform_triangle};
use glam::{Vec2, Vec3};

/// One emitting triangle, sampled uniformly by area.
#[derive(Clone, Debug)]
pub struct TriangleLight {
    pub v: [Vec3; 3],
    /// Unit geometric normal (from the winding, or flipped to agree with the mesh's shading normals).
    pub n: Vec3,
    pub area: f32,
    pub emission: AreaEmission,
}

impl TriangleLight {
    pub fn new(v: [Vec3; 3], n: Vec3, emission: AreaEmission) -> Self {
        let area = 0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length();
        TriangleLight {
            v,
            n,
            area,
            emission,
        }
    }

    #[inline]
    fn point(&self, u: Vec2) -> Vec3 {
        let b = square_to_uniform_triangle(u);
        (1.0 - b.x - b.y) * self.v[0] + b.x * self.v[1] + b.y * self.v[2]
    }

    #[inline]
    pub fn sample_li(&self, p_ref: Vec3, u: Vec2) -> Option<LiSample> {
        let p = self.point(u);
        let d = p - p_ref;
        let dist2 = d.length_squared();
        if dist2 == 0.0 {
            return None;
        }
        let dist = dist2.sqrt();
        let wi = d / dist;
        let pdf = area_to_solid_angle(1.0 / self.area, wi.dot(self.n).abs(), dist2);
        if pdf <= 0.0 || !pdf.is_finite() {
            return None;
        }
        Some(LiSample {
            p,
            n: self.n,
            wi,
            dist,
            li: self.emission.le(self.n, -wi),
            pdf,
            delta: false,
        })
    }

    #[inline]
    pub fn pdf_li(&self, p_ref: Vec3, p: Vec3, n: Vec3) -> f32 {
        let d = p - p_ref;
        let dist2 = d.length_squared();
        area_to_solid_angle(1.0 / self.area, (d / dist2.sqrt()).dot(n).abs(), dist2)
    }

    #[inline]
    pub fn sample_le(&self, u_pos: Vec2, u_dir: Vec2) -> Option<LeSample> {
        let p = self.point(u_pos);
        let (dir, pdf_dir) = self.emission.sample_dir(self.n, u_dir);
        if pdf_dir <= 0.0 {
            return None;
        }
        Some(LeSample {
            p,
            n: self.n,
            dir,
            le: self.emission.le(self.n, dir),
            pdf_pos: 1.0 / self.area,
            pdf_dir,
            delta_pos: false,
        })
    }

    #[inline]
    pub fn pdf_le(&self, n: Vec3, dir: Vec3) -> (f32, f32) {
        (1.0 / self.area, self.emission.pdf_dir(n, dir))
    }

    pub fn power(&self) -> Rgb {
        self.emission.power(self.area)
    }
}
