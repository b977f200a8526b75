//! Shared proof tools for the integration tests: a chi-square goodness-of-fit harness for every sampler on
//! the sphere, block statistics (mean ± k·standard error), and tiny scene builders.
#![allow(dead_code)]

pub mod blocks;
pub mod chi2;
pub mod scenes;

use glam::Vec3;
use veach::integrators::{IntegratorKind, IntegratorSettings};
use veach::render::{render, RenderSettings};
use veach::scene::Scene;
pub use veach::stats::MeanStderr;

/// Settings for a test render.
pub fn settings(kind: IntegratorKind, spp: u32, max_depth: u32, seed: u64) -> RenderSettings {
    RenderSettings {
        integrator: IntegratorSettings {
            kind,
            max_depth,
            rr_depth: 1000,
            mis: veach::sampling::MisHeuristic::Balance,
            ..Default::default()
        },
        spp,
        seed,
        threads: 2,
        ..Default::default()
    }
}

/// Renders `blocks` independent images (seeds base_seed, base_seed+1, …) and returns, for each pixel
/// region given by `region(x, y) -> Option<usize>`, the per-block means of the luminance-free channel sum
/// (R+G+B)/3, so a region's mean and standard error come from independent blocks.
pub fn block_means(
    scene: &Scene,
    base: &RenderSettings,
    blocks: usize,
    regions: usize,
    region: impl Fn(u32, u32) -> Option<usize>,
) -> Vec<MeanStderr> {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut per_region: Vec<Vec<f64>> = vec![Vec::with_capacity(blocks); regions];
    for b in 0..blocks {
        let mut s = base.clone();
        s.seed = base.seed.wrapping_add(b as u64 * 7919);
        let img = render(scene, &s).expect("render").film.image();
        let mut sum = vec![0.0f64; regions];
        let mut cnt = vec![0usize; regions];
        for y in 0..h {
            for x in 0..w {
                if let Some(r) = region(x, y) {
                    let p = img[(y * w + x) as usize];
                    sum[r] += ((p.x + p.y + p.z) / 3.0) as f64;
                    cnt[r] += 1;
                }
            }
        }
        for r in 0..regions {
            per_region[r].push(sum[r] / cnt[r].max(1) as f64);
        }
    }
    per_region.iter().map(|v| MeanStderr::of(v)).collect()
}

/// Per-channel mean over a whole image.
pub fn image_mean(img: &[Vec3]) -> Vec3 {
    img.iter().copied().sum::<Vec3>() / img.len() as f32
}

/// Asserts two block estimates agree: |a − b| ≤ k · sqrt(σa² + σb²).
pub fn assert_agree(a: &MeanStderr, b: &MeanStderr, k: f64, what: &str) {
    let s = (a.stderr * a.stderr + b.stderr * b.stderr).sqrt();
    assert!(
        (a.mean - b.mean).abs() <= k * s,
        "{what}: {:.6} ± {:.6} vs {:.6} ± {:.6} differ by {:.2} σ (allowed {k})",
        a.mean,
        a.stderr,
        b.mean,
        b.stderr,
        (a.mean - b.mean).abs() / s
    );
}
