use super::{area_pdf_li, AreaEmission, LeSample, LiSample};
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
        let inv_area = 1.0 / self.area;
        self.emission
            .li_sample(p_ref, self.point(u), self.n, |wi, dist2| {
                area_to_solid_angle(inv_area, wi.dot(self.n).abs(), dist2)
            })
    }

    #[inline]
    pub fn pdf_li(&self, p_ref: Vec3, p: Vec3, n: Vec3) -> f32 {
        area_pdf_li(self.area, p_ref, p, n)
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
