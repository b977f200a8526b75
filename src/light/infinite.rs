//! Lights at infinity: a directional light and an environment (constant or a lat-long map importance-sampled
//! by luminance). For emission (light subpaths) they emit from a disk of the scene's bounding radius R facing
//! the scene, placed just outside it (pbrt-v3 §12.5–12.6): the origin is uniform on the disk (density
//! 1/(πR²)), the direction that of the light. BDPT measures their endpoint by direction, and the first
//! surface vertex by parallel projection (density · |cos|), see `integrators::bdpt::vertex`.
use super::{LeSample, LiSample};
use crate::math::{Frame, Rgb};
use crate::sampling::{warp, Distribution2D};
use crate::texture::Image;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;
use std::sync::Arc;

/// Where the scene sits, for emission from a bounding disk and for shadow rays "to infinity".
#[derive(Clone, Copy, Debug)]
pub struct SceneSphere {
    pub center: Vec3,
    pub radius: f32,
}

impl SceneSphere {
    /// A point far enough along `w` from `p` to lie outside the scene.
    #[inline]
    pub fn far_point(&self, p: Vec3, w: Vec3) -> Vec3 {
        p + w * (2.0 * self.radius + (p - self.center).length())
    }

    /// An emitted ray arriving from direction `w_env` (pointing from the scene toward the light), with origin
    /// on the bounding disk perpendicular to it.
    #[inline]
    pub fn disk_origin(&self, w_env: Vec3, u: Vec2) -> Vec3 {
        let f = Frame::from_normal(w_env);
        let d = warp::square_to_disk_concentric(u) * self.radius;
        self.center + self.radius * w_env + f.s * d.x + f.t * d.y
    }

    #[inline]
    pub fn disk_pdf(&self) -> f32 {
        1.0 / (PI * self.radius * self.radius)
    }
}

/// Parallel light arriving along `-w_env` with irradiance `irradiance` on a perpendicular surface.
#[derive(Clone, Debug)]
pub struct DirectionalLight {
    /// Unit direction from the scene toward the light.
    pub w_env: Vec3,
    pub irradiance: Rgb,
    pub sphere: SceneSphere,
}

impl DirectionalLight {
    #[inline]
    pub fn sample_li(&self, p_ref: Vec3) -> Option<LiSample> {
        let p = self.sphere.far_point(p_ref, self.w_env);
        Some(LiSample {
            p,
            n: Vec3::ZERO,
            wi: self.w_env,
            dist: (p - p_ref).length(),
            li: self.irradiance,
            pdf: 1.0,
            delta: true,
        })
    }

    #[inline]
    pub fn sample_le(&self, u_pos: Vec2) -> Option<LeSample> {
        Some(LeSample {
            p: self.sphere.disk_origin(self.w_env, u_pos),
            n: -self.w_env,
            dir: -self.w_env,
            le: self.irradiance,
            pdf_pos: self.sphere.disk_pdf(),
            pdf_dir: 1.0,
            delta_pos: false,
        })
    }

    pub fn power(&self) -> Rgb {
        self.irradiance * PI * self.sphere.radius * self.sphere.radius
    }
}

/// Radiance arriving from every direction: a constant, or a lat-long RGB map (Mitsuba's `envmap` layout:
/// u = atan2(x, −z) / 2π, v = acos(y) / π, +y up) times `scale`, sampled in proportion to luminance · sin θ.
#[derive(Clone, Debug)]
pub struct EnvironmentLight {
    pub map: Option<Arc<Image>>,
    pub scale: Rgb,
    /// Rotation from world to the map's frame (identity by default).
    pub to_local: glam::Mat3,
    pub dist: Option<Arc<Distribution2D>>,
    pub sphere: SceneSphere,
}

impl EnvironmentLight {
    pub fn constant(radiance: Rgb, sphere: SceneSphere) -> Self {
        EnvironmentLight {
            map: None,
            scale: radiance,
            to_local: glam::Mat3::IDENTITY,
            dist: None,
            sphere,
        }
    }

    pub fn from_map(
        map: Arc<Image>,
        scale: Rgb,
        to_local: glam::Mat3,
        sphere: SceneSphere,
    ) -> Self {
        let (w, h) = (map.width as usize, map.height as usize);
        // the luminance of the radiance itself: a coloured `scale` changes which texels are bright
        let lum = |x: i64, y: i64| {
            let (x, y) = (
                x.rem_euclid(w as i64) as usize,
                y.clamp(0, h as i64 - 1) as usize,
            );
            crate::math::luminance(map.pixels[y * w + x] * scale).max(0.0)
        };
        // Each texel's cell is weighted by the mean of the radiance over it, not by the texel alone: the
        // bilinear lookup reaches half a texel into the neighbours, so a black texel next to a bright one
        // still emits, and a density of zero there lost that light for every strategy that starts on the
        // light (a sun-only map lit the ground 23% too dark in the light tracer). The mean of the
        // interpolant over a cell is (1/8, 3/4, 1/8) ⊗ (1/8, 3/4, 1/8) over the 3 × 3 texels around it
        // (periodic in u, clamped in v as in `radiance`), positive wherever the radiance is.
        const K: [f32; 3] = [0.125, 0.75, 0.125];
        let mut vals = Vec::with_capacity(w * h);
        for y in 0..h {
            let sin_t = (PI * (y as f32 + 0.5) / h as f32).sin();
            for x in 0..w {
                let mut l = 0.0;
                for (dy, ky) in K.iter().enumerate() {
                    for (dx, kx) in K.iter().enumerate() {
                        l += ky * kx * lum(x as i64 + dx as i64 - 1, y as i64 + dy as i64 - 1);
                    }
                }
                vals.push(l * sin_t);
            }
        }
        let d = Distribution2D::new(&vals, w, h);
        EnvironmentLight {
            dist: (!d.is_empty()).then(|| Arc::new(d)),
            map: Some(map),
            scale,
            to_local,
            sphere,
        }
    }

    #[inline]
    fn uv(&self, w: Vec3) -> Vec2 {
        let d = self.to_local * w;
        let u = (d.x.atan2(-d.z) / (2.0 * PI)).rem_euclid(1.0);
        // θ from atan2, not acos(y): acos loses precision near the poles, where the density's 1 / sin θ
        // then disagreed with the one `sample_dir` returned (and fell to zero for sampled directions)
        let v = d.x.hypot(d.z).atan2(d.y) / PI;
        Vec2::new(u, v)
    }

    #[inline]
    fn dir(&self, uv: Vec2) -> Vec3 {
        let phi = 2.0 * PI * uv.x;
        let theta = PI * uv.y;
        let (st, ct) = theta.sin_cos();
        let local = Vec3::new(st * phi.sin(), ct, -st * phi.cos());
        self.to_local.transpose() * local
    }

    /// Radiance arriving from direction `w` (pointing from the scene toward the environment).
    #[inline]
    pub fn radiance(&self, w: Vec3) -> Rgb {
        match &self.map {
            None => self.scale,
            Some(m) => {
                let uv = self.uv(w);
                // no wrap-around across the poles: within half a row of a pole, the edge row alone (the
                // texture lookup repeats in v, which blended the zenith with the bottom row)
                let half_row = 0.5 / m.height as f32;
                let v = uv.y.clamp(half_row, 1.0 - half_row);
                // the map's v = 0 is its top row; Image::lookup takes v = 0 at the bottom
                m.lookup(Vec2::new(uv.x, 1.0 - v)) * self.scale
            }
        }
    }

    /// Solid-angle density of sampling direction `w`.
    #[inline]
    pub fn pdf_dir(&self, w: Vec3) -> f32 {
        match &self.dist {
            None => warp::UNIFORM_SPHERE_PDF,
            Some(d) => {
                let uv = self.uv(w);
                let sin_t = (PI * uv.y).sin();
                if sin_t <= 0.0 {
                    return 0.0;
                }
                d.pdf(uv) / (2.0 * PI * PI * sin_t)
            }
        }
    }

    #[inline]
    fn sample_dir(&self, u: Vec2) -> Option<(Vec3, f32)> {
        match &self.dist {
            None => Some((warp::square_to_uniform_sphere(u), warp::UNIFORM_SPHERE_PDF)),
            Some(d) => {
                let (uv, pdf_uv) = d.sample(u)?;
                let sin_t = (PI * uv.y).sin();
                if sin_t <= 0.0 || pdf_uv <= 0.0 {
                    return None;
                }
                Some((self.dir(uv), pdf_uv / (2.0 * PI * PI * sin_t)))
            }
        }
    }

    #[inline]
    pub fn sample_li(&self, p_ref: Vec3, u: Vec2) -> Option<LiSample> {
        let (w, pdf) = self.sample_dir(u)?;
        let p = self.sphere.far_point(p_ref, w);
        Some(LiSample {
            p,
            n: -w,
            wi: w,
            dist: (p - p_ref).length(),
            li: self.radiance(w),
            pdf,
            delta: false,
        })
    }

    #[inline]
    pub fn sample_le(&self, u_pos: Vec2, u_dir: Vec2) -> Option<LeSample> {
        let (w, pdf) = self.sample_dir(u_dir)?;
        Some(LeSample {
            p: self.sphere.disk_origin(w, u_pos),
            n: -w,
            dir: -w,
            le: self.radiance(w),
            pdf_pos: self.sphere.disk_pdf(),
            pdf_dir: pdf,
            delta_pos: false,
        })
    }

    /// Flux through the bounding disk: π R² ∫ L(ω) dω, exactly for the radiance [`Self::radiance`] returns.
    pub fn power(&self) -> Rgb {
        let area = PI * self.sphere.radius * self.sphere.radius;
        match &self.map {
            None => self.scale * 4.0 * PI * area,
            Some(m) => {
                // dω = 2π² sin(πv) du dv. The lookup is linear in u between texel centres and periodic, so a
                // row integrates over u to its mean; in v it is linear between row centres v_y = (y + ½)/h and
                // constant beyond the edge rows' centres. So ∫ L dω = 2π² Σ_y mean_y · ∫ hat_y(v) sin(πv) dv,
                // with the hat functions' integrals in closed form (the midpoint rule in θ is off by O(1/h²),
                // 0.2% for a 16-row map).
                let (w, h) = (m.width as usize, m.height as usize);
                let pi = std::f64::consts::PI;
                let vc = |y: usize| (y as f64 + 0.5) / h as f64;
                // ∫_a^b sin(πv) dv, and ∫_a^b (v − a)/(b − a) · sin(πv) dv
                let flat = |a: f64, b: f64| ((pi * a).cos() - (pi * b).cos()) / pi;
                let ramp = |a: f64, b: f64| {
                    (-(b - a) * (pi * b).cos() / pi + ((pi * b).sin() - (pi * a).sin()) / (pi * pi))
                        / (b - a)
                };
                let mut weight = vec![0.0f64; h];
                weight[0] += flat(0.0, vc(0));
                weight[h - 1] += flat(vc(h - 1), 1.0);
                for y in 0..h - 1 {
                    let (a, b) = (vc(y), vc(y + 1));
                    let r = ramp(a, b);
                    weight[y] += flat(a, b) - r;
                    weight[y + 1] += r;
                }
                let mut sum = glam::DVec3::ZERO;
                for (y, wy) in weight.iter().enumerate() {
                    let row: glam::DVec3 = m.pixels[y * w..(y + 1) * w]
                        .iter()
                        .map(|p| p.as_dvec3())
                        .sum();
                    sum += row * (*wy / w as f64);
                }
                (sum * (2.0 * pi * pi)).as_vec3() * self.scale * area
            }
        }
    }
}
