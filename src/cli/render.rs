//! `veach render`.
use super::{
    check_output_folder, default_output, install_interrupt_handler, load_scene, EstimatorArgs,
    Integrator,
};
use crate::film::output::{write_exr, write_png, ExrLayer};
use crate::integrators::{AuxRequest, InjectedNan, IntegratorKind};
use crate::render::{render, RenderOutput, RenderSettings};
use crate::scene::Scene;
use crate::stats::{BadSampleTable, Estimator};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

#[derive(clap::Args)]
pub struct RenderArgs {
    /// Scene file (.json).
    scene: PathBuf,
    /// Output EXR path [default: SCENE-NAME.exr in the working directory]; the PNG preview goes beside it.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Samples per pixel [default: the scene's render.spp, else 64].
    #[arg(long, conflicts_with = "time")]
    spp: Option<u64>,
    /// Render for this many seconds of wall time instead of a fixed sample count (whole passes only).
    #[arg(long, allow_negative_numbers = true)]
    time: Option<f64>,
    /// Light-transport algorithm [default: the scene's render.integrator, else path].
    #[arg(long, value_enum)]
    integrator: Option<Integrator>,
    #[command(flatten)]
    est: EstimatorArgs,
    /// (bdpt, light) Write one EXR per strategy (s, t) into DIR, for paths of up to --strategies-depth segments.
    #[arg(long, value_name = "DIR")]
    strategies: Option<PathBuf>,
    /// Longest path (segments) with per-strategy images.
    #[arg(long, default_value_t = 5)]
    strategies_depth: u32,
    /// With --strategies: also write the unweighted estimate of every strategy.
    #[arg(long)]
    unweighted: bool,
    /// Write one EXR per path length (segments) into DIR: the terms of the Neumann series.
    #[arg(long, value_name = "DIR")]
    per_depth: Option<PathBuf>,
    /// Exposure of the PNG preview, in stops.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    exposure: f32,
    /// Debug: replay one sample of pixel X,Y (see --sample) and print its path vertices, densities and MIS
    /// weights instead of rendering. Nothing is written.
    #[arg(long, value_name = "X,Y", value_parser = parse_pixel)]
    pixel: Option<(u32, u32)>,
    /// With --pixel: the sample index to replay (as reported for bad samples).
    #[arg(long, default_value_t = 0, requires = "pixel")]
    sample: u64,
}

pub(super) fn parse_injection(text: &str) -> std::result::Result<InjectedNan, String> {
    let bad = || format!("expected KEY@X,Y,SAMPLE (e.g. s2t3@5,4,0), got '{text}'");
    let (key, at) = text.split_once('@').ok_or_else(bad)?;
    let estimator = Estimator::from_key(key).ok_or_else(bad)?;
    let mut it = at.split(',').map(|v| v.trim().parse::<u64>());
    match (it.next(), it.next(), it.next(), it.next()) {
        (Some(Ok(x)), Some(Ok(y)), Some(Ok(sample)), None)
            if x <= u32::MAX as u64 && y <= u32::MAX as u64 =>
        {
            Ok(InjectedNan {
                estimator,
                pixel: (x as u32, y as u32),
                sample,
            })
        }
        _ => Err(bad()),
    }
}

fn parse_pixel(s: &str) -> std::result::Result<(u32, u32), String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("expected X,Y, got '{s}'"))?;
    Ok((
        x.trim().parse().map_err(|_| format!("bad x in '{s}'"))?,
        y.trim().parse().map_err(|_| format!("bad y in '{s}'"))?,
    ))
}

/// Replays one sample with tracing on.
fn replay(
    scene: &Scene,
    settings: &RenderSettings,
    (x, y): (u32, u32),
    sample: u64,
) -> Result<i32> {
    let (w, h) = (scene.camera.width, scene.camera.height);
    if x >= w || y >= h {
        bail!("pixel ({x}, {y}) lies outside the {w}x{h} image");
    }
    let mut ts = crate::integrators::ThreadState::new(scene, &settings.integrator);
    ts.trace = Some(Vec::new());
    ts.current = (x, y, sample);
    let pixel_index = y as u64 * w as u64 + x as u64;
    let kind = settings.integrator.sampler;
    let mut sampler =
        crate::sampling::Sampler::with_kind(kind, settings.seed, pixel_index, sample, 0);
    let mut light_sampler =
        crate::sampling::Sampler::with_kind(kind, settings.seed, pixel_index, sample, 1);
    let v = crate::integrators::sample_pixel(
        scene,
        &settings.integrator,
        x,
        y,
        &mut sampler,
        &mut light_sampler,
        &mut ts,
    );
    println!(
        "{} sample {sample} of pixel ({x}, {y}), seed {}, max depth {}, MIS {}, sampler {}:",
        settings.integrator.kind.name(),
        settings.seed,
        settings.integrator.max_depth,
        settings.integrator.mis.name(),
        kind.name()
    );
    for line in ts.trace.take().unwrap_or_default() {
        println!("  {line}");
    }
    let valid = crate::stats::is_valid_contribution(v);
    println!(
        "camera-side estimate {v:.6}{}",
        if valid {
            ""
        } else {
            "  <- BAD: would be rejected"
        }
    );
    for line in bad_sample_lines(settings.integrator.kind, &ts.bad, None) {
        println!("rejected: {line}");
    }
    Ok(0)
}

pub fn run(a: RenderArgs) -> Result<i32> {
    let t_load = Instant::now();
    let scene = load_scene(&a.scene, a.est.resolution, &a.est.define)?;
    let load_time = t_load.elapsed();
    let kind = match a.integrator {
        Some(i) => i.kind(),
        None => IntegratorKind::parse(&scene.defaults.integrator).unwrap_or(IntegratorKind::Path),
    };
    if a.strategies.is_some() && kind == IntegratorKind::Path {
        bail!("--strategies needs --integrator bdpt or light");
    }
    if a.unweighted && a.strategies.is_none() {
        bail!("--unweighted goes with --strategies DIR");
    }
    let aux = AuxRequest {
        strategies_up_to: a.strategies.as_ref().map(|_| a.strategies_depth),
        per_depth: a.per_depth.is_some(),
    };
    let integrator = a
        .est
        .settings(&scene, kind, aux, super::DEFAULT_RENDER_SAMPLER)?;
    let time_limit = match a.time {
        Some(t) if t.is_finite() && t > 0.0 => Some(Duration::from_secs_f64(t)),
        Some(t) => bail!("--time must be a positive number of seconds, got {t}"),
        None => None,
    };
    let spp = match (a.spp, time_limit) {
        (Some(0), _) => bail!("--spp must be at least 1"),
        (Some(s), _) if s > u32::MAX as u64 => bail!(
            "--spp {s} is too large: at most {} samples per pixel",
            u32::MAX
        ),
        (Some(s), _) => s as u32,
        (None, Some(_)) => u32::MAX,
        (None, None) => scene.defaults.spp,
    };
    let settings = RenderSettings {
        integrator,
        spp,
        time_limit,
        seed: a.est.seed(&scene),
        threads: a.est.threads,
        sample_start: 0,
        progress: !a.est.quiet,
        cancel: Some(install_interrupt_handler()),
        pass_spp: None,
        keep_partial_pass: true,
    };
    if let Some(p) = a.pixel {
        return replay(&scene, &settings, p, a.sample);
    }
    let out_exr = a
        .output
        .clone()
        .unwrap_or_else(|| default_output(&a.scene, ""));
    check_output_folder(&out_exr)?;
    let out = render(&scene, &settings)?;
    let meta = metadata(&scene, &settings, &out, &a.scene, load_time);
    let image = out.film.image();
    let (w, h) = (scene.camera.width, scene.camera.height);
    write_exr(
        &out_exr,
        w,
        h,
        &[ExrLayer {
            name: "",
            pixels: &image,
        }],
        &meta,
    )?;
    let out_png = out_exr.with_extension("png");
    write_png(&out_png, w, h, &image, a.exposure)?;
    if let Some(dir) = &a.per_depth {
        write_per_depth(dir, &out, &meta, w, h)?;
    }
    if let Some(dir) = &a.strategies {
        write_strategies(dir, &out, &meta, w, h, a.unweighted)?;
    }
    print_summary(kind, &out, load_time);
    let replay = format!("veach render {}", a.scene.display());
    for line in bad_sample_warnings(kind, &out.stats, Some(&replay)) {
        eprintln!("{line}");
    }
    eprintln!("wrote {} and {}", out_exr.display(), out_png.display());
    Ok(if out.stats.interrupted { 130 } else { 0 })
}

/// The closing line of a render: spp, wall time, samples/s, rays/s, and bad samples if any.
pub fn print_summary(kind: IntegratorKind, out: &RenderOutput, load_time: Duration) {
    let (min_spp, max_spp) = out.film.spp_range();
    let secs = out.stats.wall.as_secs_f64().max(1e-9);
    let samples = out.stats.camera_samples as f64;
    let spp_text = if min_spp == max_spp {
        format!("{min_spp}")
    } else {
        format!("{min_spp}-{max_spp}")
    };
    eprintln!(
        "{}{}: {} spp in {:.2} s ({} threads): {:.3} M samples/s, {:.2} M rays/s, {:.1} rays/sample; scene loaded in {:.2} s",
        if out.stats.interrupted { "PARTIAL (interrupted) " } else { "" },
        kind.name(),
        spp_text,
        secs,
        out.stats.threads,
        samples / secs / 1e6,
        out.stats.rays as f64 / secs / 1e6,
        out.stats.rays as f64 / samples.max(1.0),
        load_time.as_secs_f64()
    );
}

/// The warnings of a render with rejected samples: one line for all of them, then one per estimator that
/// formed them, each with the `veach render` command that replays its first (`replay`, the command without
/// `--pixel X,Y --sample I`; see [`super::replay_command`]). Empty when no sample was rejected.
pub fn bad_sample_warnings(
    kind: IntegratorKind,
    stats: &crate::render::RenderStats,
    replay: Option<&str>,
) -> Vec<String> {
    if stats.bad.count == 0 {
        return Vec::new();
    }
    let (x, y, s) = stats.bad.first.unwrap_or_default();
    let mut lines = vec![format!(
        "warning: {} bad contribution{} (NaN, infinite or negative) rejected; the first at pixel ({x}, {y}), sample {s}",
        stats.bad.count,
        if stats.bad.count == 1 { "" } else { "s" }
    )];
    for line in bad_sample_lines(kind, &stats.bad_by_estimator, replay) {
        lines.push(format!("warning:   {line}"));
    }
    lines
}

/// One line per estimator with bad samples: the estimator, the count, the first pixel and sample, and with
/// `replay` (a `veach render` command) the command that replays it.
pub fn bad_sample_lines(
    kind: IntegratorKind,
    table: &BadSampleTable,
    replay: Option<&str>,
) -> Vec<String> {
    table
        .rows()
        .iter()
        .map(|r| {
            let what = match (kind, r.estimator) {
                (IntegratorKind::Light, Estimator::Strategy { s, t }) if !r.long_strategies => {
                    format!("light: splat of strategy (s={s}, t={t})")
                }
                _ if r.long_strategies => format!(
                    "{}: strategies with s or t above {} (the first: {})",
                    kind.name(),
                    Estimator::MAX_STRATEGY,
                    r.estimator.describe()
                ),
                (_, e) => format!("{}: {}", kind.name(), e.describe()),
            };
            let (x, y, s) = r.bad.first.unwrap_or_default();
            let replay = replay.map_or(String::new(), |command| {
                format!(" (replay: {command} --pixel {x},{y} --sample {s})")
            });
            format!(
                "{what}: {} bad contribution{}, the first at pixel ({x}, {y}), sample {s}{replay}",
                r.bad.count,
                if r.bad.count == 1 { "" } else { "s" }
            )
        })
        .collect()
}

/// EXR header attributes of a render.
pub fn metadata(
    scene: &Scene,
    settings: &RenderSettings,
    out: &RenderOutput,
    scene_path: &Path,
    load_time: Duration,
) -> Vec<(String, String)> {
    let (min_spp, max_spp) = out.film.spp_range();
    let i = &settings.integrator;
    let mut meta: Vec<(String, String)> = vec![
        ("veach.version".into(), env!("CARGO_PKG_VERSION").into()),
        ("veach.scene".into(), scene_path.display().to_string()),
        ("veach.integrator".into(), i.kind.name().into()),
        ("veach.mis".into(), i.mis.name().into()),
        ("veach.sampler".into(), i.sampler.name().into()),
        ("veach.max_depth".into(), i.max_depth.to_string()),
        (
            "veach.spp".into(),
            if min_spp == max_spp {
                min_spp.to_string()
            } else {
                format!("{min_spp}-{max_spp}")
            },
        ),
        ("veach.seed".into(), settings.seed.to_string()),
        (
            "veach.sample_range".into(),
            format!(
                "{}..{}",
                settings.sample_start,
                settings.sample_start + max_spp as u64
            ),
        ),
        ("veach.light_paths".into(), out.film.light_paths.to_string()),
        (
            "veach.render_time_s".into(),
            format!("{:.3}", out.stats.wall.as_secs_f64()),
        ),
        (
            "veach.load_time_s".into(),
            format!("{:.3}", load_time.as_secs_f64()),
        ),
        ("veach.partial".into(), out.stats.interrupted.to_string()),
        (
            "veach.resolution".into(),
            format!("{}x{}", scene.camera.width, scene.camera.height),
        ),
        ("veach.bad_samples".into(), out.stats.bad.count.to_string()),
    ];
    if i.kind == IntegratorKind::Bdpt {
        meta.push((
            "veach.connection_roulette".into(),
            i.connection_roulette.to_string(),
        ));
        meta.push((
            "veach.specular_splits".into(),
            i.specular_splits.to_string(),
        ));
    }
    // one attribute per estimator with bad samples, e.g. veach.bad_samples.s2t3 = "count=4 first_pixel=5,6 first_sample=7"
    for r in out.stats.bad_by_estimator.rows() {
        let key = if r.long_strategies {
            "long_strategies".to_string()
        } else {
            r.estimator.key()
        };
        let (x, y, s) = r.bad.first.unwrap_or_default();
        meta.push((
            format!("veach.bad_samples.{key}"),
            format!("count={} first_pixel={x},{y} first_sample={s}", r.bad.count),
        ));
    }
    meta
}

fn ensure_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("{}: cannot create the folder", dir.display()))
}

fn write_per_depth(
    dir: &Path,
    out: &RenderOutput,
    meta: &[(String, String)],
    w: u32,
    h: u32,
) -> Result<()> {
    ensure_dir(dir)?;
    let Some(aux) = &out.aux else { return Ok(()) };
    let scale = out.aux_scale();
    for (k, img) in aux.per_depth.iter().enumerate().skip(1) {
        let px: Vec<_> = img.iter().map(|p| *p * scale).collect();
        write_exr(
            &dir.join(format!("depth-{k:02}.exr")),
            w,
            h,
            &[ExrLayer {
                name: "",
                pixels: &px,
            }],
            meta,
        )?;
    }
    Ok(())
}

fn write_strategies(
    dir: &Path,
    out: &RenderOutput,
    meta: &[(String, String)],
    w: u32,
    h: u32,
    unweighted: bool,
) -> Result<()> {
    ensure_dir(dir)?;
    let Some(aux) = &out.aux else { return Ok(()) };
    let scale = out.aux_scale();
    for k in 1..=aux.k_max {
        for s in 0..=k {
            let t = k + 1 - s;
            let i = crate::integrators::aux::strategy_index(s, t);
            let px: Vec<_> = aux.strategies[i].iter().map(|p| *p * scale).collect();
            write_exr(
                &dir.join(format!("k{k}-s{s}-t{t}.exr")),
                w,
                h,
                &[ExrLayer {
                    name: "",
                    pixels: &px,
                }],
                meta,
            )?;
            if unweighted {
                let px: Vec<_> = aux.unweighted[i].iter().map(|p| *p * scale).collect();
                write_exr(
                    &dir.join(format!("k{k}-s{s}-t{t}-unweighted.exr")),
                    w,
                    h,
                    &[ExrLayer {
                        name: "",
                        pixels: &px,
                    }],
                    meta,
                )?;
            }
        }
    }
    Ok(())
}
