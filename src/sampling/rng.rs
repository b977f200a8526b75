use glam::Vec2;
use rand_core::Rng;
use rand_pcg::Pcg32;

/// The random-number stream of one sample: a PCG32 generator whose state is keyed by (seed, pixel, sample index),
/// so an image does not depend on the number of threads or on the order in which work is scheduled.
pub struct Sampler {
    rng: Pcg32,
}

/// SplitMix64 finalizer: a bijective mixing of 64 bits.
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
    z ^ (z >> 31)
}

impl Sampler {
    /// The stream for sample `sample_index` of pixel `pixel_index` under `seed`. `domain` separates independent
    /// uses of the same (pixel, sample) key, e.g. the camera and the light subpath of one BDPT sample.
    #[inline]
    pub fn new(seed: u64, pixel_index: u64, sample_index: u64, domain: u64) -> Self {
        let state = mix64(seed ^ mix64(sample_index.wrapping_add(0x9e3779b97f4a7c15)));
        let stream = mix64(pixel_index ^ mix64(domain.wrapping_mul(0x632be59bd9b4e019) ^ seed));
        Sampler {
            rng: Pcg32::new(state, stream),
        }
    }

    /// A uniform number in [0, 1).
    #[inline]
    pub fn next_1d(&mut self) -> f32 {
        // 24 random bits: exactly representable and strictly below 1.
        (self.rng.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    #[inline]
    pub fn next_2d(&mut self) -> Vec2 {
        let x = self.next_1d();
        Vec2::new(x, self.next_1d())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<f32> = {
            let mut s = Sampler::new(7, 3, 11, 0);
            (0..8).map(|_| s.next_1d()).collect()
        };
        let b: Vec<f32> = {
            let mut s = Sampler::new(7, 3, 11, 0);
            (0..8).map(|_| s.next_1d()).collect()
        };
        assert_eq!(a, b);
        for (p, i, d) in [(4, 11, 0), (3, 12, 0), (3, 11, 1)] {
            let mut s = Sampler::new(7, p, i, d);
            let c: Vec<f32> = (0..8).map(|_| s.next_1d()).collect();
            assert_ne!(a, c);
        }
    }

    #[test]
    fn uniform_mean_and_range() {
        let mut s = Sampler::new(1, 2, 3, 0);
        let n = 100_000;
        let mut sum = 0.0f64;
        for _ in 0..n {
            let x = s.next_1d();
            assert!((0.0..1.0).contains(&x));
            sum += x as f64;
        }
        let mean = sum / n as f64;
        // standard error of the mean of U(0,1) is 1/sqrt(12 n)
        assert!((mean - 0.5).abs() < 4.0 / (12.0 * n as f64).sqrt());
    }
}
