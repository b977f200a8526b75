//! Pixel accumulation. Every camera sample adds its estimate to its own pixel (box filter: the pixel value is
//! the mean over its samples); light-tracing contributions (t = 1) are splatted to the pixel they project to,
//! into per-thread buffers that are summed at the end, and normalized by the number of light paths per pixel.
//! A second-moment buffer gives a per-pixel variance estimate of the camera-sample part.

pub mod output;

use crate::math::Rgb;

#[derive(Clone, Debug)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    /// Σ of per-sample pixel estimates.
    pub sum: Vec<Rgb>,
    /// Σ of their squares (per channel).
    pub sum_sq: Vec<Rgb>,
    /// Samples taken per pixel.
    pub count: Vec<u32>,
    /// Σ of splatted contributions (already multiplied by the pixel count of the film: see [`Film::image`]).
    pub splat: Vec<Rgb>,
    /// Number of light paths whose splats are in `splat`.
    pub light_paths: u64,
}

impl Film {
    pub fn new(width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        Film {
            width,
            height,
            sum: vec![Rgb::ZERO; n],
            sum_sq: vec![Rgb::ZERO; n],
            count: vec![0; n],
            splat: vec![Rgb::ZERO; n],
            light_paths: 0,
        }
    }

    pub fn pixel_count(&self) -> usize {
        self.sum.len()
    }

    /// Adds a per-thread splat buffer.
    pub fn add_splats(&mut self, buf: &[Rgb]) {
        for (a, b) in self.splat.iter_mut().zip(buf) {
            *a += *b;
        }
    }

    /// The estimate of every pixel: the mean of its camera samples plus the splats normalized by light paths per
    /// pixel. A splat of contribution C (which carries the film-wide importance W_e) estimates the pixel value
    /// as C · N_pixels / N_light_paths (pbrt-v3 §16.3.4).
    pub fn image(&self) -> Vec<Rgb> {
        let splat_scale = if self.light_paths > 0 {
            self.pixel_count() as f64 / self.light_paths as f64
        } else {
            0.0
        } as f32;
        self.sum
            .iter()
            .zip(&self.count)
            .zip(&self.splat)
            .map(|((s, &c), sp)| {
                let m = if c > 0 { *s / c as f32 } else { Rgb::ZERO };
                m + *sp * splat_scale
            })
            .collect()
    }

    /// Unbiased per-pixel variance of the *mean* (σ²/n) of the camera-sample estimates.
    pub fn variance_of_mean(&self) -> Vec<Rgb> {
        self.sum
            .iter()
            .zip(&self.sum_sq)
            .zip(&self.count)
            .map(|((s, q), &c)| {
                if c < 2 {
                    return Rgb::ZERO;
                }
                let n = c as f32;
                let mean = *s / n;
                let var = ((*q / n - mean * mean) * (n / (n - 1.0))).max(Rgb::ZERO);
                var / n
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
