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

/// Renders `blocks` independent images with the seeds [`block_means`] uses (base seed + 7919 b) and returns
/// each as per-pixel (R+G+B)/3 values, row-major: for statistics that one partition of the pixels into regions
/// does not give, e.g. every pixel and the whole image from the same renders.
pub fn block_images(scene: &Scene, base: &RenderSettings, blocks: usize) -> Vec<Vec<f64>> {
    (0..blocks)
        .map(|b| {
            let mut s = base.clone();
            s.seed = base.seed.wrapping_add(b as u64 * 7919);
            render(scene, &s)
                .expect("render")
                .film
                .image()
                .iter()
                .map(|p| ((p.x + p.y + p.z) / 3.0) as f64)
                .collect()
        })
        .collect()
}

/// Per-pixel block statistics of [`block_images`]: one estimate per pixel over the blocks.
pub fn pixel_stats(images: &[Vec<f64>]) -> Vec<MeanStderr> {
    (0..images[0].len())
        .map(|i| MeanStderr::of(&images.iter().map(|img| img[i]).collect::<Vec<_>>()))
        .collect()
}

/// The variance across [`block_images`]' blocks of each pixel's estimate (one block's variance, not the
/// mean's).
pub fn pixel_variances(images: &[Vec<f64>]) -> Vec<f64> {
    pixel_stats(images)
        .iter()
        .map(|p| p.stderr * p.stderr * p.n as f64)
        .collect()
}

/// The image mean over the pixels selected by `keep(pixel index)`, as a block estimate over the images.
pub fn region_stats(images: &[Vec<f64>], keep: impl Fn(usize) -> bool) -> MeanStderr {
    let means: Vec<f64> = images
        .iter()
        .map(|img| {
            let (s, n) = img
                .iter()
                .enumerate()
                .filter(|(i, _)| keep(*i))
                .fold((0.0, 0usize), |(s, n), (_, v)| (s + v, n + 1));
            s / n.max(1) as f64
        })
        .collect();
    MeanStderr::of(&means)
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

/// Checks region estimates (e.g. from [`block_means`]) against their expected values: each with a two-sided
/// Student t-test on its n − 1 degrees of freedom, at an overall significance of 1% over all regions (Šidák
/// correction, as for the chi-square tests), and each standard error at most `max_rel_stderr` of its expected
/// value, so that the test could see a bias of a few times that size. A deviation within `rel_rounding` of the
/// expected value is floating-point accumulation, not evidence of bias (it matters for estimators of nearly
/// zero variance, whose standard error is itself at rounding level). Panics naming the worst region.
pub fn assert_regions_match(
    est: &[MeanStderr],
    expected: &[f64],
    max_rel_stderr: f64,
    rel_rounding: f64,
    what: &str,
) {
    assert_eq!(
        est.len(),
        expected.len(),
        "{what}: one expected value per region"
    );
    assert!(!est.is_empty(), "{what}: no regions");
    let alpha = chi2::significance(est.len());
    let mut worst: Option<(usize, f64)> = None;
    for (i, (e, &x)) in est.iter().zip(expected).enumerate() {
        assert!(
            e.n >= 2,
            "{what}: region {i} has {} block(s); need at least 2",
            e.n
        );
        assert!(
            e.stderr <= max_rel_stderr * x.abs(),
            "{what}: region {i}: standard error {:.3e} exceeds {max_rel_stderr} of the expected {x:.6}: too few \
             samples for a meaningful test",
            e.stderr
        );
        let diff = e.mean - x;
        let p = if diff.abs() <= rel_rounding * x.abs() {
            1.0
        } else {
            chi2::student_t_two_sided(diff / e.stderr, (e.n - 1) as f64)
        };
        if worst.is_none_or(|(_, wp)| p < wp) {
            worst = Some((i, p));
        }
    }
    let (i, p) = worst.unwrap();
    let e = &est[i];
    assert!(
        p >= alpha,
        "{what}: region {i}: {:.6} ± {:.6} vs expected {:.6} ({:.2} σ, p = {p:.2e} < {alpha:.2e})",
        e.mean,
        e.stderr,
        expected[i],
        (e.mean - expected[i]) / e.stderr
    );
}

/// [`assert_agree`] after checking that the comparison can matter: k · sqrt(σa² + σb²) must resolve a
/// relative bias of `resolve` of the larger mean.
pub fn assert_agree_resolved(a: &MeanStderr, b: &MeanStderr, k: f64, resolve: f64, what: &str) {
    let s = (a.stderr * a.stderr + b.stderr * b.stderr).sqrt();
    assert!(
        k * s <= resolve * a.mean.abs().max(b.mean.abs()),
        "{what}: {:.5} ± {:.5} vs {:.5} ± {:.5} is too noisy for the comparison to matter",
        a.mean,
        a.stderr,
        b.mean,
        b.stderr
    );
    assert_agree(a, b, k, what);
}

/// Runs the `veach` binary with `args` (stdin closed) and returns its exit status and output.
pub fn run_veach(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_veach"))
        .args(args)
        .stdin(std::process::Stdio::null())
        .output()
        .expect("cannot run veach")
}
