//! Block statistics over whole render outputs: the film image and the per-strategy / per-depth images of
//! [`veach::integrators::AuxImages`], reduced to a few numbers per independent render (block) so that each
//! number's mean and standard error come from independent blocks.
use glam::Vec3;
use veach::integrators::aux::strategy_index;
use veach::render::{render, RenderOutput, RenderSettings};
use veach::scene::Scene;
use veach::stats::MeanStderr;

/// Renders `blocks` independent renders (seeds `base.seed + b · 7919`, as [`super::block_means`] does) and
/// reduces each with `stats` to a vector of numbers (of the same length every time); returns the mean and
/// standard error of each number over the blocks.
pub fn block_stats(
    scene: &Scene,
    base: &RenderSettings,
    blocks: usize,
    stats: impl Fn(&RenderOutput) -> Vec<f64>,
) -> Vec<MeanStderr> {
    let mut per_stat: Vec<Vec<f64>> = Vec::new();
    for b in 0..blocks {
        let mut s = base.clone();
        s.seed = base.seed.wrapping_add(b as u64 * 7919);
        let out = render(scene, &s).expect("render");
        let v = stats(&out);
        if per_stat.is_empty() {
            per_stat = vec![Vec::with_capacity(blocks); v.len()];
        }
        assert_eq!(v.len(), per_stat.len(), "block_stats: stats changed length");
        for (p, x) in per_stat.iter_mut().zip(v) {
            p.push(x);
        }
    }
    per_stat.iter().map(|v| MeanStderr::of(v)).collect()
}

/// Mean of the channel average (R+G+B)/3 over the pixels of a `width`-wide image for which `inside(x, y)`
/// holds, times `scale` (e.g. [`RenderOutput::aux_scale`] for aux images, 1 for the film image).
pub fn region_mean(img: &[Vec3], width: u32, scale: f32, inside: impl Fn(u32, u32) -> bool) -> f64 {
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (i, p) in img.iter().enumerate() {
        let (x, y) = (i as u32 % width, i as u32 / width);
        if inside(x, y) {
            sum += ((p.x + p.y + p.z) / 3.0) as f64;
            n += 1;
        }
    }
    assert!(n > 0, "region_mean: empty region");
    sum / n as f64 * scale as f64
}

/// The image split into a `k` × `k` grid of equal rectangles (the last row and column take the remainder):
/// the index of the cell of pixel (x, y), row-major. For per-region comparisons.
pub fn grid_cell(x: u32, y: u32, width: u32, height: u32, k: u32) -> usize {
    let cx = (x * k / width).min(k - 1);
    let cy = (y * k / height).min(k - 1);
    (cy * k + cx) as usize
}

/// The pixels whose centre ray (through a pinhole or the lens centre) first hits the shape named `shape`,
/// as a row-major mask: a region for comparisons on one object.
pub fn shape_mask(scene: &Scene, shape: &str) -> Vec<bool> {
    let id = scene
        .shapes
        .iter()
        .position(|s| s.name == shape)
        .unwrap_or_else(|| panic!("no shape named {shape:?}")) as u32;
    let (w, h) = (scene.camera.width, scene.camera.height);
    (0..w * h)
        .map(|i| {
            let raster = glam::Vec2::new((i % w) as f32 + 0.5, (i / w) as f32 + 0.5);
            let ray = scene.camera.generate_ray(raster, glam::Vec2::splat(0.5));
            scene.intersect(&ray).is_some_and(|si| si.shape == id)
        })
        .collect()
}

/// The white-furnace identity for every unweighted BDPT strategy (tests/bdpt_strategies.rs, and tests/qmc.rs
/// under the Sobol sampler): inside the emitting diffuse sphere of [`super::scenes::furnace`] (albedo 0.5,
/// emission 1, 8×8) the geometry term between two of its points is constant, so every connection strategy is
/// nearly noiseless, and the k-segment term is exactly le · ρ^(k−1). `base` must record the unweighted
/// strategy images up to `k_max` segments. Each strategy's mean over `blocks` renders must hit it within
/// `k_sigma` standard errors plus a float allowance of 1e-4 relative (the estimators are noiseless to ~1e-6,
/// f32 arithmetic along a path is not), after asserting that `k_sigma` standard errors resolve 3 %.
pub fn assert_unweighted_strategies_match_furnace(
    base: &RenderSettings,
    k_max: u32,
    blocks: usize,
    k_sigma: f64,
    label: &str,
) {
    assert!(
        base.integrator.aux.strategies_up_to >= Some(k_max),
        "{label}: the settings must record the unweighted strategies up to {k_max} segments"
    );
    let (rho, le) = (0.5f64, 1.0f64);
    let scene = super::scenes::furnace(rho as f32, le as f32, 8);
    let strategies: Vec<(u32, u32)> = (1..=k_max)
        .flat_map(|k| (0..=k).map(move |s| (s, k + 1 - s)))
        .collect();
    let est = block_stats(&scene, base, blocks, |out: &RenderOutput| {
        let aux = out.aux.as_ref().expect("aux images");
        strategies
            .iter()
            .map(|&(s, t)| {
                region_mean(
                    &aux.unweighted[strategy_index(s, t)],
                    8,
                    out.aux_scale(),
                    |_, _| true,
                )
            })
            .collect()
    });
    for (e, &(s, t)) in est.iter().zip(&strategies) {
        let k = s + t - 1;
        let exact = le * rho.powi(k as i32 - 1);
        let what = format!("{label}, unweighted ({s},{t}) vs le ρ^(k−1) = {exact}");
        eprintln!("{what}: {:.6} ± {:.6}", e.mean, e.stderr);
        assert!(
            k_sigma * e.stderr <= 0.03 * exact,
            "{what}: too few samples"
        );
        let allowed = k_sigma * e.stderr + 1e-4 * exact;
        assert!(
            (e.mean - exact).abs() <= allowed,
            "{what}: {:.6} ± {:.6} is off by {:.3e} (allowed {allowed:.3e})",
            e.mean,
            e.stderr,
            e.mean - exact
        );
    }
}
