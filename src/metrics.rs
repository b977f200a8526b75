//! Image error metrics against a reference, and false-colour error maps.
//! relMSE follows pbrt's `imgtool diff`: the mean over pixels and channels of (a − b)² / (b + 0.01)².
use crate::math::Rgb;

#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Metrics {
    /// Mean squared error over pixels and channels.
    pub mse: f64,
    /// Relative MSE: mean of (a − b)² / (b + 0.01)².
    pub rel_mse: f64,
    /// Mean absolute error.
    pub mae: f64,
    pub mean_a: f64,
    pub mean_b: f64,
}

/// Metrics of `a` against reference `b` (same size), optionally restricted to pixels where `mask` is true.
pub fn compare(a: &[Rgb], b: &[Rgb], mask: Option<&[bool]>) -> Metrics {
    assert_eq!(a.len(), b.len());
    let (mut mse, mut rel, mut mae, mut ma, mut mb, mut n) =
        (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64, 0usize);
    for i in 0..a.len() {
        if mask.is_some_and(|m| !m[i]) {
            continue;
        }
        for c in 0..3 {
            let (x, y) = (a[i][c] as f64, b[i][c] as f64);
            let d = x - y;
            mse += d * d;
            rel += d * d / ((y + 0.01) * (y + 0.01));
            mae += d.abs();
            ma += x;
            mb += y;
        }
        n += 3;
    }
    let n = n.max(1) as f64;
    Metrics {
        mse: mse / n,
        rel_mse: rel / n,
        mae: mae / n,
        mean_a: ma / n,
        mean_b: mb / n,
    }
}

/// Per-pixel relative squared error (mean over channels).
pub fn rel_error_map(a: &[Rgb], b: &[Rgb]) -> Vec<f32> {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            let d = *x - *y;
            let den = (*y + Rgb::splat(0.01)) * (*y + Rgb::splat(0.01));
            ((d * d) / den).element_sum() / 3.0
        })
        .collect()
}

/// Maps values to colours on a log scale from `lo` (dark blue) to `hi` (yellow-white), a perceptually
/// ordered ramp in the manner of matplotlib's "inferno" (piecewise linear through five of its stops).
pub fn false_colour(values: &[f32], lo: f32, hi: f32) -> Vec<Rgb> {
    const STOPS: [[f32; 3]; 5] = [
        [0.0015, 0.0005, 0.0139],
        [0.2582, 0.0386, 0.4065],
        [0.5783, 0.1480, 0.4044],
        [0.8650, 0.3168, 0.2261],
        [0.9884, 0.9984, 0.6449],
    ];
    let (llo, lhi) = (lo.max(1e-30).ln(), hi.max(lo * 1.0001).ln());
    values
        .iter()
        .map(|&v| {
            let t = if v.is_finite() && v > 0.0 {
                ((v.ln() - llo) / (lhi - llo)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let x = t * (STOPS.len() - 1) as f32;
            let i = (x as usize).min(STOPS.len() - 2);
            let f = x - i as f32;
            let (a, b) = (Rgb::from(STOPS[i]), Rgb::from(STOPS[i + 1]));
            // the stops are sRGB-encoded: linearize so the PNG writer's sRGB encoding restores them
            let c = a * (1.0 - f) + b * f;
            Rgb::new(
                srgb_to_linear(c.x),
                srgb_to_linear(c.y),
                srgb_to_linear(c.z),
            )
        })
        .collect()
}

fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_by_hand() {
        let b = vec![Rgb::new(1.0, 0.0, 0.5), Rgb::new(0.0, 0.0, 0.0)];
        let a = vec![Rgb::new(1.5, 0.0, 0.5), Rgb::new(0.0, 0.1, 0.0)];
        let m = compare(&a, &b, None);
        // squared errors: 0.25, 0, 0, 0, 0.01, 0 over 6 values
        assert!((m.mse - 0.26 / 6.0).abs() < 1e-9);
        let rel = 0.25 / (1.01f64 * 1.01) + 0.01 / (0.01 * 0.01);
        assert!(
            (m.rel_mse - rel / 6.0).abs() < 1e-6,
            "{} vs {}",
            m.rel_mse,
            rel / 6.0
        );
        assert!((m.mae - 0.6 / 6.0).abs() < 1e-7);
        let masked = compare(&a, &b, Some(&[true, false]));
        assert!((masked.mse - 0.25 / 3.0).abs() < 1e-9);
        let map = rel_error_map(&a, &b);
        assert!((map[1] as f64 - 100.0 / 3.0).abs() < 1e-3);
    }
}
