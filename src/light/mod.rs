//! Emitters. Every light answers the same questions, so that next-event estimation (s = 1), emission
//! (light subpaths) and hitting an emitter (s = 0) share one code path:
//! - `sample_li`: a point on the light seen from a reference point, with its solid-angle density there;
//! - `pdf_li`: that density for a given light point (for MIS when a BSDF-sampled ray hits the light);
//! - `sample_le` / `pdf_le`: an emitted ray, its position density (area measure) and direction density
//!   (solid angle);
//! - `le`: emitted radiance; `power`: the emitted flux (W), used to pick lights.
//!
//! Delta lights (point) report `delta = true`; their "densities" are never mixed into MIS sums as densities.

mod infinite;
mod point;
mod rectangle;
mod select;
mod sphere;
mod spot;
mod triangle;

pub use infinite::{DirectionalLight, EnvironmentLight, SceneSphere};
pub use point::PointLight;
pub use rectangle::{RectangleLight, SOLID_ANGLE_SAMPLING_MIN};
pub use select::LightSampler;
pub use sphere::SphereLight;
pub use spot::{SpotFalloff, SpotLight};
pub use triangle::TriangleLight;

use crate::math::Rgb;
use glam::{Vec2, Vec3};

/// A light point sampled from a reference point.
#[derive(Clone, Copy, Debug)]
pub struct LiSample {
    /// Point on the light.
    pub p: Vec3,
    /// Light surface normal at `p` (zero for point lights).
    pub n: Vec3,
    /// Unit direction from the reference point toward `p`.
    pub wi: Vec3,
    pub dist: f32,
    /// Radiance arriving from `p` (for a point light, the intensity divided by dist²).
    pub li: Rgb,
    /// Solid-angle density at the reference point (1 for delta lights).
    pub pdf: f32,
    pub delta: bool,
}

/// An emitted ray.
#[derive(Clone, Copy, Debug)]
pub struct LeSample {
    pub p: Vec3,
    /// Light surface normal (zero for point lights).
    pub n: Vec3,
    pub dir: Vec3,
    /// Emitted radiance (for a point light, intensity).
    pub le: Rgb,
    /// Area density of `p` (1 for a delta position).
    pub pdf_pos: f32,
    /// Solid-angle density of `dir` given `p`.
    pub pdf_dir: f32,
    pub delta_pos: bool,
}

#[derive(Clone, Debug)]
pub enum Light {
    Triangle(TriangleLight),
    Rectangle(RectangleLight),
    Sphere(SphereLight),
    Point(PointLight),
    Spot(SpotLight),
    Directional(DirectionalLight),
    Environment(EnvironmentLight),
}

impl Light {
    #[inline]
    pub fn sample_li(&self, p_ref: Vec3, u: Vec2) -> Option<LiSample> {
        match self {
            Light::Triangle(l) => l.sample_li(p_ref, u),
            Light::Rectangle(l) => l.sample_li(p_ref, u),
            Light::Sphere(l) => l.sample_li(p_ref, u),
            Light::Point(l) => l.sample_li(p_ref),
            Light::Spot(l) => l.sample_li(p_ref),
            Light::Directional(l) => l.sample_li(p_ref),
            Light::Environment(l) => l.sample_li(p_ref, u),
        }
    }

    /// Solid-angle density at `p_ref` with which `sample_li` picks the light point `p` (normal `n`); for
    /// lights at infinity `p` is any point along the direction. Zero for delta lights.
    #[inline]
    pub fn pdf_li(&self, p_ref: Vec3, p: Vec3, n: Vec3) -> f32 {
        match self {
            Light::Triangle(l) => l.pdf_li(p_ref, p, n),
            Light::Rectangle(l) => l.pdf_li(p_ref, p, n),
            Light::Sphere(l) => l.pdf_li(p_ref, p, n),
            Light::Environment(l) => l.pdf_dir((p - p_ref).normalize()),
            Light::Point(_) | Light::Spot(_) | Light::Directional(_) => 0.0,
        }
    }

    #[inline]
    pub fn sample_le(&self, u_pos: Vec2, u_dir: Vec2) -> Option<LeSample> {
        match self {
            Light::Triangle(l) => l.sample_le(u_pos, u_dir),
            Light::Rectangle(l) => l.sample_le(u_pos, u_dir),
            Light::Sphere(l) => l.sample_le(u_pos, u_dir),
            Light::Point(l) => l.sample_le(u_dir),
            Light::Spot(l) => l.sample_le(u_dir),
            Light::Directional(l) => l.sample_le(u_pos),
            Light::Environment(l) => l.sample_le(u_pos, u_dir),
        }
    }

    /// (area density of the position, solid-angle density of the direction) for an emitted ray leaving a
    /// point with normal `n` in direction `dir`. For lights at infinity the position density is that of the
    /// bounding disk and the direction density that of the light's direction.
    #[inline]
    pub fn pdf_le(&self, n: Vec3, dir: Vec3) -> (f32, f32) {
        match self {
            Light::Triangle(l) => l.pdf_le(n, dir),
            Light::Rectangle(l) => l.pdf_le(n, dir),
            Light::Sphere(l) => l.pdf_le(n, dir),
            Light::Point(_) => (1.0, crate::sampling::warp::UNIFORM_SPHERE_PDF),
            Light::Spot(l) => (1.0, l.pdf_dir(dir)),
            Light::Directional(l) => (l.sphere.disk_pdf(), 1.0),
            Light::Environment(l) => (l.sphere.disk_pdf(), l.pdf_dir(-dir)),
        }
    }

    /// Radiance emitted from a surface point with normal `n` toward `w` (area lights only).
    #[inline]
    pub fn le(&self, n: Vec3, w: Vec3) -> Rgb {
        match self {
            Light::Triangle(l) => l.emission.le(n, w),
            Light::Rectangle(l) => l.emission.le(n, w),
            Light::Sphere(l) => l.emission.le(n, w),
            _ => Rgb::ZERO,
        }
    }

    /// Radiance arriving from direction `w_env` (toward the light) for lights at infinity that rays can hit.
    #[inline]
    pub fn radiance_from(&self, w_env: Vec3) -> Rgb {
        match self {
            Light::Environment(l) => l.radiance(w_env),
            _ => Rgb::ZERO,
        }
    }

    /// Intensity (W/sr) toward `w` of lights at a point.
    #[inline]
    pub fn intensity_toward(&self, w: Vec3) -> Rgb {
        match self {
            Light::Point(l) => l.intensity,
            Light::Spot(l) => l.intensity_toward(w),
            _ => Rgb::ZERO,
        }
    }

    /// Total emitted flux.
    pub fn power(&self) -> Rgb {
        match self {
            Light::Triangle(l) => l.power(),
            Light::Rectangle(l) => l.power(),
            Light::Sphere(l) => l.power(),
            Light::Point(l) => l.power(),
            Light::Spot(l) => l.power(),
            Light::Directional(l) => l.power(),
            Light::Environment(l) => l.power(),
        }
    }

    /// True for lights at a single point (cannot be hit by rays; not connected through area densities).
    #[inline]
    pub fn is_delta_position(&self) -> bool {
        matches!(self, Light::Point(_) | Light::Spot(_))
    }

    /// True for lights emitting in a single direction (cannot be hit by rays).
    #[inline]
    pub fn is_delta_direction(&self) -> bool {
        matches!(self, Light::Directional(_))
    }

    /// True if light tracing may join this light's own points to the lens (strategy (1, 1)): not for lights
    /// at a point, which no camera ray can see either (so every integrator shows them alike, as pbrt and
    /// Mitsuba do), nor for lights at infinity, whose endpoint is a direction.
    #[inline]
    pub fn visible_to_lens(&self) -> bool {
        !self.is_delta_position() && !self.is_infinite()
    }

    /// True for lights at infinity.
    #[inline]
    pub fn is_infinite(&self) -> bool {
        matches!(self, Light::Directional(_) | Light::Environment(_))
    }
}

/// Solid-angle density, seen from `p_ref`, of choosing the point `p` (normal `n`) uniformly by area on an
/// emitter of area `area`: (1/A) d² / |cos θ| (Veach 1997, eq. 8.10).
#[inline]
pub fn area_pdf_li(area: f32, p_ref: Vec3, p: Vec3, n: Vec3) -> f32 {
    let d = p - p_ref;
    let dist2 = d.length_squared();
    crate::sampling::area_to_solid_angle(1.0 / area, (d / dist2.sqrt()).dot(n).abs(), dist2)
}

/// Diffuse emission of an area light: constant radiance on the side of the normal (or both sides).
#[derive(Clone, Copy, Debug)]
pub struct AreaEmission {
    pub radiance: Rgb,
    pub two_sided: bool,
}

impl AreaEmission {
    #[inline]
    pub fn le(&self, n: Vec3, w: Vec3) -> Rgb {
        let c = n.dot(w);
        if c > 0.0 || (self.two_sided && c < 0.0) {
            self.radiance
        } else {
            Rgb::ZERO
        }
    }

    /// Samples a cosine-weighted emission direction about `n` (either side, if two-sided); returns the
    /// direction and its solid-angle density.
    #[inline]
    pub fn sample_dir(&self, n: Vec3, u: Vec2) -> (Vec3, f32) {
        let (u, side) = if self.two_sided {
            if u.x < 0.5 {
                (Vec2::new(u.x * 2.0, u.y), 1.0)
            } else {
                (Vec2::new((u.x - 0.5) * 2.0, u.y), -1.0)
            }
        } else {
            (u, 1.0)
        };
        let local = crate::sampling::warp::square_to_cosine_hemisphere(u);
        let frame = crate::math::Frame::from_normal(n * side);
        let dir = frame.to_world(local);
        (dir, self.pdf_dir(n, dir))
    }

    #[inline]
    pub fn pdf_dir(&self, n: Vec3, dir: Vec3) -> f32 {
        let c = n.dot(dir);
        if self.two_sided {
            0.5 * c.abs() * std::f32::consts::FRAC_1_PI
        } else if c > 0.0 {
            c * std::f32::consts::FRAC_1_PI
        } else {
            0.0
        }
    }

    /// The next-event sample of the point `p` (normal `n`) of a planar emitter seen from `p_ref`, whose
    /// solid-angle density the light's technique gives as `pdf(wi, dist²)`; None where the point coincides
    /// with `p_ref` or the density is unusable. Shared by triangle and rectangle lights.
    #[inline]
    pub fn li_sample(
        &self,
        p_ref: Vec3,
        p: Vec3,
        n: Vec3,
        pdf: impl FnOnce(Vec3, f32) -> f32,
    ) -> Option<LiSample> {
        let d = p - p_ref;
        let dist2 = d.length_squared();
        if dist2 == 0.0 {
            return None;
        }
        let dist = dist2.sqrt();
        let wi = d / dist;
        let pdf = pdf(wi, dist2);
        if pdf <= 0.0 || !pdf.is_finite() {
            return None;
        }
        Some(LiSample {
            p,
            n,
            wi,
            dist,
            li: self.le(n, -wi),
            pdf,
            delta: false,
        })
    }

    /// An emitted ray from `p` (normal `n`), a point drawn uniformly on a planar emitter of area `area`:
    /// position density 1/A (area measure), direction cosine-weighted (solid angle).
    #[inline]
    pub fn sample_le_at(&self, p: Vec3, n: Vec3, area: f32, u_dir: Vec2) -> Option<LeSample> {
        let (dir, pdf_dir) = self.sample_dir(n, u_dir);
        if pdf_dir <= 0.0 {
            return None;
        }
        Some(LeSample {
            p,
            n,
            dir,
            le: self.le(n, dir),
            pdf_pos: 1.0 / area,
            pdf_dir,
            delta_pos: false,
        })
    }

    /// Densities of [`Self::sample_le_at`]: (1/A by area, the direction's by solid angle).
    #[inline]
    pub fn pdf_le_at(&self, area: f32, n: Vec3, dir: Vec3) -> (f32, f32) {
        (1.0 / area, self.pdf_dir(n, dir))
    }

    /// Flux of an emitter of the given area: π A Le per emitting side.
    pub fn power(&self, area: f32) -> Rgb {
        self.radiance * std::f32::consts::PI * area * if self.two_sided { 2.0 } else { 1.0 }
    }
}
