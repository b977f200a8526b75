//! Rectangle lights sampled by solid angle (Ureña, Fajardo and King 2013, "An Area-Preserving
//! Parametrization for Spherical Rectangles"), and by area where that is fragile:
//! - `pdf_li` integrates to one over the directions toward the light (quadrature over the rectangle with the
//!   Jacobian A |cos θ_l| / d², and Monte Carlo over a cone or the sphere of directions);
//! - `sample_li` follows `pdf_li` (chi-square) from points close, far, oblique, near the plane (on both sides
//!   of the solid-angle threshold) and behind a one-sided light; every sample carries its own pdf, normal,
//!   radiance and a direction that meets the rectangle at `dist`;
//! - next-event estimation from the rectangle gives the irradiance of Lambert's closed form for a polygon
//!   (itself checked against the classical corner form factor), and with less variance than the same
//!   rectangle sampled by area as two triangle lights (the light before this change);
//! - a scene's emitting `quad` becomes one rectangle light, a box's faces six, and the renderers agree on a
//!   box lit by a large rectangle: path and BDPT (which sample it by solid angle) against the light tracer
//!   (which never does) and against the path tracer with the same light as two triangle lights.
mod common;

use common::blocks::{block_stats, grid_cell, region_mean};
use common::chi2::{integrate_rect, ChiResult, ChiSquare, Draw, Quadrature};
use common::{assert_agree_resolved, scenes, settings, MeanStderr};
use glam::{DVec3, Vec3};
use std::f64::consts::PI;
use veach::geometry::Mesh;
use veach::integrators::IntegratorKind;
use veach::light::SOLID_ANGLE_SAMPLING_MIN;
use veach::light::{AreaEmission, Light, RectangleLight, TriangleLight};
use veach::math::Frame;
use veach::render::RenderOutput;
use veach::sampling::spherical_rectangle::{RectangleFrame, SphericalRectangle};
use veach::sampling::warp::{square_to_uniform_cone, square_to_uniform_sphere, uniform_cone_pdf};
use veach::sampling::Sampler;
use veach::scene::Scene;

/// Chi-square tests in this file, each at the Šidák-corrected level (1% overall).
const CHI2_TESTS: usize = 11;

fn emission(two_sided: bool) -> AreaEmission {
    AreaEmission {
        radiance: Vec3::new(1.5, 3.0, 0.75),
        two_sided,
    }
}

/// A 1.2 × 0.7 rectangle in general position (edges along no axis).
fn test_rect(two_sided: bool) -> RectangleLight {
    let ex = 1.2 * Vec3::new(0.8, 0.0, 0.6);
    let ey = 0.7 * Vec3::new(0.36, 0.8, -0.48);
    RectangleLight::new(
        Vec3::new(-0.4, -0.3, 1.1),
        ex,
        ey,
        ex.cross(ey).normalize(),
        emission(two_sided),
    )
    .expect("perpendicular edges")
}

fn center(l: &RectangleLight) -> Vec3 {
    l.corner + 0.5 * (l.ex + l.ey)
}

/// Reference points around [`test_rect`]: (name, point, whether it is sampled by solid angle).
fn reference_points(l: &RectangleLight) -> Vec<(&'static str, Vec3, bool)> {
    let (c, n) = (center(l), l.n);
    let (ux, uy) = (l.ex.normalize(), l.ey.normalize());
    vec![
        ("close, over the centre", c + 0.05 * n, true),
        (
            "over a corner",
            l.corner + 0.1 * ux + 0.05 * uy + 0.4 * n,
            true,
        ),
        ("medium, off centre", c + 0.3 * ux + 0.8 * n, true),
        ("far", c + 3.0 * ux + 15.0 * n, true),
        (
            "oblique, beside",
            l.corner - 0.6 * ux + 0.2 * uy + 0.15 * n,
            true,
        ),
        (
            "near the plane, beside",
            l.corner - 0.05 * ux + 0.3 * uy + 0.02 * n,
            true,
        ),
        (
            "grazing, beside",
            l.corner - 0.3 * ux + 0.3 * uy + 1e-4 * n,
            true,
        ),
        (
            "in the plane's skin, beside",
            l.corner - 0.3 * ux + 0.3 * uy + 1e-5 * n,
            false,
        ),
        ("behind", c + 0.2 * uy - 0.4 * n, true),
        ("very far", c + 300.0 * n, false),
    ]
}

/// Rectangle coordinates (s, t) of a point in the rectangle's plane, in double precision.
fn st_of(l: &RectangleLight, p: Vec3) -> (f64, f64) {
    let q = (p - l.corner).as_dvec3();
    let (ex, ey) = (l.ex.as_dvec3(), l.ey.as_dvec3());
    (
        q.dot(ex) / ex.length_squared(),
        q.dot(ey) / ey.length_squared(),
    )
}

fn point_at(l: &RectangleLight, s: f64, t: f64) -> DVec3 {
    l.corner.as_dvec3() + s * l.ex.as_dvec3() + t * l.ey.as_dvec3()
}

/// The rectangle's unit normal in double precision (the f32 `n`, off by ~6e-8, would misplace points
/// 1e-4 above the plane by 0.1%).
fn normal64(l: &RectangleLight) -> DVec3 {
    l.ex.as_dvec3().cross(l.ey.as_dvec3()).normalize()
}

/// dω / ds dt at the rectangle point (s, t) seen from `p`: A |cos θ_l| / d² (computed here, in f64).
fn jacobian(l: &RectangleLight, p: Vec3, s: f64, t: f64) -> f64 {
    let to = point_at(l, s, t) - p.as_dvec3();
    let d2 = to.length_squared();
    let area = l.ex.as_dvec3().cross(l.ey.as_dvec3()).length();
    area * (to.dot(normal64(l)).abs() / d2.sqrt()) / d2
}

/// The rectangle's solid angle seen from `p` as the quadrature of the Jacobian, independent of the code
/// under test.
fn solid_angle_quadrature(l: &RectangleLight, p: Vec3) -> f64 {
    integrate_rect(
        &|s, t| jacobian(l, p, s, t),
        [0.0, 1.0],
        [0.0, 1.0],
        1e-10,
        1e-14,
    )
}

/// Where the ray from `p` along `w` meets the rectangle (widened by `margin` in s and t), as (s, t,
/// distance), in f64.
fn hit_within(l: &RectangleLight, p: Vec3, w: Vec3, margin: f64) -> Option<(f64, f64, f64)> {
    let (o, w, n) = (p.as_dvec3(), w.as_dvec3(), normal64(l));
    let den = w.dot(n);
    if den == 0.0 {
        return None;
    }
    let t = (l.corner.as_dvec3() - o).dot(n) / den;
    if t <= 0.0 {
        return None;
    }
    let q = o + t * w - l.corner.as_dvec3();
    let (ex, ey) = (l.ex.as_dvec3(), l.ey.as_dvec3());
    let (a, b) = (
        q.dot(ex) / ex.length_squared(),
        q.dot(ey) / ey.length_squared(),
    );
    let range = -margin..=1.0 + margin;
    (range.contains(&a) && range.contains(&b)).then_some((a, b, t))
}

fn hit(l: &RectangleLight, p: Vec3, w: Vec3) -> Option<(f64, f64, f64)> {
    hit_within(l, p, w, 0.0)
}

fn check(name: &str, r: ChiResult) {
    assert!(
        r.success_fraction > 0.99,
        "{name}: only {:.3} of the samples succeeded",
        r.success_fraction
    );
    r.assert_passes(name, CHI2_TESTS);
}

fn monte_carlo(n: usize, key: u64, mut f: impl FnMut(&mut Sampler) -> f64) -> MeanStderr {
    let batches = 100;
    let mut means = Vec::with_capacity(batches);
    for b in 0..batches {
        let mut s = Sampler::new(0x2EC7, key, b as u64, 5);
        means.push((0..n / batches).map(|_| f(&mut s)).sum::<f64>() / (n / batches) as f64);
    }
    MeanStderr::of(&means)
}

fn assert_mc(what: &str, m: MeanStderr, expected: f64, max_rel_stderr: f64) {
    assert!(
        m.stderr < max_rel_stderr * expected.abs(),
        "{what}: standard error {:.2e} too large for a meaningful test",
        m.stderr
    );
    assert!(
        m.contains(expected, 4.0),
        "{what}: {:.6} ± {:.6} vs {expected:.6} ({:.2} σ)",
        m.mean,
        m.stderr,
        (m.mean - expected) / m.stderr
    );
}

#[test]
fn the_reference_points_cover_both_sampling_modes() {
    let l = test_rect(false);
    for (name, p, solid) in reference_points(&l) {
        let sr = SphericalRectangle::new(&RectangleFrame::new(l.corner, l.ex, l.ey), p);
        assert_eq!(sr.is_some(), solid, "{name}: sampled by solid angle?");
        // the light uses it only where its solid angle may reach SOLID_ANGLE_SAMPLING_MIN: A / d_min² with
        // the nearest point found here by brute force over the rectangle
        let d_min2 = (0..=200)
            .flat_map(|i| (0..=200).map(move |j| (i as f64 / 200.0, j as f64 / 200.0)))
            .map(|(s, t)| (point_at(&l, s, t) - p.as_dvec3()).length_squared())
            .fold(f64::INFINITY, f64::min);
        let gate = l.area as f64 >= SOLID_ANGLE_SAMPLING_MIN as f64 * d_min2;
        assert_eq!(
            l.samples_solid_angle(p),
            gate,
            "{name}: light's choice of solid-angle sampling (A / d_min² = {})",
            l.area as f64 / d_min2
        );
        let sr = sr.filter(|_| gate);
        // where the spherical rectangle is used, its solid angle is the quadrature's
        if let Some(sr) = sr {
            let q = solid_angle_quadrature(&l, p);
            assert!(
                (sr.solid_angle() - q).abs() < 1e-6 * q,
                "{name}: solid angle {} vs quadrature {q}",
                sr.solid_angle()
            );
            // and pdf_li is its inverse at every point of the light
            for (s, t) in [(0.1, 0.2), (0.9, 0.5), (0.5, 0.99)] {
                let pdf = l.pdf_li(p, point_at(&l, s, t).as_vec3(), l.n) as f64;
                assert!(
                    (pdf * q - 1.0).abs() < 1e-5,
                    "{name}: pdf_li {pdf} vs 1/Ω {}",
                    1.0 / q
                );
            }
        }
    }
}

#[test]
fn pdf_li_integrates_to_one() {
    let l = test_rect(false);
    for (k, (name, p, solid)) in reference_points(&l).into_iter().enumerate() {
        // Area-sampled densities carry the f32 rounding of the light's normal and points (~3e-8 of the
        // distance d) through cos θ_l ≈ h / d, for a point at height h above the plane: 3e-8 d / h relative.
        let h = (p.as_dvec3() - l.corner.as_dvec3()).dot(normal64(&l)).abs();
        let d_max = (0..4)
            .map(|i| (point_at(&l, (i % 2) as f64, (i / 2) as f64) - p.as_dvec3()).length())
            .fold(0.0, f64::max);
        let tol = 2e-5 + 3e-8 * d_max / h;
        // over the rectangle, with dω = A |cos θ_l| / d² ds dt: adaptive cubature, or where the density
        // is the area density, whose f32 rounding keeps the cubature from converging, a 256² midpoint grid
        // (the integrand is then 1 up to that rounding)
        let f = |s: f64, t: f64| {
            l.pdf_li(p, point_at(&l, s, t).as_vec3(), l.n) as f64 * jacobian(&l, p, s, t)
        };
        let total = if solid {
            integrate_rect(&f, [0.0, 1.0], [0.0, 1.0], 1e-7, 1e-10)
        } else {
            let n = 256;
            let mid = |i: usize| (i as f64 + 0.5) / n as f64;
            (0..n * n).map(|i| f(mid(i % n), mid(i / n))).sum::<f64>() / (n * n) as f64
        };
        assert!(
            (total - 1.0).abs() < tol,
            "{name}: ∫ pdf_li dω = {total} by quadrature (tolerance {tol:.1e})"
        );
        // over directions: uniform in a cone holding the rectangle, or over the sphere when it is wide
        let dirs: Vec<Vec3> = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
            .iter()
            .map(|&(s, t)| (point_at(&l, s, t).as_vec3() - p).normalize())
            .collect();
        let axis = (center(&l) - p).normalize();
        let cos_max = dirs.iter().map(|d| d.dot(axis)).fold(1.0f32, f32::min) - 1e-3;
        // (skipped where the light fills under 1% of the directions drawn: the quadrature covers those)
        let omega = solid_angle_quadrature(&l, p);
        let m = if cos_max > 0.05 {
            if omega * (uniform_cone_pdf(cos_max) as f64) < 0.01 {
                continue;
            }
            let frame = Frame::from_normal(axis);
            let p_cone = uniform_cone_pdf(cos_max) as f64;
            monte_carlo(2_000_000, k as u64, |s| {
                let w = frame.to_world(square_to_uniform_cone(s.next_2d(), cos_max));
                hit(&l, p, w).map_or(0.0, |(a, b, _)| {
                    l.pdf_li(p, point_at(&l, a, b).as_vec3(), l.n) as f64 / p_cone
                })
            })
        } else {
            if omega / (4.0 * PI) < 0.01 {
                continue;
            }
            monte_carlo(2_000_000, k as u64, |s| {
                let w = square_to_uniform_sphere(s.next_2d());
                hit(&l, p, w).map_or(0.0, |(a, b, _)| {
                    l.pdf_li(p, point_at(&l, a, b).as_vec3(), l.n) as f64 * 4.0 * PI
                })
            })
        };
        assert_mc(
            &format!("{name}: ∫ pdf_li dω over directions"),
            m,
            1.0,
            1e-2,
        );
    }
}

#[test]
fn sample_li_matches_pdf_li() {
    let chi = ChiSquare::default();
    let mut tested = 0;
    for two_sided in [false, true] {
        let l = test_rect(two_sided);
        for (name, p, _) in reference_points(&l) {
            // the chi-square tests run on one-sided lights, and for a two-sided one from behind
            let chi_test = !two_sided || name == "behind";
            if chi_test {
                // Histogrammed by where samples land on the rectangle, (s, t) ↦ (z = 2s − 1, φ = 2πt), an
                // equal-area map of the unit square onto the sphere (dω' = 4π ds dt): the support is the whole
                // sphere, with no boundary for the quadrature to miss. A solid-angle density p_ω at p is
                // p_ω · A |cos θ_l| / d² per unit (s, t) area.
                let r = chi.run_draws(
                    |_, u| {
                        l.sample_li(p, u).map_or(Draw::Failed, |s| {
                            let (a, b) = st_of(&l, s.p);
                            let z = (2.0 * a - 1.0).clamp(-1.0, 1.0);
                            let phi = 2.0 * PI * b.clamp(0.0, 1.0 - 1e-9);
                            let r = (1.0 - z * z).max(0.0).sqrt();
                            Draw::Dir(DVec3::new(r * phi.cos(), r * phi.sin(), z).as_vec3())
                        })
                    },
                    |d| {
                        let a = (d.z as f64 + 1.0) * 0.5;
                        let mut phi = (d.y as f64).atan2(d.x as f64);
                        if phi < 0.0 {
                            phi += 2.0 * PI;
                        }
                        let b = phi / (2.0 * PI);
                        l.pdf_li(p, point_at(&l, a, b).as_vec3(), l.n) as f64
                            * jacobian(&l, p, a, b)
                            / (4.0 * PI)
                    },
                    Quadrature::Midpoint { sub: 16 },
                );
                assert!(
                    r.zero_pdf_hits.is_empty(),
                    "{name}: samples where the pdf is zero"
                );
                check(
                    &format!("rectangle sample_li, {name}, two-sided {two_sided}"),
                    r,
                );
                tested += 1;
            }
            // every sample: on the rectangle, where wi and dist point, with its own pdf, normal, radiance
            let mut rng = Sampler::new(17, 0, 0, 0);
            for _ in 0..10_000 {
                let s = l.sample_li(p, rng.next_2d()).expect("sample_li");
                let (a, b) = st_of(&l, s.p);
                assert!((-1e-5..=1.0 + 1e-5).contains(&a) && (-1e-5..=1.0 + 1e-5).contains(&b));
                let dist = (s.p - p).length();
                assert!(
                    (p + s.wi * s.dist - s.p).length() < 1e-5 * (1.0 + dist),
                    "{name}"
                );
                // (where a grazing ray meets the plane is ill-conditioned: the error of the f32 direction
                // grows by 1 / |cos θ_l| there)
                let cos = s.wi.dot(l.n).abs() as f64;
                let (_, _, t) = hit_within(&l, p, s.wi, 1e-5 / cos)
                    .unwrap_or_else(|| panic!("{name}: the sampled direction misses the light"));
                assert!(
                    (t - s.dist as f64).abs() < 1e-5 * (1.0 + t) / cos,
                    "{name}: {t} vs {}",
                    s.dist
                );
                let pdf = l.pdf_li(p, s.p, s.n);
                assert!(
                    (s.pdf - pdf).abs() <= 1e-5 * pdf,
                    "{name}: {} vs {pdf}",
                    s.pdf
                );
                assert_eq!(s.n, l.n);
                assert_eq!(s.li, l.emission.le(s.n, -s.wi));
                assert!(!s.delta);
                // one-sided: dark from behind; two-sided: lit from both sides
                let front = (p - l.corner).dot(l.n) > 0.0;
                assert_eq!(s.li != Vec3::ZERO, front || two_sided, "{name}");
            }
        }
    }
    assert_eq!(tested, CHI2_TESTS);
}

/// Lambert's irradiance from a uniform polygon (Lambert 1760; e.g. Arvo 1995, "Applications of irradiance
/// tensors", eq. 1): E / L = ½ Σ_i Θ_i (n · u_i), with Θ_i the angle between the directions to consecutive
/// vertices and u_i the unit normal of the plane through them, for a polygon wholly above the horizon of a
/// receiver with normal n at p.
fn lambert_irradiance(vertices: &[DVec3], p: DVec3, n: DVec3) -> f64 {
    let r: Vec<DVec3> = vertices.iter().map(|v| (*v - p).normalize()).collect();
    let mut sum = 0.0;
    for i in 0..r.len() {
        let (a, b) = (r[i], r[(i + 1) % r.len()]);
        sum += a.dot(b).clamp(-1.0, 1.0).acos() * n.dot(a.cross(b).normalize());
    }
    0.5 * sum.abs()
}

/// The form factor from a receiver parallel to a rectangle a × b, under one of its corners at height h
/// (Howell's catalogue of configuration factors, C-11): F = 1/(2π) [A/√(1+A²) atan(B/√(1+A²)) +
/// B/√(1+B²) atan(A/√(1+B²))], A = a/h, B = b/h; the irradiance is π F L.
fn corner_form_factor(a: f64, b: f64, h: f64) -> f64 {
    let (a, b) = (a / h, b / h);
    let (sa, sb) = ((1.0 + a * a).sqrt(), (1.0 + b * b).sqrt());
    (a / sa * (b / sa).atan() + b / sb * (a / sb).atan()) / (2.0 * PI)
}

#[test]
fn lambert_formula_matches_the_corner_form_factor() {
    for (a, b, h) in [(1.0, 1.0, 1.0), (0.5, 2.0, 0.3), (3.0, 0.2, 4.0)] {
        let v = [
            DVec3::new(0.0, 0.0, h),
            DVec3::new(a, 0.0, h),
            DVec3::new(a, b, h),
            DVec3::new(0.0, b, h),
        ];
        let e = lambert_irradiance(&v, DVec3::ZERO, DVec3::Z);
        let want = PI * corner_form_factor(a, b, h);
        assert!((e - want).abs() < 1e-12, "{a} × {b} at {h}: {e} vs {want}");
    }
}

/// The NEE estimate of irradiance at `p` (normal `n`): Li |cos θ| / p_ω averaged, channel 0.
fn nee_irradiance(
    light: &Light,
    p: Vec3,
    n: Vec3,
    samples: usize,
    key: u64,
) -> (MeanStderr, MeanStderr) {
    // per batch: the estimate's mean, and the per-sample variance (for the variance comparison)
    let batches = 100;
    let per = samples / batches;
    let (mut means, mut vars) = (Vec::new(), Vec::new());
    for b in 0..batches {
        let mut s = Sampler::new(0x1EE, key, b as u64, 3);
        let (mut sum, mut sum2) = (0.0f64, 0.0f64);
        for _ in 0..per {
            let x = light.sample_li(p, s.next_2d()).map_or(0.0, |ls| {
                ls.li.x as f64 * ls.wi.dot(n).max(0.0) as f64 / ls.pdf as f64
            });
            sum += x;
            sum2 += x * x;
        }
        let mean = sum / per as f64;
        means.push(mean);
        vars.push((sum2 / per as f64 - mean * mean) * per as f64 / (per - 1) as f64);
    }
    (MeanStderr::of(&means), MeanStderr::of(&vars))
}

#[test]
fn nee_gives_the_analytic_irradiance() {
    let l = test_rect(false);
    let light = Light::Rectangle(l.clone());
    let corners: Vec<DVec3> = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
        .map(|(s, t)| point_at(&l, s, t))
        .to_vec();
    let (c, n) = (center(&l), l.n);
    let (ux, uy) = (l.ex.normalize(), l.ey.normalize());
    // receivers facing the emitting side, with the whole rectangle above their horizon
    let cases = [
        ("close, parallel", c + 0.05 * n, -n),
        (
            "medium, tilted",
            c + 0.3 * ux + 0.8 * n,
            (-n + 0.3 * uy).normalize(),
        ),
        ("far, parallel", c + 3.0 * ux + 15.0 * n, -n),
        (
            "beside, facing the light",
            l.corner - 0.6 * ux + 0.2 * uy + 0.15 * n,
            (ux - 0.5 * n).normalize(),
        ),
        (
            "near the plane, beside",
            l.corner - 0.05 * ux + 0.3 * uy + 0.02 * n,
            ux,
        ),
        (
            "in the plane's skin (area sampled)",
            l.corner - 0.3 * ux + 0.3 * uy + 1e-3 * n,
            ux,
        ),
    ];
    for (k, (name, p, nr)) in cases.into_iter().enumerate() {
        assert!(corners
            .iter()
            .all(|v| (*v - p.as_dvec3()).dot(nr.as_dvec3()) > 0.0));
        let want = l.emission.radiance.x as f64
            * lambert_irradiance(&corners, p.as_dvec3(), nr.as_dvec3());
        let (m, _) = nee_irradiance(&light, p, nr, 400_000, k as u64);
        assert_mc(&format!("{name}: NEE irradiance"), m, want, 5e-3);
    }
}

#[test]
fn solid_angle_sampling_has_less_variance_than_area_sampling() {
    // a 2 × 2 light 0.25 above a receiver under its centre, facing it: large and near
    let em = emission(false);
    let (corner, ex, ey) = (
        Vec3::new(-1.0, 0.25, -1.0),
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 2.0),
    );
    let n = ex.cross(ey).normalize();
    assert_eq!(n, Vec3::NEG_Y);
    let rect = Light::Rectangle(RectangleLight::new(corner, ex, ey, n, em).unwrap());
    // the same light as the two triangle lights a quad used to become, picked by power (1/2 each)
    let m = Mesh::quad(corner, ex, ey);
    let tris: Vec<Light> = (0..2)
        .map(|i| Light::Triangle(TriangleLight::new(m.triangle(i), n, em)))
        .collect();
    let (p, nr) = (Vec3::new(0.3, 0.0, -0.2), Vec3::Y);
    let corners: Vec<DVec3> = [corner, corner + ex, corner + ex + ey, corner + ey]
        .map(|v| v.as_dvec3())
        .to_vec();
    let want = em.radiance.x as f64 * lambert_irradiance(&corners, p.as_dvec3(), nr.as_dvec3());

    let (m_rect, v_rect) = nee_irradiance(&rect, p, nr, 1_000_000, 1);
    // area sampling: a triangle with probability 1/2, then a point on it by area
    let batches = 100;
    let per = 10_000;
    let (mut means, mut vars) = (Vec::new(), Vec::new());
    for b in 0..batches {
        let mut s = Sampler::new(0x1EE, 2, b as u64, 3);
        let (mut sum, mut sum2) = (0.0f64, 0.0f64);
        for _ in 0..per {
            let tri = &tris[(s.next_1d() * 2.0).min(1.0) as usize];
            let x = tri.sample_li(p, s.next_2d()).map_or(0.0, |ls| {
                ls.li.x as f64 * ls.wi.dot(nr).max(0.0) as f64 / (0.5 * ls.pdf as f64)
            });
            sum += x;
            sum2 += x * x;
        }
        let mean = sum / per as f64;
        means.push(mean);
        vars.push((sum2 / per as f64 - mean * mean) * per as f64 / (per - 1) as f64);
    }
    let (m_area, v_area) = (MeanStderr::of(&means), MeanStderr::of(&vars));
    // both unbiased ...
    assert_mc("solid-angle sampling: irradiance", m_rect, want, 5e-3);
    assert_mc("area sampling: irradiance", m_area, want, 5e-3);
    // ... and the per-sample variance of solid-angle sampling is below half that of area sampling, each
    // bounded by 4 standard errors of its batch estimates
    let hi_rect = v_rect.mean + 4.0 * v_rect.stderr;
    let lo_area = v_area.mean - 4.0 * v_area.stderr;
    assert!(
        hi_rect < 0.5 * lo_area,
        "per-sample variance: solid angle {:.4e} ± {:.1e}, area {:.4e} ± {:.1e}",
        v_rect.mean,
        v_rect.stderr,
        v_area.mean,
        v_area.stderr
    );
    eprintln!(
        "per-sample variance of NEE irradiance: solid angle {:.4e} ± {:.1e}, area {:.4e} ± {:.1e} \
         (ratio {:.3})",
        v_rect.mean,
        v_rect.stderr,
        v_area.mean,
        v_area.stderr,
        v_rect.mean / v_area.mean
    );
}

#[test]
fn emitting_quads_and_boxes_become_rectangle_lights() {
    // the test scenes' quad lights are rectangles (so every test rendering them samples by solid angle)
    let scene = scenes::small_cornell(8, true, true);
    let rects = scene
        .lights
        .iter()
        .filter(|l| matches!(l, Light::Rectangle(_)))
        .count();
    assert_eq!(rects, 1);
    assert_eq!(scene.lights.len(), 2); // the rectangle and the point light
                                       // a box: six rectangles, and every triangle hit maps to the light of its own face
    let mut b = scenes::open_box(8, 0.3, 0.0);
    let white = b.material_id("white").unwrap();
    let mut cube = Mesh::cube();
    cube.transform(
        &veach::math::Transform::new(
            glam::Mat4::from_rotation_y(0.4) * glam::Mat4::from_scale(Vec3::splat(0.2)),
        )
        .unwrap(),
    );
    b.mesh("glowing box", cube, white, scenes::emission(2.0));
    // and a mesh of two unrelated triangles stays two triangle lights
    let mut two = Mesh::quad(Vec3::new(-0.5, -0.9, -0.5), Vec3::X * 0.3, Vec3::Z * 0.3);
    two.positions[3] += Vec3::new(0.05, 0.0, 0.0); // a trapezoid
    b.mesh("trapezoid", two, white, scenes::emission(1.0));
    let scene = b.build().unwrap();
    let kinds: Vec<&str> = scene
        .lights
        .iter()
        .map(|l| match l {
            Light::Rectangle(_) => "rectangle",
            Light::Triangle(_) => "triangle",
            _ => "other",
        })
        .collect();
    assert_eq!(
        kinds,
        [["rectangle"; 6].as_slice(), &["triangle"; 2]].concat()
    );
    // power: the box's six faces of 0.4 × 0.4, one-sided, π A L each
    let power: f32 = scene.lights[..6].iter().map(|l| l.power().x).sum();
    assert!((power - 6.0 * 0.16 * PI as f32 * 2.0).abs() < 1e-4 * power);
    // rays toward each face's centre hit a triangle whose light is that face's rectangle
    for (i, l) in scene.lights[..6].iter().enumerate() {
        let Light::Rectangle(r) = l else {
            unreachable!()
        };
        let target = r.corner + 0.3 * r.ex + 0.6 * r.ey;
        let o = target + 0.5 * r.n;
        let ray = veach::math::Ray::new(o, -r.n, 1.0);
        let si = scene.intersect(&ray).expect("the face");
        assert_eq!(si.light, Some(i as u32), "face {i}");
    }
}

// ---------------------------------------------------------------------------------------------------------
// renders

const RES: u32 = 16;
const BLOCKS: usize = 24;

/// The open box lit by a large 1.8 × 1.8 light just below the ceiling, as one rectangle (`rect`) or as
/// two single-triangle meshes (triangle lights, sampled by area).
fn big_light_box(rect: bool) -> Scene {
    let mut b = scenes::open_box(RES, 0.9, 0.0); // its own light quad dark
    let white = b.material_id("white").unwrap();
    let m = Mesh::quad(
        Vec3::new(-0.9, 0.985, -0.9),
        Vec3::new(1.8, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 1.8),
    );
    if rect {
        b.mesh("light", m, white, scenes::emission(2.0));
    } else {
        for t in 0..2 {
            let tri = Mesh {
                indices: vec![m.indices[t]],
                ..m.clone()
            };
            b.mesh("light", tri, white, scenes::emission(2.0));
        }
    }
    let scene = b.build().unwrap();
    let want = if rect { "rectangle" } else { "triangle" };
    assert!(scene.lights.iter().all(|l| match l {
        Light::Rectangle(_) => want == "rectangle",
        Light::Triangle(_) => want == "triangle",
        _ => false,
    }));
    scene
}

fn estimate(scene: &Scene, kind: IntegratorKind, spp: u32, seed: u64) -> Vec<MeanStderr> {
    let s = settings(kind, spp, 4, seed);
    block_stats(scene, &s, BLOCKS, |out: &RenderOutput| {
        let img = out.film.image();
        let mut v = vec![region_mean(&img, RES, 1.0, |_, _| true)];
        for q in 0..4 {
            v.push(region_mean(&img, RES, 1.0, |x, y| {
                grid_cell(x, y, RES, RES, 2) == q
            }));
        }
        v
    })
}

#[test]
fn renderers_agree_under_a_large_rectangle_light() {
    let rect = big_light_box(true);
    let tris = big_light_box(false);
    let path_rect = estimate(&rect, IntegratorKind::Path, 32, 1);
    let bdpt_rect = estimate(&rect, IntegratorKind::Bdpt, 8, 2);
    let light = estimate(&rect, IntegratorKind::Light, 32, 3);
    let path_tris = estimate(&tris, IntegratorKind::Path, 32, 4);
    let names = [
        "whole image",
        "quadrant 0",
        "quadrant 1",
        "quadrant 2",
        "quadrant 3",
    ];
    for (i, name) in names.iter().enumerate() {
        assert_agree_resolved(
            &path_rect[i],
            &path_tris[i],
            4.0,
            0.03,
            &format!("path, rectangle vs triangles: {name}"),
        );
        assert_agree_resolved(
            &path_rect[i],
            &light[i],
            4.0,
            0.03,
            &format!("path vs light tracer: {name}"),
        );
        assert_agree_resolved(
            &bdpt_rect[i],
            &light[i],
            4.0,
            0.03,
            &format!("bdpt vs light tracer: {name}"),
        );
    }
    // and the rectangle's solid-angle sampling is the less noisy one for the path tracer
    eprintln!(
        "whole image, path tracer: rectangle {:.5} ± {:.5}, triangles {:.5} ± {:.5}",
        path_rect[0].mean, path_rect[0].stderr, path_tris[0].mean, path_tris[0].stderr
    );
}
