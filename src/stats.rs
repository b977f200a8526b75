//! Statistics helpers shared by the renderer's reports and by the tests: running mean and standard error
//! over independent blocks, and rejection accounting of bad samples.

/// Mean and standard error of independent estimates (for example block means of a render).
#[derive(Clone, Copy, Debug, Default)]
pub struct MeanStderr {
    pub mean: f64,
    pub stderr: f64,
    pub n: usize,
}

impl MeanStderr {
    pub fn of(values: &[f64]) -> Self {
        let n = values.len();
        if n == 0 {
            return MeanStderr::default();
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        if n < 2 {
            return MeanStderr {
                mean,
                stderr: f64::INFINITY,
                n,
            };
        }
        let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1) as f64;
        MeanStderr {
            mean,
            stderr: (var / n as f64).sqrt(),
            n,
        }
    }

    /// True if `expected` lies within k standard errors of the mean.
    pub fn contains(&self, expected: f64, k: f64) -> bool {
        (self.mean - expected).abs() <= k * self.stderr
    }
}

/// Samples rejected because their value was NaN, infinite or negative.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BadSamples {
    pub count: u64,
    /// (pixel x, pixel y, sample index) of the first one seen (lowest sample index, then pixel).
    pub first: Option<(u32, u32, u64)>,
}

impl BadSamples {
    pub fn record(&mut self, px: u32, py: u32, sample: u64) {
        self.count += 1;
        let key = (sample, py, px);
        match self.first {
            Some((x, y, s)) if (s, y, x) <= key => {}
            _ => self.first = Some((px, py, sample)),
        }
    }

    pub fn merge(&mut self, o: &BadSamples) {
        self.count += o.count;
        if let Some((x, y, s)) = o.first {
            let c = self.count;
            self.record(x, y, s);
            self.count = c;
        }
    }
}

/// True if a contribution may enter the film: every channel finite and non-negative.
#[inline]
pub fn is_valid_contribution(c: glam::Vec3) -> bool {
    c.x.is_finite() && c.y.is_finite() && c.z.is_finite() && c.x >= 0.0 && c.y >= 0.0 && c.z >= 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_stderr_by_hand() {
        let m = MeanStderr::of(&[1.0, 2.0, 3.0, 4.0]);
        assert!((m.mean - 2.5).abs() < 1e-12);
        // sample variance 5/3, stderr sqrt(5/12)
        assert!((m.stderr - (5.0f64 / 12.0).sqrt()).abs() < 1e-12);
        assert!(m.contains(3.0, 1.0) && !m.contains(4.0, 1.0));
    }

    #[test]
    fn bad_samples_keep_the_first() {
        let mut b = BadSamples::default();
        b.record(3, 4, 10);
        b.record(1, 1, 2);
        b.record(0, 0, 5);
        assert_eq!(b.count, 3);
        assert_eq!(b.first, Some((1, 1, 2)));
        assert!(!is_valid_contribution(glam::Vec3::new(1.0, f32::NAN, 0.0)));
        assert!(!is_valid_contribution(glam::Vec3::new(-1e-3, 0.0, 0.0)));
        assert!(is_valid_contribution(glam::Vec3::ZERO));
    }
}
