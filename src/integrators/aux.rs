//! Debug and analysis images beside the main estimate: one image per (s, t) strategy (weighted, and the raw
//! unweighted estimate; Veach 1997 fig. 10.3), and one per path length k (the terms Tᵏ Le of the Neumann series).
//! Allocated only when asked for; every buffer is a per-thread sum, normalized like splats (÷ spp).
use crate::math::Rgb;

#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct AuxRequest {
    /// Record per-strategy images for path lengths up to this many segments.
    pub strategies_up_to: Option<u32>,
    /// Record one image per path length.
    pub per_depth: bool,
}

/// Index of strategy (s, t) for a path of k = s + t − 1 segments (k ≥ 1, 0 ≤ s ≤ k).
#[inline]
pub fn strategy_index(s: u32, t: u32) -> usize {
    let k = (s + t - 1) as usize;
    (k - 1) * (k + 2) / 2 + s as usize
}

pub struct AuxImages {
    pub k_max: u32,
    pub width: u32,
    /// Weighted strategy images, by [`strategy_index`].
    pub strategies: Vec<Vec<Rgb>>,
    /// Unweighted strategy images.
    pub unweighted: Vec<Vec<Rgb>>,
    /// Per path length k (index k, 0 unused).
    pub per_depth: Vec<Vec<Rgb>>,
}

impl AuxImages {
    pub fn new(req: &AuxRequest, width: u32, height: u32, max_depth: u32) -> Self {
        let n = width as usize * height as usize;
        let k_max = req.strategies_up_to.unwrap_or(0).min(max_depth);
        let count = if k_max > 0 {
            strategy_index(k_max, 1) + 1
        } else {
            0
        };
        AuxImages {
            k_max,
            width,
            strategies: (0..count).map(|_| vec![Rgb::ZERO; n]).collect(),
            unweighted: (0..count).map(|_| vec![Rgb::ZERO; n]).collect(),
            per_depth: if req.per_depth {
                (0..=max_depth).map(|_| vec![Rgb::ZERO; n]).collect()
            } else {
                Vec::new()
            },
        }
    }

    #[inline]
    pub fn enabled(&self) -> bool {
        self.k_max > 0 || !self.per_depth.is_empty()
    }

    /// Records a contribution of strategy (s, t) at pixel `pixel`: unweighted value `c` and MIS weight `w`.
    #[inline]
    pub fn record_strategy(&mut self, s: u32, t: u32, pixel: usize, c: Rgb, w: f32) {
        let k = s + t - 1;
        if k >= 1 && k <= self.k_max {
            let i = strategy_index(s, t);
            self.strategies[i][pixel] += c * w;
            self.unweighted[i][pixel] += c;
        }
        self.record_depth(k, pixel, c * w);
    }

    /// Records a (weighted) contribution of a path with k segments.
    #[inline]
    pub fn record_depth(&mut self, k: u32, pixel: usize, c: Rgb) {
        if let Some(img) = self.per_depth.get_mut(k as usize) {
            img[pixel] += c;
        }
    }

    /// Adds another thread's images.
    pub fn merge(&mut self, o: &AuxImages) {
        for (a, b) in self
            .strategies
            .iter_mut()
            .chain(self.unweighted.iter_mut())
            .chain(self.per_depth.iter_mut())
            .zip(
                o.strategies
                    .iter()
                    .chain(o.unweighted.iter())
                    .chain(o.per_depth.iter()),
            )
        {
            for (x, y) in a.iter_mut().zip(b) {
                *x += *y;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strategy_indices_are_dense() {
        let mut expect = 0;
        for k in 1..8u32 {
            for s in 0..=k {
                assert_eq!(strategy_index(s, k + 1 - s), expect);
                expect += 1;
            }
        }
    }
}
