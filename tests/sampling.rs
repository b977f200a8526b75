//! Every sampling routine against its density (test pyramid, level 1):
//! (a) each warp's pdf integrates to 1 over its domain (midpoint quadrature on grids whose cell edges fall on
//!     the support's boundary, so the quadrature is exact up to f32 rounding of the pdf values);
//! (b) the samples of each warp follow its pdf (chi-square, Šidák-corrected over every chi-square test here);
//! (c) the diffuse BSDF through `SurfaceBsdf`: sample vs pdf, and `weight`, `f`, `pdf_rev` consistent with
//!     `eval` and `pdf`;
//! (d) lights: `sample_li` vs `pdf_li`, `sample_le` vs `pdf_le`, `pdf_li` integrating to 1 over the directions
//!     that reach the light, `power()` equal to the integrated emitted flux;
//! (e) the thin-lens camera: `sample_wi` follows the density of lens points, importance integrates to 1.
mod common;

use common::chi2::{ChiResult, ChiSquare};
use common::MeanStderr;
use glam::{Vec2, Vec3};
use std::f64::consts::PI;
use veach::bsdf::{Bsdf, Diffuse, SurfaceBsdf, TransportMode};
use veach::camera::Camera;
use veach::geometry::{intersect_triangle, Sphere, TriangleData};
use veach::light::{AreaEmission, Light, PointLight, SphereLight, TriangleLight};
use veach::math::Frame;
use veach::sampling::warp::*;
use veach::sampling::Sampler;

/// Number of chi-square tests in this file: each runs at the Šidák-corrected level, 1% overall.
const CHI2_TESTS: usize = 41;

/// Relative accuracy of a quadrature that is exact in real arithmetic: what remains is the f32 rounding of
/// the pdf values (2⁻²⁴ ≈ 6e-8 relative each) and of the directions they are evaluated at.
const EXACT_QUADRATURE_TOL: f64 = 1e-6;

fn check(name: &str, r: ChiResult) {
    assert!(
        r.success_fraction > 0.5,
        "{name}: only {:.3} of the samples succeeded: the test would say little",
        r.success_fraction
    );
    r.assert_passes(name, CHI2_TESTS);
}

fn dir(z: f64, phi: f64) -> Vec3 {
    let s = (1.0 - z * z).max(0.0).sqrt();
    Vec3::new((s * phi.cos()) as f32, (s * phi.sin()) as f32, z as f32)
}

/// ∫ f dω over the sphere by the midpoint rule in (z = cos θ, φ), where dω = dz dφ; `nz` cells in z, so the
/// cell edges are the multiples of 2/nz in [-1, 1].
fn integrate_sphere(nz: usize, nphi: usize, f: impl Fn(Vec3) -> f64) -> f64 {
    let dz = 2.0 / nz as f64;
    let dphi = 2.0 * PI / nphi as f64;
    let mut sum = 0.0;
    for i in 0..nz {
        let z = -1.0 + (i as f64 + 0.5) * dz;
        let mut row = 0.0;
        for j in 0..nphi {
            row += f(dir(z, (j as f64 + 0.5) * dphi));
        }
        sum += row;
    }
    sum * dz * dphi
}

/// The same in a frame whose pole is `n`: for integrands that depend on the angle to `n` (emission lobes),
/// so that the horizon n·w = 0 is a cell edge.
fn integrate_sphere_about(n: Vec3, nz: usize, nphi: usize, f: impl Fn(Vec3) -> f64) -> f64 {
    let frame = Frame::from_normal(n);
    integrate_sphere(nz, nphi, |d| f(frame.to_world(d)))
}

fn assert_close(what: &str, got: f64, want: f64, rel: f64) {
    assert!(
        (got - want).abs() <= rel * want.abs(),
        "{what}: {got:.9} vs {want:.9} (relative error {:.2e} > {rel:.1e})",
        ((got - want) / want).abs()
    );
}

/// Mean ± standard error of `n` Monte Carlo estimates `f(sampler)` from a fixed stream.
fn monte_carlo(n: usize, key: u64, mut f: impl FnMut(&mut Sampler) -> f64) -> MeanStderr {
    // accumulate in batches of equal size, so the standard error comes from many independent batch means
    let batches = 100;
    let per = n / batches;
    let mut means = Vec::with_capacity(batches);
    for b in 0..batches {
        let mut s = Sampler::new(0x5EED, key, b as u64, 7);
        let mut acc = 0.0;
        for _ in 0..per {
            acc += f(&mut s);
        }
        means.push(acc / per as f64);
    }
    MeanStderr::of(&means)
}

/// A Monte Carlo estimate must contain `expected` within 4 standard errors, and that standard error must be
/// below 0.5% of it (or the test could not see a bias of a few percent).
fn assert_mc(what: &str, m: MeanStderr, expected: f64) {
    assert!(
        m.stderr < 5e-3 * expected.abs(),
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

// ---------------------------------------------------------------------------------------------------------
// planar domains mapped onto the sphere by equal-area maps, so the sphere harness can test them

/// Disk → sphere, (r, θ) ↦ (z = 2r² − 1, φ = θ): dω = 4 dA, so the sphere density is p_disk / 4.
fn disk_to_sphere(p: Vec2) -> Vec3 {
    let r2 = p.length_squared() as f64;
    let phi = (p.y as f64).atan2(p.x as f64);
    dir(2.0 * r2 - 1.0, phi)
}

fn sphere_to_disk(d: Vec3) -> Vec2 {
    let r = ((d.z as f64 + 1.0) * 0.5).max(0.0).sqrt();
    let phi = (d.y as f64).atan2(d.x as f64);
    Vec2::new((r * phi.cos()) as f32, (r * phi.sin()) as f32)
}

/// Barycentric triangle → sphere: (b0, b1) ↦ (u = b0 + b1, v = b1 / u) ↦ (z = 2u − 1, φ = 2πv). The first map
/// has Jacobian u, the second dω = 4π du dv, so a barycentric density p becomes p · u / (4π) on the sphere, and
/// the triangle's diagonal edge maps to the pole: no cell boundary cuts the support.
fn bary_to_sphere(b: Vec2) -> Vec3 {
    let u = (b.x + b.y) as f64;
    let v = if u > 0.0 { b.y as f64 / u } else { 0.0 };
    dir(2.0 * u - 1.0, 2.0 * PI * v)
}

/// (b0, b1, u) of a sphere direction under [`bary_to_sphere`].
fn sphere_to_bary(d: Vec3) -> (Vec2, f64) {
    let u = ((d.z as f64 + 1.0) * 0.5).clamp(0.0, 1.0);
    let mut phi = (d.y as f64).atan2(d.x as f64);
    if phi < 0.0 {
        phi += 2.0 * PI;
    }
    let v = phi / (2.0 * PI);
    (Vec2::new((u * (1.0 - v)) as f32, (u * v) as f32), u)
}

/// The density `square_to_uniform_triangle` claims: 2 per unit of barycentric area (1/area on a triangle).
fn uniform_triangle_pdf(b: Vec2) -> f64 {
    if b.x >= 0.0 && b.y >= 0.0 && b.x + b.y <= 1.0 {
        2.0
    } else {
        0.0
    }
}

/// Barycentric coordinates (b1, b2) of a point in the plane of triangle v (p = b0 v0 + b1 v1 + b2 v2).
fn barycentric(v: &[Vec3; 3], p: Vec3) -> Vec2 {
    let (e1, e2, q) = (
        (v[1] - v[0]).as_dvec3(),
        (v[2] - v[0]).as_dvec3(),
        (p - v[0]).as_dvec3(),
    );
    let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (q1, q2) = (q.dot(e1), q.dot(e2));
    let det = d11 * d22 - d12 * d12;
    Vec2::new(
        ((d22 * q1 - d12 * q2) / det) as f32,
        ((d11 * q2 - d12 * q1) / det) as f32,
    )
}

// ---------------------------------------------------------------------------------------------------------
// (a) pdfs integrate to 1

#[test]
fn direction_warp_pdfs_integrate_to_one() {
    // 64 cells in z: the edges are the multiples of 1/32, which include z = 0 and every cos_max below
    type Pdf = Box<dyn Fn(Vec3) -> f64>;
    let cases: Vec<(&str, Pdf)> = vec![
        (
            "cosine hemisphere",
            Box::new(|d| square_to_cosine_hemisphere_pdf(d) as f64),
        ),
        ("uniform sphere", Box::new(|_| UNIFORM_SPHERE_PDF as f64)),
        (
            "uniform hemisphere",
            Box::new(|d| {
                if d.z > 0.0 {
                    UNIFORM_HEMISPHERE_PDF as f64
                } else {
                    0.0
                }
            }),
        ),
    ];
    for (name, pdf) in &cases {
        let i = integrate_sphere(64, 256, pdf);
        assert_close(name, i, 1.0, EXACT_QUADRATURE_TOL);
    }
    for cos_max in [0.96875f32, 0.875, 0.5, 0.0, -0.5] {
        let i = integrate_sphere(64, 256, |d| square_to_uniform_cone_pdf(d, cos_max) as f64);
        assert_close(
            &format!("uniform cone, cos_max {cos_max}"),
            i,
            1.0,
            EXACT_QUADRATURE_TOL,
        );
        // the constant that callers use directly agrees with the pdf function inside the cone
        assert_eq!(
            uniform_cone_pdf(cos_max),
            square_to_uniform_cone_pdf(Vec3::Z, cos_max)
        );
    }
}

#[test]
fn disk_and_triangle_pdfs_integrate_to_one() {
    // disk: polar midpoint rule over r ∈ [0, 1.25] (r = 1 is a cell edge), so density outside the disk would
    // show too; ∫ r dr is exact under the midpoint rule
    let (nr, nt) = (1000usize, 512usize);
    let (dr, dt) = (1.25 / nr as f64, 2.0 * PI / nt as f64);
    let mut sum = 0.0;
    for i in 0..nr {
        let r = (i as f64 + 0.5) * dr;
        for j in 0..nt {
            let t = (j as f64 + 0.5) * dt;
            let p = Vec2::new((r * t.cos()) as f32, (r * t.sin()) as f32);
            sum += square_to_disk_pdf(p) as f64 * r * dr * dt;
        }
    }
    assert_close("concentric disk", sum, 1.0, EXACT_QUADRATURE_TOL);

    // triangle: a TriangleLight's position density 1/area over the world triangle, with the area computed
    // independently in double precision, and the barycentric density the warp documents (2 per unit of
    // barycentric area) over the unit square in the coordinates of `bary_to_sphere` (Jacobian u: exact)
    let v = [
        Vec3::new(-0.5, -0.3, 1.2),
        Vec3::new(0.8, -0.1, 1.0),
        Vec3::new(0.1, 0.9, 1.5),
    ];
    let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
    let light = TriangleLight::new(v, n, emission(1.0, false));
    let area = 0.5
        * (v[1] - v[0])
            .as_dvec3()
            .cross((v[2] - v[0]).as_dvec3())
            .length();
    let (pdf_pos, _) = light.pdf_le(n, n);
    assert_close(
        "triangle position density",
        pdf_pos as f64 * area,
        1.0,
        1e-6,
    );
    let m = 1000usize;
    let mut sum = 0.0;
    for i in 0..m {
        let u = (i as f64 + 0.5) / m as f64;
        for j in 0..m {
            let w = (j as f64 + 0.5) / m as f64;
            let b = Vec2::new((u * (1.0 - w)) as f32, (u * w) as f32);
            sum += uniform_triangle_pdf(b) * u / (m * m) as f64;
        }
    }
    assert_close(
        "uniform triangle (barycentric)",
        sum,
        1.0,
        EXACT_QUADRATURE_TOL,
    );
}

// ---------------------------------------------------------------------------------------------------------
// (b) warps: samples follow their pdfs

#[test]
fn direction_warps_match_their_pdfs() {
    let chi = ChiSquare::default();
    check(
        "cosine hemisphere",
        chi.run(
            |_, u| Some(square_to_cosine_hemisphere(u)),
            |d| square_to_cosine_hemisphere_pdf(d) as f64,
        ),
    );
    check(
        "uniform sphere",
        chi.run(
            |_, u| Some(square_to_uniform_sphere(u)),
            |_| UNIFORM_SPHERE_PDF as f64,
        ),
    );
    check(
        "uniform hemisphere",
        chi.run(
            |_, u| Some(square_to_uniform_hemisphere(u)),
            |d| {
                if d.z > 0.0 {
                    UNIFORM_HEMISPHERE_PDF as f64
                } else {
                    0.0
                }
            },
        ),
    );
    // cos_max on cell edges of the 32-row grid (multiples of 1/16)
    for cos_max in [0.875f32, 0.5, 0.0, -0.5] {
        check(
            &format!("uniform cone, cos_max {cos_max}"),
            chi.run(
                |_, u| Some(square_to_uniform_cone(u, cos_max)),
                |d| square_to_uniform_cone_pdf(d, cos_max) as f64,
            ),
        );
    }
}

#[test]
fn planar_warps_match_their_pdfs() {
    let chi = ChiSquare::default();
    check(
        "concentric disk",
        chi.run(
            |_, u| Some(disk_to_sphere(square_to_disk_concentric(u))),
            |d| square_to_disk_pdf(sphere_to_disk(d)) as f64 / 4.0,
        ),
    );
    check(
        "uniform triangle",
        chi.run(
            |_, u| Some(bary_to_sphere(square_to_uniform_triangle(u))),
            |d| {
                let (b, u) = sphere_to_bary(d);
                uniform_triangle_pdf(b) * u / (4.0 * PI)
            },
        ),
    );
}

// ---------------------------------------------------------------------------------------------------------
// (c) the diffuse BSDF through SurfaceBsdf

fn diffuse_at(ns: Vec3, ng: Vec3, wo: Vec3, two_sided: bool) -> SurfaceBsdf {
    SurfaceBsdf::new(
        Bsdf::Diffuse(Diffuse {
            albedo: Vec3::new(0.8, 0.5, 0.2),
        }),
        Frame::from_normal(ns),
        ng,
        wo,
        two_sided,
    )
}

/// (shading normal, geometric normal, wo, two-sided) configurations: shading = geometric normal, a tilted
/// shading normal (as on a smooth mesh), and a viewer below a two-sided surface (the frame flips).
fn bsdf_cases() -> Vec<(&'static str, Vec3, Vec3, Vec3, bool)> {
    let ng = Vec3::new(0.2, -0.3, 0.9).normalize();
    let ns = (ng + Vec3::new(0.25, 0.1, 0.0)).normalize();
    let f = Frame::from_normal(ng);
    let w = |x: f32, y: f32, z: f32| f.to_world(Vec3::new(x, y, z).normalize());
    let fs = Frame::from_normal(ns);
    let ws = |x: f32, y: f32, z: f32| fs.to_world(Vec3::new(x, y, z).normalize());
    vec![
        ("flat, wo near the normal", ng, ng, w(0.05, 0.1, 1.0), false),
        ("flat, wo at 60°", ng, ng, w(0.8, -0.3, 0.5), false),
        ("flat, grazing wo", ng, ng, w(-0.7, 0.7, 0.04), false),
        ("tilted shading normal", ns, ng, w(0.3, 0.2, 0.9), false),
        (
            "tilted shading normal, grazing",
            ns,
            ng,
            ws(-0.9, -0.3, 0.15),
            false,
        ),
        ("two-sided, wo below", ns, ng, w(0.2, -0.4, -0.8), true),
    ]
}

#[test]
fn diffuse_bsdf_sampling_matches_its_pdf() {
    let chi = ChiSquare::default();
    for (name, ns, ng, wo, two_sided) in bsdf_cases() {
        let b = diffuse_at(ns, ng, wo, two_sided);
        for mode in [TransportMode::Radiance, TransportMode::Importance] {
            // the lobe is tilted against the grid and cut by the geometric horizon: a fine quadrature
            let r = chi.run_with_subdivision(
                48,
                |ul, u| b.sample(wo, ul, u, mode).map(|s| s.wi),
                |d| b.pdf(wo, d, mode).0 as f64,
            );
            check(&format!("diffuse, {name}, {mode:?}"), r);
        }
    }
}

#[test]
fn diffuse_bsdf_sample_agrees_with_eval_and_pdf() {
    let rel = 1e-5f32; // f32 rounding of the local-frame round trip
    let close = |a: f32, b: f32| (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-30);
    let close3 = |a: Vec3, b: Vec3| close(a.x, b.x) && close(a.y, b.y) && close(a.z, b.z);
    for (name, ns, ng, wo, two_sided) in bsdf_cases() {
        let b = diffuse_at(ns, ng, wo, two_sided);
        for mode in [TransportMode::Radiance, TransportMode::Importance] {
            let mut rng = Sampler::new(3, 1, 4, 1);
            let mut taken = 0;
            for _ in 0..20_000 {
                let (ul, u) = (rng.next_1d(), rng.next_2d());
                let Some(s) = b.sample(wo, ul, u, mode) else {
                    continue;
                };
                taken += 1;
                assert!(!s.delta, "{name}: a diffuse lobe is not a delta");
                let f = b.eval(wo, s.wi, mode);
                let (pdf, pdf_rev) = b.pdf(wo, s.wi, mode);
                let (swapped, _) = b.pdf(s.wi, wo, mode.adjoint());
                let what = format!("{name}, {mode:?}, wi {}", s.wi);
                assert!(close3(s.f, f), "{what}: sample f {} vs eval {f}", s.f);
                assert!(
                    close(s.pdf, pdf),
                    "{what}: sample pdf {} vs pdf {pdf}",
                    s.pdf
                );
                assert!(
                    close(s.pdf_rev, pdf_rev) && close(s.pdf_rev, swapped),
                    "{what}: pdf_rev {} vs reverse pdf {pdf_rev} and swapped pdf {swapped}",
                    s.pdf_rev
                );
                let w = f * b.abs_cos(s.wi) / pdf;
                assert!(
                    close3(s.weight, w),
                    "{what}: weight {} vs eval·|cos|/pdf {w}",
                    s.weight
                );
                if mode == TransportMode::Radiance {
                    // ρ/π · cos / (cos/π) = ρ whatever the shading normal
                    assert!(close3(s.weight, Vec3::new(0.8, 0.5, 0.2)), "{what}: weight");
                }
            }
            assert!(taken > 15_000, "{name}: only {taken} of 20000 samples");
        }
    }
    // a one-sided surface seen from below neither samples nor scatters
    let ng = Vec3::Z;
    let wo = Vec3::new(0.3, 0.0, -0.9).normalize();
    let b = diffuse_at(ng, ng, wo, false);
    assert!(b
        .sample(wo, 0.5, Vec2::new(0.3, 0.3), TransportMode::Radiance)
        .is_none());
    assert_eq!(b.pdf(wo, Vec3::Z, TransportMode::Radiance), (0.0, 0.0));
    assert_eq!(b.eval(wo, Vec3::Z, TransportMode::Radiance), Vec3::ZERO);
}

// ---------------------------------------------------------------------------------------------------------
// (d) lights

fn emission(r: f32, two_sided: bool) -> AreaEmission {
    AreaEmission {
        radiance: Vec3::new(r, 2.0 * r, 0.5 * r),
        two_sided,
    }
}

fn test_triangle(two_sided: bool) -> TriangleLight {
    let v = [
        Vec3::new(-0.5, -0.3, 1.2),
        Vec3::new(0.8, -0.1, 1.0),
        Vec3::new(0.1, 0.9, 1.5),
    ];
    let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
    TriangleLight::new(v, n, emission(1.5, two_sided))
}

fn triangle_data(l: &TriangleLight) -> TriangleData {
    TriangleData {
        v0: l.v[0],
        v1: l.v[1],
        v2: l.v[2],
    }
}

/// The smallest cone about the direction to the centroid that holds the triangle seen from `p`: a spherical
/// cap of half-angle below 90° is geodesically convex, so holding the three vertices it holds the triangle.
fn triangle_cone(l: &TriangleLight, p: Vec3) -> (Frame, f32) {
    let c = ((l.v[0] + l.v[1] + l.v[2]) / 3.0 - p).normalize();
    let cos_max =
        l.v.iter()
            .map(|&v| (v - p).normalize().dot(c))
            .fold(1.0f32, f32::min);
    (Frame::from_normal(c), cos_max - 1e-3)
}

#[test]
fn triangle_light_sample_li_matches_pdf_li() {
    let chi = ChiSquare::default();
    let l = test_triangle(false);
    let tri = triangle_data(&l);
    // in front, off to the side, and low over the triangle's plane (a long, thin solid angle)
    for p_ref in [
        Vec3::new(0.1, 0.2, 0.0),
        Vec3::new(-1.5, 0.8, 0.3),
        l.v[0] + 0.6 * (l.v[1] - l.v[0]) + 0.6 * (l.v[2] - l.v[0]) + 0.25 * l.n,
    ] {
        // Directions are histogrammed by where they meet the triangle, in the barycentric coordinates of
        // `bary_to_sphere`: the support is then the whole sphere, with no edge or corner for the quadrature to
        // miss. A solid-angle density p_ω at p_ref is p_ω · 2A |cos θ_l| / dist² per unit barycentric area.
        let r = chi.run(
            |_, u| {
                l.sample_li(p_ref, u).map(|s| {
                    let (_, b1, b2) = intersect_triangle(&tri, p_ref, s.wi, f32::INFINITY)
                        .unwrap_or_else(|| {
                            panic!("sampled direction {} misses the triangle", s.wi)
                        });
                    bary_to_sphere(Vec2::new(b1, b2))
                })
            },
            |d| {
                let (b, u) = sphere_to_bary(d);
                let p = (1.0 - b.x - b.y) * l.v[0] + b.x * l.v[1] + b.y * l.v[2];
                let to = (p - p_ref).as_dvec3();
                let dist2 = to.length_squared();
                let cos = (to / dist2.sqrt()).dot(l.n.as_dvec3()).abs();
                l.pdf_li(p_ref, p, l.n) as f64 * 2.0 * l.area as f64 * cos / dist2 * u / (4.0 * PI)
            },
        );
        check(&format!("triangle light sample_li from {p_ref}"), r);
        // each sample: a point on the triangle, where wi and dist point, with its own pdf and radiance
        let mut rng = Sampler::new(8, 0, 0, 0);
        for _ in 0..10_000 {
            let s = l.sample_li(p_ref, rng.next_2d()).expect("sample_li");
            let b = barycentric(&l.v, s.p);
            assert!(b.x >= -1e-5 && b.y >= -1e-5 && b.x + b.y <= 1.0 + 1e-5);
            assert!((p_ref + s.wi * s.dist - s.p).length() < 1e-5 * (1.0 + s.dist));
            let pdf = l.pdf_li(p_ref, s.p, s.n);
            assert!((s.pdf - pdf).abs() <= 1e-5 * pdf, "{} vs {pdf}", s.pdf);
            assert_eq!(s.li, l.emission.le(s.n, -s.wi));
            assert!(!s.delta);
        }
    }
}

#[test]
fn triangle_light_pdf_li_integrates_to_one() {
    let l = test_triangle(false);
    let tri = triangle_data(&l);
    for (k, p_ref) in [
        Vec3::new(0.1, 0.2, 0.0),
        Vec3::new(-1.5, 0.8, 0.3),
        Vec3::new(0.3, 0.4, 3.0),
    ]
    .into_iter()
    .enumerate()
    {
        // directions uniform in a cone that holds the triangle: ∫ pdf_li dω = E[pdf_li · 1_hit / p_cone]
        let (frame, cos_max) = triangle_cone(&l, p_ref);
        let p_cone = uniform_cone_pdf(cos_max) as f64;
        let m = monte_carlo(2_000_000, k as u64, |s| {
            let d = frame.to_world(square_to_uniform_cone(s.next_2d(), cos_max));
            match intersect_triangle(&tri, p_ref, d, f32::INFINITY) {
                Some((t, _, _)) => l.pdf_li(p_ref, p_ref + t * d, l.n) as f64 / p_cone,
                None => 0.0,
            }
        });
        assert_mc(&format!("triangle ∫ pdf_li dω from {p_ref}"), m, 1.0);
    }
}

fn sphere_light(center: Vec3, radius: f32, flip: bool, two_sided: bool) -> SphereLight {
    SphereLight {
        sphere: Sphere {
            center,
            radius,
            flip,
        },
        emission: emission(0.7, two_sided),
    }
}

/// pdf_li of the direction `d` from `p_ref`: zero unless the ray meets the sphere, at its first hit.
fn sphere_pdf_li(l: &SphereLight, p_ref: Vec3, d: Vec3) -> f64 {
    match l.sphere.intersect(p_ref, d, f32::INFINITY) {
        Some(t) => {
            let p = l.sphere.reproject(p_ref + t * d);
            l.pdf_li(p_ref, p, l.sphere.normal_at(p)) as f64
        }
        None => 0.0,
    }
}

/// The cone of directions from `p` that meet a sphere seen from outside, mapped onto the whole unit sphere
/// by (cos θ, φ) about the centre direction ↦ (z' = 2 (cos θ − cos θ_max) / (1 − cos θ_max) − 1, φ): then
/// dω' = 2 / (1 − cos θ_max) dω, so a density p becomes p (1 − cos θ_max) / 2. No support boundary is left
/// for the quadrature to miss (a cell that the silhouette clips by less than its quadrature spacing would
/// get samples but no expectation); a direction outside the cone fails the assertion in `to_sphere`.
struct Cap {
    frame: Frame,
    cos_max: f64,
}

impl Cap {
    fn new(s: &Sphere, p: Vec3) -> Self {
        let to = (s.center - p).as_dvec3();
        let dc = to.length();
        let sin_max = s.radius as f64 / dc;
        Cap {
            frame: Frame::from_normal((to / dc).as_vec3()),
            cos_max: (1.0 - sin_max * sin_max).sqrt(),
        }
    }

    fn to_sphere(&self, w: Vec3) -> Vec3 {
        let l = self.frame.to_local(w);
        let z = 2.0 * (l.z as f64 - self.cos_max) / (1.0 - self.cos_max) - 1.0;
        assert!(
            z >= -1.0 - 1e-3,
            "direction {w} lies outside the cone of the sphere"
        );
        dir(z.max(-1.0), (l.y as f64).atan2(l.x as f64))
    }

    fn of_sphere(&self, d: Vec3) -> Vec3 {
        let c = self.cos_max + (d.z as f64 + 1.0) * 0.5 * (1.0 - self.cos_max);
        self.frame.to_world(dir(c, (d.y as f64).atan2(d.x as f64)))
    }

    fn jacobian(&self) -> f64 {
        0.5 * (1.0 - self.cos_max)
    }

    /// Where the ray from `p` along `w` (inside the cone) first meets the sphere, in double precision (the
    /// discriminant clamped at the silhouette).
    fn hit(&self, s: &Sphere, p: Vec3, w: Vec3) -> Vec3 {
        let (o, w, c) = (p.as_dvec3(), w.as_dvec3().normalize(), s.center.as_dvec3());
        let f = c - o;
        let b = f.dot(w);
        let perp = (f - b * w).length_squared();
        let t = b - (s.radius as f64 * s.radius as f64 - perp).max(0.0).sqrt();
        (o + t * w).as_vec3()
    }
}

#[test]
fn sphere_light_sample_li_matches_pdf_li() {
    // (name, light, reference point, support on the grid's cell edges). Outside on the axis, the cone is
    // about +z with cos θ_max = 0.875, a cell edge; inside, every direction meets the sphere. Elsewhere the
    // directions are histogrammed in the coordinates of their cone (`Cap`).
    let sin_max = (1.0f32 - 0.875 * 0.875).sqrt();
    let cases = [
        (
            "outside, on axis",
            sphere_light(Vec3::new(0.0, 0.0, 3.0), 3.0 * sin_max, false, false),
            Vec3::ZERO,
            true,
        ),
        (
            "outside, off axis",
            sphere_light(Vec3::new(1.0, -2.0, 0.5), 0.8, false, false),
            Vec3::new(0.2, 0.3, -0.4),
            false,
        ),
        (
            "outside, close",
            sphere_light(Vec3::new(0.3, 0.1, -0.2), 1.0, false, true),
            Vec3::new(0.3, 0.1, -0.2) + 1.25 * Vec3::new(0.6, 0.8, 0.0),
            false,
        ),
        (
            "inside",
            sphere_light(Vec3::new(0.3, -0.2, 0.1), 2.0, false, true),
            Vec3::new(0.5, 0.4, -0.3),
            true,
        ),
        (
            "inside, flipped normals",
            sphere_light(Vec3::new(0.3, -0.2, 0.1), 2.0, true, false),
            Vec3::new(-1.2, 0.9, 0.6),
            true,
        ),
    ];
    for (name, l, p_ref, aligned) in cases {
        let r = if aligned {
            ChiSquare::default().run(
                |_, u| l.sample_li(p_ref, u).map(|s| s.wi),
                |d| sphere_pdf_li(&l, p_ref, d),
            )
        } else {
            let cap = Cap::new(&l.sphere, p_ref);
            ChiSquare::default().run(
                |_, u| l.sample_li(p_ref, u).map(|s| cap.to_sphere(s.wi)),
                |d| {
                    let w = cap.of_sphere(d);
                    let p = cap.hit(&l.sphere, p_ref, w);
                    l.pdf_li(p_ref, p, l.sphere.normal_at(p)) as f64 * cap.jacobian()
                },
            )
        };
        check(&format!("sphere light sample_li, {name}"), r);
        // each sample lies on the sphere, is the first point the ray toward it meets (the visible side),
        // carries its own pdf, normal and radiance
        let mut rng = Sampler::new(9, 0, 0, 0);
        for _ in 0..10_000 {
            let s = l.sample_li(p_ref, rng.next_2d()).expect("sample_li");
            let r = l.sphere.radius;
            assert!(((s.p - l.sphere.center).length() - r).abs() < 1e-5 * (1.0 + r));
            assert!((s.n - l.sphere.normal_at(s.p)).length() < 1e-4);
            let t = l
                .sphere
                .intersect(p_ref, s.wi, f32::INFINITY)
                .expect("the sampled direction meets the sphere");
            assert!(
                (t - s.dist).abs() < 1e-3 * (1.0 + s.dist),
                "{name}: sampled point at {} but the ray meets the sphere first at {t}",
                s.dist
            );
            let pdf = l.pdf_li(p_ref, s.p, s.n);
            assert!(
                (s.pdf - pdf).abs() <= 1e-4 * pdf,
                "{name}: {} vs {pdf}",
                s.pdf
            );
            assert_eq!(s.li, l.emission.le(s.n, -s.wi));
        }
    }
}

#[test]
fn sphere_light_pdf_li_integrates_to_one() {
    let cases = [
        (
            sphere_light(Vec3::new(1.0, -2.0, 0.5), 0.8, false, false),
            Vec3::new(0.2, 0.3, -0.4),
        ),
        (
            sphere_light(Vec3::new(0.3, 0.1, -0.2), 1.0, false, false),
            Vec3::new(0.3, 0.1, -0.2) + 1.05 * Vec3::new(0.6, 0.8, 0.0),
        ),
        (
            sphere_light(Vec3::new(0.3, -0.2, 0.1), 2.0, false, false),
            Vec3::new(0.5, 0.4, -0.3),
        ),
        (
            sphere_light(Vec3::new(0.3, -0.2, 0.1), 2.0, true, false),
            Vec3::new(-1.2, 0.9, 0.6),
        ),
    ];
    for (k, (l, p_ref)) in cases.into_iter().enumerate() {
        let dc = (l.sphere.center - p_ref).length();
        let m = if dc > l.sphere.radius {
            // a cone a little wider than the sphere's silhouette
            let sin_max = l.sphere.radius / dc;
            let cos_max = (1.0 - sin_max * sin_max).sqrt() - 1e-3;
            let frame = Frame::from_normal((l.sphere.center - p_ref) / dc);
            let p_cone = uniform_cone_pdf(cos_max) as f64;
            monte_carlo(2_000_000, 10 + k as u64, |s| {
                let d = frame.to_world(square_to_uniform_cone(s.next_2d(), cos_max));
                sphere_pdf_li(&l, p_ref, d) / p_cone
            })
        } else {
            monte_carlo(2_000_000, 10 + k as u64, |s| {
                let d = square_to_uniform_sphere(s.next_2d());
                sphere_pdf_li(&l, p_ref, d) / UNIFORM_SPHERE_PDF as f64
            })
        };
        assert_mc(&format!("sphere ∫ pdf_li dω from {p_ref}"), m, 1.0);
    }
}

#[test]
fn area_light_sample_le_matches_pdf_le() {
    let chi = ChiSquare::default();
    for two_sided in [false, true] {
        let tl = test_triangle(two_sided);
        let l = Light::Triangle(tl.clone());
        // emitted directions (the normal is fixed)
        let r = chi.run_with_subdivision(
            48,
            |_, u| l.sample_le(Vec2::new(0.3, 0.6), u).map(|s| s.dir),
            |d| l.pdf_le(tl.n, d).1 as f64,
        );
        check(
            &format!("triangle sample_le direction, two-sided {two_sided}"),
            r,
        );
        // emitted positions, in barycentric coordinates mapped to the sphere: the density in (b1, b2) is
        // pdf_pos · 2 · area
        let r = chi.run(
            |_, u| {
                l.sample_le(u, Vec2::new(0.2, 0.7))
                    .map(|s| bary_to_sphere(barycentric(&tl.v, s.p)))
            },
            |d| {
                let (b, u) = sphere_to_bary(d);
                let inside = b.x >= 0.0 && b.y >= 0.0 && b.x + b.y <= 1.0;
                if inside {
                    l.pdf_le(tl.n, tl.n).0 as f64 * 2.0 * tl.area as f64 * u / (4.0 * PI)
                } else {
                    0.0
                }
            },
        );
        check(
            &format!("triangle sample_le position, two-sided {two_sided}"),
            r,
        );

        let sl = sphere_light(Vec3::new(0.4, -1.0, 2.0), 1.3, false, two_sided);
        let r2 = sl.sphere.radius as f64 * sl.sphere.radius as f64;
        let l = Light::Sphere(sl.clone());
        // positions: the direction from the centre, with density pdf_pos · r² on the unit sphere
        let r = chi.run(
            |_, u| {
                l.sample_le(u, Vec2::new(0.4, 0.1))
                    .map(|s| ((s.p - sl.sphere.center) / sl.sphere.radius).normalize())
            },
            |d| l.pdf_le(d, d).0 as f64 * r2,
        );
        check(
            &format!("sphere sample_le position, two-sided {two_sided}"),
            r,
        );
        // directions relative to the sampled normal: in that normal's frame they must follow pdf_le
        let n0 = Vec3::new(0.6, 0.0, -0.8);
        let f0 = Frame::from_normal(n0);
        let mut positions = Sampler::new(14, 0, 0, 0);
        let r = chi.run(
            |_, u| {
                l.sample_le(positions.next_2d(), u)
                    .map(|s| Frame::from_normal(s.n).to_local(s.dir))
            },
            |d| l.pdf_le(n0, f0.to_world(d)).1 as f64,
        );
        check(
            &format!("sphere sample_le direction, two-sided {two_sided}"),
            r,
        );
    }
}

#[test]
fn sample_le_reports_its_own_densities() {
    let lights = [
        Light::Triangle(test_triangle(false)),
        Light::Triangle(test_triangle(true)),
        Light::Sphere(sphere_light(Vec3::new(0.4, -1.0, 2.0), 1.3, false, false)),
        Light::Sphere(sphere_light(Vec3::new(0.4, -1.0, 2.0), 1.3, true, true)),
        Light::Point(PointLight {
            position: Vec3::new(1.0, 2.0, 3.0),
            intensity: Vec3::new(1.0, 2.0, 3.0),
        }),
    ];
    let mut rng = Sampler::new(11, 0, 0, 0);
    for (i, l) in lights.iter().enumerate() {
        for _ in 0..10_000 {
            let s = l
                .sample_le(rng.next_2d(), rng.next_2d())
                .expect("sample_le");
            assert!((s.dir.length() - 1.0).abs() < 1e-5);
            let (pp, pd) = l.pdf_le(s.n, s.dir);
            assert!((s.pdf_pos - pp).abs() <= 1e-6 * pp, "light {i}: pdf_pos");
            assert!((s.pdf_dir - pd).abs() <= 1e-5 * pd, "light {i}: pdf_dir");
            assert!(s.pdf_dir > 0.0);
            assert_eq!(s.delta_pos, l.is_delta_position(), "light {i}");
            if !l.is_delta_position() {
                assert_eq!(s.le, l.le(s.n, s.dir), "light {i}: le");
            }
        }
    }
    // point light emission directions are uniform on the sphere
    let point = &lights[4];
    let r = ChiSquare::default().run(
        |_, u| point.sample_le(Vec2::ZERO, u).map(|s| s.dir),
        |d| point.pdf_le(Vec3::ZERO, d).1 as f64,
    );
    check("point light sample_le direction", r);
}

/// ∫ Le(n, ω) |n·ω| dω of one surface point, by the midpoint rule about n (z = 0 is a cell edge, and |z| is
/// linear on each cell: exact).
fn emitted_per_area(l: &Light, n: Vec3) -> glam::DVec3 {
    let mut acc = glam::DVec3::ZERO;
    for c in 0..3 {
        acc[c] =
            integrate_sphere_about(n, 64, 64, |w| l.le(n, w)[c] as f64 * n.dot(w).abs() as f64);
    }
    acc
}

#[test]
fn light_power_equals_integrated_flux() {
    for two_sided in [false, true] {
        // triangle: constant exitance over the area (computed in double precision from the vertices)
        let tl = test_triangle(two_sided);
        let area = 0.5
            * (tl.v[1] - tl.v[0])
                .as_dvec3()
                .cross((tl.v[2] - tl.v[0]).as_dvec3())
                .length();
        let l = Light::Triangle(tl.clone());
        let flux = emitted_per_area(&l, tl.n) * area;
        for c in 0..3 {
            assert_close(
                &format!("triangle power[{c}], two-sided {two_sided}"),
                l.power()[c] as f64,
                flux[c],
                1e-5,
            );
        }
        // sphere: positions by the midpoint rule in (z, φ) about the centre (dA = r² dz dφ), each with the
        // emitted radiance integrated about its own normal
        for flip in [false, true] {
            let sl = sphere_light(Vec3::new(0.4, -1.0, 2.0), 1.3, flip, two_sided);
            let l = Light::Sphere(sl.clone());
            let r2 = (sl.sphere.radius as f64).powi(2);
            let (nz, nphi) = (16, 32);
            let mut flux = glam::DVec3::ZERO;
            for i in 0..nz {
                let z = -1.0 + (i as f64 + 0.5) * 2.0 / nz as f64;
                for j in 0..nphi {
                    let d = dir(z, (j as f64 + 0.5) * 2.0 * PI / nphi as f64);
                    let p = sl.sphere.center + sl.sphere.radius * d;
                    let n = sl.sphere.normal_at(p);
                    flux +=
                        emitted_per_area(&l, n) * r2 * (2.0 / nz as f64) * (2.0 * PI / nphi as f64);
                }
            }
            for c in 0..3 {
                assert_close(
                    &format!("sphere power[{c}], two-sided {two_sided}, flip {flip}"),
                    l.power()[c] as f64,
                    flux[c],
                    1e-5,
                );
            }
        }
    }
    // point light: ∮ I(ω) dω, with I read back from what it delivers, Li · dist², at points around it
    let pl = PointLight {
        position: Vec3::new(1.0, 2.0, 3.0),
        intensity: Vec3::new(1.0, 2.0, 3.0),
    };
    let l = Light::Point(pl.clone());
    for c in 0..3 {
        let flux = integrate_sphere(64, 128, |d| {
            let s = pl.sample_li(pl.position + 2.5 * d).expect("sample_li");
            assert!(s.delta && s.pdf == 1.0);
            s.li[c] as f64 * (s.dist as f64).powi(2)
        });
        assert_close(
            &format!("point power[{c}]"),
            l.power()[c] as f64,
            flux,
            1e-5,
        );
    }
}

// ---------------------------------------------------------------------------------------------------------
// (e) the thin-lens camera

const FOV: f32 = 50.0;

fn thin_lens(position: Vec3, look: Vec3, lens_radius: f32, focus: f32, fov: f32) -> Camera {
    Camera::new(
        position,
        position + look,
        Vec3::Y,
        fov,
        48,
        32,
        lens_radius,
        focus,
    )
    .unwrap()
}

/// Where the ray from `p_ref` along `d` crosses the lens plane, if it does (in front of p_ref, from the side
/// the camera looks at).
fn lens_crossing(c: &Camera, p_ref: Vec3, d: Vec3) -> Option<Vec3> {
    let n = c.frame.n.as_dvec3();
    let (p, d) = (p_ref.as_dvec3(), d.as_dvec3());
    let dn = d.dot(n);
    if dn >= 0.0 {
        return None;
    }
    let t = (c.position.as_dvec3() - p).dot(n) / dn;
    (t > 0.0).then(|| (p + t * d).as_vec3())
}

/// The solid-angle density at `p_ref` of the direction `d` when the lens point is uniform on the lens disk:
/// p_A · dist² / |cos θ_lens| where the ray meets the lens plane inside the disk, zero elsewhere.
fn lens_density(c: &Camera, p_ref: Vec3, d: Vec3) -> f64 {
    let Some(q) = lens_crossing(c, p_ref, d) else {
        return 0.0;
    };
    let r = c.lens_radius as f64;
    let (q, p, o) = (q.as_dvec3(), p_ref.as_dvec3(), c.position.as_dvec3());
    if (q - o).length_squared() > r * r {
        return 0.0;
    }
    let dist2 = (q - p).length_squared();
    let cos = d.as_dvec3().normalize().dot(c.frame.n.as_dvec3()).abs();
    dist2 / (cos * PI * r * r)
}

#[test]
fn thin_lens_sample_wi_matches_the_lens_density() {
    // camera at the origin looking along +z; from (0, 0, F) on the axis the lens disk subtends a cone about
    // −z with cos θ_max = 0.875 (a cell edge) when r / F = tan(acos 0.875)
    let f = 1.0f32;
    let r_axis = f * (1.0f32 - 0.875 * 0.875).sqrt() / 0.875;
    // off axis the camera looks along x, so the lens seen from the reference point stays away from the poles
    // of the chi-square grid, where its cells are too thin for the quadrature to resolve a boundary
    let side = thin_lens(
        Vec3::new(0.2, 0.1, -0.3),
        Vec3::new(1.0, 0.2, 0.1).normalize(),
        0.4,
        1.5,
        FOV,
    );
    let wide = thin_lens(
        Vec3::new(1.0, 2.0, -1.0),
        Vec3::new(1.0, -0.1, 0.3).normalize(),
        0.3,
        3.0,
        100.0,
    );
    let at = |c: &Camera, depth: f32, x: f32, y: f32| {
        c.position + depth * c.frame.n + x * c.frame.s + y * c.frame.t
    };
    let cases = [
        // (name, camera, reference point, support boundary on the grid's cell edges); points on the focus plane reach the same
        // raster position from every lens point, so no sample is lost off the film
        (
            "on axis, in focus",
            thin_lens(Vec3::ZERO, Vec3::Z, r_axis, f, FOV),
            Vec3::new(0.0, 0.0, f),
            true,
        ),
        (
            "off axis, in focus",
            side.clone(),
            at(&side, 1.5, 0.3, -0.2),
            false,
        ),
        (
            "off axis, out of focus",
            wide.clone(),
            at(&wide, 1.6, 0.5, -0.1),
            false,
        ),
    ];
    for (name, c, p_ref, aligned) in cases {
        let r = if aligned {
            ChiSquare::default().run(
                |_, u| c.sample_wi(p_ref, u).map(|s| s.wi),
                |d| lens_density(&c, p_ref, d),
            )
        } else {
            // by the lens point each direction reaches, in units of the lens radius, on the sphere by the
            // equal-area `disk_to_sphere`: a solid-angle density p_ω at p_ref is p_ω |cos θ_lens| / dist²
            // per unit lens area, × r² per unit of the unit disk, / 4 on the sphere
            let r = c.lens_radius;
            ChiSquare::default().run(
                |_, u| {
                    c.sample_wi(p_ref, u).map(|s| {
                        let q = lens_crossing(&c, p_ref, s.wi).expect("toward the lens plane");
                        let l = (q - c.position) / r;
                        let disk = Vec2::new(l.dot(c.frame.s), l.dot(c.frame.t));
                        assert!(disk.length() <= 1.0 + 1e-4, "{disk} is off the lens");
                        disk_to_sphere(disk)
                    })
                },
                |d| {
                    let disk = sphere_to_disk(d);
                    let q = c.position + r * (disk.x * c.frame.s + disk.y * c.frame.t);
                    let to = (q - p_ref).as_dvec3();
                    let dist2 = to.length_squared();
                    let w = to / dist2.sqrt();
                    let cos = w.dot(c.frame.n.as_dvec3()).abs();
                    lens_density(&c, p_ref, w.as_vec3()) * cos / dist2 * (r * r) as f64 / 4.0
                },
            )
        };
        assert!(
            r.success_fraction == 1.0,
            "{name}: {} of the lens samples were lost",
            1.0 - r.success_fraction
        );
        check(&format!("thin lens sample_wi, {name}"), r);
        // the reported pdf is that density; the importance is that of the sampled ray
        let mut rng = Sampler::new(12, 0, 0, 0);
        for _ in 0..10_000 {
            let s = c.sample_wi(p_ref, rng.next_2d()).expect("sample_wi");
            let want = lens_density(&c, p_ref, s.wi);
            assert!(
                (s.pdf as f64 - want).abs() <= 1e-4 * want,
                "{name}: pdf {} vs lens density {want}",
                s.pdf
            );
            assert!((s.p_lens - c.position).length() <= c.lens_radius * (1.0 + 1e-5));
            let (we, raster) = c.importance(s.p_lens, -s.wi);
            assert!((we - s.importance).abs() <= 1e-5 * we);
            assert!((raster.unwrap() - s.raster).length() < 1e-3);
        }
    }
}

#[test]
fn thin_lens_importance_integrates_to_one() {
    let (tan_half, aspect) = (((FOV as f64).to_radians() * 0.5).tan(), 48.0 / 32.0);
    let film_area = 4.0 * tan_half * tan_half * aspect;
    for (radius, focus) in [(0.05f32, 2.0f32), (0.5, 0.7)] {
        let c = thin_lens(
            Vec3::new(0.3, -0.2, 1.0),
            Vec3::new(0.2, 0.1, -1.0).normalize(),
            radius,
            focus,
            FOV,
        );
        let lens_area = PI * radius as f64 * radius as f64;
        assert_close("lens area", c.lens_area() as f64, lens_area, 1e-6);
        // ∫_lens ∫_film W_e cos θ dω dA over a grid of lens samples (the concentric map is uniform: equal
        // areas) and raster cells, with dω = cos³θ dA_film for a plane at distance 1 from the lens point
        let (nl, nx, ny) = (24usize, 96usize, 64usize);
        let mut sum = 0.0f64;
        for a in 0..nl {
            for b in 0..nl {
                let u = Vec2::new((a as f32 + 0.5) / nl as f32, (b as f32 + 0.5) / nl as f32);
                for i in 0..nx {
                    for j in 0..ny {
                        let raster = Vec2::new(
                            (i as f32 + 0.5) / nx as f32 * 48.0,
                            (j as f32 + 0.5) / ny as f32 * 32.0,
                        );
                        let ray = c.generate_ray(raster, u);
                        let cos = ray.d.dot(c.frame.n) as f64;
                        let (we, _) = c.importance(ray.o, ray.d);
                        sum += we as f64 * cos.powi(4) * film_area / (nx * ny) as f64 * lens_area
                            / (nl * nl) as f64;
                    }
                }
            }
        }
        assert_close(&format!("thin lens r = {radius}: ∫∫ W cos"), sum, 1.0, 1e-4);
        // from a lens point, over uniformly sampled directions: ∫ W_e cos dω = 1 / A_lens, and the direction
        // density of camera rays integrates to 1
        let mut rng = Sampler::new(13, 0, 0, 0);
        for k in 0..3 {
            let lens_u = rng.next_2d();
            let o = c.generate_ray(Vec2::new(10.0, 10.0), lens_u).o;
            let fr = Frame::from_normal(c.frame.n);
            let m = monte_carlo(1_000_000, 100 + k, |s| {
                let d = fr.to_world(square_to_uniform_hemisphere(s.next_2d()));
                let (we, _) = c.importance(o, d);
                we as f64 * d.dot(c.frame.n) as f64 / UNIFORM_HEMISPHERE_PDF as f64
            });
            assert_mc(
                &format!("thin lens r = {radius}: ∫ W cos dω at lens point {o}"),
                m,
                1.0 / lens_area,
            );
            let m = monte_carlo(1_000_000, 200 + k, |s| {
                let d = fr.to_world(square_to_uniform_hemisphere(s.next_2d()));
                c.pdf_we(o, d).1 as f64 / UNIFORM_HEMISPHERE_PDF as f64
            });
            assert_mc(&format!("thin lens r = {radius}: ∫ pdf_dir dω"), m, 1.0);
            let (pdf_pos, _) = c.pdf_we(o, c.frame.n);
            assert_close(
                "lens position density",
                pdf_pos as f64 * lens_area,
                1.0,
                1e-6,
            );
        }
    }
}
