//! Whole-render throughput of every gallery scene with every integrator, one **subprocess per run** so that
//! each run's peak memory (`getrusage` `ru_maxrss`) and CPU time are its own.
//!
//! A `[[bench]]` with `harness = false` rather than a `src/bin` tool: it uses the dev-dependency `libc`
//! (process CPU time and peak memory), it is not installed with the renderer, and `cargo bench --no-run`
//! (run by `.ci/run`) keeps it compiling. Run it with
//!
//! ```text
//! cargo bench --bench perf -- [--width 64] [--spp 4] [--depth D] [--seed 0] [--threads 1,2]
//!                             [--scenes cornell-caustic,veach-bidir] [--integrators path,light,bdpt]
//!                             [--repeat 1]
//! ```
//!
//! Defaults: every `scenes/*.json` except `example.json`, integrators path, light and bdpt, 64 pixels wide
//! (height from the scene's aspect ratio), 4 spp, each scene's own `max_depth` (or `--depth`), seed 0,
//! thread counts 1 and 2 (both measured in the same invocation, side by side). Russian roulette from 5
//! segments and the CLI's default heuristics (power for path, balance for light and bdpt). With `--repeat N`
//! each configuration runs N times and the least wall and least CPU time are reported (the run least
//! disturbed by other work on the machine).
//!
//! Per run it prints samples/s and rays/s (wall clock of the render call only), rays per camera sample,
//! CPU-s per spp (user + system CPU time of the render call, all threads, divided by spp: at the run's
//! resolution, not normalized), the peak resident set of the subprocess (scene, BVH and film included),
//! and per scene the 2-thread / 1-thread wall-clock speed-up and the bdpt / path CPU cost per camera sample.
//! On a shared machine read only ratios taken within one invocation; use callgrind instruction counts for
//! before/after comparisons (benches/README.md).
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use veach::integrators::{IntegratorKind, IntegratorSettings};
use veach::render::{render, RenderSettings};
use veach::sampling::MisHeuristic;

#[derive(Clone, Debug)]
struct Options {
    width: u32,
    spp: u32,
    depth: Option<u32>,
    seed: u64,
    threads: Vec<usize>,
    scenes: Vec<String>,
    integrators: Vec<String>,
    /// Runs per configuration; the fastest (least wall and least CPU time) is reported.
    repeat: u32,
}

/// What one child run reports (one line of `key=value` pairs on stdout).
#[derive(Clone, Debug, Default)]
struct RunResult {
    wall_s: f64,
    cpu_s: f64,
    samples: u64,
    rays: u64,
    maxrss_kib: u64,
    width: u32,
    height: u32,
}

fn usage() -> ! {
    eprintln!(
        "usage: cargo bench --bench perf -- [--width W] [--spp N] [--depth D] [--seed S] \
         [--threads 1,2] [--scenes a,b] [--integrators path,light,bdpt] [--repeat N]"
    );
    std::process::exit(2)
}

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes")
}

fn gallery_scenes() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(scenes_dir())
        .expect("read scenes/")
        .filter_map(|e| {
            let p = e.ok()?.path();
            (p.extension()? == "json").then(|| p.file_stem()?.to_str().map(str::to_string))?
        })
        .filter(|n| n != "example")
        .collect();
    names.sort();
    names
}

fn list(v: &str) -> Vec<String> {
    v.split(',')
        .filter(|s| !s.is_empty())
        .map(str::to_string)
        .collect()
}

fn parse_options(args: &[String]) -> Options {
    let mut o = Options {
        width: 64,
        spp: 4,
        depth: None,
        seed: 0,
        threads: vec![1, 2],
        scenes: gallery_scenes(),
        integrators: list("path,light,bdpt"),
        repeat: 1,
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut val = || it.next().cloned().unwrap_or_else(|| usage());
        let num = |s: String| s.parse::<u64>().unwrap_or_else(|_| usage());
        match a.as_str() {
            "--width" => o.width = num(val()) as u32,
            "--spp" => o.spp = num(val()) as u32,
            "--depth" => o.depth = Some(num(val()) as u32),
            "--seed" => o.seed = num(val()),
            "--threads" => o.threads = list(&val()).into_iter().map(|s| num(s) as usize).collect(),
            "--scenes" => o.scenes = list(&val()),
            "--integrators" => o.integrators = list(&val()),
            "--repeat" => o.repeat = num(val()) as u32,
            // cargo bench passes --bench to harness = false targets
            "--bench" => {}
            _ => usage(),
        }
    }
    if o.width == 0 || o.spp == 0 || o.threads.is_empty() || o.threads.contains(&0) || o.repeat == 0
    {
        usage();
    }
    o
}

#[cfg(unix)]
fn rusage() -> (f64, u64) {
    // SAFETY: a zeroed rusage is a valid out-parameter and RUSAGE_SELF a constant of the platform.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut ru) };
    assert_eq!(rc, 0, "getrusage failed");
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    (tv(ru.ru_utime) + tv(ru.ru_stime), ru.ru_maxrss as u64)
}

#[cfg(not(unix))]
fn rusage() -> (f64, u64) {
    (f64::NAN, 0)
}

/// Renders one (scene, integrator, threads) in this process and prints its [`RunResult`] line.
fn child(o: &Options, scene_name: &str, integrator: &str, threads: usize) {
    let path = scenes_dir().join(format!("{scene_name}.json"));
    let (mut scene, _warnings) =
        veach::scene_file::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let (w0, h0) = (scene.camera.width, scene.camera.height);
    let width = o.width;
    let height = ((o.width as f64 * h0 as f64 / w0 as f64).round() as u32).max(1);
    scene.camera = scene
        .camera
        .with_resolution(width, height)
        .expect("resolution");
    let kind = IntegratorKind::parse(integrator).unwrap_or_else(|| usage());
    let settings = RenderSettings {
        integrator: IntegratorSettings {
            kind,
            max_depth: o.depth.unwrap_or(scene.defaults.max_depth),
            rr_depth: 5,
            mis: match kind {
                IntegratorKind::Path => veach::integrators::path::DEFAULT_MIS,
                _ => MisHeuristic::Balance,
            },
            ..Default::default()
        },
        spp: o.spp,
        seed: o.seed,
        threads,
        ..Default::default()
    };
    let (cpu0, _) = rusage();
    let t0 = Instant::now();
    let out = render(&scene, &settings).expect("render");
    let wall = t0.elapsed().as_secs_f64();
    let (cpu1, maxrss) = rusage();
    std::hint::black_box(&out.film);
    println!(
        "wall_s={wall} cpu_s={} samples={} rays={} maxrss_kib={maxrss} width={width} height={height}",
        cpu1 - cpu0,
        out.stats.camera_samples,
        out.stats.rays
    );
}

fn parse_result(line: &str) -> Option<RunResult> {
    let mut r = RunResult::default();
    for kv in line.split_whitespace() {
        let (k, v) = kv.split_once('=')?;
        match k {
            "wall_s" => r.wall_s = v.parse().ok()?,
            "cpu_s" => r.cpu_s = v.parse().ok()?,
            "samples" => r.samples = v.parse().ok()?,
            "rays" => r.rays = v.parse().ok()?,
            "maxrss_kib" => r.maxrss_kib = v.parse().ok()?,
            "width" => r.width = v.parse().ok()?,
            "height" => r.height = v.parse().ok()?,
            _ => return None,
        }
    }
    Some(r)
}

fn run_child(o: &Options, scene: &str, integrator: &str, threads: usize) -> RunResult {
    let exe = std::env::current_exe().expect("current_exe");
    let mut cmd = Command::new(exe);
    cmd.args(["--child", scene, integrator, &threads.to_string()]);
    cmd.args(["--width", &o.width.to_string(), "--spp", &o.spp.to_string()]);
    cmd.args(["--seed", &o.seed.to_string()]);
    if let Some(d) = o.depth {
        cmd.args(["--depth", &d.to_string()]);
    }
    let out = cmd.output().expect("spawn the bench child");
    let stdout = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        panic!(
            "{scene} {integrator} {threads}t failed: {}\n{stdout}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    stdout
        .lines()
        .find_map(parse_result)
        .unwrap_or_else(|| panic!("{scene} {integrator}: no result line in {stdout:?}"))
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--child") {
        if args.len() < 4 {
            usage();
        }
        let o = parse_options(&args[4..]);
        let threads = args[3].parse().unwrap_or_else(|_| usage());
        child(&o, &args[1], &args[2], threads);
        return;
    }
    let o = parse_options(&args);
    println!(
        "veach perf: {} px wide, {} spp, depth {}, seed {}, threads {:?}, best of {} (wall clock of the render call; \
         CPU = user + system of all threads)",
        o.width,
        o.spp,
        o.depth
            .map_or("scene's".to_string(), |d| d.to_string()),
        o.seed,
        o.threads,
        o.repeat
    );
    println!(
        "{:<16} {:<6} {:>3} {:>9} {:>12} {:>10} {:>9} {:>12} {:>10}",
        "scene",
        "integ",
        "thr",
        "res",
        "k samples/s",
        "M rays/s",
        "rays/smp",
        "CPU-s/spp",
        "peak MiB"
    );
    for scene in &o.scenes {
        // per integrator: CPU-s per camera sample and samples/s, per thread count
        let mut per: Vec<(String, Vec<(usize, RunResult)>)> = Vec::new();
        for integ in &o.integrators {
            let mut runs = Vec::new();
            for &th in &o.threads {
                let mut r = run_child(&o, scene, integ, th);
                for _ in 1..o.repeat {
                    let again = run_child(&o, scene, integ, th);
                    r.wall_s = r.wall_s.min(again.wall_s);
                    r.cpu_s = r.cpu_s.min(again.cpu_s);
                    r.maxrss_kib = r.maxrss_kib.max(again.maxrss_kib);
                }
                println!(
                    "{:<16} {:<6} {:>3} {:>9} {:>12.2} {:>10.3} {:>9.2} {:>12.5} {:>10.1}",
                    scene,
                    integ,
                    th,
                    format!("{}x{}", r.width, r.height),
                    r.samples as f64 / r.wall_s / 1e3,
                    r.rays as f64 / r.wall_s / 1e6,
                    r.rays as f64 / r.samples.max(1) as f64,
                    r.cpu_s / o.spp as f64,
                    r.maxrss_kib as f64 / 1024.0
                );
                runs.push((th, r));
            }
            per.push((integ.clone(), runs));
        }
        for (integ, runs) in &per {
            if let (Some((t1, r1)), true) = (runs.first(), runs.len() > 1) {
                let speedups: Vec<String> = runs[1..]
                    .iter()
                    .map(|(t, r)| {
                        format!(
                            "{t}t/{t1}t {:.2}",
                            (r.samples as f64 / r.wall_s) / (r1.samples as f64 / r1.wall_s)
                        )
                    })
                    .collect();
                println!(
                    "  {scene} {integ}: wall-clock speed-up {}",
                    speedups.join(", ")
                );
            }
        }
        let cost = |name: &str, i: usize| {
            per.iter()
                .find(|(n, _)| n == name)
                .map(|(_, runs)| runs[i].1.cpu_s / runs[i].1.samples.max(1) as f64)
        };
        for (i, th) in o.threads.iter().enumerate() {
            if let (Some(b), Some(p)) = (cost("bdpt", i), cost("path", i)) {
                println!(
                    "  {scene}: bdpt / path CPU cost per camera sample ({th}t): {:.2}",
                    b / p
                );
            }
        }
    }
}
