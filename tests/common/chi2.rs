//! One chi-square goodness-of-fit harness for every sampler of directions (BSDFs, lights, cameras), in the
//! manner of Mitsuba's `ChiSquareTest`: histogram many samples over a (cos θ, φ) grid of the sphere, integrate
//! the claimed pdf over each cell numerically for the expected counts, pool sparse cells, and reject when the
//! p-value is below a significance level corrected for the number of tests (Šidák).
use glam::{Vec2, Vec3};
use std::f64::consts::PI;

pub struct ChiSquare {
    pub res_cos: usize,
    pub res_phi: usize,
    pub samples: usize,
}

impl Default for ChiSquare {
    fn default() -> Self {
        ChiSquare {
            res_cos: 32,
            res_phi: 64,
            samples: 1_000_000,
        }
    }
}

pub struct ChiResult {
    pub p_value: f64,
    pub statistic: f64,
    pub dof: usize,
    /// Integral of the pdf over the sphere (should be 1 for a sampler that never fails, or match the
    /// fraction of successful samples).
    pub pdf_integral: f64,
    pub success_fraction: f64,
}

fn cell_of(d: Vec3, rc: usize, rp: usize) -> usize {
    let c = ((d.z as f64 + 1.0) * 0.5 * rc as f64)
        .floor()
        .clamp(0.0, rc as f64 - 1.0) as usize;
    let mut phi = (d.y as f64).atan2(d.x as f64);
    if phi < 0.0 {
        phi += 2.0 * PI;
    }
    let p = (phi / (2.0 * PI) * rp as f64)
        .floor()
        .clamp(0.0, rp as f64 - 1.0) as usize;
    c * rp + p
}

impl ChiSquare {
    /// `sample(u) -> Option<direction>` draws from the sampler (u uniform in [0,1)³); `pdf(direction)` is the
    /// claimed solid-angle density. Samples are deterministic (a fixed PCG stream).
    pub fn run(
        &self,
        sample: impl FnMut(f32, Vec2) -> Option<Vec3>,
        pdf: impl Fn(Vec3) -> f64,
    ) -> ChiResult {
        self.run_with_subdivision(8, sample, pdf)
    }

    /// [`ChiSquare::run`] with the pdf integrated over each cell on a `sub` × `sub` midpoint grid. The default
    /// of 8 is exact enough where the pdf is smooth and its support follows the grid (a hemisphere, a cone
    /// about ±z whose cos θ_max is a cell edge); a support with an arbitrary boundary (a triangle, a disk seen
    /// off axis) needs a finer grid, or the quadrature error of the boundary cells alone fails the test.
    pub fn run_with_subdivision(
        &self,
        sub: usize,
        mut sample: impl FnMut(f32, Vec2) -> Option<Vec3>,
        pdf: impl Fn(Vec3) -> f64,
    ) -> ChiResult {
        let (rc, rp) = (self.res_cos, self.res_phi);
        let mut observed = vec![0.0f64; rc * rp];
        let mut rng = veach::sampling::Sampler::new(0xC417, 1, 2, 3);
        let mut ok = 0usize;
        for _ in 0..self.samples {
            let u1 = rng.next_1d();
            let u2 = rng.next_2d();
            if let Some(d) = sample(u1, u2) {
                let l = d.length();
                assert!(
                    (l - 1.0).abs() < 1e-3,
                    "sampled direction is not unit length: {d}"
                );
                observed[cell_of(d / l, rc, rp)] += 1.0;
                ok += 1;
            }
        }
        // expected counts: integrate the pdf over each cell (midpoint rule on a sub-grid, in cos θ and φ,
        // where dω = d(cos θ) dφ)
        let mut expected = vec![0.0f64; rc * rp];
        let mut total = 0.0f64;
        let dc = 2.0 / (rc * sub) as f64;
        let dp = 2.0 * PI / (rp * sub) as f64;
        for ci in 0..rc * sub {
            let c = -1.0 + (ci as f64 + 0.5) * dc;
            let s = (1.0 - c * c).max(0.0).sqrt();
            for pi in 0..rp * sub {
                let phi = (pi as f64 + 0.5) * dp;
                let d = Vec3::new((s * phi.cos()) as f32, (s * phi.sin()) as f32, c as f32);
                let v = pdf(d) * dc * dp;
                expected[(ci / sub) * rp + pi / sub] += v;
                total += v;
            }
        }
        for e in &mut expected {
            *e *= self.samples as f64;
        }
        // pool cells with small expectation (Mitsuba pools below 5)
        let mut idx: Vec<usize> = (0..rc * rp).collect();
        idx.sort_by(|&a, &b| expected[a].partial_cmp(&expected[b]).unwrap());
        let (mut pooled_o, mut pooled_e) = (0.0, 0.0);
        let mut stat = 0.0;
        let mut dof = 0usize;
        for &i in &idx {
            if expected[i] == 0.0 {
                assert!(
                    observed[i] == 0.0,
                    "samples landed in cell {i} where the pdf is zero ({} of them)",
                    observed[i]
                );
                continue;
            }
            if expected[i] < 5.0 {
                pooled_o += observed[i];
                pooled_e += expected[i];
                if pooled_e >= 5.0 {
                    stat += (pooled_o - pooled_e) * (pooled_o - pooled_e) / pooled_e;
                    dof += 1;
                    pooled_o = 0.0;
                    pooled_e = 0.0;
                }
                continue;
            }
            stat += (observed[i] - expected[i]) * (observed[i] - expected[i]) / expected[i];
            dof += 1;
        }
        if pooled_e > 0.0 {
            stat += (pooled_o - pooled_e) * (pooled_o - pooled_e) / pooled_e;
            dof += 1;
        }
        let dof = dof.saturating_sub(1).max(1);
        ChiResult {
            p_value: chi2_survival(stat, dof as f64),
            statistic: stat,
            dof,
            pdf_integral: total,
            success_fraction: ok as f64 / self.samples as f64,
        }
    }
}

/// The significance level for one of `tests` independent tests at overall level 1% (Šidák correction).
pub fn significance(tests: usize) -> f64 {
    1.0 - (1.0f64 - 0.01).powf(1.0 / tests as f64)
}

/// P(X ≥ x) for X ~ χ²(k): the regularized upper incomplete gamma function Q(k/2, x/2).
pub fn chi2_survival(x: f64, k: f64) -> f64 {
    gamma_q(k / 2.0, x / 2.0)
}

fn ln_gamma(x: f64) -> f64 {
    // Lanczos approximation (g = 7, n = 9)
    let c = [
        0.999_999_999_999_809_9,
        676.5203681218851,
        -1259.1392167224028,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507343278686905,
        -0.13857109526572012,
        9.984_369_578_019_572e-6,
        1.5056327351493116e-7,
    ];
    if x < 0.5 {
        return (PI / (PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = c[0];
    let t = x + 7.5;
    for (i, &ci) in c.iter().enumerate().skip(1) {
        a += ci / (x + i as f64);
    }
    0.5 * (2.0 * PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularized upper incomplete gamma Q(a, x) (Numerical Recipes §6.2: series below a+1, continued fraction above).
pub fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    if x < a + 1.0 {
        let mut sum = 1.0 / a;
        let mut del = sum;
        let mut ap = a;
        for _ in 0..10_000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        1.0 - sum * (-x + a * x.ln() - ln_gamma(a)).exp()
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (-x + a * x.ln() - ln_gamma(a)).exp() * h
    }
}

/// Two-sided p-value of Student's t statistic with `dof` degrees of freedom: P(|T| ≥ |t|) =
/// I_{ν/(ν+t²)}(ν/2, 1/2). For a mean of n independent blocks compared with its expectation, t = (mean −
/// expected) / stderr has n − 1 degrees of freedom, which is what makes a per-pixel test from a few blocks exact.
pub fn student_t_two_sided(t: f64, dof: f64) -> f64 {
    if !t.is_finite() {
        return 0.0;
    }
    incomplete_beta(dof / (dof + t * t), 0.5 * dof, 0.5)
}

/// Regularized incomplete beta function I_x(a, b) (Numerical Recipes §6.4, continued fraction).
pub fn incomplete_beta(x: f64, a: f64, b: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let front =
        (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    // the continued fraction converges fast for x < (a + 1) / (a + b + 2); use the symmetry otherwise
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_cf(x, a, b) / a
    } else {
        1.0 - front * beta_cf(1.0 - x, b, a) / b
    }
}

fn beta_cf(x: f64, a: f64, b: f64) -> f64 {
    let tiny = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < tiny {
        d = tiny;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..10_000 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < tiny {
            d = tiny;
        }
        c = 1.0 + aa / c;
        if c.abs() < tiny {
            c = tiny;
        }
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < tiny {
            d = tiny;
        }
        c = 1.0 + aa / c;
        if c.abs() < tiny {
            c = tiny;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}
