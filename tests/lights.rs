//! Spot, directional and environment lights (and the flux of area lights) against their own claims:
//! - sampled directions follow the claimed densities (chi-square, `common::chi2`): `sample_li` against
//!   `pdf_li` for the environment, `sample_le` against `pdf_le`'s direction density for the spot (a uniform
//!   cone) and the environment (the emitted direction is −w_env), and emission origins on the bounding disk
//!   against `pdf_le`'s position density (directional, environment);
//! - `pdf_li` integrates to one over the sphere (constant and map environments), and a map is sampled in
//!   proportion to luminance in Mitsuba's lat-long layout;
//! - `sample_li` / `sample_le` return exactly what `radiance_from` / `intensity_toward` / `pdf_li` / `pdf_le`
//!   say about the sampled direction;
//! - `power()` equals the flux integrated numerically (quadrature over the sphere, and the Monte Carlo
//!   estimate Le |cos| / (p_pos p_dir) of `sample_le`).
//!
//! Piecewise-constant densities (a lat-long map) are tested on an equal-area chart of the map, so that the
//! harness's cells line up with the map's texels and its cell integrals stay exact (see [`LatLong`]).
mod common;

use common::chi2::ChiSquare;
use common::MeanStderr;
use glam::{Mat3, Vec2, Vec3};
use std::f64::consts::PI;
use std::sync::Arc;
use veach::geometry::Sphere;
use veach::light::{
    AreaEmission, DirectionalLight, EnvironmentLight, Light, SceneSphere, SphereLight, SpotLight,
    TriangleLight,
};
use veach::math::{luminance, Frame, Rgb};
use veach::sampling::Sampler;

/// Chi-square tests in this file (for the Šidák-corrected significance level of each).
const CHI2_TESTS: usize = 8;

const SCENE: SceneSphere = SceneSphere {
    center: Vec3::new(0.3, -0.2, 0.5),
    radius: 2.5,
};

/// A reference point inside the scene.
const P_REF: Vec3 = Vec3::new(-0.4, 0.7, 0.1);

fn map_rotation() -> Mat3 {
    Mat3::from_rotation_y(0.7) * Mat3::from_rotation_x(0.4)
}

fn constant_env() -> Light {
    Light::Environment(EnvironmentLight::constant(Rgb::new(0.5, 0.8, 1.2), SCENE))
}

fn map_env() -> (Light, Arc<veach::texture::Image>) {
    let img = Arc::new(common::scenes::procedural_sky(32, 16));
    let l = EnvironmentLight::from_map(img.clone(), Rgb::new(1.0, 0.9, 1.1), map_rotation(), SCENE);
    (Light::Environment(l), img)
}

fn spot() -> SpotLight {
    SpotLight {
        position: Vec3::new(0.2, 1.5, -0.3),
        frame: Frame::from_normal(Vec3::new(0.3, -1.0, 0.2).normalize()),
        intensity: Rgb::new(3.0, 2.0, 1.0),
        // 0.75 and 0.90625 lie on the chi-square sub-grid in cos θ, so cell integrals of the cone are exact
        cos_cutoff: 0.75,
        cos_falloff_start: 0.90625,
        falloff: Default::default(),
    }
}

fn directional() -> DirectionalLight {
    DirectionalLight {
        w_env: Vec3::new(0.4, 0.8, -0.3).normalize(),
        irradiance: Rgb::new(2.0, 1.5, 1.0),
        sphere: SCENE,
    }
}

/// Mitsuba's lat-long parameterization of directions (u = atan2(x, −z) / 2π, v = acos(y) / π in the map's
/// frame, world → map by `to_local`), written here independently of the renderer, and an equal-area chart
/// of it: (u, v) ↦ the direction with z = 1 − 2v and φ = 2πu. The chi-square harness bins z and φ uniformly,
/// so with 2 × height cells in z and a multiple of width in φ its cells are unions of texels; the density
/// on the chart is p_ω · dω / (dz dφ) = p_ω · 2π² sin(πv) / 4π, constant on each texel for a density
/// proportional to luminance · sin θ_texel / sin θ.
struct LatLong {
    to_local: Mat3,
}

impl LatLong {
    fn uv(&self, w: Vec3) -> (f64, f64) {
        let d = (self.to_local * w).as_dvec3().normalize();
        let u = (d.x.atan2(-d.z) / (2.0 * PI)).rem_euclid(1.0);
        let v = d.y.clamp(-1.0, 1.0).acos() / PI;
        (u, v)
    }

    fn dir(&self, u: f64, v: f64) -> Vec3 {
        let (phi, theta) = (2.0 * PI * u, PI * v);
        let local = glam::DVec3::new(
            theta.sin() * phi.sin(),
            theta.cos(),
            -theta.sin() * phi.cos(),
        );
        self.to_local.transpose() * local.as_vec3()
    }

    fn dir_to_chart(&self, w: Vec3) -> Vec3 {
        let (u, v) = self.uv(w);
        let z = 1.0 - 2.0 * v;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * PI * u;
        glam::DVec3::new(r * phi.cos(), r * phi.sin(), z).as_vec3()
    }

    /// The world direction of a chart point, and its v.
    fn chart_to_dir(&self, c: Vec3) -> (Vec3, f64) {
        let c = c.as_dvec3();
        let v = ((1.0 - c.z) * 0.5).clamp(0.0, 1.0);
        let u = (c.y.atan2(c.x) / (2.0 * PI)).rem_euclid(1.0);
        (self.dir(u, v), v)
    }

    fn chart_density(pdf_solid_angle: f64, v: f64) -> f64 {
        pdf_solid_angle * 0.5 * PI * (PI * v).sin()
    }
}

/// ∫ f over the unit sphere by the midpoint rule in (cos θ, φ) on an n × 2n grid, in f64.
fn sphere_integral(n: usize, f: impl Fn(Vec3) -> f64) -> f64 {
    let (dc, dp) = (2.0 / n as f64, PI / n as f64);
    let mut sum = 0.0;
    for i in 0..n {
        let c = -1.0 + (i as f64 + 0.5) * dc;
        let s = (1.0 - c * c).max(0.0).sqrt();
        let mut row = 0.0;
        for j in 0..2 * n {
            let phi = (j as f64 + 0.5) * dp;
            row += f(glam::DVec3::new(s * phi.cos(), s * phi.sin(), c).as_vec3());
        }
        sum += row;
    }
    sum * dc * dp
}

fn rel_close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * a.abs().max(b.abs())
}

fn assert_rgb_close(a: Rgb, b: Rgb, tol: f32, what: &str) {
    assert!(
        (a - b).abs().max_element() <= tol * a.abs().max(b.abs()).max_element().max(1e-12),
        "{what}: {a} vs {b}"
    );
}

fn check_chi2(r: &common::chi2::ChiResult, what: &str) {
    r.assert_passes(what, CHI2_TESTS);
    assert!(
        (r.pdf_integral - r.success_fraction).abs() < 2e-3,
        "{what}: the pdf integrates to {} over the harness grid but {} of the samples succeeded",
        r.pdf_integral,
        r.success_fraction
    );
}

// ---------------------------------------------------------------- spot

#[test]
fn spot_emission_is_a_uniform_cone() {
    let s = spot();
    let light = Light::Spot(s.clone());
    // bin in the spot's own frame (a rotation preserves solid angle) so the cone's rim lies on cell edges
    let r = ChiSquare::default().run(
        |_, u| Some(s.frame.to_local(light.sample_le(Vec2::ZERO, u)?.dir)),
        |d| light.pdf_le(Vec3::ZERO, s.frame.to_world(d)).1 as f64,
    );
    check_chi2(&r, "spot sample_le");
    assert!((r.success_fraction - 1.0).abs() < 1e-12);
    // the claimed density is the uniform cone's, and zero outside it
    let cone = 1.0 / (2.0 * PI * (1.0 - s.cos_cutoff as f64));
    let axis = s.frame.n;
    assert!(rel_close(
        light.pdf_le(Vec3::ZERO, axis).1 as f64,
        cone,
        1e-5
    ));
    assert_eq!(light.pdf_le(Vec3::ZERO, -axis).1, 0.0);
    let mut rng = Sampler::new(7, 0, 0, 0);
    for _ in 0..10_000 {
        let e = light.sample_le(rng.next_2d(), rng.next_2d()).unwrap();
        assert!(e.delta_pos && e.pdf_pos == 1.0 && e.p == s.position);
        assert_rgb_close(e.le, light.intensity_toward(e.dir), 1e-6, "spot le");
        assert!(rel_close(
            e.pdf_dir as f64,
            light.pdf_le(e.n, e.dir).1 as f64,
            1e-6
        ));
    }
}

#[test]
fn spot_profile_and_delta_direct_sampling() {
    let s = spot();
    let light = Light::Spot(s.clone());
    assert!(light.is_delta_position() && !light.is_infinite());
    // the profile: 1 inside the beam, a smoothstep in cos θ down to 0 at the cutoff, 0 outside
    let frame = s.frame;
    for (c, expect) in [
        (1.0f64, 1.0f64),
        (0.95, 1.0),
        (0.5, 0.0),
        (-0.3, 0.0),
        (0.80, {
            let t = (0.80 - 0.75) / (0.90625 - 0.75);
            t * t * (3.0 - 2.0 * t)
        }),
        (0.85, {
            let t = (0.85 - 0.75) / (0.90625 - 0.75);
            t * t * (3.0 - 2.0 * t)
        }),
    ] {
        let w = frame.to_world(Vec3::new((1.0 - c * c).sqrt() as f32, 0.0, c as f32));
        let i = light.intensity_toward(w);
        assert_rgb_close(i, s.intensity * expect as f32, 1e-4, "spot profile");
    }
    // sample_li: toward the light's position, intensity / d², a delta (pdf 1, pdf_li 0)
    let mut rng = Sampler::new(8, 0, 0, 0);
    for _ in 0..1000 {
        let p = SCENE.center + (rng.next_2d().extend(rng.next_1d()) - 0.5) * 3.0;
        let ls = light.sample_li(p, rng.next_2d()).unwrap();
        let d = s.position - p;
        assert!((ls.wi - d.normalize()).length() < 1e-5);
        assert!(rel_close(ls.dist as f64, d.length() as f64, 1e-5));
        assert!(ls.delta && ls.pdf == 1.0 && ls.p == s.position);
        assert_rgb_close(
            ls.li,
            light.intensity_toward(-ls.wi) / d.length_squared(),
            1e-5,
            "spot li",
        );
        assert_eq!(light.pdf_li(p, ls.p, ls.n), 0.0);
    }
}

// ---------------------------------------------------------------- directional

/// The equal-area map of the unit disk onto the sphere (r² ↦ z = 1 − 2r², same angle): a uniform disk
/// becomes a uniform sphere, and a disk density p_A (per unit area of the radius-R disk) becomes
/// p_A · πR² / 4π on the sphere.
fn disk_to_sphere(q: Vec2) -> Vec3 {
    let r2 = q.length_squared().min(1.0);
    let z = 1.0 - 2.0 * r2;
    let s = (1.0 - z * z).max(0.0).sqrt();
    let phi = q.y.atan2(q.x);
    Vec3::new(s * phi.cos(), s * phi.sin(), z)
}

/// Checks an emitted origin lies on the disk of radius R centred at c + R w, perpendicular to w, and returns
/// its coordinates on the unit disk.
fn disk_coords(o: Vec3, w: Vec3) -> Vec2 {
    let q = o - (SCENE.center + SCENE.radius * w);
    assert!(
        q.dot(w).abs() < 1e-4 * SCENE.radius,
        "origin {o} is off the disk plane for w = {w}"
    );
    let f = Frame::from_normal(w);
    let d = Vec2::new(q.dot(f.s), q.dot(f.t)) / SCENE.radius;
    assert!(d.length() <= 1.0 + 1e-4, "origin {o} outside the disk");
    d
}

#[test]
fn directional_emits_a_parallel_beam_from_a_uniform_disk() {
    let dl = directional();
    let light = Light::Directional(dl.clone());
    assert!(light.is_delta_direction() && light.is_infinite() && !light.is_delta_position());
    let (pdf_pos, pdf_dir) = light.pdf_le(-dl.w_env, -dl.w_env);
    let disk = 1.0 / (PI * (SCENE.radius as f64).powi(2));
    assert!(rel_close(pdf_pos as f64, disk, 1e-5) && pdf_dir == 1.0);
    let mut r_max = 0.0f32;
    let r = ChiSquare::default().run(
        |_, u| {
            let e = light.sample_le(u, Vec2::new(0.3, 0.6))?;
            assert!((e.dir + dl.w_env).length() < 1e-6, "direction {}", e.dir);
            assert!(!e.delta_pos && e.pdf_dir == 1.0);
            assert!(rel_close(e.pdf_pos as f64, disk, 1e-5));
            assert_rgb_close(e.le, dl.irradiance, 1e-6, "directional le");
            let q = disk_coords(e.p, dl.w_env);
            r_max = r_max.max(q.length());
            Some(disk_to_sphere(q))
        },
        |_| pdf_pos as f64 * (SCENE.radius as f64).powi(2) / 4.0,
    );
    check_chi2(&r, "directional sample_le origins");
    // the disk covers the whole bounding sphere
    assert!(r_max > 0.999, "emission disk radius {r_max} R");
    // sample_li: the direction toward the light, a far point outside the scene, irradiance, a delta
    let mut rng = Sampler::new(9, 0, 0, 0);
    for _ in 0..1000 {
        let p = SCENE.center + (rng.next_2d().extend(rng.next_1d()) - 0.5) * 3.0;
        let ls = light.sample_li(p, rng.next_2d()).unwrap();
        assert!((ls.wi - dl.w_env).length() < 1e-6);
        assert!(ls.delta && ls.pdf == 1.0);
        assert!((ls.p - SCENE.center).length() > SCENE.radius);
        assert!(((ls.p - p).normalize() - dl.w_env).length() < 1e-4);
        assert!(rel_close(ls.dist as f64, (ls.p - p).length() as f64, 1e-5));
        assert_rgb_close(ls.li, dl.irradiance, 1e-6, "directional li");
        assert_eq!(light.pdf_li(p, ls.p, ls.n), 0.0);
        assert_eq!(light.radiance_from(dl.w_env), Rgb::ZERO);
    }
}

// ---------------------------------------------------------------- environment

#[test]
fn constant_environment_samples_match_their_densities() {
    let light = constant_env();
    assert!(light.is_infinite() && !light.is_delta_direction() && !light.is_delta_position());
    let r = ChiSquare::default().run(
        |_, u| Some(light.sample_li(P_REF, u)?.wi),
        |d| light.pdf_li(P_REF, P_REF + d, -d) as f64,
    );
    check_chi2(&r, "constant environment sample_li");
    assert!((r.success_fraction - 1.0).abs() < 1e-12);
    // emission: directions are −w_env, with pdf_le's direction density
    let mut rng = Sampler::new(10, 0, 0, 0);
    let r = ChiSquare::default().run(
        |_, u| Some(light.sample_le(rng.next_2d(), u)?.dir),
        |d| light.pdf_le(-d, d).1 as f64,
    );
    check_chi2(&r, "constant environment sample_le directions");
    // emission origins: uniform on the disk perpendicular to each direction
    let disk = 1.0 / (PI * (SCENE.radius as f64).powi(2));
    let r = ChiSquare::default().run(
        |_, u| {
            let e = light.sample_le(u, rng.next_2d())?;
            assert!(rel_close(e.pdf_pos as f64, disk, 1e-5));
            assert!(rel_close(
                e.pdf_pos as f64,
                light.pdf_le(e.n, e.dir).0 as f64,
                1e-6
            ));
            Some(disk_to_sphere(disk_coords(e.p, -e.dir)))
        },
        |_| disk * (SCENE.radius as f64).powi(2) / 4.0,
    );
    check_chi2(&r, "constant environment sample_le origins");
}

#[test]
fn environment_map_samples_match_their_densities() {
    let (light, _) = map_env();
    let chart = LatLong {
        to_local: map_rotation(),
    };
    let r = ChiSquare::default().run(
        |_, u| Some(chart.dir_to_chart(light.sample_li(P_REF, u)?.wi)),
        |c| {
            let (w, v) = chart.chart_to_dir(c);
            LatLong::chart_density(light.pdf_li(P_REF, P_REF + w, -w) as f64, v)
        },
    );
    check_chi2(&r, "environment map sample_li");
    assert!((r.success_fraction - 1.0).abs() < 1e-4);
    let mut rng = Sampler::new(11, 0, 0, 0);
    let r = ChiSquare::default().run(
        |_, u| Some(chart.dir_to_chart(-light.sample_le(rng.next_2d(), u)?.dir)),
        |c| {
            let (w, v) = chart.chart_to_dir(c);
            LatLong::chart_density(light.pdf_le(w, -w).1 as f64, v)
        },
    );
    check_chi2(&r, "environment map sample_le directions");
    // origins on the disk perpendicular to each sampled direction
    let r = ChiSquare::default().run(
        |_, u| {
            let e = light.sample_le(u, rng.next_2d())?;
            Some(disk_to_sphere(disk_coords(e.p, -e.dir)))
        },
        |_| 0.25 / PI,
    );
    check_chi2(&r, "environment map sample_le origins");
}

#[test]
fn environment_pdf_li_integrates_to_one() {
    let (map, _) = map_env();
    for (light, what) in [(constant_env(), "constant"), (map, "map")] {
        let total = sphere_integral(1024, |w| light.pdf_li(P_REF, P_REF + w, -w) as f64);
        assert!(
            (total - 1.0).abs() < 1e-3,
            "{what} environment: ∫ pdf_li dω = {total}"
        );
        // and the density is the same from any reference point (a light at infinity)
        for w in [Vec3::X, Vec3::new(0.3, 0.5, -0.8).normalize()] {
            let p2 = Vec3::new(1.1, -0.6, 0.9);
            assert!(rel_close(
                light.pdf_li(P_REF, P_REF + w, -w) as f64,
                light.pdf_li(p2, p2 + 3.0 * w, -w) as f64,
                1e-4
            ));
        }
    }
}

#[test]
fn environment_map_layout_and_importance_by_luminance() {
    let (light, img) = map_env();
    let scale = Rgb::new(1.0, 0.9, 1.1);
    let chart = LatLong {
        to_local: map_rotation(),
    };
    let (w, h) = (img.width as usize, img.height as usize);
    // between texel centres: bilinear, periodic in u, and not across the poles (the top row's neighbour across
    // the zenith is the top row itself, half a turn away, never the bottom row)
    let texel = |x: i64, y: i64| img.pixels[(y as usize) * w + x.rem_euclid(w as i64) as usize];
    let reference = |u: f64, v: f64| -> Rgb {
        let x = u * w as f64 - 0.5;
        let y = (v * h as f64 - 0.5).clamp(0.0, h as f64 - 1.0);
        let (x0, y0) = (x.floor(), y.floor().min(h as f64 - 2.0));
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let a = texel(x0, y0) * (1.0 - fx) + texel(x0 + 1, y0) * fx;
        let b = texel(x0, y0 + 1) * (1.0 - fx) + texel(x0 + 1, y0 + 1) * fx;
        (a * (1.0 - fy) + b * fy) * scale
    };
    // at texel centres the bilinear lookup returns the texel; row 0 is the top (+y in the map's frame)
    let mut ratio = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let dir = chart.dir((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
            let texel = img.pixels[y * w + x] * scale;
            assert_rgb_close(
                light.radiance_from(dir),
                texel,
                1e-4,
                &format!("texel ({x}, {y})"),
            );
            // the density ∝ the luminance of the radiance averaged over the texel's cell (so that it is
            // positive wherever the interpolated radiance is), its sin θ factor that of the cell's centre;
            // the mean of the bilinear reference by the midpoint rule on a 4 × 4 grid (exact: the grid lines
            // include the texel centre's, where the interpolant has its kinks)
            let mut mean = Rgb::ZERO;
            for i in 0..4 {
                for j in 0..4 {
                    let u = (x as f64 + (i as f64 + 0.5) / 4.0) / w as f64;
                    let v = (y as f64 + (j as f64 + 0.5) / 4.0) / h as f64;
                    mean += reference(u, v) / 16.0;
                }
            }
            ratio.push(light.pdf_li(P_REF, P_REF + dir, -dir) as f64 / luminance(mean) as f64);
        }
    }
    let r0 = ratio[0];
    for (i, r) in ratio.iter().enumerate() {
        assert!(
            rel_close(*r, r0, 1e-5),
            "texel {i}: pdf / cell-mean luminance = {r}, texel 0: {r0}"
        );
    }
    let mut rng = Sampler::new(14, 0, 0, 0);
    let mut uvs: Vec<(f64, f64)> = (0..2000)
        .map(|_| (rng.next_1d() as f64, rng.next_1d() as f64))
        .collect();
    // near the zenith and the nadir (within half a texel row)
    for k in 0..64 {
        let u = (k as f64 + 0.37) / 64.0;
        uvs.extend([
            (u, 1e-3),
            (u, 0.3 / h as f64),
            (u, 1.0 - 1e-3),
            (u, 1.0 - 0.3 / h as f64),
        ]);
    }
    for (u, v) in uvs {
        assert_rgb_close(
            light.radiance_from(chart.dir(u, v)),
            reference(u, v),
            2e-3,
            &format!("radiance at (u, v) = ({u:.4}, {v:.4})"),
        );
    }
    // importance sampling matters: the sun is sampled far above the uniform density
    let sun = chart.dir(
        (3 * w / 5 + 1) as f64 / w as f64,
        (h / 4 + 1) as f64 / h as f64,
    );
    let p_sun = light.pdf_li(P_REF, P_REF + sun, -sun) as f64;
    assert!(p_sun > 20.0 / (4.0 * PI), "pdf toward the sun {p_sun}");
}

#[test]
fn environment_density_covers_the_radiance() {
    // a black map with a 2 × 2 sun: the bilinear radiance reaches half a texel into the black texels
    // around it, and sampling must reach there too, or every strategy that starts on the light misses it
    let (w, h) = (32u32, 16u32);
    let mut pixels = vec![Rgb::ZERO; (w * h) as usize];
    for y in 4..6 {
        for x in 19..21 {
            pixels[(y * w + x) as usize] = Rgb::new(60.0, 50.0, 35.0);
        }
    }
    let img = Arc::new(veach::texture::Image {
        width: w,
        height: h,
        pixels,
    });
    let light = Light::Environment(EnvironmentLight::from_map(
        img,
        Rgb::ONE,
        map_rotation(),
        SCENE,
    ));
    let total = sphere_integral(1024, |w| light.pdf_li(P_REF, P_REF + w, -w) as f64);
    assert!((total - 1.0).abs() < 1e-3, "∫ pdf_li dω = {total}");
    // the solid angle that is lit, and the part of it with a density
    let lit = sphere_integral(1024, |w| {
        (light.radiance_from(w).max_element() > 0.0) as u8 as f64
    });
    let covered = sphere_integral(1024, |w| {
        (light.radiance_from(w).max_element() > 0.0 && light.pdf_li(P_REF, P_REF + w, -w) > 0.0)
            as u8 as f64
    });
    assert!(lit > 0.01, "lit solid angle {lit}");
    assert_eq!(
        covered,
        lit,
        "radiance without density over {} sr",
        lit - covered
    );
}

#[test]
fn environment_samples_return_what_the_light_says() {
    let (map, _) = map_env();
    let mut rng = Sampler::new(12, 0, 0, 0);
    let tol = |w: Vec3| {
        let d = map_rotation() * w;
        1e-5 + 1e-6 / (d.x.hypot(d.z) as f64).max(1e-7)
    };
    for light in [constant_env(), map] {
        let mut mismatches = 0;
        for _ in 0..20_000 {
            let ls = light.sample_li(P_REF, rng.next_2d()).unwrap();
            assert!(!ls.delta);
            assert!((ls.wi.length() - 1.0).abs() < 1e-5);
            assert!((ls.p - SCENE.center).length() > SCENE.radius, "not outside");
            assert!(((ls.p - P_REF).normalize() - ls.wi).length() < 1e-4);
            assert!(rel_close(
                ls.dist as f64,
                (ls.p - P_REF).length() as f64,
                1e-5
            ));
            assert!((ls.n + ls.wi).length() < 1e-5, "n = −wi");
            assert_rgb_close(ls.li, light.radiance_from(ls.wi), 1e-5, "li");
            // pdf_li of the sampled direction (given as a point along it: recomputing the direction from the
            // far point ls.p costs ~1e-7 rad). Rotating into the map's frame and back rounds the direction by
            // ~1e-7, a relative 1e-7 / sin θ in a density ∝ 1 / sin θ near the map's poles.
            let p_li = light.pdf_li(P_REF, P_REF + ls.wi, ls.n) as f64;
            if !rel_close(ls.pdf as f64, p_li, tol(ls.wi)) {
                mismatches += 1;
            }
            let e = light.sample_le(rng.next_2d(), rng.next_2d()).unwrap();
            assert!(!e.delta_pos);
            assert!(
                (e.n - e.dir).length() < 1e-5,
                "emitted along the disk normal"
            );
            assert_rgb_close(e.le, light.radiance_from(-e.dir), 1e-5, "le");
            let (pp, pd) = light.pdf_le(e.n, e.dir);
            assert!(rel_close(e.pdf_pos as f64, pp as f64, 1e-6));
            if !rel_close(e.pdf_dir as f64, pd as f64, tol(-e.dir)) {
                mismatches += 1;
            }
        }
        // a handful at most, from directions within rounding of a texel edge
        assert!(
            mismatches <= 2,
            "{mismatches} sampled densities differ from pdf_li / pdf_le"
        );
    }
}

// ---------------------------------------------------------------- power

/// Monte Carlo flux of an emitter from its own emission sampling: E[Le |cos θ| / (p_pos p_dir)] (cos = 1 at
/// points and at infinity), per channel, from 40 blocks.
fn emitted_flux(light: &Light, samples: usize) -> [MeanStderr; 3] {
    let mut rng = Sampler::new(13, 0, 0, 0);
    let blocks = 40;
    let mut means: [Vec<f64>; 3] = Default::default();
    for _ in 0..blocks {
        let mut sum = [0.0f64; 3];
        for _ in 0..samples / blocks {
            let Some(e) = light.sample_le(rng.next_2d(), rng.next_2d()) else {
                continue;
            };
            let cos = if e.n == Vec3::ZERO || light.is_infinite() {
                1.0
            } else {
                e.n.dot(e.dir).abs()
            };
            let v = e.le * (cos / (e.pdf_pos * e.pdf_dir));
            for c in 0..3 {
                sum[c] += v[c] as f64;
            }
        }
        for c in 0..3 {
            means[c].push(sum[c] / (samples / blocks) as f64);
        }
    }
    [0, 1, 2].map(|c| MeanStderr::of(&means[c]))
}

fn check_power(light: &Light, quadrature: Rgb, what: &str) {
    let p = light.power();
    for c in 0..3 {
        assert!(
            rel_close(p[c] as f64, quadrature[c] as f64, 1e-4),
            "{what}: power {p} vs integrated flux {quadrature}"
        );
    }
    let mc = emitted_flux(light, 200_000);
    for (c, m) in mc.iter().enumerate() {
        assert!(
            m.stderr < 0.01 * m.mean.abs().max(1e-9),
            "{what}: Monte Carlo flux too noisy to matter ({} ± {})",
            m.mean,
            m.stderr
        );
        // 4σ, with a floor for f32 rounding (some estimators here have zero variance)
        assert!(
            (m.mean - p[c] as f64).abs() <= 4.0 * m.stderr + 1e-5 * m.mean.abs(),
            "{what}: power {} vs emitted flux {} ± {} (channel {c})",
            p[c],
            m.mean,
            m.stderr
        );
    }
}

fn rgb_integral(n: usize, f: impl Fn(Vec3) -> Rgb) -> Rgb {
    Rgb::new(
        sphere_integral(n, |w| f(w).x as f64) as f32,
        sphere_integral(n, |w| f(w).y as f64) as f32,
        sphere_integral(n, |w| f(w).z as f64) as f32,
    )
}

#[test]
fn spot_power_is_its_integrated_intensity() {
    // the test spot, and one built from angles
    let s2 = SpotLight::new(
        Vec3::ZERO,
        Vec3::new(-0.2, 0.1, 1.0),
        Rgb::new(1.0, 4.0, 0.5),
        40.0,
        25.0,
    );
    for s in [spot(), s2] {
        let light = Light::Spot(s);
        let q = rgb_integral(1024, |w| light.intensity_toward(w));
        check_power(&light, q, "spot");
    }
}

#[test]
fn environment_power_is_pi_r2_times_integrated_radiance() {
    let (map, _) = map_env();
    let area = (PI * (SCENE.radius as f64).powi(2)) as f32;
    for (light, what) in [(constant_env(), "constant environment"), (map, "map")] {
        let q = rgb_integral(1024, |w| light.radiance_from(w)) * area;
        check_power(&light, q, what);
    }
}

#[test]
fn directional_power_is_pi_r2_times_irradiance() {
    let dl = directional();
    let light = Light::Directional(dl.clone());
    // the flux through the emission disk, whose radius the origin test above pins to R
    let q = dl.irradiance * (PI * (SCENE.radius as f64).powi(2)) as f32;
    check_power(&light, q, "directional");
}

#[test]
fn area_light_power_is_pi_a_le_per_side() {
    let le = Rgb::new(2.0, 3.0, 0.5);
    for two_sided in [false, true] {
        let em = AreaEmission {
            radiance: le,
            two_sided,
        };
        let v = [
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(1.5, 1.2, 0.1),
            Vec3::new(0.2, 1.1, 0.9),
        ];
        let n = (v[1] - v[0]).cross(v[2] - v[0]);
        let area = 0.5 * n.length();
        let tri = Light::Triangle(TriangleLight::new(v, n.normalize(), em));
        let sphere = Sphere {
            center: Vec3::new(0.3, 0.2, -0.1),
            radius: 0.7,
            flip: false,
        };
        let sph = Light::Sphere(SphereLight {
            sphere,
            emission: em,
        });
        let sphere_area = 4.0 * std::f32::consts::PI * 0.7 * 0.7;
        let sides = if two_sided { 2.0 } else { 1.0 };
        // ∫ Le(n, ω) |cos| dω over the sphere of directions (π Le per emitting side), times the area
        let nn = n.normalize();
        let per_area = rgb_integral(512, |w| tri.le(nn, w) * w.dot(nn).abs());
        assert_rgb_close(
            per_area,
            le * std::f32::consts::PI * sides,
            1e-4,
            "∫ Le |cos| dω",
        );
        check_power(&tri, per_area * area, "triangle light");
        // the sphere's exitance integral is the same at every point (radial normals)
        check_power(&sph, per_area * sphere_area, "sphere light");
    }
}
