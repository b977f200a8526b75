//! `veach compare` and `veach diff`.
use super::render::bad_sample_warnings;
use super::{
    load_scene_with_inputs, replay_command, scene_file_only_warning, EstimatorArgs, HashMatch,
    Integrator, SceneHash,
};
use crate::film::output::{read_exr, write_exr, write_png, ExrLayer};
use crate::film::Film;
use crate::integrators::AuxRequest;
use crate::math::Rgb;
use crate::metrics::{compare, false_colour, rel_error_map, Metrics};
use crate::plot::{loglog, Series};
use crate::reference::Reference;
use crate::render::{render_into, RenderSettings};
use anyhow::{anyhow, bail, Context, Result};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

#[derive(clap::Args)]
pub struct CompareArgs {
    /// Scene file (.json): the one the reference was rendered from.
    scene: PathBuf,
    /// Reference EXR written by `veach reference` (or any EXR of the same resolution, with --any-reference).
    #[arg(long)]
    reference: PathBuf,
    /// Integrators to compare, comma separated.
    #[arg(long, value_enum, value_delimiter = ',', default_values = ["path", "bdpt"])]
    integrators: Vec<Integrator>,
    /// Equal time: each integrator renders for this many seconds.
    #[arg(long, conflicts_with = "spp")]
    time: Option<f64>,
    /// Equal samples: each integrator renders this many samples per pixel.
    #[arg(long)]
    spp: Option<u32>,
    /// Number of growing budgets measured (each twice the previous), ending at the full budget.
    #[arg(long, default_value_t = 5)]
    steps: u32,
    /// Output folder [default: compare-SCENE-NAME].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Accept a plain EXR as reference (no scene check; the resolution must match).
    #[arg(long)]
    any_reference: bool,
    #[command(flatten)]
    est: EstimatorArgs,
}

#[derive(clap::Args)]
pub struct DiffArgs {
    /// The image to measure.
    a: PathBuf,
    /// The reference image.
    b: PathBuf,
    /// Write a false-colour map of the per-pixel relative squared error (PNG).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Print the metrics as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(serde::Serialize, Clone)]
struct Step {
    time_s: f64,
    spp: u32,
    #[serde(flatten)]
    metrics: Metrics,
    efficiency: f64,
}

#[derive(serde::Serialize)]
struct IntegratorReport {
    integrator: String,
    steps: Vec<Step>,
    rays: u64,
    final_image: String,
    error_map: String,
    efficiency_ratio_to_path: Option<f64>,
}

fn efficiency(rel_mse: f64, time: f64) -> f64 {
    if rel_mse > 0.0 && time > 0.0 {
        1.0 / (rel_mse * time)
    } else {
        f64::INFINITY
    }
}

fn write_error_map(path: &Path, w: u32, h: u32, img: &[Rgb], reference: &[Rgb]) -> Result<()> {
    let map = rel_error_map(img, reference);
    write_png(path, w, h, &false_colour(&map, 1e-4, 10.0), 0.0)
}

pub fn run(a: CompareArgs) -> Result<i32> {
    let (time_budget, spp_budget) = match (a.time, a.spp) {
        (Some(t), None) if t.is_finite() && t > 0.0 => (Some(t), None),
        (Some(t), None) => bail!("--time must be a positive number of seconds, got {t}"),
        (None, Some(0)) => bail!("--spp must be at least 1"),
        (None, Some(n)) => (None, Some(n)),
        _ => bail!("give either --time SECONDS (equal time) or --spp N (equal samples)"),
    };
    if a.steps == 0 || a.steps > 20 {
        bail!("--steps must be between 1 and 20");
    }
    let t_load = Instant::now();
    let ref_img = read_exr(&a.reference)?;
    let reference: Vec<Rgb> = ref_img
        .layer("")
        .ok_or_else(|| anyhow!("{}: no R, G, B channels", a.reference.display()))?
        .to_vec();
    let (rw, rh) = (ref_img.width, ref_img.height);
    // the scene must be the reference's, and the resolution too
    let mut resolution = a.est.resolution;
    let mut reference_seed: Option<u64> = None;
    let mut stored_identity = None;
    if !a.any_reference {
        let r = Reference::load(&a.reference).with_context(|| {
            format!(
                "{} is not a veach reference (pass --any-reference to use a plain EXR)",
                a.reference.display()
            )
        })?;
        if resolution.is_none() {
            resolution = Some((rw, rh));
        }
        reference_seed = Some(r.identity.seed);
        stored_identity = Some(r.identity);
    }
    let (scene, inputs) = load_scene_with_inputs(&a.scene, resolution, &a.est.define)?;
    if let Some(id) = stored_identity {
        let hash = SceneHash::new(&a.scene, &a.est.define, &inputs)?;
        match hash.matches(&id.scene_hash) {
            HashMatch::Same => {}
            HashMatch::SceneFileOnly => {
                eprintln!("{}", scene_file_only_warning(&a.reference, &a.scene))
            }
            HashMatch::Different => bail!(
                "{} was rendered from another scene ({}, hash {}) than {} (hash {}{})",
                a.reference.display(),
                id.scene,
                id.scene_hash,
                a.scene.display(),
                hash.hash,
                if inputs.is_empty() {
                    String::new()
                } else {
                    format!(
                        ", over the scene file and the {} file(s) it names",
                        inputs.len()
                    )
                }
            ),
        }
    }
    let load_time = t_load.elapsed();
    let (w, h) = (scene.camera.width, scene.camera.height);
    if (w, h) != (rw, rh) {
        bail!(
            "{} is {rw}x{rh} but the render is {w}x{h}: use --resolution {rw}x{rh}",
            a.reference.display()
        );
    }
    let out_dir = a.out.clone().unwrap_or_else(|| {
        PathBuf::from(format!(
            "compare-{}",
            a.scene
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        ))
    });
    std::fs::create_dir_all(&out_dir)
        .with_context(|| format!("{}: cannot create the folder", out_dir.display()))?;
    // the renders must be independent of the reference: never reuse its random streams
    let seed = match (a.est.seed, reference_seed) {
        (Some(s), Some(rs)) if s == rs => {
            bail!("--seed {s} is the reference's own seed: the errors would be correlated")
        }
        (Some(s), _) => s,
        (None, Some(rs)) => rs.wrapping_add(0x9e37_79b9),
        (None, None) => scene.defaults.seed.wrapping_add(0x9e37_79b9),
    };
    let k = a.steps;
    let mut reports: Vec<IntegratorReport> = Vec::new();
    for integ in &a.integrators {
        let kind = integ.kind();
        let settings_i = a.est.settings(
            &scene,
            kind,
            AuxRequest::default(),
            super::DEFAULT_RENDER_SAMPLER,
        )?;
        // budgets: B / 2^(k-1), …, B/2, B
        let thresholds: Vec<f64> = (0..k).map(|i| 0.5f64.powi((k - 1 - i) as i32)).collect();
        let (spp, time_limit, pass_spp) = match (time_budget, spp_budget) {
            (Some(t), _) => (u32::MAX, Some(Duration::from_secs_f64(t)), None),
            (_, Some(n)) => {
                let first = ((n as f64 * thresholds[0]).round() as u32).max(1);
                (n, None, Some(first))
            }
            _ => unreachable!(),
        };
        let settings = RenderSettings {
            integrator: settings_i,
            spp,
            time_limit,
            seed,
            threads: a.est.threads,
            sample_start: 0,
            progress: !a.est.quiet,
            cancel: None,
            pass_spp,
            keep_partial_pass: true,
        };
        crate::render::check_memory(&scene, &settings.integrator, settings.threads)?;
        let mut film = Film::new(w, h);
        let mut steps: Vec<Step> = Vec::new();
        let mut next_step = 0usize;
        let (stats, _) = render_into(&scene, &settings, &mut film, |info, film| {
            let progress = match (time_budget, spp_budget) {
                (Some(t), _) => info.elapsed.as_secs_f64() / t,
                (_, Some(n)) => info.done as f64 / n as f64,
                _ => 1.0,
            };
            while next_step < thresholds.len() && progress + 1e-9 >= thresholds[next_step] {
                next_step += 1;
                let img = film.image();
                let m = compare(&img, &reference, None);
                let t = info.elapsed.as_secs_f64();
                // several thresholds crossed by one pass share one measurement
                if steps.last().is_none_or(|s: &Step| s.spp != info.done) {
                    steps.push(Step {
                        time_s: t,
                        spp: info.done,
                        metrics: m,
                        efficiency: efficiency(m.rel_mse, t),
                    });
                }
            }
            true
        })?;
        let replay = replay_command(
            &a.scene,
            &scene,
            &settings.integrator,
            settings.seed,
            &a.est.define,
        );
        for line in bad_sample_warnings(kind, &stats, Some(&replay)) {
            eprintln!("{line}");
        }
        // the last pass always counts as the final budget
        let img = film.image();
        let final_t = stats.wall.as_secs_f64();
        if steps
            .last()
            .is_none_or(|s| s.spp != stats.samples_per_pixel)
        {
            let m = compare(&img, &reference, None);
            steps.push(Step {
                time_s: final_t,
                spp: stats.samples_per_pixel,
                metrics: m,
                efficiency: efficiency(m.rel_mse, final_t),
            });
        }
        let name = kind.name();
        let exr = out_dir.join(format!("{name}.exr"));
        write_exr(
            &exr,
            w,
            h,
            &[ExrLayer {
                name: "",
                pixels: &img,
            }],
            &[("veach.integrator".into(), name.into())],
        )?;
        write_png(&exr.with_extension("png"), w, h, &img, 0.0)?;
        let map = out_dir.join(format!("error-{name}.png"));
        write_error_map(&map, w, h, &img, &reference)?;
        reports.push(IntegratorReport {
            integrator: name.into(),
            steps,
            rays: stats.rays,
            final_image: exr.file_name().unwrap().to_string_lossy().into_owned(),
            error_map: map.file_name().unwrap().to_string_lossy().into_owned(),
            efficiency_ratio_to_path: None,
        });
    }
    let path_eff = reports
        .iter()
        .find(|r| r.integrator == "path")
        .and_then(|r| r.steps.last())
        .map(|s| s.efficiency);
    for r in &mut reports {
        r.efficiency_ratio_to_path =
            path_eff.map(|p| r.steps.last().map_or(0.0, |s| s.efficiency) / p);
    }
    // report.json, report.csv
    let mode = if time_budget.is_some() {
        "equal-time"
    } else {
        "equal-spp"
    };
    let doc = serde_json::json!({
        "scene": a.scene.display().to_string(),
        "reference": a.reference.display().to_string(),
        "resolution": [w, h],
        "mode": mode,
        "budget": time_budget.map(|t| serde_json::json!({"seconds": t})).unwrap_or_else(|| serde_json::json!({"spp": spp_budget})),
        "scene_load_time_s": load_time.as_secs_f64(),
        "seed": seed,
        "metric": "relMSE = mean over pixels and channels of (a - b)^2 / (b + 0.01)^2; efficiency = 1 / (relMSE * render time)",
        "integrators": reports,
    });
    let json_path = out_dir.join("report.json");
    let text = serde_json::to_string_pretty(&doc)? + "\n";
    crate::film::output::write_atomically(&json_path, |tmp| {
        Ok(std::fs::write(tmp, text.as_bytes())?)
    })?;
    let mut csv = String::from("integrator,step,time_s,spp,mse,rel_mse,efficiency\n");
    for r in &reports {
        for (i, s) in r.steps.iter().enumerate() {
            csv += &format!(
                "{},{},{:.4},{},{:.6e},{:.6e},{:.6e}\n",
                r.integrator, i, s.time_s, s.spp, s.metrics.mse, s.metrics.rel_mse, s.efficiency
            );
        }
    }
    crate::film::output::write_atomically(&out_dir.join("report.csv"), |tmp| {
        Ok(std::fs::write(tmp, csv.as_bytes())?)
    })?;
    // convergence plot
    let series: Vec<Series> = reports
        .iter()
        .map(|r| Series {
            name: r.integrator.clone(),
            points: r
                .steps
                .iter()
                .map(|s| {
                    (
                        if time_budget.is_some() {
                            s.time_s
                        } else {
                            s.spp as f64
                        },
                        s.metrics.rel_mse,
                    )
                })
                .collect(),
        })
        .collect();
    let title = format!(
        "{} ({mode})",
        a.scene
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    );
    let x_label = if time_budget.is_some() {
        "render time (s)"
    } else {
        "samples per pixel"
    };
    loglog(
        &out_dir.join("convergence.svg"),
        &out_dir.join("convergence.png"),
        &title,
        x_label,
        "relative MSE",
        &series,
    )?;
    // table
    println!(
        "{:<8} {:>8} {:>9} {:>12} {:>12} {:>10}",
        "", "spp", "time (s)", "relMSE", "efficiency", "vs path"
    );
    for r in &reports {
        let s = r.steps.last().expect("at least one step");
        let ratio = r
            .efficiency_ratio_to_path
            .map_or("-".to_string(), |x| format!("{x:.2}x"));
        println!(
            "{:<8} {:>8} {:>9.2} {:>12.4e} {:>12.4e} {:>10}",
            r.integrator, s.spp, s.time_s, s.metrics.rel_mse, s.efficiency, ratio
        );
    }
    println!(
        "scene loaded in {:.2} s; wrote {}",
        load_time.as_secs_f64(),
        out_dir.display()
    );
    Ok(0)
}

pub fn run_diff(a: DiffArgs) -> Result<i32> {
    let ia = read_exr(&a.a)?;
    let ib = read_exr(&a.b)?;
    if (ia.width, ia.height) != (ib.width, ib.height) {
        bail!(
            "{} is {}x{} but {} is {}x{}",
            a.a.display(),
            ia.width,
            ia.height,
            a.b.display(),
            ib.width,
            ib.height
        );
    }
    let pa = ia
        .layer("")
        .ok_or_else(|| anyhow!("{}: no R, G, B channels", a.a.display()))?;
    let pb = ib
        .layer("")
        .ok_or_else(|| anyhow!("{}: no R, G, B channels", a.b.display()))?;
    let m = compare(pa, pb, None);
    if a.json {
        println!("{}", serde_json::to_string_pretty(&m)?);
    } else {
        println!(
            "MSE {:.6e}  relMSE {:.6e}  MAE {:.6e}  mean {:.6} vs {:.6}",
            m.mse, m.rel_mse, m.mae, m.mean_a, m.mean_b
        );
    }
    if let Some(o) = &a.output {
        super::check_output_folder(o)?;
        write_error_map(o, ia.width, ia.height, pa, pb)?;
    }
    Ok(0)
}
