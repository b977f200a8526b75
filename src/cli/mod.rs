//! The command line. Parses flags, loads scenes, runs renders, writes outputs; no light transport here.
//! - `veach render`: one image (EXR + PNG preview), optional per-strategy and per-depth images;
//! - `veach reference` / `veach merge`: long, resumable, splittable reference renders with error bars;
//! - `veach compare` / `veach diff`: convergence and efficiency against a reference.

mod compare;
mod reference;
mod render;

use crate::integrators::{AuxRequest, IntegratorKind, IntegratorSettings};
use crate::sampling::{MisHeuristic, SamplerKind};
use crate::scene::Scene;
use anyhow::{anyhow, bail, Result};
use clap::{Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

pub use render::metadata;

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
    Render(render::RenderArgs),
    /// Render a converged reference with per-pixel error bars; checkpoints, resumes, splits into sample ranges.
    Reference(reference::ReferenceArgs),
    /// Merge references of disjoint sample ranges of one scene into the reference of their union.
    Merge(reference::MergeArgs),
    /// Run integrators at growing equal-time or equal-sample budgets and measure them against a reference.
    Compare(compare::CompareArgs),
    /// Error metrics of one image against another, and a false-colour error map.
    Diff(compare::DiffArgs),
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum Integrator {
    /// Unidirectional path tracing with next-event estimation and MIS.
    Path,
    /// Light tracing: light subpaths connected to the camera.
    Light,
    /// Bidirectional path tracing: every (s, t) strategy, MIS-weighted.
    Bdpt,
}

impl Integrator {
    pub fn kind(self) -> IntegratorKind {
        match self {
            Integrator::Path => IntegratorKind::Path,
            Integrator::Light => IntegratorKind::Light,
            Integrator::Bdpt => IntegratorKind::Bdpt,
        }
    }
}

/// The random numbers of a render.
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum SamplerArg {
    /// Independent uniform numbers (PCG32).
    Independent,
    /// Owen-scrambled Sobol: each of a sample's first draws stratified over the pixel's samples.
    Sobol,
}

impl SamplerArg {
    pub fn kind(self) -> SamplerKind {
        match self {
            SamplerArg::Independent => SamplerKind::Independent,
            SamplerArg::Sobol => SamplerKind::Sobol,
        }
    }
}

/// `veach render`'s and `veach compare`'s sampler unless `--sampler` says otherwise. `sobol` renders most
/// scenes with less noise per CPU-second (benches/README.md, "Session 5: qmc"), but the default stays the
/// independent sampler for now: the replay lines of independent references (`reference` keeps independent
/// samples, whose per-sample variance makes its error bars exact) would then need `--sampler independent`,
/// and tests/bad_samples.rs pins those lines without it.
pub const DEFAULT_RENDER_SAMPLER: SamplerKind = SamplerKind::Independent;

#[derive(Clone, Copy, ValueEnum)]
pub enum Mis {
    /// p_s / Σ p_i
    Balance,
    /// p_s² / Σ p_i²
    Power,
    /// 1 / number of strategies
    Uniform,
}

/// Options shared by every command that renders.
#[derive(clap::Args, Clone)]
pub struct EstimatorArgs {
    /// Largest number of path segments: 1 = emitters only, 2 = direct lighting, … [default: scene, else 16].
    #[arg(long)]
    pub max_depth: Option<u32>,
    /// Russian roulette starts after this many segments [default: the scene's, else 5].
    #[arg(long)]
    pub rr_depth: Option<u32>,
    /// Set a Mitsuba XML scene parameter: `$NAME` in the file becomes VALUE (repeatable).
    #[arg(short = 'D', long = "define", value_name = "NAME=VALUE", value_parser = parse_define)]
    pub define: Vec<(String, String)>,
    /// Random seed [default: the scene's render.seed, else 0]. Same seed, same image, whatever --threads.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads [default: all cores].
    #[arg(long, default_value_t = 0, value_parser = parse_threads)]
    pub threads: usize,
    /// Override the image resolution, e.g. 640x480 (the vertical field of view is kept).
    #[arg(long, value_parser = parse_resolution)]
    pub resolution: Option<(u32, u32)>,
    /// MIS heuristic [default: balance for bdpt, power for path].
    #[arg(long, value_enum)]
    pub mis: Option<Mis>,
    /// Random numbers: `independent`, or `sobol` (Owen-scrambled Sobol, the first draws of every sample
    /// stratified over the pixel's samples: less noise per sample, about 8 % more CPU per sample)
    /// [default: independent]. With `sobol`, `reference`'s error bars are estimates, usually conservative:
    /// they come from batch means, and a scrambled sequence's batches are not independent.
    #[arg(long, value_enum)]
    pub sampler: Option<SamplerArg>,
    /// BDPT only: Russian roulette on connection shadow rays; a connection from a camera vertex t ≥ 2 whose
    /// weighted contribution is below KAPPA × the sample's estimate so far traces its ray with probability
    /// contribution / threshold (unbiased; see benches/README.md, "BDPT connections by Russian roulette").
    /// 0 traces every ray [default: 0.2].
    #[arg(long, value_name = "KAPPA", value_parser = parse_connection_roulette)]
    pub connection_roulette: Option<f32>,
    /// BDPT only: N extra walks, each through specular (mirror, glass) surfaces only, from the first
    /// diffuse or glossy vertex of every camera subpath (4N where the lens sees that vertex through glass
    /// or a mirror), for caustics that only a camera path hitting the light (s = 0) or light tracing
    /// (t = 1) can find, such as a caustic seen directly or through glass; unbiased (multi-sample MIS,
    /// Veach 1997 §9.2.4). 0 makes none [default: 4].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(0..=64))]
    pub specular_splits: Option<u32>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
    /// Testing only: make one estimator's contribution NaN at one sample, `KEY@X,Y,SAMPLE`, KEY one of
    /// `emission`, `next_event`, `environment`, `sample` or `sSTtT` (a strategy, e.g. `s2t3`).
    #[arg(long, hide = true, value_name = "KEY@X,Y,SAMPLE", value_parser = render::parse_injection)]
    pub inject_nan: Option<crate::integrators::InjectedNan>,
}

impl EstimatorArgs {
    /// The estimator settings for `kind` on `scene`, validated; the sampler is `--sampler`, else
    /// `default_sampler`.
    pub fn settings(
        &self,
        scene: &Scene,
        kind: IntegratorKind,
        aux: AuxRequest,
        default_sampler: SamplerKind,
    ) -> Result<IntegratorSettings> {
        let mis = match self.mis {
            Some(Mis::Balance) => MisHeuristic::Balance,
            Some(Mis::Power) => MisHeuristic::Power,
            Some(Mis::Uniform) => MisHeuristic::Uniform,
            None if kind == IntegratorKind::Path => crate::integrators::path::DEFAULT_MIS,
            None => MisHeuristic::Balance,
        };
        let max_depth = self.max_depth.unwrap_or(scene.defaults.max_depth);
        let limit = crate::integrators::MAX_DEPTH_LIMIT;
        if max_depth == 0 || max_depth > limit {
            bail!("--max-depth must be between 1 and {limit} segments, got {max_depth}");
        }
        Ok(IntegratorSettings {
            kind,
            max_depth,
            rr_depth: self.rr_depth.unwrap_or(scene.defaults.rr_depth),
            mis,
            aux,
            inject_nan: self.inject_nan,
            hide_emitters: scene.defaults.hide_emitters,
            sampler: self.sampler.map_or(default_sampler, SamplerArg::kind),
            specular_splits: self
                .specular_splits
                .unwrap_or(crate::integrators::bdpt::SPECULAR_SPLITS),
            connection_roulette: self
                .connection_roulette
                .unwrap_or(crate::integrators::bdpt::CONNECTION_ROULETTE),
        })
    }

    pub fn seed(&self, scene: &Scene) -> u64 {
        self.seed.unwrap_or(scene.defaults.seed)
    }
}

/// The `veach render` command (without `--pixel X,Y --sample I`) that replays single samples of a render
/// of `scene` with `settings`, `seed` and the scene's resolution: what `reference` and `compare` print for
/// their rejected samples, whose flags are not `render`'s.
pub fn replay_command(
    path: &Path,
    scene: &Scene,
    settings: &IntegratorSettings,
    seed: u64,
    defines: &[(String, String)],
) -> String {
    let mut c = format!(
        "veach render {} --integrator {} --resolution {}x{} --seed {seed} --max-depth {} --rr-depth {} --mis {}",
        path.display(),
        settings.kind.name(),
        scene.camera.width,
        scene.camera.height,
        settings.max_depth,
        settings.rr_depth,
        settings.mis.name()
    );
    // `render`'s own default needs no flag
    if settings.sampler != DEFAULT_RENDER_SAMPLER {
        c.push_str(&format!(" --sampler {}", settings.sampler.name()));
    }
    if settings.kind == IntegratorKind::Bdpt
        && settings.connection_roulette != crate::integrators::bdpt::CONNECTION_ROULETTE
    {
        c.push_str(&format!(
            " --connection-roulette {}",
            settings.connection_roulette
        ));
    }
    if settings.kind == IntegratorKind::Bdpt
        && settings.specular_splits != crate::integrators::bdpt::SPECULAR_SPLITS
    {
        c.push_str(&format!(" --specular-splits {}", settings.specular_splits));
    }
    for (k, v) in defines {
        c.push_str(&format!(" -D {k}={v}"));
    }
    c
}

fn parse_connection_roulette(s: &str) -> std::result::Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(k) if k.is_finite() && k >= 0.0 => Ok(k),
        _ => Err(format!(
            "'{s}': expected a finite number >= 0 (0 traces every connection's ray)"
        )),
    }
}

/// The most worker threads accepted.
pub const MAX_THREADS: usize = 1024;

fn parse_threads(s: &str) -> std::result::Result<usize, String> {
    match s.trim().parse::<u64>() {
        Ok(n) if n <= MAX_THREADS as u64 => Ok(n as usize),
        Ok(n) => Err(format!(
            "{n} threads is too many: at most {MAX_THREADS} (0 = one per core)"
        )),
        Err(_) => Err(format!("expected a number of threads, got '{s}'")),
    }
}

/// `NAME=VALUE` of `-D`.
pub fn parse_define(s: &str) -> std::result::Result<(String, String), String> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| format!("expected NAME=VALUE, got '{s}'"))?;
    if k.is_empty() || !k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err(format!(
            "'{k}' is not a parameter name (letters, digits, _)"
        ));
    }
    Ok((k.to_string(), v.to_string()))
}

pub fn parse_resolution(s: &str) -> std::result::Result<(u32, u32), String> {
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
            // a flag value out of range is a refused request like any other (1); a command line that does
            // not parse (unknown or missing flags) is a usage error (2)
            use clap::error::ErrorKind;
            return match e.kind() {
                _ if !e.use_stderr() => 0,
                ErrorKind::ValueValidation | ErrorKind::InvalidValue => 1,
                _ => 2,
            };
        }
    };
    let result = match cli.command {
        Command::Render(a) => render::run(a),
        Command::Reference(a) => reference::run(a),
        Command::Merge(a) => reference::run_merge(a),
        Command::Compare(a) => compare::run(a),
        Command::Diff(a) => compare::run_diff(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            1
        }
    }
}

/// Loads a scene file, printing its warnings; applies a resolution override.
pub fn load_scene(
    path: &Path,
    resolution: Option<(u32, u32)>,
    defines: &[(String, String)],
) -> Result<Scene> {
    load_scene_with_inputs(path, resolution, defines).map(|(scene, _)| scene)
}

/// [`load_scene`], and the other files the scene is made from (meshes, textures, included XML files), for
/// [`SceneHash::new`].
pub fn load_scene_with_inputs(
    path: &Path,
    resolution: Option<(u32, u32)>,
    defines: &[(String, String)],
) -> Result<(Scene, Vec<PathBuf>)> {
    let (mut scene, warnings, inputs) =
        crate::scene_file::load_with_inputs(path, defines).map_err(|e| anyhow!("{e}"))?;
    for w in warnings {
        eprintln!("warning: {w}");
    }
    if let Some((w, h)) = resolution {
        scene.camera = scene.camera.with_resolution(w, h).map_err(|e| anyhow!(e))?;
    }
    Ok((scene, inputs))
}

/// The hash naming a scene in reference files: FNV-1a over the scene file's bytes, then the `-D` parameters
/// (Mitsuba XML), then, for every other file the scene is made from ([`load_scene_with_inputs`]), its name
/// relative to the scene file's folder and its bytes. A scene without such files hashes as before meshes and
/// textures were hashed (`legacy`), so references made then stay valid.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneHash {
    pub hash: String,
    /// The hash of the scene file and parameters alone (references written before the inputs were hashed);
    /// equal to `hash` when the scene has no other files.
    pub legacy: String,
}

/// Whether a reference's stored scene hash names this scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HashMatch {
    Same,
    /// The stored hash covers the scene file only (written before mesh and texture files were hashed):
    /// the scene file is the same, its other files could not be checked.
    SceneFileOnly,
    Different,
}

impl SceneHash {
    pub fn new(path: &Path, defines: &[(String, String)], inputs: &[PathBuf]) -> Result<Self> {
        let mut bytes = std::fs::read(path).map_err(|e| anyhow!("{}: {e}", path.display()))?;
        for (k, v) in defines {
            bytes.extend_from_slice(format!("\0-D {k}={v}").as_bytes());
        }
        let legacy = crate::reference::hash_bytes(&bytes);
        let folder = path.parent().unwrap_or(Path::new(""));
        for f in inputs {
            let name = f.strip_prefix(folder).unwrap_or(f);
            bytes.extend_from_slice(format!("\0input {}\0", name.display()).as_bytes());
            let content = std::fs::read(f).map_err(|e| anyhow!("{}: {e}", f.display()))?;
            bytes.extend_from_slice(&content);
        }
        Ok(SceneHash {
            hash: crate::reference::hash_bytes(&bytes),
            legacy,
        })
    }

    /// Does `stored` (a reference's `veach.scene_hash`) name this scene?
    pub fn matches(&self, stored: &str) -> HashMatch {
        if stored == self.hash {
            HashMatch::Same
        } else if stored == self.legacy {
            HashMatch::SceneFileOnly
        } else {
            HashMatch::Different
        }
    }
}

/// The warning printed when a reference's hash covers its scene file only.
pub fn scene_file_only_warning(reference: &Path, scene: &Path) -> String {
    format!(
        "warning: {} was written before veach hashed the meshes and textures of a scene: only {} itself is \
         known to be the same, not the files it names",
        reference.display(),
        scene.display()
    )
}

/// Sets up Ctrl-C / SIGTERM handling: the first signal asks the render to stop (the flag returned), a second
/// one exits at once.
pub fn install_interrupt_handler() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    let _ = ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\ninterrupted: finishing the samples under way …");
    });
    flag
}

/// Fails unless the folder of `path` exists.
pub fn check_output_folder(path: &Path) -> Result<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        if !parent.is_dir() {
            bail!("{}: the output folder does not exist", parent.display());
        }
    }
    Ok(())
}

/// `NAME.exr` in the working directory for scene `scene`.
pub fn default_output(scene: &Path, suffix: &str) -> PathBuf {
    PathBuf::from(format!(
        "{}{suffix}.exr",
        scene
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "render".into())
    ))
}
