//! The command line: `veach render SCENE …`. Parses flags, loads the scene, runs the render, writes outputs.
//! No light transport here.
use crate::film::output::{write_exr, write_png, ExrLayer};
use crate::integrators::{AuxRequest, IntegratorKind, IntegratorSettings};
use crate::render::{render, RenderOutput, RenderSettings};
use crate::sampling::MisHeuristic;
use crate::scene::Scene;
use anyhow::{anyhow, bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[derive(Parser)]
#[command(
    name = "veach",
    version,
    about = "A physically based renderer built around bidirectional path tracing with MIS"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene to an OpenEXR image (linear RGB) and a PNG preview beside it.
    Render(RenderArgs),
}

#[derive(Clone, Copy, ValueEnum)]
enum Integrator {
    /// Unidirectional path tracing with next-event estimation and MIS.
    Path,
    /// Light tracing: light subpaths connected to the camera.
    Light,
    /// Bidirectional path tracing: every (s, t) strategy, MIS-weighted.
    Bdpt,
}

#[derive(Clone, Copy, ValueEnum)]
enum Mis {
    /// p_s / Σ p_i
    Balance,
    /// p_s² / Σ p_i²
    Power,
    /// 1 / number of strategies
    Uniform,
}

#[derive(clap::Args)]
struct RenderArgs {
    /// Scene file (.json).
    scene: PathBuf,
    /// Output EXR path [default: SCENE-NAME.exr in the working directory]; the PNG preview goes beside it.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Samples per pixel [default: the scene's render.spp, else 64].
    #[arg(long, conflicts_with = "time")]
    spp: Option<u32>,
    /// Render for this many seconds of wall time instead of a fixed sample count (whole passes only).
    #[arg(long)]
    time: Option<f64>,
    /// Light-transport algorithm [default: the scene's render.integrator, else path].
    #[arg(long, value_enum)]
    integrator: Option<Integrator>,
    /// Largest number of path segments: 1 = emitters only, 2 = direct lighting, … [default: scene, else 16].
    #[arg(long)]
    max_depth: Option<u32>,
    /// Russian roulette starts after this many segments.
    #[arg(long, default_value_t = 5)]
    rr_depth: u32,
    /// Random seed [default: the scene's render.seed, else 0]. Same seed, same image, whatever --threads.
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads [default: all cores].
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Override the image resolution, e.g. 640x480 (the vertical field of view is kept).
    #[arg(long, value_parser = parse_resolution)]
    resolution: Option<(u32, u32)>,
    /// MIS heuristic [default: balance for bdpt, power for path].
    #[arg(long, value_enum)]
    mis: Option<Mis>,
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
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

fn parse_resolution(s: &str) -> std::result::Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT, got '{s}'"))?;
    let w: u32 = w
        .trim()
        .parse()
        .map_err(|_| format!("bad width in '{s}'"))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("bad height in '{s}'"))?;
    if w == 0 || h == 0 || w > 1 << 15 || h > 1 << 15 {
        return Err(format!("resolution {w}x{h} is outside 1x1 … 32768x32768"));
    }
    Ok((w, h))
}

/// Runs the CLI; returns the process exit code.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    let result = match cli.command {
        Command::Render(a) => cmd_render(a),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e:#}");
            1
        }
    }
}

/// Loads a scene file, printing its warnings.
pub fn load_scene(path: &Path) -> Result<Scene> {
    let (scene, warnings) = crate::scene_file::load(path).map_err(|e| anyhow!("{e}"))?;
    for w in warnings {
        eprintln!("warning: {w}");
    }
    Ok(scene)
}

fn install_interrupt_handler() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    // a second Ctrl-C while the first is being honoured aborts at once
    let _ = ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\ninterrupted: finishing the samples under way and writing the partial image …");
    });
    flag
}

fn cmd_render(a: RenderArgs) -> Result<()> {
    let t_load = Instant::now();
    let mut scene = load_scene(&a.scene)?;
    if let Some((w, h)) = a.resolution {
        scene.camera = scene.camera.with_resolution(w, h).map_err(|e| anyhow!(e))?;
    }
    let load_time = t_load.elapsed();
    let kind = match a.integrator {
        Some(Integrator::Path) => IntegratorKind::Path,
        Some(Integrator::Light) => IntegratorKind::Light,
        Some(Integrator::Bdpt) => IntegratorKind::Bdpt,
        None => IntegratorKind::parse(&scene.defaults.integrator).unwrap_or(IntegratorKind::Path),
    };
    let mis = match a.mis {
        Some(Mis::Balance) => MisHeuristic::Balance,
        Some(Mis::Power) => MisHeuristic::Power,
        Some(Mis::Uniform) => MisHeuristic::Uniform,
        None if kind == IntegratorKind::Path => crate::integrators::path::DEFAULT_MIS,
        None => MisHeuristic::Balance,
    };
    let max_depth = a.max_depth.unwrap_or(scene.defaults.max_depth);
    if max_depth == 0 || max_depth > 1024 {
        bail!("--max-depth must be between 1 and 1024 segments, got {max_depth}");
    }
    if a.strategies.is_some() && kind == IntegratorKind::Path {
        bail!("--strategies needs --integrator bdpt or light");
    }
    if a.unweighted && a.strategies.is_none() {
        bail!("--unweighted goes with --strategies DIR");
    }
    let time_limit = match a.time {
        Some(t) if t.is_finite() && t > 0.0 => Some(Duration::from_secs_f64(t)),
        Some(t) => bail!("--time must be a positive number of seconds, got {t}"),
        None => None,
    };
    let spp = match (a.spp, time_limit) {
        (Some(0), _) => bail!("--spp must be at least 1"),
        (Some(s), _) => s,
        (None, Some(_)) => u32::MAX,
        (None, None) => scene.defaults.spp,
    };
    let seed = a.seed.unwrap_or(scene.defaults.seed);
    let settings = RenderSettings {
        integrator: IntegratorSettings {
            kind,
            max_depth,
            rr_depth: a.rr_depth,
            mis,
            aux: AuxRequest {
                strategies_up_to: a.strategies.as_ref().map(|_| a.strategies_depth),
                per_depth: a.per_depth.is_some(),
            },
        },
        spp,
        time_limit,
        seed,
        threads: a.threads,
        sample_start: 0,
        progress: !a.quiet,
        cancel: Some(install_interrupt_handler()),
    };
    let out_exr = match &a.output {
        Some(p) => p.clone(),
        None => PathBuf::from(format!(
            "{}.exr",
            a.scene
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "render".into())
        )),
    };
    if let Some(parent) = out_exr.parent().filter(|p| !p.as_os_str().is_empty()) {
        if !parent.is_dir() {
            bail!("{}: the output folder does not exist", parent.display());
        }
    }
    let out = render(&scene, &settings)?;
    let (min_spp, max_spp) = out.film.spp_range();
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
    let secs = out.stats.wall.as_secs_f64();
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
    if out.stats.bad.count > 0 {
        let (x, y, s) = out.stats.bad.first.unwrap_or_default();
        eprintln!(
            "warning: {} bad samples (NaN, infinite or negative) were rejected; the first at pixel ({x}, {y}), sample {s}",
            out.stats.bad.count
        );
    }
    eprintln!("wrote {} and {}", out_exr.display(), out_png.display());
    Ok(())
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
    vec![
        ("veach.version".into(), env!("CARGO_PKG_VERSION").into()),
        ("veach.scene".into(), scene_path.display().to_string()),
        ("veach.integrator".into(), i.kind.name().into()),
        ("veach.mis".into(), i.mis.name().into()),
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
        (
            "veach.light_paths".into(),
            out.stats.light_paths.to_string(),
        ),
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
    ]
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
