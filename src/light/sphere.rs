use super::{AreaEmission, LeSample, LiSample};
use crate::geometry::Sphere;
use crate::math::{Frame, Rgb};
use crate::sampling::{area_to_solid_angle, warp};
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// An emitting analytic sphere. Seen from outside it is sampled uniformly within the cone it subtends
/// (the visible cap), from inside uniformly by area.
#[derive(Clone, Debug)]
pub struct SphereLight {
    pub sphere: Sphere,
    pub emission: AreaEmission,
}

impl SphereLight {
    #[inline]
    fn cos_theta_max(&self, p_ref: Vec3) -> Option<f32> {
        let dc2 = (self.sphere.center - p_ref).length_squared();
        let r2 = self.sphere.radius * self.sphere.radius;
        if self.sphere.flip || dc2 <= r2 * 1.0001 {
            return None;
        }
        let sin2 = r2 / dc2;
        Some((1.0 - sin2).max(0.0).sqrt())
    }

    #[inline]
    pub fn sample_li(&self, p_ref: Vec3, u: Vec2) -> Option<LiSample> {
        let s = &self.sphere;
        let (p, n, pdf) = match self.cos_theta_max(p_ref) {
            Some(cos_max) => {
                // Direction in the cone, then the point it meets (the robust form of pbrt-v3 §14.2.2: the
                // surface point from the law of cosines rather than a ray intersection).
                let dc = (s.center - p_ref).length();
                let wc = (s.center - p_ref) / dc;
                let frame = Frame::from_normal(wc);
                let cos_t = 1.0 - u.x * (1.0 - cos_max);
                let sin2_t = (1.0 - cos_t * cos_t).max(0.0);
                let r = s.radius;
                let ds = dc * cos_t - (r * r - dc * dc * sin2_t).max(0.0).sqrt();
                let cos_a = ((dc * dc + r * r - ds * ds) / (2.0 * dc * r)).clamp(-1.0, 1.0);
                let sin_a = (1.0 - cos_a * cos_a).max(0.0).sqrt();
                let phi = 2.0 * PI * u.y;
                let n = -frame.to_world(Vec3::new(sin_a * phi.cos(), sin_a * phi.sin(), cos_a));
                (s.center + r * n, n, warp::uniform_cone_pdf(cos_max))
            }
            None => {
                let d = warp::square_to_uniform_sphere(u);
                let p = s.center + s.radius * d;
                let n = s.normal_at(p);
                let to = p - p_ref;
                let dist2 = to.length_squared();
                let pdf =
                    area_to_solid_angle(1.0 / s.area(), (to / dist2.sqrt()).dot(n).abs(), dist2);
                (p, n, pdf)
            }
        };
        let d = p - p_ref;
        let dist = d.length();
        if dist == 0.0 || !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        let wi = d / dist;
        Some(LiSample {
            p,
            n,
            wi,
            dist,
            li: self.emission.le(n, -wi),
            pdf,
            delta: false,
        })
    }

    #[inline]
    pub fn pdf_li(&self, p_ref: Vec3, p: Vec3, n: Vec3) -> f32 {
        match self.cos_theta_max(p_ref) {
            Some(cos_max) => warp::uniform_cone_pdf(cos_max),
            None => {
                let d = p - p_ref;
                let dist2 = d.length_squared();
                area_to_solid_angle(
                    1.0 / self.sphere.area(),
                    (d / dist2.sqrt()).dot(n).abs(),
                    dist2,
                )
            }
        }
    }

    #[inline]
    pub fn sample_le(&self, u_pos: Vec2, u_dir: Vec2) -> Option<LeSample> {
        let s = &self.sphere;
        let p = s.center + s.radius * warp::square_to_uniform_sphere(u_pos);
        let n = s.normal_at(p);
        let (dir, pdf_dir) = self.emission.sample_dir(n, u_dir);
        if pdf_dir <= 0.0 {
            return None;
        }
        Some(LeSample {
            p,
            n,
            dir,
            le: self.emission.le(n, dir),
            pdf_pos: 1.0 / s.area(),
            pdf_dir,
            delta_pos: false,
        })
    }

    #[inline]
    pub fn pdf_le(&self, n: Vec3, dir: Vec3) -> (f32, f32) {
        (1.0 / self.sphere.area(), self.emission.pdf_dir(n, dir))
    }

    pub fn power(&self) -> Rgb {
        self.emission.power(self.sphere.area())
    }
}
