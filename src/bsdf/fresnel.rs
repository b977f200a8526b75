//! Fresnel equations (Born and Wolf; pbrt-v4 §9.3).
use crate::math::Rgb;
use glam::Vec3;

/// Unpolarized Fresnel reflectance of a dielectric interface. `cos_i` is the cosine of the incident direction
/// with the normal (negative: incident from inside), `eta` = η_inside / η_outside.
/// Returns (F, cos_t, eta_rel) where cos_t ≥ 0 is the transmitted cosine (0 under total internal reflection)
/// and eta_rel = η_t / η_i for this side.
#[inline]
pub fn dielectric(cos_i: f32, eta: f32) -> (f32, f32, f32) {
    let (cos_i, eta) = if cos_i < 0.0 {
        (-cos_i, 1.0 / eta)
    } else {
        (cos_i, eta)
    };
    let sin2_i = (1.0 - cos_i * cos_i).max(0.0);
    let sin2_t = sin2_i / (eta * eta);
    if sin2_t >= 1.0 {
        return (1.0, 0.0, eta);
    }
    let cos_t = (1.0 - sin2_t).max(0.0).sqrt();
    let r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    (0.5 * (r_parl * r_parl + r_perp * r_perp), cos_t, eta)
}

/// Fresnel reflectance of a conductor with complex index η + iκ (relative to the outside medium), per channel.
#[inline]
pub fn conductor(cos_i: f32, eta: Rgb, k: Rgb) -> Rgb {
    Vec3::new(
        conductor1(cos_i, eta.x, k.x),
        conductor1(cos_i, eta.y, k.y),
        conductor1(cos_i, eta.z, k.z),
    )
}

/// The exact formula for one wavelength (pbrt-v4 `FrComplex`, written with real arithmetic).
#[inline]
fn conductor1(cos_i: f32, eta: f32, k: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0) as f64;
    let (eta, k) = (eta as f64, k as f64);
    let sin2 = 1.0 - cos_i * cos_i;
    // complex η² − sin² θ = a + ib, its square root c + id
    let a = eta * eta - k * k - sin2;
    let b = 2.0 * eta * k;
    let m = (a * a + b * b).sqrt();
    let c = ((m + a) * 0.5).max(0.0).sqrt();
    let d = ((m - a) * 0.5).max(0.0).sqrt();
    // r_perp = (cos − (c + id)) / (cos + (c + id))
    let rs = ((cos_i - c).powi(2) + d * d) / ((cos_i + c).powi(2) + d * d);
    // r_parl = (η̃² cos − (c+id)) / (η̃² cos + (c+id)), η̃² = (η² − κ²) + i 2ηκ
    let (e2r, e2i) = (eta * eta - k * k, 2.0 * eta * k);
    let (nr, ni) = (e2r * cos_i - c, e2i * cos_i - d);
    let (dr, di) = (e2r * cos_i + c, e2i * cos_i + d);
    let rp = (nr * nr + ni * ni) / (dr * dr + di * di);
    (0.5 * (rs + rp)) as f32
}

/// Hemispherical average of the dielectric Fresnel reflectance, F_dr = ∫ F(cos θ) 2 cos θ d(cos θ), for light
/// arriving from the side where the relative index is `eta` (numerical quadrature; used once per material).
pub fn diffuse_reflectance(eta: f32) -> f32 {
    let n = 4096;
    let mut sum = 0.0f64;
    for i in 0..n {
        let c = (i as f64 + 0.5) / n as f64;
        sum += dielectric(c as f32, eta).0 as f64 * 2.0 * c / n as f64;
    }
    sum as f32
}

/// Named conductors: (η, κ) at roughly 650, 550 and 450 nm (from the measured data pbrt and Mitsuba ship).
pub fn conductor_preset(name: &str) -> Option<(Rgb, Rgb)> {
    Some(match name {
        "Au" | "gold" => (
            Vec3::new(0.143, 0.374, 1.442),
            Vec3::new(3.983, 2.385, 1.603),
        ),
        "Ag" | "silver" => (
            Vec3::new(0.155, 0.117, 0.138),
            Vec3::new(4.828, 3.122, 2.147),
        ),
        "Cu" | "copper" => (
            Vec3::new(0.200, 0.924, 1.102),
            Vec3::new(3.912, 2.452, 2.142),
        ),
        "Al" | "aluminium" | "aluminum" => (
            Vec3::new(1.657, 0.880, 0.521),
            Vec3::new(9.224, 6.270, 4.837),
        ),
        "Cr" | "chromium" => (
            Vec3::new(3.105, 3.194, 2.442),
            Vec3::new(3.313, 3.330, 3.071),
        ),
        _ => return None,
    })
}

pub const CONDUCTOR_PRESETS: &[&str] = &["Au", "Ag", "Cu", "Al", "Cr"];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dielectric_matches_tabulated_values() {
        // glass n = 1.5: normal incidence ((n-1)/(n+1))² = 0.04; 45°: 0.0502; Brewster-adjacent 60°: 0.0892
        assert!((dielectric(1.0, 1.5).0 - 0.04).abs() < 1e-6);
        assert!((dielectric(45f32.to_radians().cos(), 1.5).0 - 0.050_23).abs() < 1e-4);
        assert!((dielectric(60f32.to_radians().cos(), 1.5).0 - 0.089_2).abs() < 2e-4);
        // total internal reflection from inside beyond the critical angle asin(1/1.5) = 41.8°
        assert_eq!(dielectric(-(45f32.to_radians().cos()), 1.5).0, 1.0);
        // reciprocity of transmission: 1 − F is the same from both sides for matching angles
        let (f_out, cos_t, _) = dielectric(0.8, 1.5);
        let (f_in, _, _) = dielectric(-cos_t, 1.5);
        assert!((f_out - f_in).abs() < 1e-5);
    }

    #[test]
    fn conductor_limits() {
        // κ = 0 reduces to the dielectric formula
        for c in [1.0, 0.7, 0.3] {
            assert!((conductor1(c, 1.5, 0.0) - dielectric(c, 1.5).0).abs() < 1e-5);
        }
        // normal incidence: ((η−1)² + κ²) / ((η+1)² + κ²)
        let (e, k) = (0.2f32, 3.9f32);
        let r0 = ((e - 1.0).powi(2) + k * k) / ((e + 1.0).powi(2) + k * k);
        assert!((conductor1(1.0, e, k) - r0).abs() < 1e-5);
        // grazing: 1
        assert!((conductor1(0.0, e, k) - 1.0).abs() < 1e-4);
    }

    #[test]
    fn diffuse_reflectance_of_glass() {
        // F_dr for n = 1.5 from outside ≈ 0.092; from inside (1/1.5) ≈ 0.596 (1 − (1 − 0.092)/1.5²)
        let out = diffuse_reflectance(1.5);
        assert!((out - 0.0918).abs() < 2e-3, "{out}");
        let inside = diffuse_reflectance(1.0 / 1.5);
        assert!(
            (inside - (1.0 - (1.0 - out) / 2.25)).abs() < 2e-3,
            "{inside}"
        );
    }
}
