//! Double-precision `atan2` and `sin_cos` for the small arguments of the spherical-rectangle sampler
//! ([`crate::sampling::spherical_rectangle`]), inline instead of calls into libm (whose double-precision
//! entry points also save and restore the floating-point control word around every call).
//!
//! The algorithms and coefficients are those of fdlibm 5.3 (Sun Microsystems 1993: `s_atan.c`,
//! `k_sin.c`, `k_cos.c`, `e_rem_pio2.c`'s medium-size reduction), in the branch-free polynomial
//! arrangement of musl's `__sin` / `__cos`; both are within one ulp of the exact values over the ranges
//! used here (checked against the standard library by this module's tests).
#![allow(clippy::excessive_precision)]

use std::f64::consts::{FRAC_2_PI, FRAC_PI_2, FRAC_PI_4, PI};

/// atan of the reduction's reference points 0.5 and 1, as a high and a low part (fdlibm `atanhi`,
/// `atanlo`).
const ATAN_HI: [f64; 2] = [4.63647609000806093515e-01, FRAC_PI_4];
const ATAN_LO: [f64; 2] = [2.26987774529616870924e-17, 3.06161699786838301793e-17];
/// The odd polynomial of atan on |x| ≤ 7/16 (fdlibm `aT`).
const AT: [f64; 11] = [
    3.33333333333329318027e-01,
    -1.99999999998764832476e-01,
    1.42857142725034663711e-01,
    -1.11111104054623557880e-01,
    9.09088713343650656196e-02,
    -7.69187620504482999495e-02,
    6.66107313738753120669e-02,
    -5.83357013379057348645e-02,
    4.97687799461593236017e-02,
    -3.65315727442169155270e-02,
    1.62858201153657823623e-02,
];
/// The low parts of π/2 and π (π/2 = FRAC_PI_2 + PIO2_LO beyond double precision; fdlibm `pi_lo`).
const PIO2_LO: f64 = 6.12323399573676603587e-17;
const PI_LO: f64 = 1.2246467991473531772e-16;

/// atan x for 0 ≤ x ≤ 1 (fdlibm `s_atan.c`: below 7/16 the polynomial itself, else the polynomial of
/// the argument reduced about 0.5 or 1 by atan x = atan c + atan((x − c) / (1 + c·x))).
#[inline]
fn atan_unit(x: f64) -> f64 {
    let (x, id) = if x < 0.4375 {
        (x, None)
    } else if x < 0.6875 {
        ((2.0 * x - 1.0) / (2.0 + x), Some(0))
    } else {
        ((x - 1.0) / (x + 1.0), Some(1))
    };
    let z = x * x;
    let w = z * z;
    // odd and even parts of the polynomial, interleaved (fdlibm's s1, s2)
    let s1 = z * (AT[0] + w * (AT[2] + w * (AT[4] + w * (AT[6] + w * (AT[8] + w * AT[10])))));
    let s2 = w * (AT[1] + w * (AT[3] + w * (AT[5] + w * (AT[7] + w * AT[9]))));
    match id {
        None => x - x * (s1 + s2),
        Some(i) => ATAN_HI[i] - ((x * (s1 + s2) - ATAN_LO[i]) - x),
    }
}

/// The angle of the point (x, y) in (−π, π], as `y.atan2(x)` (finite arguments; (0, 0) gives 0).
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    // the angle of (|x|, |y|) in [0, π/2], from the atan of the smaller ratio
    let a = if ay <= ax {
        if ax == 0.0 {
            0.0
        } else {
            atan_unit(ay / ax)
        }
    } else {
        FRAC_PI_2 - (atan_unit(ax / ay) - PIO2_LO)
    };
    // to the quadrant of (x, y)
    let a = if x < 0.0 { PI - (a - PI_LO) } else { a };
    a.copysign(y)
}

/// fdlibm's sin polynomial on |x| ≤ π/4 (`k_sin.c`, `S1`–`S6`), for x + y, y a small tail of x.
#[inline]
fn sin_kernel(x: f64, y: f64) -> f64 {
    const S: [f64; 6] = [
        -1.66666666666666324348e-01,
        8.33333333332248946124e-03,
        -1.98412698298579493134e-04,
        2.75573137070700676789e-06,
        -2.50507602534068634195e-08,
        1.58969099521155010221e-10,
    ];
    let z = x * x;
    let w = z * z;
    let r = S[1] + z * (S[2] + z * S[3]) + z * w * (S[4] + z * S[5]);
    let v = z * x;
    x - ((z * (0.5 * y - v * r) - y) - v * S[0])
}

/// fdlibm's cos polynomial on |x| ≤ π/4 (`k_cos.c`, `C1`–`C6`), for x + y, y a small tail of x.
#[inline]
fn cos_kernel(x: f64, y: f64) -> f64 {
    const C: [f64; 6] = [
        4.16666666666666019037e-02,
        -1.38888888888741095749e-03,
        2.48015872894767294178e-05,
        -2.75573143513906633035e-07,
        2.08757232129817482790e-09,
        -1.13596475577881948265e-11,
    ];
    let z = x * x;
    let w = z * z;
    let r = z * (C[0] + z * (C[1] + z * C[2])) + w * w * (C[3] + z * (C[4] + z * C[5]));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}

/// (sin x, cos x) for 0 ≤ x ≤ 8 (the spherical rectangle's u·Ω ≤ 2π), as `x.sin_cos()`. The argument is
/// reduced by the nearest multiple n of π/2 in two parts (fdlibm `e_rem_pio2.c`, `pio2_1`, `pio2_1t`:
/// n·pio2_1 is exact for n < 2¹⁹), the kernels evaluated at the remainder and rotated by n quarter turns.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    const PIO2_1: f64 = 1.57079632673412561417e+00;
    const PIO2_1T: f64 = 6.07710050650619224932e-11;
    debug_assert!(
        (0.0..=8.0).contains(&x),
        "sin_cos argument {x} outside [0, 8]"
    );
    let n = (x * FRAC_2_PI + 0.5) as i32;
    let f = n as f64;
    let r = x - f * PIO2_1;
    let t = f * PIO2_1T;
    let y0 = r - t;
    let y1 = (r - y0) - t;
    let (s, c) = (sin_kernel(y0, y1), cos_kernel(y0, y1));
    // a quarter turn maps (sin, cos) to (cos, −sin); a half turn negates both
    let (s, c) = if n & 1 == 0 { (s, c) } else { (c, -s) };
    if n & 2 == 0 {
        (s, c)
    } else {
        (-s, -c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units of `max(|want|, floor)` · 2⁻⁵²: relative for floor 0; with floor 1, values below
    /// 1 are compared in absolute terms (sine and cosine near their zeros, where the rotations they
    /// build need absolute accuracy only).
    fn ulps(got: f64, want: f64, floor: f64) -> f64 {
        if got == want {
            return 0.0;
        }
        (got - want).abs() / (want.abs().max(floor) * f64::EPSILON)
    }

    /// A deterministic sequence of uniform numbers in [0, 1) (SplitMix64).
    fn uniforms(n: usize) -> impl Iterator<Item = f64> {
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        (0..n).map(move |_| {
            s = s.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        })
    }

    #[test]
    fn sin_cos_within_an_ulp_of_the_standard_library() {
        let special = [
            0.0,
            1e-300,
            1e-9,
            FRAC_PI_2,
            PI,
            1.5 * PI,
            2.0 * PI,
            6.22,
            8.0,
        ];
        let mut worst = 0.0f64;
        for x in uniforms(200_000).map(|u| 8.0 * u).chain(special) {
            let (s, c) = sin_cos(x);
            let (ws, wc) = x.sin_cos();
            worst = worst.max(ulps(s, ws, 1.0)).max(ulps(c, wc, 1.0));
        }
        assert!(worst <= 1.0, "worst {worst} ulp");
    }

    #[test]
    fn atan2_within_an_ulp_of_the_standard_library() {
        let mut worst = 0.0f64;
        let u: Vec<f64> = uniforms(400_000).collect();
        for p in u.chunks(2) {
            // all quadrants, and magnitudes from 1e-12 to 1e3 so that the ratio spans every reduction
            let (a, b) = (2.0 * p[0] - 1.0, 2.0 * p[1] - 1.0);
            let (y, x) = (
                a * 10f64.powf(15.0 * p[1] - 12.0),
                b * 10f64.powf(15.0 * p[0] - 12.0),
            );
            worst = worst.max(ulps(atan2(y, x), y.atan2(x), 0.0));
        }
        for (y, x) in [
            (0.0, 1.0),
            (1.0, 0.0),
            (0.0, -1.0),
            (-1.0, 0.0),
            (1.0, 1.0),
            (-1e-5, 1.0),
            (1e-5, -1.0),
            (-1e-5, -1.0),
            (0.4375, 1.0),
            (0.6875, 1.0),
        ] {
            worst = worst.max(ulps(atan2(y, x), y.atan2(x), 0.0));
        }
        assert!(worst <= 1.0, "worst {worst} ulp");
        assert_eq!(atan2(0.0, 0.0), 0.0);
    }
}
