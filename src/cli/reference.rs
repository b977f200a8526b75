//! `veach reference` and `veach merge`.
use super::render::bad_sample_warnings;
use super::{
    check_output_folder, default_output, install_interrupt_handler, load_scene_with_inputs,
    replay_command, scene_file_only_warning, EstimatorArgs, HashMatch, Integrator, SceneHash,
};
use crate::film::Film;
use crate::integrators::AuxRequest;
use crate::reference::{mean_relative_stderr, Reference, RenderIdentity, SampleRanges};
use crate::render::{default_pass_spp, render_into, RenderSettings};
use crate::sampling::SamplerKind;
use anyhow::{anyhow, bail, Context, Result};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

#[derive(clap::Args)]
pub struct ReferenceArgs {
    /// Scene file (.json).
    scene: PathBuf,
    /// Output reference EXR [default: SCENE-NAME-ref.exr in the working directory].
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Samples per pixel (the range 0..N).
    #[arg(long, conflicts_with_all = ["time", "sample_range"])]
    spp: Option<u32>,
    /// Render for this many seconds (whole passes), from sample 0.
    #[arg(long, conflicts_with = "sample_range")]
    time: Option<f64>,
    /// Render only the sample indices A..B (for splitting one reference into independent jobs).
    #[arg(long, value_name = "A..B")]
    sample_range: Option<String>,
    /// Checkpoint file: written periodically and on Ctrl-C / SIGTERM; if it exists, the render resumes from it.
    #[arg(long)]
    checkpoint: Option<PathBuf>,
    /// Seconds between periodic checkpoints.
    #[arg(long, default_value_t = 300.0)]
    checkpoint_interval: f64,
    /// Light-transport algorithm [default: bdpt].
    #[arg(long, value_enum, default_value = "bdpt")]
    integrator: Integrator,
    #[command(flatten)]
    est: EstimatorArgs,
    /// Add or update this reference's entry in a JSON manifest (e.g. references/manifest.json).
    #[arg(long)]
    manifest: Option<PathBuf>,
}

#[derive(clap::Args)]
pub struct MergeArgs {
    /// Reference parts of disjoint sample ranges of the same scene and settings.
    #[arg(required = true, num_args = 2..)]
    parts: Vec<PathBuf>,
    /// The merged reference.
    #[arg(short, long)]
    output: PathBuf,
}

pub fn run(a: ReferenceArgs) -> Result<i32> {
    let (scene, inputs) = load_scene_with_inputs(&a.scene, a.est.resolution, &a.est.define)?;
    let hash = SceneHash::new(&a.scene, &a.est.define, &inputs)?;
    let kind = a.integrator.kind();
    let integrator = a.est.settings(
        &scene,
        kind,
        AuxRequest::default(),
        SamplerKind::Independent,
    )?;
    let seed = a.est.seed(&scene);
    let (w, h) = (scene.camera.width, scene.camera.height);
    let (range_start, range_end, time_limit) = match (&a.sample_range, a.spp, a.time) {
        (Some(r), _, _) => {
            let r = SampleRanges::parse(r)?;
            if r.0.len() != 1 {
                bail!("--sample-range takes one range A..B");
            }
            (r.0[0].0, r.0[0].1, None)
        }
        (None, Some(0), _) => bail!("--spp must be at least 1"),
        (None, Some(n), _) => (0, n as u64, None),
        (None, None, Some(t)) if t.is_finite() && t > 0.0 => (0, u32::MAX as u64, Some(t)),
        (None, None, Some(t)) => bail!("--time must be a positive number of seconds, got {t}"),
        (None, None, None) => bail!("give --spp N, --time SECONDS or --sample-range A..B"),
    };
    if range_end - range_start > u32::MAX as u64 {
        bail!("a sample range holds at most {} samples", u32::MAX);
    }
    let mut identity = RenderIdentity {
        scene: a.scene.display().to_string(),
        scene_hash: hash.hash.clone(),
        scene_file_hash: Some(hash.legacy.clone()),
        resolution: (w, h),
        integrator: kind.name().into(),
        mis: integrator.mis.name().into(),
        max_depth: integrator.max_depth,
        rr_depth: integrator.rr_depth,
        seed,
        sampler: integrator.sampler.name().into(),
    };
    let out = a
        .output
        .clone()
        .unwrap_or_else(|| default_output(&a.scene, "-ref"));
    check_output_folder(&out)?;
    let npix = w as u64 * h as u64;
    let mut pass_spp = default_pass_spp(
        npix,
        (range_end - range_start).min(u32::MAX as u64) as u32,
        time_limit.is_some(),
    );
    crate::render::check_memory(&scene, &integrator, a.est.threads)?;
    // resume?
    let mut film = Film::new(w, h);
    let mut next = range_start;
    let mut time_before = 0.0f64;
    if let Some(cp) = &a.checkpoint {
        if cp.exists() {
            let r = Reference::load(cp)
                .with_context(|| format!("{}: cannot resume from this checkpoint", cp.display()))?;
            // a checkpoint written before the scene's meshes and textures were hashed: resumed, with a warning
            let scene_file_only = hash.matches(&r.identity.scene_hash) == HashMatch::SceneFileOnly;
            if scene_file_only {
                eprintln!("{}", scene_file_only_warning(cp, &a.scene));
                // the finished reference can vouch for no more than the samples it continues
                identity.scene_hash = r.identity.scene_hash.clone();
                identity.scene_file_hash = Some(r.identity.scene_hash.clone());
            }
            let differ: Vec<String> = r
                .identity
                .differences(&identity)
                .into_iter()
                .map(|(what, x, y)| format!("{what} ({x} vs {y})"))
                .collect();
            if !differ.is_empty() {
                bail!(
                    "{}: the checkpoint belongs to another render: it differs in {}; remove it or pick another --checkpoint",
                    cp.display(),
                    differ.join(", ")
                );
            }
            let stored_next: u64 = r
                .extra
                .iter()
                .find(|(k, _)| k == "veach.next_sample")
                .and_then(|(_, v)| v.parse().ok())
                .ok_or_else(|| anyhow!("{}: checkpoint lacks veach.next_sample", cp.display()))?;
            let stored_end: u64 = r
                .extra
                .iter()
                .find(|(k, _)| k == "veach.target_end")
                .and_then(|(_, v)| v.parse().ok())
                .unwrap_or(0);
            if r.ranges != SampleRanges::single(range_start, stored_next) || stored_end != range_end
            {
                bail!(
                    "{}: the checkpoint holds samples {} of a render aiming at {range_start}..{stored_end}, not {range_start}..{range_end}",
                    cp.display(),
                    r.ranges
                );
            }
            film = r.film;
            next = stored_next;
            pass_spp = r.pass_spp;
            time_before = r.render_time;
            eprintln!(
                "resuming from {} at sample {next} ({:.1} s rendered before)",
                cp.display(),
                time_before
            );
        }
    }
    let remaining_time = time_limit.map(|t| Duration::from_secs_f64((t - time_before).max(0.0)));
    let settings = RenderSettings {
        integrator,
        spp: (range_end - next) as u32,
        time_limit: remaining_time,
        seed,
        threads: a.est.threads,
        sample_start: next,
        progress: !a.est.quiet,
        cancel: Some(install_interrupt_handler()),
        pass_spp: Some(pass_spp),
        keep_partial_pass: false,
    };
    let make_ref = |film: &Film, next: u64, time: f64, done: bool| Reference {
        film: film.clone(),
        identity: identity.clone(),
        ranges: SampleRanges::single(range_start, next),
        render_time: time,
        pass_spp,
        extra: if done {
            vec![]
        } else {
            vec![
                ("veach.next_sample".into(), next.to_string()),
                ("veach.target_end".into(), range_end.to_string()),
            ]
        },
    };
    let t0 = Instant::now();
    let mut last_checkpoint = Instant::now();
    let mut last_next = next;
    let mut checkpoint_error: Option<anyhow::Error> = None;
    let interval = Duration::from_secs_f64(a.checkpoint_interval.max(1.0));
    let (stats, _) = render_into(&scene, &settings, &mut film, |info, film| {
        last_next = info.next_sample;
        if let Some(cp) = &a.checkpoint {
            if last_checkpoint.elapsed() >= interval {
                let r = make_ref(
                    film,
                    info.next_sample,
                    time_before + t0.elapsed().as_secs_f64(),
                    false,
                );
                if let Err(e) = r.save(cp) {
                    checkpoint_error = Some(e);
                    return false;
                }
                last_checkpoint = Instant::now();
            }
        }
        true
    })?;
    if let Some(e) = checkpoint_error {
        return Err(e.context("cannot write the checkpoint"));
    }
    let time = time_before + t0.elapsed().as_secs_f64();
    let finished = !stats.interrupted && (last_next == range_end || time_limit.is_some());
    let replay = replay_command(&a.scene, &scene, &settings.integrator, seed, &a.est.define);
    if !finished {
        for line in bad_sample_warnings(kind, &stats, Some(&replay)) {
            eprintln!("{line}");
        }
        match &a.checkpoint {
            Some(cp) => {
                make_ref(&film, last_next, time, false).save(cp)?;
                eprintln!(
                    "interrupted at sample {last_next} of {range_start}..{range_end}: checkpoint written to {}; run the same command again to resume",
                    cp.display()
                );
            }
            None => eprintln!("interrupted: no --checkpoint given, nothing saved"),
        }
        return Ok(130);
    }
    let r = make_ref(&film, last_next, time, true);
    r.save(&out)?;
    if let Some(cp) = &a.checkpoint {
        let _ = std::fs::remove_file(cp);
    }
    let img = film.image();
    let rel = mean_relative_stderr(&img, &film.variance_of_mean());
    eprintln!(
        "{}: samples {} ({} spp) in {:.1} s, {} batches, mean relative standard error {:.4}; wrote {}",
        kind.name(),
        r.ranges,
        r.ranges.total(),
        time,
        film.batches,
        rel,
        out.display()
    );
    for line in bad_sample_warnings(kind, &stats, Some(&replay)) {
        eprintln!("{line}");
    }
    if let Some(m) = &a.manifest {
        update_manifest(m, &a.scene, &out, &r, rel)?;
    }
    Ok(0)
}

fn update_manifest(
    manifest: &Path,
    scene: &Path,
    out: &Path,
    r: &Reference,
    rel: f64,
) -> Result<()> {
    let mut doc: serde_json::Value = if manifest.exists() {
        let t =
            std::fs::read_to_string(manifest).with_context(|| manifest.display().to_string())?;
        serde_json::from_str(&t)
            .with_context(|| format!("{}: not valid JSON", manifest.display()))?
    } else {
        serde_json::json!({ "references": [] })
    };
    let list = doc
        .get_mut("references")
        .and_then(|v| v.as_array_mut())
        .ok_or_else(|| {
            anyhow!(
                "{}: expected an object with a \"references\" array",
                manifest.display()
            )
        })?;
    let file = out
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    list.retain(|e| e.get("file").and_then(|f| f.as_str()) != Some(file.as_str()));
    list.push(serde_json::json!({
        "file": file,
        "scene": scene.display().to_string(),
        "scene_hash": r.identity.scene_hash,
        "resolution": [r.identity.resolution.0, r.identity.resolution.1],
        "integrator": r.identity.integrator,
        "mis": r.identity.mis,
        "max_depth": r.identity.max_depth,
        "spp": r.ranges.total(),
        "seed": r.identity.seed,
        "veach_version": env!("CARGO_PKG_VERSION"),
        "wall_time_s": (r.render_time * 10.0).round() / 10.0,
        "mean_relative_standard_error": (rel * 1e6).round() / 1e6,
    }));
    list.sort_by(|a, b| a["file"].as_str().cmp(&b["file"].as_str()));
    let text = serde_json::to_string_pretty(&doc)? + "\n";
    crate::film::output::write_atomically(manifest, |tmp| Ok(std::fs::write(tmp, text.as_bytes())?))
}

pub fn run_merge(a: MergeArgs) -> Result<i32> {
    check_output_folder(&a.output)?;
    let mut parts = Vec::new();
    for p in &a.parts {
        let r = Reference::load(p)?;
        if r.extra.iter().any(|(k, _)| k == "veach.next_sample") {
            bail!("{}: this is an unfinished checkpoint; finish it (run its reference command again) before merging", p.display());
        }
        parts.push((p.clone(), r));
    }
    let merged = Reference::merge(&parts)?;
    // parts written before meshes and textures were hashed name the scene by its file alone: merged under that
    let file_only: Vec<String> = parts
        .iter()
        .filter(|(_, r)| r.identity.scene_hash == merged.identity.scene_hash)
        .map(|(p, _)| p.display().to_string())
        .collect();
    if file_only.len() < parts.len() {
        eprintln!(
            "warning: {} written before veach hashed the meshes and textures of a scene: merged under the scene \
             file's hash; the files the scene names are not known to be the same in every part",
            file_only.join(", ") + if file_only.len() == 1 { " was" } else { " were" }
        );
    }
    merged.save(&a.output)?;
    let rel = mean_relative_stderr(&merged.film.image(), &merged.film.variance_of_mean());
    eprintln!(
        "merged {} parts: samples {} ({} spp), {} batches, mean relative standard error {:.4}; wrote {}",
        parts.len(),
        merged.ranges,
        merged.ranges.total(),
        merged.film.batches,
        rel,
        a.output.display()
    );
    Ok(0)
}
