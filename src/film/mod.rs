#![allow(clippy::needless_range_loop)] // parallel arrays indexed by pixel
//! Pixel accumulation. Every camera sample adds its estimate to its own pixel (box filter: the pixel value is
//! the mean over its samples); light-tracing contributions (t = 1) are splatted to the pixel they project to
//! and normalized by the number of light paths per pixel. Sums are kept in f64 so long reference renders do
//! not lose precision.
//!
//! Error bars come from **batch means**: each complete pass of the render (the same number of samples n_p in
//! every pixel) gives an independent estimate I_p of every pixel, splats included; with N = Σ n_p,
//! s² = Σ n_p (I_p − Ī)² / (P − 1) estimates the per-sample variance and s² / N the variance of the mean.
//! Batches from separate renders (machines, sample ranges) combine exactly by adding the accumulators.

pub mod output;

use crate::math::Rgb;
use glam::DVec3;
use rayon::prelude::*;

/// Pixels per parallel job of [`Film::add_batch`].
const PIXELS_PER_JOB: usize = 4096;

#[derive(Clone, Debug)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    /// Σ of per-sample camera estimates.
    pub sum: Vec<DVec3>,
    /// Samples taken per pixel.
    pub count: Vec<u32>,
    /// Σ of splatted contributions.
    pub splat: Vec<DVec3>,
    /// Number of light paths whose splats are in `splat`.
    pub light_paths: u64,
    /// Σ_p n_p I_p² over complete batches (per channel).
    pub batch_sq: Vec<DVec3>,
    /// Number of complete batches, and the samples per pixel they hold (N).
    pub batches: u32,
    pub batch_samples: u64,
}

impl Film {
    pub fn new(width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        Film {
            width,
            height,
            sum: vec![DVec3::ZERO; n],
            count: vec![0; n],
            splat: vec![DVec3::ZERO; n],
            light_paths: 0,
            batch_sq: vec![DVec3::ZERO; n],
            batches: 0,
            batch_samples: 0,
        }
    }

    pub fn pixel_count(&self) -> usize {
        self.sum.len()
    }

    /// The factor that turns a splat sum into a pixel estimate: N_pixels / N_light_paths (pbrt-v3 §16.3.4: a
    /// splat carries the film-wide importance W_e).
    pub fn splat_scale(&self) -> f64 {
        if self.light_paths > 0 {
            self.pixel_count() as f64 / self.light_paths as f64
        } else {
            0.0
        }
    }

    /// Adds one complete batch: its camera sums (`n` samples in every pixel), its splats and light paths.
    /// The pixels are added in parallel (on the current rayon pool), each exactly as alone.
    pub fn add_batch(&mut self, sum: &[Rgb], n: u32, splat: &[DVec3], light_paths: u64) {
        let scale = if light_paths > 0 {
            self.pixel_count() as f64 / light_paths as f64
        } else {
            0.0
        };
        (
            &mut self.sum,
            &mut self.count,
            &mut self.splat,
            &mut self.batch_sq,
        )
            .into_par_iter()
            .enumerate()
            .with_min_len(PIXELS_PER_JOB)
            .for_each(|(i, (acc, count, acc_splat, batch_sq))| {
                let s = sum[i].as_dvec3();
                let sp = splat.get(i).copied().unwrap_or(DVec3::ZERO);
                let est = s / n as f64 + sp * scale;
                *acc += s;
                *count += n;
                *acc_splat += sp;
                *batch_sq += est * est * n as f64;
            });
        self.light_paths += light_paths;
        self.batches += 1;
        self.batch_samples += n as u64;
    }

    /// Adds an incomplete batch (an interrupted pass: per-pixel counts differ): it enters the estimate but not
    /// the error bars.
    pub fn add_partial(&mut self, sum: &[Rgb], counts: &[u32], splat: &[DVec3], light_paths: u64) {
        for i in 0..self.pixel_count() {
            self.sum[i] += sum[i].as_dvec3();
            self.count[i] += counts[i];
            self.splat[i] += splat.get(i).copied().unwrap_or(DVec3::ZERO);
        }
        self.light_paths += light_paths;
    }

    /// Adds another film of the same size (disjoint samples): the exact union of the two renders.
    pub fn merge(&mut self, o: &Film) {
        for i in 0..self.pixel_count() {
            self.sum[i] += o.sum[i];
            self.count[i] += o.count[i];
            self.splat[i] += o.splat[i];
            self.batch_sq[i] += o.batch_sq[i];
        }
        self.light_paths += o.light_paths;
        self.batches += o.batches;
        self.batch_samples += o.batch_samples;
    }

    /// The estimate of every pixel: the mean of its camera samples plus its normalized splats.
    pub fn image(&self) -> Vec<Rgb> {
        let scale = self.splat_scale();
        self.sum
            .iter()
            .zip(&self.count)
            .zip(&self.splat)
            .map(|((s, &c), sp)| {
                let m = if c > 0 { *s / c as f64 } else { DVec3::ZERO };
                (m + *sp * scale).as_vec3()
            })
            .collect()
    }

    /// Per-pixel variance of the estimate (σ² / N) from the batch means; zero with fewer than two batches.
    pub fn variance_of_mean(&self) -> Vec<Rgb> {
        let p = self.batches;
        let n = self.batch_samples as f64;
        if p < 2 || n == 0.0 {
            return vec![Rgb::ZERO; self.pixel_count()];
        }
        let img = self.image();
        self.batch_sq
            .iter()
            .zip(img)
            .map(|(q, m)| {
                let m = m.as_dvec3();
                let s2 = ((*q - m * m * n) / (p - 1) as f64).max(DVec3::ZERO);
                (s2 / n).as_vec3()
            })
            .collect()
    }

    /// The fewest and most samples any pixel received.
    pub fn spp_range(&self) -> (u32, u32) {
        let min = self.count.iter().copied().min().unwrap_or(0);
        let max = self.count.iter().copied().max().unwrap_or(0);
        (min, max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batch_variance_by_hand() {
        // one pixel, three batches of 2 samples with estimates 1, 2, 3 → mean 2, s² = 2·(1+0+1)/2 = 2, /N=6
        let mut f = Film::new(1, 1);
        for v in [1.0f32, 2.0, 3.0] {
            f.add_batch(&[Rgb::splat(2.0 * v)], 2, &[], 0);
        }
        assert!((f.image()[0].x - 2.0).abs() < 1e-6);
        assert!((f.variance_of_mean()[0].x - 2.0 / 6.0).abs() < 1e-6);
        // merging two halves equals the whole
        let mut a = Film::new(1, 1);
        let mut b = Film::new(1, 1);
        a.add_batch(&[Rgb::splat(2.0)], 2, &[], 0);
        b.add_batch(&[Rgb::splat(4.0)], 2, &[], 0);
        b.add_batch(&[Rgb::splat(6.0)], 2, &[], 0);
        a.merge(&b);
        assert_eq!(a.image(), f.image());
        assert!((a.variance_of_mean()[0].x - f.variance_of_mean()[0].x).abs() < 1e-9);
    }
}
