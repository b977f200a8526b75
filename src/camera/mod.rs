//! The sensor as an endpoint of light paths (Veach 1997, §8.1; pbrt-v3 §16.1.1): importance W_e, the density of
//! the rays it emits, and a sampled connection from a scene point to the lens (for t = 1 strategies and the
//! light tracer). A perspective camera whose lens is either a pinhole (a delta position) or a thin lens.
use crate::math::{Frame, Ray};
use crate::sampling::warp::square_to_disk_concentric;
use glam::{Vec2, Vec3};

#[derive(Clone, Debug)]
pub struct Camera {
    pub position: Vec3,
    /// s = right, t = up, n = viewing direction.
    pub frame: Frame,
    pub width: u32,
    pub height: u32,
    /// tan(vertical fov / 2).
    tan_half: f32,
    aspect: f32,
    pub lens_radius: f32,
    pub focus_distance: f32,
    /// Area of the image rectangle on the plane at distance 1.
    film_area: f32,
    /// π r², or 1 for a pinhole (a delta position: its density is not a density).
    lens_area: f32,
}

/// A sampled connection from a scene point to the lens.
#[derive(Clone, Copy, Debug)]
pub struct CameraSample {
    pub p_lens: Vec3,
    /// Unit direction from the reference point toward the lens point.
    pub wi: Vec3,
    pub dist: f32,
    /// Importance W_e of the ray from the lens point toward the reference point.
    pub importance: f32,
    /// Solid-angle density at the reference point.
    pub pdf: f32,
    pub raster: Vec2,
}

impl Camera {
    /// `fov_y_degrees` is the full vertical field of view. A zero `lens_radius` makes a pinhole.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        position: Vec3,
        look_at: Vec3,
        up: Vec3,
        fov_y_degrees: f32,
        width: u32,
        height: u32,
        lens_radius: f32,
        focus_distance: f32,
    ) -> Result<Self, String> {
        let forward = (look_at - position).normalize_or_zero();
        if forward == Vec3::ZERO {
            return Err("camera position and look_at coincide".into());
        }
        let right = forward.cross(up).normalize_or_zero();
        if right == Vec3::ZERO {
            return Err("camera up vector is parallel to the viewing direction".into());
        }
        if !(fov_y_degrees > 0.0 && fov_y_degrees < 180.0) {
            return Err(format!(
                "fov must be in (0, 180) degrees, got {fov_y_degrees}"
            ));
        }
        if width == 0 || height == 0 {
            return Err("resolution must be at least 1x1".into());
        }
        if lens_radius < 0.0 || (lens_radius > 0.0 && focus_distance <= 0.0) {
            return Err("a thin lens needs aperture_radius >= 0 and focus_distance > 0".into());
        }
        let up = right.cross(forward);
        let tan_half = (fov_y_degrees.to_radians() * 0.5).tan();
        let aspect = width as f32 / height as f32;
        Ok(Camera {
            position,
            frame: Frame {
                s: right,
                t: up,
                n: forward,
            },
            width,
            height,
            tan_half,
            aspect,
            lens_radius,
            focus_distance: if lens_radius > 0.0 {
                focus_distance
            } else {
                1.0
            },
            film_area: 4.0 * tan_half * tan_half * aspect,
            lens_area: if lens_radius > 0.0 {
                std::f32::consts::PI * lens_radius * lens_radius
            } else {
                1.0
            },
        })
    }

    /// The same camera with another image resolution (the vertical field of view is kept).
    pub fn with_resolution(&self, width: u32, height: u32) -> Result<Self, String> {
        let fov = 2.0 * self.tan_half.atan().to_degrees();
        let c = Camera::new(
            self.position,
            self.position + self.frame.n,
            self.frame.t,
            fov,
            width,
            height,
            self.lens_radius,
            self.focus_distance,
        )?;
        Ok(if self.is_mirrored() { c.mirrored() } else { c })
    }

    /// The mirror image: the image's right becomes (up × viewing direction) instead of (viewing direction ×
    /// up), as a Mitsuba sensor whose `to_world` has a negative determinant (e.g. `<scale x="-1"/>`).
    pub fn mirrored(mut self) -> Self {
        self.frame.s = -self.frame.s;
        self
    }

    /// True for a [`Camera::mirrored`] camera.
    pub fn is_mirrored(&self) -> bool {
        self.frame.s.dot(self.frame.n.cross(self.frame.t)) < 0.0
    }

    /// True for a pinhole: the lens is a single point, never hit by rays, never sampled as an area.
    #[inline]
    pub fn is_pinhole(&self) -> bool {
        self.lens_radius == 0.0
    }

    /// Lens point in world space for a lens sample.
    #[inline]
    fn lens_point(&self, u_lens: Vec2) -> Vec2 {
        if self.is_pinhole() {
            Vec2::ZERO
        } else {
            self.lens_radius * square_to_disk_concentric(u_lens)
        }
    }

    /// The ray through raster position `raster` (pixels, y down) and lens sample `u_lens`. Its weight
    /// W_e · cos θ / (p_pos · p_dir) is exactly 1 under this camera's own densities.
    #[inline]
    pub fn generate_ray(&self, raster: Vec2, u_lens: Vec2) -> Ray {
        let x = (2.0 * raster.x / self.width as f32 - 1.0) * self.tan_half * self.aspect;
        let y = (1.0 - 2.0 * raster.y / self.height as f32) * self.tan_half;
        let p_focus = Vec3::new(x, y, 1.0) * self.focus_distance;
        let l = self.lens_point(u_lens);
        let p_lens = Vec3::new(l.x, l.y, 0.0);
        let d_cam = (p_focus - p_lens).normalize();
        Ray::new(
            self.frame.to_world(p_lens) + self.position,
            self.frame.to_world(d_cam),
            f32::INFINITY,
        )
    }

    /// Raster position of the ray leaving world lens point `p_lens` in direction `dir`, if it lands on the film.
    #[inline]
    pub fn raster(&self, p_lens: Vec3, dir: Vec3) -> Option<Vec2> {
        let d = self.frame.to_local(dir);
        if d.z <= 0.0 {
            return None;
        }
        let l = self.frame.to_local(p_lens - self.position);
        let p_focus = l + d * (self.focus_distance / d.z);
        let x = p_focus.x / self.focus_distance;
        let y = p_focus.y / self.focus_distance;
        let rx = (x / (self.tan_half * self.aspect) + 1.0) * 0.5 * self.width as f32;
        let ry = (1.0 - y / self.tan_half) * 0.5 * self.height as f32;
        if rx >= 0.0 && rx < self.width as f32 && ry >= 0.0 && ry < self.height as f32 {
            Some(Vec2::new(rx, ry))
        } else {
            None
        }
    }

    /// Importance W_e(p_lens → dir) = 1 / (A_film · A_lens · cos⁴θ) inside the image, zero outside
    /// (pbrt-v3 eq. 16.3, normalized so that ∫∫ W_e cos θ dA dω = 1 over the whole film).
    #[inline]
    pub fn importance(&self, p_lens: Vec3, dir: Vec3) -> (f32, Option<Vec2>) {
        let cos = dir.dot(self.frame.n);
        match self.raster(p_lens, dir) {
            Some(r) if cos > 0.0 => {
                let c2 = cos * cos;
                (1.0 / (self.film_area * self.lens_area * c2 * c2), Some(r))
            }
            _ => (0.0, None),
        }
    }

    /// (area density of the lens point, solid-angle density of the direction) of a camera ray.
    #[inline]
    pub fn pdf_we(&self, p_lens: Vec3, dir: Vec3) -> (f32, f32) {
        let cos = dir.dot(self.frame.n);
        if cos <= 0.0 || self.raster(p_lens, dir).is_none() {
            return (0.0, 0.0);
        }
        (
            1.0 / self.lens_area,
            1.0 / (self.film_area * cos * cos * cos),
        )
    }

    /// Samples a lens point seen from `p_ref`; None if the point projects outside the image or lies behind.
    #[inline]
    pub fn sample_wi(&self, p_ref: Vec3, u_lens: Vec2) -> Option<CameraSample> {
        let l = self.lens_point(u_lens);
        let p_lens = self.position + self.frame.s * l.x + self.frame.t * l.y;
        let d = p_lens - p_ref;
        let dist2 = d.length_squared();
        if dist2 == 0.0 {
            return None;
        }
        let dist = dist2.sqrt();
        let wi = d / dist;
        let (importance, raster) = self.importance(p_lens, -wi);
        let raster = raster?;
        let cos = (-wi).dot(self.frame.n);
        let pdf = dist2 / (cos * self.lens_area);
        if importance <= 0.0 || !pdf.is_finite() {
            return None;
        }
        Some(CameraSample {
            p_lens,
            wi,
            dist,
            importance,
            pdf,
            raster,
        })
    }

    #[inline]
    pub fn lens_area(&self) -> f32 {
        self.lens_area
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam(lens: f32) -> Camera {
        Camera::new(
            Vec3::new(0.0, 1.0, 5.0),
            Vec3::ZERO,
            Vec3::Y,
            40.0,
            64,
            48,
            lens,
            4.0,
        )
        .unwrap()
    }

    #[test]
    fn generated_rays_project_back_to_their_raster_position() {
        for c in [cam(0.0), cam(0.2)] {
            for (r, u) in [
                (Vec2::new(0.5, 0.5), Vec2::new(0.3, 0.8)),
                (Vec2::new(63.2, 47.9), Vec2::new(0.9, 0.1)),
            ] {
                let ray = c.generate_ray(r, u);
                let back = c.raster(ray.o, ray.d).unwrap();
                assert!((back - r).length() < 1e-2, "{r} -> {back}");
            }
        }
    }

    #[test]
    fn importance_integrates_to_one_over_the_film() {
        // ∫ W_e cos θ dω over directions (pinhole): sum over a fine grid of raster positions, using
        // dω = cos³θ dA_film (plane at distance 1).
        let c = cam(0.0);
        let n = 200;
        let mut sum = 0.0f64;
        let da = c.film_area as f64 / (n * n) as f64;
        for i in 0..n {
            for j in 0..n {
                let r = Vec2::new(
                    (i as f32 + 0.5) / n as f32 * 64.0,
                    (j as f32 + 0.5) / n as f32 * 48.0,
                );
                let ray = c.generate_ray(r, Vec2::ZERO);
                let cos = ray.d.dot(c.frame.n) as f64;
                let (we, _) = c.importance(ray.o, ray.d);
                sum += we as f64 * cos * cos * cos * cos * da;
            }
        }
        assert!((sum - 1.0).abs() < 1e-3, "{sum}");
    }

    #[test]
    fn sample_wi_matches_importance_and_raster() {
        let c = cam(0.1);
        let p = Vec3::new(0.3, -0.2, 0.5);
        let s = c.sample_wi(p, Vec2::new(0.4, 0.6)).unwrap();
        let (we, r) = c.importance(s.p_lens, -s.wi);
        assert!((we - s.importance).abs() < 1e-4 * we);
        assert!((r.unwrap() - s.raster).length() < 1e-4);
    }
}
