/// A discrete distribution over `n` items with weights, sampled by inverting its CDF (binary search).
#[derive(Clone, Debug, Default)]
pub struct Distribution1D {
    /// cdf[i] = (w_0 + … + w_{i−1}) / total; cdf[n] = 1.
    cdf: Vec<f32>,
    pmf: Vec<f32>,
    total: f64,
}

impl Distribution1D {
    /// Builds the distribution; weights must be finite and non-negative. All-zero weights give an empty
    /// distribution (`sample` returns `None`).
    pub fn new(weights: &[f32]) -> Self {
        let total: f64 = weights.iter().map(|&w| w.max(0.0) as f64).sum();
        let mut cdf = Vec::with_capacity(weights.len() + 1);
        let mut pmf = Vec::with_capacity(weights.len());
        cdf.push(0.0);
        let mut acc = 0.0f64;
        for &w in weights {
            let w = w.max(0.0) as f64;
            acc += w;
            cdf.push(if total > 0.0 {
                (acc / total) as f32
            } else {
                0.0
            });
            pmf.push(if total > 0.0 { (w / total) as f32 } else { 0.0 });
        }
        if total > 0.0 {
            *cdf.last_mut().unwrap() = 1.0;
        }
        Distribution1D { cdf, pmf, total }
    }

    pub fn len(&self) -> usize {
        self.pmf.len()
    }

    pub fn is_empty(&self) -> bool {
        self.total <= 0.0
    }

    /// The sum of the weights.
    pub fn total(&self) -> f64 {
        self.total
    }

    #[inline]
    pub fn pmf(&self, i: usize) -> f32 {
        self.pmf.get(i).copied().unwrap_or(0.0)
    }

    /// Picks an index with probability pmf(i), returning it with its probability and `u` remapped to [0, 1)
    /// within the chosen bin, so it can be reused.
    #[inline]
    pub fn sample(&self, u: f32) -> Option<(usize, f32, f32)> {
        if self.is_empty() {
            return None;
        }
        // first index i with cdf[i+1] > u, skipping zero-probability bins
        let n = self.pmf.len();
        let mut lo = 0usize;
        let mut hi = n;
        while lo < hi {
            let mid = (lo + hi) / 2;
            if self.cdf[mid + 1] <= u {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        let mut i = lo.min(n - 1);
        while self.pmf[i] == 0.0 && i > 0 {
            i -= 1;
        }
        let width = self.cdf[i + 1] - self.cdf[i];
        let remapped = if width > 0.0 {
            ((u - self.cdf[i]) / width).clamp(0.0, 1.0 - f32::EPSILON)
        } else {
            0.0
        };
        Some((i, self.pmf[i], remapped))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frequencies_follow_weights() {
        let d = Distribution1D::new(&[1.0, 0.0, 3.0, 4.0]);
        assert!((d.pmf(0) - 0.125).abs() < 1e-6 && d.pmf(1) == 0.0);
        let mut counts = [0usize; 4];
        let n = 80_000;
        for k in 0..n {
            let u = (k as f32 + 0.5) / n as f32;
            let (i, p, r) = d.sample(u).unwrap();
            assert_eq!(p, d.pmf(i));
            assert!((0.0..1.0).contains(&r));
            counts[i] += 1;
        }
        assert_eq!(counts[1], 0);
        for (i, &c) in counts.iter().enumerate() {
            assert!((c as f32 / n as f32 - d.pmf(i)).abs() < 1e-3);
        }
        assert!(Distribution1D::new(&[0.0, 0.0]).sample(0.5).is_none());
    }
}
