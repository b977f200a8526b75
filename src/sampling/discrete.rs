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
        let (i, pmf) = self.pick(u)?;
        let width = self.cdf[i + 1] - self.cdf[i];
        let remapped = if width > 0.0 {
            ((u - self.cdf[i]) / width).clamp(0.0, 1.0 - f32::EPSILON)
        } else {
            0.0
        };
        Some((i, pmf, remapped))
    }

    /// The index and probability that [`Self::sample`] returns for `u`, without the remapped `u` (for
    /// callers that do not reuse it). A single item is picked without a search.
    #[inline]
    pub fn pick(&self, u: f32) -> Option<(usize, f32)> {
        if self.is_empty() {
            return None;
        }
        let n = self.pmf.len();
        if n == 1 {
            return Some((0, self.pmf[0]));
        }
        // first index i with cdf[i+1] > u, skipping zero-probability bins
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
        Some((i, self.pmf[i]))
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

    #[test]
    fn a_single_item_is_always_picked_and_keeps_u() {
        let d = Distribution1D::new(&[2.5]);
        for u in [0.0, 0.3, 0.999_999_9] {
            assert_eq!(d.pick(u), Some((0, 1.0)));
            let (i, p, r) = d.sample(u).unwrap();
            assert_eq!((i, p), (0, 1.0));
            // the bin is all of [0, 1): u comes back unchanged (below the clamp at 1 − ε)
            assert_eq!(r, u.min(1.0 - f32::EPSILON));
        }
        assert!(Distribution1D::new(&[0.0]).pick(0.5).is_none());
    }
}

/// A piecewise-constant density on \[0,1\]² over a grid of cells (pbrt-v4's `PiecewiseConstant2D`): a marginal
/// distribution over rows and a conditional one within each row, sampled continuously within a cell.
#[derive(Clone, Debug, Default)]
pub struct Distribution2D {
    width: usize,
    height: usize,
    rows: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// `values[y * width + x]` ≥ 0.
    pub fn new(values: &[f32], width: usize, height: usize) -> Self {
        assert_eq!(values.len(), width * height);
        let rows: Vec<Distribution1D> = (0..height)
            .map(|y| Distribution1D::new(&values[y * width..(y + 1) * width]))
            .collect();
        let marginal =
            Distribution1D::new(&rows.iter().map(|r| r.total() as f32).collect::<Vec<_>>());
        Distribution2D {
            width,
            height,
            rows,
            marginal,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.marginal.is_empty()
    }

    /// A point in \[0,1\]² and its density with respect to area on the unit square.
    #[inline]
    pub fn sample(&self, u: glam::Vec2) -> Option<(glam::Vec2, f32)> {
        let (y, py, ry) = self.marginal.sample(u.y)?;
        let (x, px, rx) = self.rows[y].sample(u.x)?;
        let p = glam::Vec2::new(
            (x as f32 + rx) / self.width as f32,
            (y as f32 + ry) / self.height as f32,
        );
        Some((p, py * px * (self.width * self.height) as f32))
    }

    /// Density at a point of \[0,1\]².
    #[inline]
    pub fn pdf(&self, p: glam::Vec2) -> f32 {
        let x = ((p.x * self.width as f32) as usize).min(self.width - 1);
        let y = ((p.y * self.height as f32) as usize).min(self.height - 1);
        self.marginal.pmf(y) * self.rows[y].pmf(x) * (self.width * self.height) as f32
    }
}

#[cfg(test)]
mod tests_2d {
    use super::*;

    #[test]
    fn samples_follow_the_density_and_pdf_integrates_to_one() {
        let vals = [1.0, 2.0, 0.0, 4.0, 0.5, 0.5];
        let d = Distribution2D::new(&vals, 3, 2);
        let total: f32 = vals.iter().sum();
        // pdf is value / mean value
        assert!((d.pdf(glam::Vec2::new(0.1, 0.1)) - 1.0 / (total / 6.0)).abs() < 1e-5);
        assert_eq!(d.pdf(glam::Vec2::new(0.9, 0.2)), 0.0);
        let mut counts = [0usize; 6];
        let mut s = crate::sampling::Sampler::new(0, 0, 0, 0);
        let n = 120_000;
        for _ in 0..n {
            let (p, pdf) = d.sample(s.next_2d()).unwrap();
            assert!((pdf - d.pdf(p)).abs() < 1e-4 * pdf);
            let cell = ((p.y * 2.0) as usize).min(1) * 3 + ((p.x * 3.0) as usize).min(2);
            counts[cell] += 1;
        }
        for (c, v) in counts.iter().zip(vals) {
            let expect = v / total;
            let got = *c as f32 / n as f32;
            // binomial standard error
            let se = (expect * (1.0 - expect) / n as f32).sqrt();
            assert!((got - expect).abs() <= 4.0 * se + 1e-6, "{got} vs {expect}");
        }
    }
}
