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
    /// Fraction of draws that gave a binned direction ([`Draw::Dir`]).
    pub success_fraction: f64,
    /// Fraction of draws the sampler marked [`Draw::Excluded`] (e.g. Dirac-delta lobes the pdf leaves out).
    pub excluded_fraction: f64,
    /// Cells (index cos_bin · res_phi + phi_bin, count) where samples landed but the integrated pdf is zero.
    pub zero_pdf_hits: Vec<(usize, usize)>,
}

impl ChiResult {
    /// Asserts that the chi-square test does not reject the sampler at the Šidák-corrected level for one of
    /// `tests` tests (overall 1 %), naming `name` and the statistic in the message.
    pub fn assert_passes(&self, name: &str, tests: usize) {
        let alpha = significance(tests);
        assert!(
            self.p_value >= alpha,
            "{name}: chi-square rejects the sampler: statistic {:.1} on {} dof, p = {:.3e} < {alpha:.3e} \
             (pdf integral {:.6}, successful samples {:.6})",
            self.statistic,
            self.dof,
            self.p_value,
            self.pdf_integral,
            self.success_fraction
        );
    }
}

/// One draw of the sampler under test.
#[derive(Clone, Copy, Debug)]
pub enum Draw {
    /// A direction the claimed pdf must account for.
    Dir(Vec3),
    /// A direction the claimed pdf leaves out by construction (a Dirac-delta lobe of a mixed BSDF): counted in
    /// [`ChiResult::excluded_fraction`], not binned, so the binned counts must match the pdf alone.
    Excluded,
    /// No direction (the sampler failed or absorbed).
    Failed,
}

/// How the harness integrates the claimed pdf over each histogram cell for the expected counts.
#[derive(Clone, Copy, Debug)]
pub enum Quadrature {
    /// Midpoint rule on a `sub` × `sub` grid per cell.
    Midpoint { sub: usize },
    /// Adaptive Gauss–Legendre cubature per cell (see [`integrate_rect`]); for peaked pdfs (low roughness)
    /// whose lobes a fixed sub-grid cannot resolve.
    Adaptive { rel_tol: f64 },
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
        let r = self.run_draws(
            |u1, u2| sample(u1, u2).map_or(Draw::Failed, Draw::Dir),
            pdf,
            Quadrature::Midpoint { sub },
        );
        assert!(
            r.zero_pdf_hits.is_empty(),
            "samples landed in cells where the pdf is zero (cell, count): {:?}",
            r.zero_pdf_hits
        );
        r
    }

    /// [`ChiSquare::run`] for samplers that may also draw directions the pdf leaves out ([`Draw::Excluded`]),
    /// with a choice of quadrature for the expected counts.
    pub fn run_draws(
        &self,
        mut sample: impl FnMut(f32, Vec2) -> Draw,
        pdf: impl Fn(Vec3) -> f64,
        quadrature: Quadrature,
    ) -> ChiResult {
        let (rc, rp) = (self.res_cos, self.res_phi);
        let mut observed = vec![0.0f64; rc * rp];
        let mut rng = veach::sampling::Sampler::new(0xC417, 1, 2, 3);
        let mut ok = 0usize;
        let mut excluded = 0usize;
        for _ in 0..self.samples {
            let u1 = rng.next_1d();
            let u2 = rng.next_2d();
            match sample(u1, u2) {
                Draw::Dir(d) => {
                    let l = d.length();
                    assert!(
                        (l - 1.0).abs() < 1e-3,
                        "sampled direction is not unit length: {d}"
                    );
                    observed[cell_of(d / l, rc, rp)] += 1.0;
                    ok += 1;
                }
                Draw::Excluded => excluded += 1,
                Draw::Failed => {}
            }
        }
        // expected counts: integrate the pdf over each cell in cos θ and φ, where dω = d(cos θ) dφ
        let mut expected = vec![0.0f64; rc * rp];
        let dc = 2.0 / rc as f64;
        let dp = 2.0 * PI / rp as f64;
        let pdf_cp = |c: f64, phi: f64| {
            let s = (1.0 - c * c).max(0.0).sqrt();
            pdf(Vec3::new(
                (s * phi.cos()) as f32,
                (s * phi.sin()) as f32,
                c as f32,
            ))
        };
        for ci in 0..rc {
            let c0 = -1.0 + ci as f64 * dc;
            for pi in 0..rp {
                let p0 = pi as f64 * dp;
                expected[ci * rp + pi] = match quadrature {
                    Quadrature::Midpoint { sub } => {
                        let (sc, sp) = (dc / sub as f64, dp / sub as f64);
                        let mut v = 0.0;
                        for i in 0..sub {
                            for j in 0..sub {
                                v += pdf_cp(c0 + (i as f64 + 0.5) * sc, p0 + (j as f64 + 0.5) * sp);
                            }
                        }
                        v * sc * sp
                    }
                    Quadrature::Adaptive { rel_tol } => integrate_rect(
                        &pdf_cp,
                        [c0, c0 + dc],
                        [p0, p0 + dp],
                        rel_tol,
                        1e-2 / self.samples as f64,
                    ),
                };
            }
        }
        // A cell whose quadrature nodes all miss a thin sliver of the pdf's support (a hard edge of a lobe
        // crossing its corner) integrates to zero although samples land in it: integrate such cells again
        // on a dense midpoint grid before calling them empty.
        for i in 0..rc * rp {
            if expected[i] == 0.0 && observed[i] > 0.0 {
                let (c0, p0) = (-1.0 + (i / rp) as f64 * dc, (i % rp) as f64 * dp);
                let sub = 512;
                let (sc, sp) = (dc / sub as f64, dp / sub as f64);
                let mut v = 0.0;
                for a in 0..sub {
                    for b in 0..sub {
                        v += pdf_cp(c0 + (a as f64 + 0.5) * sc, p0 + (b as f64 + 0.5) * sp);
                    }
                }
                expected[i] = v * sc * sp;
            }
        }
        let total: f64 = expected.iter().sum();
        for e in &mut expected {
            *e *= self.samples as f64;
        }
        // pool cells with small expectation (Mitsuba pools below 5)
        let mut idx: Vec<usize> = (0..rc * rp).collect();
        idx.sort_by(|&a, &b| expected[a].partial_cmp(&expected[b]).unwrap());
        let (mut pooled_o, mut pooled_e) = (0.0, 0.0);
        let mut stat = 0.0;
        let mut dof = 0usize;
        let mut zero_pdf_hits = Vec::new();
        for &i in &idx {
            if expected[i] == 0.0 {
                if observed[i] != 0.0 {
                    zero_pdf_hits.push((i, observed[i] as usize));
                }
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
            // samples where the pdf integrates to zero reject the fit outright
            p_value: if zero_pdf_hits.is_empty() {
                chi2_survival(stat, dof as f64)
            } else {
                0.0
            },
            statistic: stat,
            dof,
            pdf_integral: total,
            success_fraction: ok as f64 / self.samples as f64,
            excluded_fraction: excluded as f64 / self.samples as f64,
            zero_pdf_hits,
        }
    }
}

/// Gauss–Legendre nodes and weights on [-1, 1] (4 points: exact for polynomials of degree 7).
const GL4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_8),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_8),
];

fn gl4(f: &impl Fn(f64, f64) -> f64, x: [f64; 2], y: [f64; 2]) -> f64 {
    let (hx, mx) = (0.5 * (x[1] - x[0]), 0.5 * (x[1] + x[0]));
    let (hy, my) = (0.5 * (y[1] - y[0]), 0.5 * (y[1] + y[0]));
    let mut v = 0.0;
    for (xi, wx) in GL4 {
        for (yi, wy) in GL4 {
            v += wx * wy * f(mx + hx * xi, my + hy * yi);
        }
    }
    v * hx * hy
}

/// ∫∫ f(x, y) dx dy over a rectangle by adaptive Gauss–Legendre cubature: a cell is split in four until its
/// estimate and the sum of its children's agree within `rel_tol` (relative) or `abs_tol` (absolute, halved
/// at each split), to a depth of 10.
pub fn integrate_rect(
    f: &impl Fn(f64, f64) -> f64,
    x: [f64; 2],
    y: [f64; 2],
    rel_tol: f64,
    abs_tol: f64,
) -> f64 {
    fn rec(
        f: &impl Fn(f64, f64) -> f64,
        x: [f64; 2],
        y: [f64; 2],
        whole: f64,
        rel_tol: f64,
        abs_tol: f64,
        depth: u32,
    ) -> f64 {
        let (xm, ym) = (0.5 * (x[0] + x[1]), 0.5 * (y[0] + y[1]));
        let cells = [
            ([x[0], xm], [y[0], ym]),
            ([xm, x[1]], [y[0], ym]),
            ([x[0], xm], [ym, y[1]]),
            ([xm, x[1]], [ym, y[1]]),
        ];
        let parts = cells.map(|(cx, cy)| gl4(f, cx, cy));
        let sum: f64 = parts.iter().sum();
        if depth == 0 || (sum - whole).abs() <= abs_tol.max(rel_tol * sum.abs()) {
            return sum;
        }
        cells
            .iter()
            .zip(parts)
            .map(|(&(cx, cy), w)| rec(f, cx, cy, w, rel_tol, abs_tol * 0.5, depth - 1))
            .sum()
    }
    rec(f, x, y, gl4(f, x, y), rel_tol, abs_tol, 10)
}

/// ∫ f(ω) dω over the unit sphere: [`integrate_rect`] in (cos θ, φ) on an initial 16 × 32 grid of cells, each
/// given an equal share of `abs_tol`.
pub fn integrate_sphere(f: impl Fn(Vec3) -> f64, rel_tol: f64, abs_tol: f64) -> f64 {
    let g = |c: f64, phi: f64| {
        let s = (1.0 - c * c).max(0.0).sqrt();
        f(Vec3::new(
            (s * phi.cos()) as f32,
            (s * phi.sin()) as f32,
            c as f32,
        ))
    };
    let (nc, np) = (16, 32);
    let (dc, dp) = (2.0 / nc as f64, 2.0 * PI / np as f64);
    let mut total = 0.0;
    for i in 0..nc {
        for j in 0..np {
            let c0 = -1.0 + i as f64 * dc;
            let p0 = j as f64 * dp;
            total += integrate_rect(
                &g,
                [c0, c0 + dc],
                [p0, p0 + dp],
                rel_tol,
                abs_tol / (nc * np) as f64,
            );
        }
    }
    total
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
