//! Warps from the unit square to common domains, each next to its density (Pharr et al., PBR 4th ed., A.5).
use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, FRAC_PI_4, PI};

/// (cos x, sin x) for |x| ≤ π/4: the single-precision kernels of Cephes (Moshier 1989, `sinf.c` /
/// `cosf.c`: minimax polynomials in x², within an ulp or two over that range), inline instead of a call to
/// the general `sin_cos` with its range reduction.
#[inline]
pub fn cos_sin_quarter(x: f32) -> (f32, f32) {
    let z = x * x;
    let sin = x + x * z * (-1.666_665_5e-1 + z * (8.332_161e-3 + z * -1.951_529_6e-4));
    let cos = 1.0 - 0.5 * z + z * z * (4.166_664_6e-2 + z * (-1.388_731_6e-3 + z * 2.443_315_7e-5));
    (cos, sin)
}

/// Shirley–Chiu concentric map of the square onto the unit disk; density 1/π per unit area.
#[inline]
pub fn square_to_disk_concentric(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    // θ = π/4 · o.y/o.x in the wedges around ±x, π/2 − π/4 · o.x/o.y in those around ±y, whose cosine
    // and sine are the sine and cosine of π/4 · o.x/o.y: either way an angle in [−π/4, π/4]
    if o.x.abs() > o.y.abs() {
        let (c, s) = cos_sin_quarter(FRAC_PI_4 * (o.y / o.x));
        Vec2::new(o.x * c, o.x * s)
    } else {
        let (c, s) = cos_sin_quarter(FRAC_PI_4 * (o.x / o.y));
        Vec2::new(o.y * s, o.y * c)
    }
}

#[inline]
pub fn square_to_disk_pdf(p: Vec2) -> f32 {
    if p.length_squared() <= 1.0 {
        FRAC_1_PI
    } else {
        0.0
    }
}

/// Cosine-weighted hemisphere around +z (Malley's method); density cos θ / π per steradian.
#[inline]
pub fn square_to_cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = square_to_disk_concentric(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

#[inline]
pub fn square_to_cosine_hemisphere_pdf(v: Vec3) -> f32 {
    if v.z > 0.0 {
        v.z * FRAC_1_PI
    } else {
        0.0
    }
}

/// Uniform direction on the unit sphere; density 1/(4π).
#[inline]
pub fn square_to_uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

pub const UNIFORM_SPHERE_PDF: f32 = 1.0 / (4.0 * PI);

/// Uniform direction on the hemisphere z > 0; density 1/(2π).
#[inline]
pub fn square_to_uniform_hemisphere(u: Vec2) -> Vec3 {
    let z = u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

pub const UNIFORM_HEMISPHERE_PDF: f32 = 1.0 / (2.0 * PI);

/// Uniform direction inside the cone of half-angle acos(cos_max) around +z; density 1/(2π (1 − cos_max)).
#[inline]
pub fn square_to_uniform_cone(u: Vec2, cos_max: f32) -> Vec3 {
    let z = 1.0 - u.x * (1.0 - cos_max);
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

#[inline]
pub fn square_to_uniform_cone_pdf(v: Vec3, cos_max: f32) -> f32 {
    if v.z >= cos_max {
        uniform_cone_pdf(cos_max)
    } else {
        0.0
    }
}

#[inline]
pub fn uniform_cone_pdf(cos_max: f32) -> f32 {
    1.0 / (2.0 * PI * (1.0 - cos_max))
}

/// Uniform barycentric coordinates (b0, b1) on a triangle (Heitz 2019 low-distortion map); density 2 per unit of
/// barycentric area, i.e. 1/area on the triangle.
#[inline]
pub fn square_to_uniform_triangle(u: Vec2) -> Vec2 {
    let (b0, b1);
    if u.x < u.y {
        b0 = u.x / 2.0;
        b1 = u.y - b0;
    } else {
        b1 = u.y / 2.0;
        b0 = u.x - b1;
    }
    Vec2::new(b0, b1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quarter_sin_cos_matches_double_precision() {
        // 2¹⁷ + 1 angles across [−π/4, π/4] against the double-precision functions, within 2 |v| ε (two
        // to four ulps; the kernels measure 1.23 ulps at worst)
        let n = 1 << 17;
        for i in 0..=n {
            let x = FRAC_PI_4 * (2.0 * i as f32 / n as f32 - 1.0);
            let (c, s) = cos_sin_quarter(x);
            let (c64, s64) = ((x as f64).cos(), (x as f64).sin());
            let ulp = |v: f64| (v as f32).abs().max(f32::MIN_POSITIVE) as f64 * f32::EPSILON as f64;
            assert!(
                (c as f64 - c64).abs() <= 2.0 * ulp(c64),
                "cos {x}: {c} vs {c64}"
            );
            assert!(
                (s as f64 - s64).abs() <= 2.0 * ulp(s64),
                "sin {x}: {s} vs {s64}"
            );
        }
    }

    #[test]
    fn warps_land_in_their_domain() {
        let mut s = crate::sampling::Sampler::new(0, 0, 0, 0);
        for _ in 0..10_000 {
            let u = s.next_2d();
            assert!(square_to_disk_concentric(u).length() <= 1.0 + 1e-6);
            assert!((square_to_cosine_hemisphere(u).length() - 1.0).abs() < 1e-5);
            assert!(square_to_cosine_hemisphere(u).z >= 0.0);
            assert!((square_to_uniform_sphere(u).length() - 1.0).abs() < 1e-5);
            let c = square_to_uniform_cone(u, 0.8);
            assert!(c.z >= 0.8 - 1e-6);
            let b = square_to_uniform_triangle(u);
            assert!(b.x >= 0.0 && b.y >= 0.0 && b.x + b.y <= 1.0 + 1e-6);
        }
    }
}
