//! Every BSDF samples what it evaluates.
//!
//! 1. Chi-square goodness of fit of `Bsdf::sample` against `Bsdf::pdf` (non-delta BSDFs; Plastic's delta lobe
//!    excluded and its frequency checked against 1 − ∫pdf).
//! 2. Each sample agrees with `eval` and `pdf`; delta lobes are exact mirrors / refractions chosen with the
//!    Fresnel probability; the Fresnel formulas against tabulated values and an independent implementation.
//! 3. Each pdf integrates (by quadrature over directions) to the probability that the sampler returns a
//!    direction, computed independently by quadrature over microfacet normals.
//! 4. White-furnace albedo: E[f |cos| / pdf] ≤ 1, lossless where it must be, the η² factors of refraction.
//! 5. Reciprocity, generalized reciprocity of refraction, and the adjoint (importance) BSDF.
//! 6. GGX: D and the visible-normal density are normalized; the visible-normal sampler matches its pdf.
//!
//! Everything is deterministic (fixed seeds); `BSDF_DEBUG=1` prints the measured integrals and albedos. Local frame: z is the shading normal; `wo` and `wi` point away
//! from the surface; η(w) below is the refractive index of the medium `w` lies in (1 above, `eta` below).
mod common;

use common::chi2::{integrate_sphere, significance, ChiSquare, Draw, Quadrature};
use glam::{Vec2, Vec3};
use std::f64::consts::PI;
use veach::bsdf::{fresnel, Bsdf, ConductorFresnel, Ggx, TransportMode};
use veach::geometry::SurfaceInteraction;
use veach::material::Material;
use veach::math::{luminance, Frame, Rgb};
use veach::sampling::Sampler;

const MODES: [TransportMode; 2] = [TransportMode::Radiance, TransportMode::Importance];
const ANGLES: [f32; 4] = [0.0, 30.0, 60.0, 85.0];
const ALPHAS: [(f32, f32); 4] = [(0.05, 0.05), (0.2, 0.2), (0.6, 0.6), (0.1, 0.5)];
const ETAS: [f32; 2] = [1.5, 1.0 / 1.5];

// ---------------------------------------------------------------------------------------------------------
// helpers

/// Direction at polar angle θ and azimuth φ (degrees) above the surface.
fn sph(theta_deg: f32, phi_deg: f32) -> Vec3 {
    let (t, p) = (theta_deg.to_radians(), phi_deg.to_radians());
    Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos())
}

/// Rotation from the local frame to the frame the quadratures and histograms use: the plane of incidence
/// (y = 0) onto their equator, where (cos θ, φ) cells are nearly square, and the normal away from their pole.
fn rot(d: Vec3) -> Vec3 {
    Vec3::new(d.x, -d.z, d.y)
}

fn unrot(d: Vec3) -> Vec3 {
    Vec3::new(d.x, d.z, -d.y)
}

fn bsdf_of(m: &Material) -> Bsdf {
    let si = SurfaceInteraction {
        p: Vec3::ZERO,
        ng: Vec3::Z,
        shading: Frame::from_normal(Vec3::Z),
        uv: Vec2::new(0.5, 0.5),
        shape: 0,
        light: None,
        t: 1.0,
    };
    m.bsdf(&si)
}

fn close(a: f32, b: f32, rel: f32) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs())
}

fn close3(a: Rgb, b: Rgb, rel: f32) -> bool {
    close(a.x, b.x, rel) && close(a.y, b.y, rel) && close(a.z, b.z, rel)
}

/// Index of refraction of the medium `w` lies in, for an interface with η_inside / η_outside = `eta`.
fn eta_of(w: Vec3, eta: f32) -> f32 {
    if w.z > 0.0 {
        1.0
    } else {
        eta
    }
}

fn eta_param(b: &Bsdf) -> Option<f32> {
    match b {
        Bsdf::Dielectric(d) => Some(d.eta),
        Bsdf::ThinDielectric(d) => Some(d.eta),
        Bsdf::RoughDielectric(d) => Some(d.eta),
        Bsdf::Plastic(p) => Some(p.eta),
        _ => None,
    }
}

fn ggx_of(b: &Bsdf) -> Option<Ggx> {
    match b {
        Bsdf::RoughConductor(c) => Some(c.ggx),
        Bsdf::RoughDielectric(d) => Some(d.ggx),
        _ => None,
    }
}

/// Sample weight f |cos θi| / pdf.
fn weight(s: &veach::bsdf::BsdfSample) -> Rgb {
    s.f * s.wi.z.abs() / s.pdf
}

fn report(failures: Vec<String>, what: &str) {
    assert!(
        failures.is_empty(),
        "{what}: {} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

// ---------------------------------------------------------------------------------------------------------
// independent references (f64, written from the textbook formulas in a different form than src/)

/// Unpolarized Fresnel reflectance by the angle form of the Fresnel equations (Hecht §4.6):
/// r_s = −sin(θi − θt)/sin(θi + θt), r_p = tan(θi − θt)/tan(θi + θt). `eta` = η_inside/η_outside, `cos_i` < 0
/// from inside. Returns (R_s, R_p).
fn fresnel_ref(cos_i: f64, eta: f64) -> (f64, f64) {
    let (ci, n) = if cos_i < 0.0 {
        (-cos_i, 1.0 / eta)
    } else {
        (cos_i, eta)
    };
    let ti = ci.min(1.0).acos();
    let st = ti.sin() / n;
    if st >= 1.0 {
        return (1.0, 1.0);
    }
    let tt = st.asin();
    if ti < 1e-9 {
        let r = ((n - 1.0) / (n + 1.0)).powi(2);
        return (r, r);
    }
    let rs = ((ti - tt).sin() / (ti + tt).sin()).powi(2);
    let rp = ((ti - tt).tan() / (ti + tt).tan()).powi(2);
    (rs, rp)
}

fn fresnel_avg(cos_i: f64, eta: f64) -> f64 {
    let (s, p) = fresnel_ref(cos_i, eta);
    0.5 * (s + p)
}

#[derive(Clone, Copy)]
struct C(f64, f64);
impl C {
    fn add(self, o: C) -> C {
        C(self.0 + o.0, self.1 + o.1)
    }
    fn sub(self, o: C) -> C {
        C(self.0 - o.0, self.1 - o.1)
    }
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn norm2(self) -> f64 {
        self.0 * self.0 + self.1 * self.1
    }
    fn sqrt(self) -> C {
        // principal square root via polar form
        let r = self.norm2().sqrt().sqrt();
        let a = 0.5 * self.1.atan2(self.0);
        C(r * a.cos(), r * a.sin())
    }
}

/// Conductor Fresnel reflectance with complex arithmetic: cos θt' = sqrt(n² − sin²θ) (n complex),
/// r_s = (cos − cos_t')/(cos + cos_t'), r_p = (n² cos − cos_t')/(n² cos + cos_t').
fn conductor_ref(cos_i: f64, eta: f64, k: f64) -> f64 {
    let n = C(eta, k);
    let n2 = n.mul(n);
    let ct = n2.sub(C(1.0 - cos_i * cos_i, 0.0)).sqrt();
    let c = C(cos_i, 0.0);
    let rs = c.sub(ct).norm2() / c.add(ct).norm2();
    let rp = n2.mul(c).sub(ct).norm2() / n2.mul(c).add(ct).norm2();
    0.5 * (rs + rp)
}

fn reflect64(w: [f64; 3], m: [f64; 3]) -> [f64; 3] {
    let d = 2.0 * (w[0] * m[0] + w[1] * m[1] + w[2] * m[2]);
    [d * m[0] - w[0], d * m[1] - w[1], d * m[2] - w[2]]
}

fn v64(v: Vec3) -> [f64; 3] {
    [v.x as f64, v.y as f64, v.z as f64]
}

/// ∫ over the hemisphere of normals (m.z > 0) of `value(m)` dm, for a value that is smooth except where the
/// signature `sig(m)` (a bitmask of the conditions that select its formula) changes: spherical coordinates,
/// Gauss–Legendre panels in φ; in θ the signature's changes are bracketed on a scan and bisected, and each
/// smooth piece is integrated by adaptive Gauss–Legendre. Accurate to ~1e-7 for the integrands here, far
/// cheaper than 2D adaptive cubature of a discontinuous function.
fn integrate_normals(sig: impl Fn(Vec3) -> u32, value: impl Fn(Vec3) -> f64) -> f64 {
    const GL: [(f64, f64); 4] = [
        (-0.861_136_311_594_052_6, 0.347_854_845_137_453_8),
        (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
        (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
        (0.861_136_311_594_052_6, 0.347_854_845_137_453_8),
    ];
    fn gl(h: &impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
        let (r, m) = (0.5 * (b - a), 0.5 * (b + a));
        GL.iter().map(|&(x, w)| w * h(m + r * x)).sum::<f64>() * r
    }
    fn adapt(h: &impl Fn(f64) -> f64, a: f64, b: f64, whole: f64, depth: u32) -> f64 {
        let m = 0.5 * (a + b);
        let (l, r) = (gl(h, a, m), gl(h, m, b));
        if depth == 0 || (l + r - whole).abs() <= 1e-9 {
            return l + r;
        }
        adapt(h, a, m, l, depth - 1) + adapt(h, m, b, r, depth - 1)
    }
    let dir = |t: f64, p: f64| {
        Vec3::new(
            (t.sin() * p.cos()) as f32,
            (t.sin() * p.sin()) as f32,
            t.cos() as f32,
        )
    };
    let (n_phi, n_theta) = (128, 128);
    let half_pi = 0.5 * PI;
    let mut total = 0.0;
    for k in 0..n_phi {
        let (p0, p1) = (
            k as f64 * 2.0 * PI / n_phi as f64,
            (k + 1) as f64 * 2.0 * PI / n_phi as f64,
        );
        for &(x, w) in &GL {
            let phi = 0.5 * (p0 + p1) + 0.5 * (p1 - p0) * x;
            let h = |t: f64| value(dir(t, phi)) * t.sin();
            // the pieces of [0, π/2] on which the signature is constant
            let mut cuts = vec![0.0];
            let mut prev = sig(dir(0.0, phi));
            for i in 1..=n_theta {
                let t = i as f64 * half_pi / n_theta as f64;
                let s = sig(dir(t, phi));
                if s != prev {
                    let (mut a, mut b) = ((i - 1) as f64 * half_pi / n_theta as f64, t);
                    for _ in 0..50 {
                        let m = 0.5 * (a + b);
                        if sig(dir(m, phi)) == prev {
                            a = m;
                        } else {
                            b = m;
                        }
                    }
                    cuts.push(0.5 * (a + b));
                    prev = s;
                }
            }
            cuts.push(half_pi);
            let inner: f64 = cuts
                .windows(2)
                .map(|c| {
                    // a fixed first subdivision, so a narrow peak (small α) cannot hide between the nodes
                    let n = 4;
                    (0..n)
                        .map(|j| {
                            let a = c[0] + (c[1] - c[0]) * j as f64 / n as f64;
                            let b = c[0] + (c[1] - c[0]) * (j + 1) as f64 / n as f64;
                            adapt(&h, a, b, gl(&h, a, b), 30)
                        })
                        .sum::<f64>()
                })
                .sum();
            total += w * 0.5 * (p1 - p0) * inner;
        }
    }
    total
}

/// Probability that the microfacet sampler (visible normal m, then reflect with probability F(wo·m), else
/// refract; `eta` None for a conductor) returns a direction on the side the lobe must reach, as an integral
/// over microfacet normals: ∫ D_wo(m) [F 1(reflection valid) + (1 − F) 1(refraction valid)] dm. Independent
/// of the BSDF's half-vector Jacobians.
fn sampler_success_by_normals(ggx: &Ggx, wo: Vec3, eta: Option<f32>) -> f64 {
    let side = wo.z.signum() as f64;
    let w = v64(wo);
    // (visible, reflection valid, total internal reflection, refraction valid) and the density
    let parts = |m: Vec3| -> (u32, f64) {
        let mm = v64(m);
        let c = w[0] * mm[0] + w[1] * mm[1] + w[2] * mm[2];
        if c * side <= 0.0 {
            return (0, 0.0); // not visible from wo
        }
        let dw = ggx.pdf_visible(wo, m) as f64;
        let r = reflect64(w, mm);
        let r_ok = r[2] * side > 0.0;
        let Some(eta) = eta else {
            return (1 | (r_ok as u32) << 1, dw * r_ok as i32 as f64);
        };
        let f = fresnel_avg(c, eta as f64);
        if f >= 1.0 {
            return (1 | (r_ok as u32) << 1 | 4, dw * r_ok as i32 as f64);
        }
        // refraction through m: η_rel = η_t/η_i on this side, n the facet normal on wo's side
        let (n, ci, er) = if c > 0.0 {
            (mm, c, eta as f64)
        } else {
            ([-mm[0], -mm[1], -mm[2]], -c, 1.0 / eta as f64)
        };
        let ct = (1.0 - (1.0 - ci * ci) / (er * er)).sqrt();
        let tz = -w[2] / er + (ci / er - ct) * n[2];
        let t_ok = tz * side < 0.0;
        (
            1 | (r_ok as u32) << 1 | (t_ok as u32) << 3,
            dw * (f * r_ok as i32 as f64 + (1.0 - f) * t_ok as i32 as f64),
        )
    };
    integrate_normals(|m| parts(m).0, |m| parts(m).1)
}

// ---------------------------------------------------------------------------------------------------------
// the BSDFs under test

struct Case {
    name: String,
    bsdf: Bsdf,
    wo: Vec3,
    /// A narrow lobe: finer histogram.
    fine: bool,
}

fn au() -> ConductorFresnel {
    let (eta, k) = fresnel::conductor_preset("Au").unwrap();
    ConductorFresnel::Complex { eta, k }
}

/// Every non-delta BSDF, over the roughness set, both sides of dielectrics, and the incident angles.
fn non_delta_cases() -> Vec<Case> {
    let mut v = Vec::new();
    for &t in &ANGLES {
        v.push(Case {
            name: format!("diffuse θ={t}"),
            bsdf: bsdf_of(&Material::diffuse("d", Rgb::new(0.7, 0.5, 0.3))),
            wo: sph(t, 0.0),
            fine: false,
        });
    }
    for &(ax, ay) in &ALPHAS {
        let phi = if ax == ay { 0.0 } else { 30.0 };
        for &t in &ANGLES {
            v.push(Case {
                name: format!("rough conductor α=({ax},{ay}) θ={t} φ={phi}"),
                bsdf: bsdf_of(&Material::conductor("c", au(), Some((ax, ay)), Rgb::ONE)),
                wo: sph(t, phi),
                fine: ax.min(ay) < 0.15,
            });
        }
    }
    for &(ax, ay) in &ALPHAS {
        let phi = if ax == ay { 0.0 } else { 30.0 };
        for &eta in &ETAS {
            for side in [1.0f32, -1.0] {
                for &t in &ANGLES {
                    let mut wo = sph(t, phi);
                    wo.z *= side;
                    v.push(Case {
                        name: format!(
                            "rough dielectric α=({ax},{ay}) η={eta:.4} θ={t} φ={phi} {}",
                            if side > 0.0 { "outside" } else { "inside" }
                        ),
                        bsdf: bsdf_of(&Material::dielectric("g", eta, Some((ax, ay)))),
                        wo,
                        fine: ax.min(ay) < 0.15,
                    });
                }
            }
        }
    }
    for (diffuse, eta) in [(Rgb::splat(0.5), 1.5), (Rgb::new(0.8, 0.3, 0.1), 1.9)] {
        for &t in &ANGLES {
            v.push(Case {
                name: format!("plastic ρ={diffuse} η={eta} θ={t}"),
                bsdf: bsdf_of(&Material::plastic("p", diffuse, eta)),
                wo: sph(t, 0.0),
                fine: false,
            });
        }
    }
    v
}

/// The delta BSDFs: smooth dielectric (both sides), thin dielectric, mirror and conductor presets.
fn delta_cases() -> Vec<Case> {
    let mut v = Vec::new();
    for &t in &ANGLES {
        for &eta in &ETAS {
            for side in [1.0f32, -1.0] {
                let mut wo = sph(t, 20.0);
                wo.z *= side;
                v.push(Case {
                    name: format!("dielectric η={eta:.4} θ={t} side {side}"),
                    bsdf: bsdf_of(&Material::dielectric("g", eta, None)),
                    wo,
                    fine: false,
                });
            }
        }
        for side in [1.0f32, -1.0] {
            let mut wo = sph(t, 20.0);
            wo.z *= side;
            v.push(Case {
                name: format!("thin dielectric θ={t} side {side}"),
                bsdf: bsdf_of(&Material::thin_dielectric("t", 1.5)),
                wo,
                fine: false,
            });
        }
        v.push(Case {
            name: format!("mirror θ={t}"),
            bsdf: bsdf_of(&Material::mirror("m", Rgb::new(0.9, 0.8, 0.7))),
            wo: sph(t, 20.0),
            fine: false,
        });
        for name in fresnel::CONDUCTOR_PRESETS {
            let (eta, k) = fresnel::conductor_preset(name).unwrap();
            v.push(Case {
                name: format!("conductor {name} θ={t}"),
                bsdf: bsdf_of(&Material::conductor(
                    "c",
                    ConductorFresnel::Complex { eta, k },
                    None,
                    Rgb::ONE,
                )),
                wo: sph(t, 20.0),
                fine: false,
            });
        }
    }
    v
}

const GGX_ALPHAS: [(f32, f32); 5] = [(0.05, 0.05), (0.2, 0.2), (0.6, 0.6), (0.1, 0.5), (0.5, 0.1)];

fn vndf_cases() -> Vec<(Ggx, Vec3, String)> {
    let mut v = Vec::new();
    for &(ax, ay) in &GGX_ALPHAS {
        for &t in &ANGLES {
            for side in [1.0f32, -1.0] {
                let mut w = sph(t, 30.0);
                w.z *= side;
                v.push((
                    Ggx::new(ax, ay),
                    w,
                    format!("vndf α=({ax},{ay}) θ={t} side {side}"),
                ));
            }
        }
    }
    v
}

/// Number of chi-square tests in this file (for the Šidák correction).
fn chi2_tests() -> usize {
    non_delta_cases().len() + vndf_cases().len()
}

// ---------------------------------------------------------------------------------------------------------
// 1. chi-square: sample() against pdf()

fn chi2_case(c: &Case, level: f64) -> Vec<String> {
    let res = if c.fine { 128 } else { 64 };
    let n = 1_000_000;
    let chi = ChiSquare {
        res_cos: res,
        res_phi: 2 * res,
        samples: n,
    };
    let (b, wo) = (c.bsdf, c.wo);
    // The sampled direction and pdf do not depend on the transport mode (checked in
    // `samples_agree_with_eval_and_pdf`), so one mode covers both.
    let mode = TransportMode::Radiance;
    let r = chi.run_draws(
        |u1, u2| match b.sample(wo, u1, u2, mode) {
            Some(s) if s.delta => Draw::Excluded,
            Some(s) => Draw::Dir(rot(s.wi)),
            None => Draw::Failed,
        },
        |d| b.pdf(wo, unrot(d), mode) as f64,
        Quadrature::Adaptive { rel_tol: 1e-4 },
    );
    let mut fails = Vec::new();
    if !r.zero_pdf_hits.is_empty() {
        let cells: Vec<String> = r
            .zero_pdf_hits
            .iter()
            .map(|&(i, k)| {
                // cell centre, back in the local frame
                let (ci, pi) = (i / chi.res_phi, i % chi.res_phi);
                let z = -1.0 + (ci as f32 + 0.5) * 2.0 / chi.res_cos as f32;
                let phi = (pi as f32 + 0.5) / chi.res_phi as f32 * std::f32::consts::TAU;
                let s = (1.0 - z * z).sqrt();
                format!(
                    "{k} near {}",
                    unrot(Vec3::new(s * phi.cos(), s * phi.sin(), z))
                )
            })
            .collect();
        fails.push(format!(
            "{}: samples where ∫pdf over the cell is 0: {cells:?}",
            c.name
        ));
    }
    if r.p_value < level {
        fails.push(format!(
            "{}: chi² = {:.1} (dof {}), p = {:.3e} < {level:.1e}",
            c.name, r.statistic, r.dof, r.p_value
        ));
    }
    // the binned mass equals ∫ pdf (binomial standard error, plus the quadrature's tolerance)
    let p = r.pdf_integral.clamp(0.0, 1.0);
    let se = (p * (1.0 - p) / n as f64).sqrt();
    if (r.success_fraction - r.pdf_integral).abs() > 4.0 * se + 5e-4 {
        fails.push(format!(
            "{}: fraction of non-delta samples {:.5} but ∫pdf = {:.5}",
            c.name, r.success_fraction, r.pdf_integral
        ));
    }
    if let Bsdf::Plastic(pl) = b {
        // delta samples: frequency 1 − ∫pdf, and that is the specular selection probability
        let f = fresnel::dielectric(wo.z, pl.eta).0;
        let ws = f * luminance(pl.specular);
        let ps = (ws / (ws + (1.0 - f) * luminance(pl.diffuse))) as f64;
        let se = (ps * (1.0 - ps) / n as f64).sqrt().max(1.0 / n as f64);
        if (r.excluded_fraction - (1.0 - r.pdf_integral)).abs() > 4.0 * se + 5e-4
            || (r.excluded_fraction - ps).abs() > 4.0 * se
        {
            fails.push(format!(
                "{}: delta fraction {:.5}, 1 − ∫pdf = {:.5}, specular probability {ps:.5}",
                c.name,
                r.excluded_fraction,
                1.0 - r.pdf_integral
            ));
        }
    } else if r.excluded_fraction != 0.0 {
        fails.push(format!("{}: non-delta BSDF drew delta samples", c.name));
    }
    fails
}

/// Runs the chi-square cases whose name starts with `prefix` and contains `part`.
fn chi2_family(prefix: &str, part: &str) {
    let level = significance(chi2_tests());
    let fails: Vec<String> = non_delta_cases()
        .iter()
        .filter(|c| c.name.starts_with(prefix) && c.name.contains(part))
        .flat_map(|c| chi2_case(c, level))
        .collect();
    report(fails, &format!("chi-square {prefix} {part}"));
}

#[test]
fn chi2_diffuse_and_plastic() {
    chi2_family("diffuse", "");
    chi2_family("plastic", "");
}

#[test]
fn chi2_rough_conductor() {
    chi2_family("rough conductor", "");
}

// the rough dielectric in two halves, so the test threads share the work
#[test]
fn chi2_rough_dielectric_outside() {
    chi2_family("rough dielectric", "outside");
}

#[test]
fn chi2_rough_dielectric_inside() {
    chi2_family("rough dielectric", "inside");
}

// ---------------------------------------------------------------------------------------------------------
// 2. each sample agrees with eval and pdf; delta lobes are exact

/// Checks one delta sample against the exact mirror / refraction and the Fresnel selection probability.
fn check_delta(
    c: &Case,
    u_lobe: f32,
    s: &veach::bsdf::BsdfSample,
    mode: TransportMode,
) -> Option<String> {
    let wo = c.wo;
    let wi = s.wi;
    let mirror = Vec3::new(-wo.x, -wo.y, wo.z);
    let fail = |what: &str| {
        Some(format!(
            "{} u_lobe={u_lobe} {mode:?}: {what} (wi {wi}, pdf {})",
            c.name, s.pdf
        ))
    };
    if (wi.length() - 1.0).abs() > 1e-5 {
        return fail("not unit length");
    }
    let reflected = wi.z * wo.z > 0.0;
    match c.bsdf {
        Bsdf::Dielectric(d) => {
            let f = fresnel::dielectric(wo.z, d.eta).0;
            if reflected != (u_lobe < f) {
                return fail("lobe not chosen by u_lobe < F");
            }
            if reflected {
                if wi != mirror || s.pdf != f {
                    return fail("reflection not the mirror with pdf F");
                }
            } else {
                // Snell: η(wo) sin θo = η(wi) sin θi, azimuth opposite, other side
                let (so, si) = (wo.truncate().length(), wi.truncate().length());
                let cross = wo.x * wi.y - wo.y * wi.x;
                if (eta_of(wo, d.eta) * so - eta_of(wi, d.eta) * si).abs() > 1e-5
                    || cross.abs() > 1e-6
                    || wo.truncate().dot(wi.truncate()) > 0.0
                    || !close(s.pdf, 1.0 - f, 1e-6)
                {
                    return fail("refraction violates Snell's law or pdf ≠ 1 − F");
                }
            }
        }
        Bsdf::ThinDielectric(d) => {
            let r = fresnel_avg(wo.z.abs() as f64, d.eta as f64);
            let r2 = (2.0 * r / (1.0 + r)) as f32; // R + T²R/(1 − R²) with T = 1 − R
            if reflected != (u_lobe < r2) && (u_lobe - r2).abs() > 1e-5 {
                return fail("lobe not chosen by u_lobe < R'");
            }
            let (dir, p) = if reflected {
                (mirror, r2)
            } else {
                (-wo, 1.0 - r2)
            };
            if wi != dir || (s.pdf - p).abs() > 1e-5 {
                return fail("not the mirror / straight-through direction with pdf R' / 1 − R'");
            }
        }
        Bsdf::Conductor(cd) => {
            if wi != mirror || s.pdf != 1.0 {
                return fail("not the mirror with pdf 1");
            }
            let expect = cd.reflectance
                * match cd.fresnel {
                    ConductorFresnel::None => Rgb::ONE,
                    ConductorFresnel::Complex { eta, k } => Vec3::new(
                        conductor_ref(wo.z as f64, eta.x as f64, k.x as f64) as f32,
                        conductor_ref(wo.z as f64, eta.y as f64, k.y as f64) as f32,
                        conductor_ref(wo.z as f64, eta.z as f64, k.z as f64) as f32,
                    ),
                };
            if !close3(weight(s), expect, 1e-4) {
                return fail(&format!(
                    "weight {} ≠ reflectance · F = {expect}",
                    weight(s)
                ));
            }
        }
        Bsdf::Plastic(pl) => {
            let f = fresnel::dielectric(wo.z, pl.eta).0;
            let ws = f * luminance(pl.specular);
            let ps = ws / (ws + (1.0 - f) * luminance(pl.diffuse));
            if wi != mirror || !close(s.pdf, ps, 1e-6) || u_lobe >= ps {
                return fail(&format!(
                    "not the mirror with the specular probability {ps}"
                ));
            }
            if !close3(weight(s), pl.specular * f / ps, 1e-5) {
                return fail("specular weight ≠ F / p_specular");
            }
        }
        _ => return fail("delta sample from a non-delta BSDF"),
    }
    None
}

#[test]
fn samples_agree_with_eval_and_pdf() {
    let mut fails = Vec::new();
    let cases: Vec<Case> = non_delta_cases().into_iter().chain(delta_cases()).collect();
    for (ci, c) in cases.iter().enumerate() {
        let mut rng = Sampler::new(17, ci as u64, 0, 2);
        let mut seen_delta = [false; 2];
        for k in 0..4000 {
            // a regular grid in u_lobe (both sides of every selection threshold), random (u1, u2)
            let u_lobe = (k as f32 + 0.5) / 4000.0;
            let u = rng.next_2d();
            let s = MODES.map(|m| c.bsdf.sample(c.wo, u_lobe, u, m));
            match (s[0], s[1]) {
                (None, None) => continue,
                (Some(a), Some(b)) => {
                    if a.wi != b.wi || a.delta != b.delta || a.pdf != b.pdf {
                        fails.push(format!(
                            "{}: sampled direction or pdf depends on the mode",
                            c.name
                        ));
                        break;
                    }
                }
                _ => {
                    fails.push(format!("{}: sampling succeeds in one mode only", c.name));
                    break;
                }
            }
            for (mi, &mode) in MODES.iter().enumerate() {
                let s = s[mi].unwrap();
                if !(s.pdf > 0.0
                    && s.pdf.is_finite()
                    && s.f.is_finite()
                    && s.f.min_element() >= 0.0)
                {
                    fails.push(format!("{} {mode:?}: bad sample {s:?}", c.name));
                    continue;
                }
                if s.delta != c.bsdf.is_delta() && !matches!(c.bsdf, Bsdf::Plastic(_)) {
                    fails.push(format!(
                        "{}: delta flag {} on a BSDF with is_delta {}",
                        c.name,
                        s.delta,
                        c.bsdf.is_delta()
                    ));
                }
                if s.delta {
                    seen_delta[mi] = true;
                    if let Some(e) = check_delta(c, u_lobe, &s, mode) {
                        fails.push(e);
                    }
                    if c.bsdf.is_delta()
                        && (c.bsdf.eval(c.wo, s.wi, mode) != Rgb::ZERO
                            || c.bsdf.pdf(c.wo, s.wi, mode) != 0.0)
                    {
                        fails.push(format!(
                            "{}: a pure delta BSDF evaluates to nonzero",
                            c.name
                        ));
                    }
                    continue;
                }
                if (s.wi.length() - 1.0).abs() > 1e-4 {
                    fails.push(format!("{}: wi {} not unit", c.name, s.wi));
                }
                let f = c.bsdf.eval(c.wo, s.wi, mode);
                let p = c.bsdf.pdf(c.wo, s.wi, mode);
                if !close3(s.f, f, 1e-4) || !close(s.pdf, p, 1e-4) {
                    fails.push(format!(
                        "{} {mode:?}: sample f {} pdf {} but eval {f} pdf {p} at wi {}",
                        c.name, s.f, s.pdf, s.wi
                    ));
                }
            }
            if fails.len() > 50 {
                break;
            }
        }
        if c.bsdf.is_delta() && !seen_delta[0] {
            fails.push(format!("{}: no delta sample", c.name));
        }
    }
    report(fails, "sample vs eval/pdf");
}

#[test]
fn fresnel_dielectric_matches_tables_and_reference() {
    let f = |deg: f32, eta: f32| fresnel::dielectric(deg.to_radians().cos(), eta).0;
    let inside = |deg: f32, eta: f32| fresnel::dielectric(-deg.to_radians().cos(), eta).0;
    // glass n = 1.5 (Hecht, Fig. 4.49 / the usual tables)
    assert!(
        (f(0.0, 1.5) - 0.04).abs() < 1e-6,
        "normal incidence {}",
        f(0.0, 1.5)
    );
    assert!((f(45.0, 1.5) - 0.0502).abs() < 2e-4, "45° {}", f(45.0, 1.5));
    assert!((f(60.0, 1.5) - 0.0892).abs() < 2e-4, "60° {}", f(60.0, 1.5));
    assert!(
        (inside(0.0, 1.5) - 0.04).abs() < 1e-6,
        "normal incidence from inside"
    );
    // Brewster angle atan(1.5) = 56.31°: R_p = 0, so F = R_s / 2 with R_s = cos²(2 θ_B) = 0.1479
    let tb = 1.5f64.atan();
    assert!((tb.to_degrees() - 56.31).abs() < 0.01);
    let (rs, rp) = fresnel_ref(tb.cos(), 1.5);
    assert!(rp < 1e-12, "reference R_p at Brewster {rp}");
    assert!((rs - (2.0 * tb).cos().powi(2)).abs() < 1e-9);
    let fb = fresnel::dielectric(tb.cos() as f32, 1.5).0;
    assert!(
        (fb as f64 - 0.5 * rs).abs() < 1e-5 && (fb - 0.073_96).abs() < 1e-4,
        "Brewster {fb}"
    );
    // internal Brewster angle atan(1/1.5) = 33.69° gives the same R_s / 2
    let fbi = fresnel::dielectric(-(1.0f64 / 1.5).atan().cos() as f32, 1.5).0;
    assert!((fbi - 0.073_96).abs() < 1e-4, "internal Brewster {fbi}");
    // critical angle asin(1/1.5) = 41.81° from inside: total internal reflection above it
    assert!(inside(41.7, 1.5) < 1.0 && inside(41.9, 1.5) == 1.0);
    assert_eq!(fresnel::dielectric(-0.5, 1.5).1, 0.0, "cos_t under TIR");
    // grazing → 1
    assert!(f(89.99, 1.5) > 0.99);
    // everywhere, both sides, both relative indices: the independent angle-form formula, and cos_t, eta_rel
    for &eta in &[1.5f32, 1.0 / 1.5, 1.33, 2.4] {
        for i in 0..=400 {
            let c = -1.0 + 2.0 * i as f32 / 400.0;
            if c == 0.0 {
                continue;
            }
            let (fr, cos_t, eta_rel) = fresnel::dielectric(c, eta);
            let r = fresnel_avg(c as f64, eta as f64) as f32;
            assert!(
                (fr - r).abs() < 2e-5,
                "η {eta} cos {c}: {fr} vs reference {r}"
            );
            let er = if c > 0.0 { eta } else { 1.0 / eta };
            assert!(close(eta_rel, er, 1e-6), "eta_rel");
            let sin_t = (1.0 - c * c).max(0.0).sqrt() / er;
            if sin_t < 1.0 {
                assert!((cos_t - (1.0 - sin_t * sin_t).sqrt()).abs() < 1e-5, "cos_t");
            }
        }
    }
}

#[test]
fn fresnel_conductor_matches_reference() {
    for name in fresnel::CONDUCTOR_PRESETS {
        let (eta, k) = fresnel::conductor_preset(name).unwrap();
        let r0 = fresnel::conductor(1.0, eta, k);
        for ch in 0..3 {
            let (n, kk) = (eta[ch] as f64, k[ch] as f64);
            // normal incidence: ((n − 1)² + κ²) / ((n + 1)² + κ²)
            let expect = ((n - 1.0).powi(2) + kk * kk) / ((n + 1.0).powi(2) + kk * kk);
            assert!(
                (r0[ch] as f64 - expect).abs() < 1e-5,
                "{name} ch {ch}: {} vs {expect}",
                r0[ch]
            );
            for i in 0..=100 {
                let c = i as f64 / 100.0;
                let got = fresnel::conductor(c as f32, eta, k)[ch] as f64;
                let want = conductor_ref(c, n, kk);
                assert!(
                    (got - want).abs() < 1e-5,
                    "{name} ch {ch} cos {c}: {got} vs {want}"
                );
            }
            assert!(
                (fresnel::conductor(0.0, eta, k)[ch] - 1.0).abs() < 1e-5,
                "grazing"
            );
        }
    }
    // the presets look like the metals they name (normal-incidence reflectance, red, green, blue)
    let r0 = |name| {
        let (e, k) = fresnel::conductor_preset(name).unwrap();
        fresnel::conductor(1.0, e, k)
    };
    for name in ["Au", "Cu"] {
        let r = r0(name);
        assert!(
            r.x > 0.9 && r.x > r.y && r.y > r.z,
            "{name} is reddish: {r}"
        );
    }
    for name in ["Ag", "Al"] {
        assert!(
            r0(name).min_element() > 0.85,
            "{name} is bright: {}",
            r0(name)
        );
    }
    let cr = r0("Cr");
    assert!(
        cr.max_element() - cr.min_element() < 0.1 && cr.min_element() > 0.5,
        "Cr is grey: {cr}"
    );
    // κ = 0 reduces to the dielectric
    for i in 1..=20 {
        let c = i as f64 / 20.0;
        assert!((conductor_ref(c, 1.5, 0.0) - fresnel_avg(c, 1.5)).abs() < 1e-12);
    }
}

// ---------------------------------------------------------------------------------------------------------
// 3. pdf integrates to the probability that the sampler returns a (non-delta) direction

#[test]
fn pdf_integrates_to_sampling_probability() {
    let mut fails = Vec::new();
    for c in non_delta_cases() {
        let (b, wo) = (c.bsdf, c.wo);
        // pdf() does not depend on the mode (checked at every sampled direction in
        // `samples_agree_with_eval_and_pdf`), so one mode is integrated
        let mode = TransportMode::Radiance;
        let integral = integrate_sphere(|d| b.pdf(wo, unrot(d), mode) as f64, 1e-4, 1e-5);
        let expect = match b {
            Bsdf::Diffuse(_) => 1.0,
            Bsdf::Plastic(pl) => {
                let f = fresnel_avg(wo.z as f64, pl.eta as f64);
                let ws = f * luminance(pl.specular) as f64;
                1.0 - ws / (ws + (1.0 - f) * luminance(pl.diffuse) as f64)
            }
            Bsdf::RoughConductor(rc) => sampler_success_by_normals(&rc.ggx, wo, None),
            Bsdf::RoughDielectric(rd) => sampler_success_by_normals(&rd.ggx, wo, Some(rd.eta)),
            _ => unreachable!(),
        };
        if std::env::var("BSDF_DEBUG").is_ok() {
            println!(
                "{}: {integral:.7} {expect:.7} {:.2e}",
                c.name,
                integral - expect
            );
        }
        if integral > 1.0 + 1e-4 || (integral - expect).abs() > 2e-4 {
            fails.push(format!(
                "{}: ∫pdf = {integral:.6}, expected {expect:.6}",
                c.name
            ));
        }
    }
    report(fails, "pdf normalization");
}

// ---------------------------------------------------------------------------------------------------------
// 4. energy: white furnace

/// White-parameter versions of every BSDF (albedo 1, reflectance 1, Fresnel none for conductors).
fn white_cases() -> Vec<Case> {
    let mut v = Vec::new();
    for &t in &ANGLES {
        let up = sph(t, 20.0);
        let mut down = up;
        down.z = -down.z;
        let mut push = |name: String, m: Material, wo: Vec3| {
            v.push(Case {
                name,
                bsdf: bsdf_of(&m),
                wo,
                fine: false,
            })
        };
        push(
            format!("diffuse θ={t}"),
            Material::diffuse("d", Rgb::ONE),
            up,
        );
        for eta in [1.5, 1.9] {
            push(
                format!("plastic η={eta} θ={t}"),
                Material::plastic("p", Rgb::ONE, eta),
                up,
            );
        }
        push(format!("mirror θ={t}"), Material::mirror("m", Rgb::ONE), up);
        for a in [0.01, 0.05, 0.2, 0.6] {
            push(
                format!("rough conductor α={a} θ={t}"),
                Material::conductor("c", ConductorFresnel::None, Some((a, a)), Rgb::ONE),
                up,
            );
        }
        push(
            format!("rough conductor α=(0.1,0.5) θ={t}"),
            Material::conductor("c", ConductorFresnel::None, Some((0.1, 0.5)), Rgb::ONE),
            up,
        );
        for &eta in &ETAS {
            for (wo, side) in [(up, "outside"), (down, "inside")] {
                push(
                    format!("dielectric η={eta:.4} θ={t} {side}"),
                    Material::dielectric("g", eta, None),
                    wo,
                );
                for &(ax, ay) in &[
                    (0.01, 0.01),
                    (0.05, 0.05),
                    (0.2, 0.2),
                    (0.6, 0.6),
                    (0.1, 0.5),
                ] {
                    push(
                        format!("rough dielectric α=({ax},{ay}) η={eta:.4} θ={t} {side}"),
                        Material::dielectric("g", eta, Some((ax, ay))),
                        wo,
                    );
                }
            }
        }
        for (wo, side) in [(up, "outside"), (down, "inside")] {
            push(
                format!("thin dielectric θ={t} {side}"),
                Material::thin_dielectric("t", 1.5),
                wo,
            );
        }
    }
    v
}

#[test]
fn white_furnace_energy() {
    let n = 100_000;
    let mut fails = Vec::new();
    let mut albedo = std::collections::HashMap::new();
    for (ci, c) in white_cases().iter().enumerate() {
        let (b, wo) = (c.bsdf, c.wo);
        let eta = eta_param(&b).unwrap_or(1.0);
        let mut w_imp = Vec::with_capacity(n);
        let mut rng = Sampler::new(23, ci as u64, 0, 4);
        let mut bad = 0usize;
        for _ in 0..n {
            let (ul, u) = (rng.next_1d(), rng.next_2d());
            let si = b.sample(wo, ul, u, TransportMode::Importance);
            let sr = b.sample(wo, ul, u, TransportMode::Radiance);
            let wi_ = match (si, sr) {
                (Some(si), Some(sr)) => {
                    let (wi_, wr_) = (weight(&si), weight(&sr));
                    // every channel is white
                    if wi_.max_element() - wi_.min_element() > 1e-5 * wi_.x {
                        bad += 1;
                    }
                    // importance-mode weights never exceed one for the microfacet models (each is
                    // G2/G1(wo)) and the delta BSDFs
                    if !matches!(b, Bsdf::Plastic(_)) && wi_.x > 1.0 + 1e-5 {
                        bad += 1;
                        if bad < 5 {
                            fails.push(format!(
                                "{}: importance weight {} > 1 at wi {}",
                                c.name, wi_.x, si.wi
                            ));
                        }
                    }
                    // radiance mode: refraction scales by 1/η_rel², η_rel = η(wi)/η(wo); reflection does not
                    let scale = if si.wi.z * wo.z < 0.0 && !matches!(b, Bsdf::ThinDielectric(_)) {
                        (eta_of(wo, eta) / eta_of(si.wi, eta)).powi(2)
                    } else {
                        1.0
                    };
                    if !close(wr_.x, wi_.x * scale, 1e-5) {
                        bad += 1;
                        if bad < 5 {
                            fails.push(format!(
                                "{}: radiance weight {} ≠ importance weight {} × {scale}",
                                c.name, wr_.x, wi_.x
                            ));
                        }
                    }
                    // white diffuse and the lossless delta BSDFs: every importance sample weighs exactly one
                    let lossless = matches!(
                        b,
                        Bsdf::Dielectric(_) | Bsdf::ThinDielectric(_) | Bsdf::Conductor(_)
                    ) || matches!(b, Bsdf::Diffuse(_));
                    if lossless && !close(wi_.x, 1.0, 1e-5) {
                        bad += 1;
                        if bad < 5 {
                            fails.push(format!("{}: weight {} ≠ 1", c.name, wi_.x));
                        }
                    }
                    wi_.x as f64
                }
                (None, None) => 0.0,
                _ => {
                    bad += 1;
                    0.0
                }
            };
            w_imp.push(wi_);
        }
        if bad > 0 {
            fails.push(format!("{}: {bad} bad samples", c.name));
        }
        let est = common::MeanStderr::of(&w_imp);
        let (m, se) = (est.mean, est.stderr);
        if std::env::var("BSDF_DEBUG").is_ok() {
            println!("{}: albedo {m:.6} ± {se:.6}", c.name);
        }
        albedo.insert(c.name.clone(), (m, se));
        if m > 1.0 + 4.0 * se + 1e-6 {
            fails.push(format!("{}: albedo {m:.6} ± {se:.6} > 1", c.name));
        }
        let theta = wo.z.abs().acos().to_degrees();
        // lossless in expectation: diffuse, white plastic (F + (1−F)(1−F_dr,ext)/(η²(1−F_dr,int)) = 1 since
        // 1 − F_dr,int = (1 − F_dr,ext)/η²), and the delta BSDFs
        let expect_one = matches!(
            b,
            Bsdf::Plastic(_)
                | Bsdf::Diffuse(_)
                | Bsdf::Dielectric(_)
                | Bsdf::ThinDielectric(_)
                | Bsdf::Conductor(_)
        );
        if expect_one && (m - 1.0).abs() > 4.0 * se + 1e-4 {
            fails.push(format!("{}: albedo {m:.6} ± {se:.6} ≠ 1", c.name));
        }
        // microfacets lose only the energy of single scattering, which vanishes as α → 0
        if let Some(g) = ggx_of(&b) {
            let amax = g.alpha_x.max(g.alpha_y);
            let floor = if amax <= 0.01 {
                Some(0.999)
            } else if amax <= 0.05 {
                Some(0.99)
            } else {
                None
            };
            if let Some(fl) = floor {
                if theta <= 60.5 && m < fl {
                    fails.push(format!(
                        "{}: albedo {m:.6} ± {se:.6} < {fl} at small roughness",
                        c.name
                    ));
                }
            }
        }
    }
    // rough conductor albedo decreases with roughness (more single-scattering loss)
    for &t in &ANGLES {
        let seq: Vec<(f64, f64)> = [0.01, 0.05, 0.2, 0.6]
            .iter()
            .map(|a| albedo[&format!("rough conductor α={a} θ={t}")])
            .collect();
        for w in seq.windows(2) {
            if w[1].0 > w[0].0 + 4.0 * (w[0].1.hypot(w[1].1)) {
                fails.push(format!(
                    "rough conductor θ={t}: albedo does not decrease with α: {seq:?}"
                ));
            }
        }
    }
    report(fails, "white furnace");
}

// ---------------------------------------------------------------------------------------------------------
// 5. reciprocity

#[test]
fn reciprocity() {
    let mut fails = Vec::new();
    #[allow(clippy::too_many_arguments)]
    fn check(
        fails: &mut Vec<String>,
        name: &str,
        a: Rgb,
        b: Rgb,
        rel: f32,
        what: &str,
        wo: Vec3,
        wi: Vec3,
    ) {
        // (a zero against a nonzero value is a relative difference of 1)
        if !close3(a, b, rel) && fails.len() < 40 {
            fails.push(format!("{name}: {what}: {a} vs {b} (wo {wo}, wi {wi})"));
        }
    }
    let mut rng = Sampler::new(29, 0, 0, 5);
    let mut uniform = move || {
        let u = rng.next_2d();
        let z = 1.0 - 2.0 * u.x;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let p = 2.0 * std::f32::consts::PI * u.y;
        Vec3::new(r * p.cos(), r * p.sin(), z)
    };
    let mut bsdfs: Vec<(String, Bsdf)> = vec![
        (
            "diffuse".into(),
            bsdf_of(&Material::diffuse("d", Rgb::new(0.7, 0.5, 0.3))),
        ),
        (
            "plastic".into(),
            bsdf_of(&Material::plastic("p", Rgb::new(0.8, 0.3, 0.1), 1.5)),
        ),
    ];
    for &(ax, ay) in &ALPHAS {
        bsdfs.push((
            format!("rough conductor α=({ax},{ay})"),
            bsdf_of(&Material::conductor("c", au(), Some((ax, ay)), Rgb::ONE)),
        ));
        for &eta in &ETAS {
            bsdfs.push((
                format!("rough dielectric α=({ax},{ay}) η={eta:.4}"),
                bsdf_of(&Material::dielectric("g", eta, Some((ax, ay)))),
            ));
        }
    }
    for (name, b) in &bsdfs {
        let mut nonzero = [0usize; 2];
        let mut well_conditioned = 0usize;
        for _ in 0..20_000 {
            let (wo, wi) = (uniform(), uniform());
            let fr = |o, i| b.eval(o, i, TransportMode::Radiance);
            let fi = |o, i| b.eval(o, i, TransportMode::Importance);
            if wo.z * wi.z > 0.0 {
                // reflection: f(wo, wi) = f(wi, wo) in both modes
                if fr(wo, wi) != Rgb::ZERO {
                    nonzero[0] += 1;
                }
                check(
                    &mut fails,
                    name,
                    fr(wo, wi),
                    fr(wi, wo),
                    1e-4,
                    "f(wo,wi) ≠ f(wi,wo) (radiance)",
                    wo,
                    wi,
                );
                check(
                    &mut fails,
                    name,
                    fi(wo, wi),
                    fi(wi, wo),
                    1e-4,
                    "f(wo,wi) ≠ f(wi,wo) (importance)",
                    wo,
                    wi,
                );
                check(
                    &mut fails,
                    name,
                    fr(wo, wi),
                    fi(wo, wi),
                    1e-6,
                    "reflection differs between modes",
                    wo,
                    wi,
                );
            } else if let Bsdf::RoughDielectric(d) = b {
                // Transmission. The code's η_rel for a pair is η(wi)/η(wo) (`etap`: η_inside/η_outside when wo is
                // outside, its inverse when wo is inside). Generalized reciprocity (Veach 1997, eq. 5.14) in
                // radiance mode, where f(wo, wi) is f_s(wi → wo):
                //     f_rad(wo, wi) / η(wo)² = f_rad(wi, wo) / η(wi)².
                // Importance mode is the adjoint, with no 1/η_rel² factor:
                //     f_imp(wo, wi) = f_rad(wo, wi) · η_rel²,  and hence  f_imp(wo, wi) = f_rad(wi, wo).
                let (eo, ei) = (eta_of(wo, d.eta), eta_of(wi, d.eta));
                // Swapping the arguments evaluates the pair from the other side, in f32: near grazing
                // incidence on the microfacet, cos θt = sqrt(1 − sin²θt) cancels catastrophically (absolute
                // error ~ε in cos², relative ~ε/cos²; checked against an f64 evaluation, which agrees to 1e-12).
                // So the relative tolerance is 1e-4 plus 16 ε / c², c the smaller facet cosine of the pair.
                let m = (
                    v64(wi).map(|x| x * ei as f64),
                    v64(wo).map(|x| x * eo as f64),
                );
                let h = [m.0[0] + m.1[0], m.0[1] + m.1[1], m.0[2] + m.1[2]];
                let hl = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
                let dot = |w: Vec3| {
                    ((w.x as f64 * h[0] + w.y as f64 * h[1] + w.z as f64 * h[2]) / hl).abs()
                };
                let c = dot(wo).min(dot(wi)) as f32;
                let rel = 1e-4 + 16.0 * f32::EPSILON / (c * c);
                if rel < 2e-4 {
                    well_conditioned += 1;
                }
                if fr(wo, wi) != Rgb::ZERO {
                    nonzero[1] += 1;
                }
                check(
                    &mut fails,
                    name,
                    fr(wo, wi) / (eo * eo),
                    fr(wi, wo) / (ei * ei),
                    rel,
                    "generalized reciprocity",
                    wo,
                    wi,
                );
                check(
                    &mut fails,
                    name,
                    fi(wo, wi),
                    fr(wo, wi) * (ei / eo).powi(2),
                    1e-5,
                    "f_imp ≠ f_rad · η_rel²",
                    wo,
                    wi,
                );
                check(
                    &mut fails,
                    name,
                    fi(wo, wi),
                    fr(wi, wo),
                    rel,
                    "f_imp(wo,wi) ≠ f_rad(wi,wo)",
                    wo,
                    wi,
                );
            } else {
                check(
                    &mut fails,
                    name,
                    fr(wo, wi),
                    Rgb::ZERO,
                    0.0,
                    "non-transmissive BSDF transmits",
                    wo,
                    wi,
                );
            }
        }
        // the test must have exercised the lobes
        let transmits = matches!(b, Bsdf::RoughDielectric(_));
        if nonzero[0] < 1000 || (transmits && (nonzero[1] < 1000 || well_conditioned < 5000)) {
            fails.push(format!(
                "{name}: too few nonzero pairs {nonzero:?} ({well_conditioned} well conditioned)"
            ));
        }
    }
    report(fails, "reciprocity");
}

// ---------------------------------------------------------------------------------------------------------
// 6. GGX

#[test]
fn ggx_normalization() {
    let mut fails = Vec::new();
    for &(ax, ay) in &GGX_ALPHAS {
        let g = Ggx::new(ax, ay);
        // projected area of the microsurface: ∫ D(m) cos θm dm = 1
        let a = integrate_normals(|_| 0, |m| (g.d(m) * m.z) as f64);
        if (a - 1.0).abs() > 1e-5 {
            fails.push(format!("α=({ax},{ay}): ∫ D cos = {a:.6}"));
        }
        // visible normals: ∫ D_w(m) dm over normals facing w = 1 (Smith: ∫ <w·m>₊ D dm = cos θ (1 + Λ(w)))
        for &t in &ANGLES {
            for side in [1.0f32, -1.0] {
                let mut w = sph(t, 30.0);
                w.z *= side;
                let facing = |m: Vec3| (m.dot(w) * side > 0.0) as u32;
                let v =
                    integrate_normals(facing, |m| g.pdf_visible(w, m) as f64 * facing(m) as f64);
                if std::env::var("BSDF_DEBUG").is_ok() {
                    println!(
                        "α=({ax},{ay}) θ={t} side {side}: ∫ D cos − 1 = {:.2e}, ∫ D_w − 1 = {:.2e}",
                        a - 1.0,
                        v - 1.0
                    );
                }
                if (v - 1.0).abs() > 1e-5 {
                    fails.push(format!("α=({ax},{ay}) θ={t} side {side}: ∫ D_w = {v:.6}"));
                }
            }
        }
    }
    report(fails, "GGX normalization");
}

#[test]
fn ggx_visible_normal_sampling_chi2() {
    let level = significance(chi2_tests());
    let mut fails = Vec::new();
    for (g, w, name) in vndf_cases() {
        let side = w.z.signum();
        let fine = g.alpha_x.min(g.alpha_y) < 0.15;
        let res = if fine { 128 } else { 64 };
        let chi = ChiSquare {
            res_cos: res,
            res_phi: 2 * res,
            samples: 1_000_000,
        };
        let r = chi.run_draws(
            |_, u| {
                let m = g.sample_visible(w, u);
                // normals face +z and are visible from w
                if m.z <= 0.0 || m.dot(w) * side < 0.0 {
                    Draw::Excluded
                } else {
                    Draw::Dir(rot(m))
                }
            },
            |d| {
                let m = unrot(d);
                if m.z > 0.0 && m.dot(w) * side > 0.0 {
                    g.pdf_visible(w, m) as f64
                } else {
                    0.0
                }
            },
            Quadrature::Adaptive { rel_tol: 1e-4 },
        );
        if r.p_value < level || r.excluded_fraction > 0.0 {
            fails.push(format!(
                "{name}: chi² = {:.1} (dof {}), p = {:.3e}; {:.2e} of the normals face away",
                r.statistic, r.dof, r.p_value, r.excluded_fraction
            ));
        }
    }
    report(fails, "VNDF chi-square");
}
