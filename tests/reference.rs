//! Reference renders end to end: merging sample ranges, checkpoint / resume after SIGINT and SIGTERM, the
//! partial image of an interrupted `veach render`, the metrics of `veach diff`, the files and refusals of
//! `veach compare` (and BDPT beating path tracing on a point-light caustic), and the batch-means error bars
//! against the spread of independent renders.
//!
//! The tests take a lock so they run one at a time: several of them send signals or measure equal-time
//! efficiency, which other renders running beside them would disturb (each render uses every core anyway).
mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};
use veach::film::output::{read_exr, write_exr, ExrImage, ExrLayer};
use veach::film::Film;
use veach::integrators::IntegratorKind;
use veach::math::Rgb;
use veach::reference::{Reference, RenderIdentity, SampleRanges};
use veach::render::render_into;
use veach::scene::Scene;

static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// One f32 ulp, relative.
const F32_EPS: f64 = f32::EPSILON as f64;

// ---------------------------------------------------------------------------------------------------------
// helpers

fn scene_file(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name)
}

fn s(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

fn veach(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_veach"));
    c.args(args).stdin(Stdio::null());
    c
}

fn run(args: &[&str]) -> Output {
    veach(args).output().expect("cannot run veach")
}

fn stderr_of(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn run_ok(args: &[&str]) -> Output {
    let o = run(args);
    assert!(
        o.status.success(),
        "veach {} failed ({}):\n{}",
        args.join(" "),
        o.status,
        stderr_of(&o)
    );
    o
}

/// Runs a command that must be refused: exit code 1 and an error naming every string in `must_name`.
fn run_refused(args: &[&str], must_name: &[&str]) -> String {
    let o = run(args);
    let err = stderr_of(&o);
    assert_eq!(
        o.status.code(),
        Some(1),
        "veach {} should have been refused with exit code 1 ({}):\n{err}",
        args.join(" "),
        o.status
    );
    assert!(err.contains("error:"), "no error message:\n{err}");
    for n in must_name {
        assert!(
            err.contains(n),
            "veach {}: the error does not name {n}:\n{err}",
            args.join(" ")
        );
    }
    err
}

fn exr(path: &Path) -> ExrImage {
    read_exr(path).unwrap_or_else(|e| panic!("{e:#}"))
}

fn layer<'a>(img: &'a ExrImage, name: &str) -> &'a [Rgb] {
    img.layer(name)
        .unwrap_or_else(|| panic!("no layer '{name}'"))
}

fn meta<'a>(img: &'a ExrImage, key: &str) -> &'a str {
    img.meta(key)
        .unwrap_or_else(|| panic!("no attribute {key}: {:?}", img.metadata))
}

/// Largest relative difference |a − b| / max(|a|, |b|) over all values (0 where both are 0).
fn max_rel_diff<T: Copy + Into<[f64; 3]>>(a: &[T], b: &[T]) -> (f64, usize) {
    assert_eq!(a.len(), b.len());
    let mut worst = (0.0f64, 0usize);
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        let (x, y): ([f64; 3], [f64; 3]) = ((*x).into(), (*y).into());
        for c in 0..3 {
            let den = x[c].abs().max(y[c].abs());
            let r = if den > 0.0 {
                (x[c] - y[c]).abs() / den
            } else {
                0.0
            };
            if r > worst.0 {
                worst = (r, i);
            }
        }
    }
    worst
}

#[derive(Clone, Copy)]
struct V([f64; 3]);
impl From<V> for [f64; 3] {
    fn from(v: V) -> [f64; 3] {
        v.0
    }
}
fn f64s(v: &[Rgb]) -> Vec<V> {
    v.iter()
        .map(|p| V([p.x as f64, p.y as f64, p.z as f64]))
        .collect()
}
fn d64s(v: &[glam::DVec3]) -> Vec<V> {
    v.iter().map(|p| V(p.to_array())).collect()
}

/// Clock ticks per second of /proc/PID/stat.
fn clock_ticks() -> f64 {
    Command::new("getconf")
        .arg("CLK_TCK")
        .output()
        .ok()
        .and_then(|o| String::from_utf8_lossy(&o.stdout).trim().parse().ok())
        .unwrap_or(100.0)
}

/// CPU seconds (user + system) used so far by a running process: progress that does not depend on how busy
/// the machine is.
fn cpu_seconds(pid: u32) -> f64 {
    let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
        return 0.0;
    };
    let Some(close) = stat.rfind(')') else {
        return 0.0;
    };
    let f: Vec<&str> = stat[close + 1..].split_whitespace().collect();
    // after "pid (comm)": state is field 3, utime field 14, stime field 15
    let t = |i: usize| {
        f.get(i - 3)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    (t(14) + t(15)) / clock_ticks()
}

/// Polls until `cond` holds; panics (after killing the child) if the child exits first or after 120 s.
fn wait_until(child: &mut Child, what: &str, mut cond: impl FnMut(&Child) -> bool) {
    let t0 = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("try_wait") {
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                use std::io::Read;
                let _ = e.read_to_string(&mut err);
            }
            panic!("veach exited ({status}) before {what}: make the render longer\n{err}");
        }
        if cond(child) {
            return;
        }
        if t0.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("timed out waiting for {what}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Sends a signal with the `kill` command.
fn signal(child: &Child, sig: &str) {
    let st = Command::new("kill")
        .args(["-s", sig, &child.id().to_string()])
        .status()
        .expect("cannot run kill");
    assert!(st.success(), "kill -s {sig} failed");
}

/// A copy of `scenes/point-caustic.json` with another floor colour: another scene for the refusals.
fn other_scene(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(scene_file("point-caustic.json")).unwrap();
    let mut doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    doc["materials"]["floor"]["albedo"] = serde_json::json!([0.5, 0.7, 0.7]);
    let p = dir.join("other-scene.json");
    std::fs::write(&p, serde_json::to_string_pretty(&doc).unwrap()).unwrap();
    p
}

fn render_range(
    scene: &Scene,
    kind: IntegratorKind,
    start: u64,
    spp: u32,
    pass: u32,
    seed: u64,
) -> Film {
    let mut st = common::settings(kind, spp, 6, seed);
    st.sample_start = start;
    st.pass_spp = Some(pass);
    let mut film = Film::new(scene.camera.width, scene.camera.height);
    render_into(scene, &st, &mut film, |_, _| true).expect("render");
    film
}

/// Two films hold the same samples: equal counts and batches, accumulators equal within `tol` (relative),
/// images within `tol` plus f32 rounding, and error bars within what those differences allow.
fn assert_same_film(a: &Film, b: &Film, tol: f64, what: &str) {
    assert_eq!(a.count, b.count, "{what}: sample counts");
    assert_eq!(a.light_paths, b.light_paths, "{what}: light paths");
    assert_eq!(a.batches, b.batches, "{what}: batches");
    assert_eq!(a.batch_samples, b.batch_samples, "{what}: batch samples");
    for (name, x, y) in [
        ("sum", &a.sum, &b.sum),
        ("splat", &a.splat, &b.splat),
        ("batch_sq", &a.batch_sq, &b.batch_sq),
    ] {
        let (r, i) = max_rel_diff(&d64s(x), &d64s(y));
        assert!(
            r <= tol,
            "{what}: {name} differs by {r:.3e} (relative) at pixel {i}: {} vs {}",
            x[i],
            y[i]
        );
    }
    let (r, i) = max_rel_diff(&f64s(&a.image()), &f64s(&b.image()));
    assert!(
        r <= tol + 2.0 * F32_EPS,
        "{what}: image differs by {r:.3e} at pixel {i}"
    );
    // v = (q − m² N) / ((P − 1) N): a change δm of the (f32) mean and δq of q move v by (2 m δm N + δq) / ((P − 1) N)
    let (va, vb) = (a.variance_of_mean(), b.variance_of_mean());
    let (img, p, n) = (a.image(), (a.batches - 1) as f64, a.batch_samples as f64);
    for i in 0..va.len() {
        for c in 0..3 {
            let m = img[i][c] as f64;
            let q = a.batch_sq[i][c];
            let allowed = (2.0 * m * m * (tol + 2.0 * F32_EPS) * n + tol * q) / (p * n)
                + 4.0 * F32_EPS * va[i][c].abs() as f64
                + 1e-30;
            let d = (va[i][c] as f64 - vb[i][c] as f64).abs();
            assert!(
                d <= allowed,
                "{what}: variance of pixel {i} differs by {d:.3e} (allowed {allowed:.3e}): {} vs {}",
                va[i][c],
                vb[i][c]
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------------------
// 1. merging disjoint sample ranges

#[test]
fn merged_halves_equal_the_whole_render_in_the_library() {
    let _g = serial();
    let scene = common::scenes::small_cornell(24, true, true);
    let dir = tempfile::tempdir().unwrap();
    // path: the same passes summed in another order (f64); bdpt: the splats of a pass are summed per thread in
    // f32 and the rows a thread renders vary, so within a few dozen f32 roundings of each pixel's splats
    for (kind, tol) in [(IntegratorKind::Path, 1e-13), (IntegratorKind::Bdpt, 1e-5)] {
        let whole = render_range(&scene, kind, 0, 32, 4, 5);
        let a = render_range(&scene, kind, 0, 16, 4, 5);
        let b = render_range(&scene, kind, 16, 16, 4, 5);
        assert_eq!(whole.batches, 8);
        let mut m = a.clone();
        m.merge(&b);
        assert_same_film(&m, &whole, tol, &format!("{kind:?} Film::merge"));

        // through reference files: saved, loaded, merged
        let identity = RenderIdentity {
            scene: "small-cornell".into(),
            scene_hash: "0123456789abcdef".into(),
            scene_file_hash: None,
            resolution: (24, 24),
            integrator: kind.name().into(),
            mis: "balance".into(),
            max_depth: 6,
            rr_depth: 1000,
            seed: 5,
            sampler: "independent".into(),
        };
        let part = |film: Film, a: u64, b: u64| Reference {
            film,
            identity: identity.clone(),
            ranges: SampleRanges::single(a, b),
            render_time: 1.0,
            pass_spp: 4,
            extra: vec![],
        };
        let (pa, pb) = (dir.path().join("a.exr"), dir.path().join("b.exr"));
        part(a.clone(), 0, 16).save(&pa).unwrap();
        part(b, 16, 32).save(&pb).unwrap();
        let (la, lb) = (Reference::load(&pa).unwrap(), Reference::load(&pb).unwrap());
        // the accumulators survive the file (hi + lo f32 pairs: ~48 bits)
        assert_same_film(&la.film, &a, 1e-13, &format!("{kind:?} saved and loaded"));
        let merged =
            Reference::merge(&[(pa.clone(), la.clone()), (pb.clone(), lb.clone())]).expect("merge");
        assert_eq!(merged.ranges, SampleRanges::single(0, 32));
        assert_eq!(merged.render_time, 2.0);
        assert_same_film(
            &merged.film,
            &whole,
            tol,
            &format!("{kind:?} Reference::merge"),
        );
        // in either order
        let merged_ba =
            Reference::merge(&[(pb.clone(), lb.clone()), (pa.clone(), la.clone())]).expect("merge");
        assert_same_film(
            &merged_ba.film,
            &whole,
            tol,
            &format!("{kind:?} Reference::merge b, a"),
        );
        // the library refuses the same samples twice and a part of another seed
        let e = Reference::merge(&[(pa.clone(), la.clone()), (pb.clone(), la.clone())])
            .expect_err("overlapping parts merged");
        assert!(e.to_string().contains("overlap"), "{e}");
        let mut other = lb.clone();
        other.identity.seed = 6;
        let e = Reference::merge(&[(pa.clone(), la.clone()), (pb.clone(), other)])
            .expect_err("parts of another seed merged");
        assert!(e.to_string().contains("seed"), "{e}");
    }
}

/// `veach reference --sample-range 0..16` and `16..32`, merged, against `--spp 32`.
fn cli_merge_matches_whole(dir: &Path, integrator: &str, tol: f64) -> (PathBuf, PathBuf) {
    let sc = scene_file("point-caustic.json");
    let common = [
        s(&sc),
        "--resolution",
        "32x24",
        "--integrator",
        integrator,
        "-q",
    ];
    let p = |n: &str| dir.join(format!("{integrator}-{n}.exr"));
    let (a, b, whole, merged) = (p("a"), p("b"), p("whole"), p("merged"));
    for (range, out) in [("0..16", &a), ("16..32", &b)] {
        let mut args = vec!["reference"];
        args.extend(common);
        args.extend(["--sample-range", range, "-o", s(out)]);
        run_ok(&args);
    }
    let mut args = vec!["reference"];
    args.extend(common);
    args.extend(["--spp", "32", "-o", s(&whole)]);
    run_ok(&args);
    run_ok(&["merge", s(&a), s(&b), "-o", s(&merged)]);
    let (m, w) = (exr(&merged), exr(&whole));
    assert_eq!(meta(&m, "veach.sample_range"), "0..32");
    assert_eq!(meta(&m, "veach.spp"), "32");
    assert_eq!(meta(&m, "veach.integrator"), integrator);
    assert_eq!(meta(&m, "veach.light_paths"), meta(&w, "veach.light_paths"));
    assert_eq!(layer(&m, "acc.count"), layer(&w, "acc.count"));
    let (r, i) = max_rel_diff(&f64s(layer(&m, "")), &f64s(layer(&w, "")));
    assert!(
        r <= tol,
        "{integrator}: merged halves differ from the whole render by {r:.3e} (relative) at pixel {i}: {} vs {}",
        layer(&m, "")[i],
        layer(&w, "")[i]
    );
    // the merged error bars come from both parts' batches
    let batches = |f: &Path| meta(&exr(f), "veach.batches").parse::<u32>().unwrap();
    assert_eq!(batches(&merged), batches(&a) + batches(&b));
    (a, b)
}

#[test]
fn cli_merge_equals_whole_and_refuses_parts_of_other_renders() {
    let _g = serial();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 16 passes of 1 spp per half, 16 of 2 in the whole: the f32 pass sums round differently (a few ulps)
    let (a, b) = cli_merge_matches_whole(d, "path", 1e-6);

    let sc = scene_file("point-caustic.json");
    let other = other_scene(d);
    let part = |name: &str, scene: &Path, range: &str, res: &str, integrator: &str| {
        let out = d.join(name);
        run_ok(&[
            "reference",
            s(scene),
            "--sample-range",
            range,
            "--resolution",
            res,
            "--integrator",
            integrator,
            "-q",
            "-o",
            s(&out),
        ]);
        out
    };
    let overlap = part("overlap.exr", &sc, "8..24", "32x24", "path");
    let scene2 = part("other-scene.exr", &other, "16..32", "32x24", "path");
    let res2 = part("other-res.exr", &sc, "16..32", "16x12", "path");
    let bdpt = part("other-integrator.exr", &sc, "16..32", "32x24", "bdpt");
    let out = d.join("never.exr");
    for (bad, why) in [
        (&overlap, "overlap"),
        (&scene2, "scene"),
        (&res2, "resolution"),
        (&bdpt, "integrator"),
    ] {
        let err = run_refused(
            &["merge", s(&a), s(bad), "-o", s(&out)],
            &[s(&a), s(bad), why],
        );
        assert!(
            !out.exists(),
            "merge wrote {} although it failed: {err}",
            out.display()
        );
        // and the same with the odd part first, after a good pair
        run_refused(
            &["merge", s(bad), s(&a), s(&b), "-o", s(&out)],
            &[s(bad), s(&a), why],
        );
        assert!(!out.exists());
    }
    // a part given twice is an overlap too
    run_refused(&["merge", s(&a), s(&b), s(&a), "-o", s(&out)], &["overlap"]);
    assert!(!out.exists());
}

#[test]
fn cli_merge_of_bdpt_halves_equals_whole_within_float_rounding() {
    let _g = serial();
    let dir = tempfile::tempdir().unwrap();
    // as for path, plus the per-thread f32 splat sums (tens of additions per pixel and pass)
    cli_merge_matches_whole(dir.path(), "bdpt", 1e-5);
}

// ---------------------------------------------------------------------------------------------------------
// 2. checkpoint, interruption, resume

fn next_sample(cp: &Path) -> u64 {
    meta(&exr(cp), "veach.next_sample").parse().unwrap()
}

#[test]
fn killed_and_resumed_reference_equals_the_uninterrupted_one() {
    let _g = serial();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = scene_file("point-caustic.json");
    // 12288 spp of 768 pixels: 16 passes of 768 spp, ~5 s of CPU time
    const SPP: u64 = 12288;
    let spp = SPP.to_string();
    let (out, cp, full) = (d.join("ref.exr"), d.join("cp.exr"), d.join("full.exr"));
    let base = [
        "reference",
        s(&sc),
        "--resolution",
        "32x24",
        "--integrator",
        "path",
        "-q",
    ];
    let with = |extra: &[&str]| -> Vec<String> {
        base.iter()
            .chain(extra)
            .map(|a| a.to_string())
            .collect::<Vec<_>>()
    };
    let resumable = with(&[
        "--spp",
        &spp,
        "-o",
        s(&out),
        "--checkpoint",
        s(&cp),
        "--checkpoint-interval",
        "1",
    ]);
    let spawn = |args: &[String]| {
        Command::new(env!("CARGO_BIN_EXE_veach"))
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("cannot start veach")
    };

    // first run: SIGINT once the periodic checkpoint shows progress
    let mut child = spawn(&resumable);
    wait_until(&mut child, "the first checkpoint", |_| cp.exists());
    signal(&child, "INT");
    let o = child.wait_with_output().unwrap();
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(130), "SIGINT: {}\n{err}", o.status);
    assert!(err.contains("checkpoint written to"), "{err}");
    assert!(cp.exists() && !out.exists());
    let c = exr(&cp);
    let n1 = next_sample(&cp);
    let pass: u64 = meta(&c, "veach.pass_spp").parse().unwrap();
    assert!(
        n1 > 0 && n1 < SPP && n1.is_multiple_of(pass),
        "the checkpoint stops at sample {n1} (passes of {pass})"
    );
    assert_eq!(meta(&c, "veach.sample_range"), format!("0..{n1}"));
    assert_eq!(meta(&c, "veach.target_end"), spp);
    assert_eq!(layer(&c, "acc.count")[0].x as u64, n1);

    // a checkpoint is not a finished part: merge refuses it
    run_refused(
        &["merge", s(&cp), s(&cp), "-o", s(&d.join("m.exr"))],
        &[s(&cp), "unfinished checkpoint"],
    );
    // another render's command refuses the checkpoint and leaves it alone
    let cp_bytes = std::fs::read(&cp).unwrap();
    for (extra, why) in [
        (&["--spp", &spp, "--seed", "7"][..], "seed (0 vs 7)"),
        (
            &["--spp", &spp, "--max-depth", "3"][..],
            "max_depth (10 vs 3)",
        ),
        (&["--spp", "24576"][..], "not 0..24576"),
        (&["--sample-range", "0..8192"][..], "not 0..8192"),
    ] {
        let mut args: Vec<&str> = base.to_vec();
        args.extend(extra);
        args.extend(["-o", s(&out), "--checkpoint", s(&cp)]);
        run_refused(&args, &[s(&cp), why]);
        assert_eq!(
            std::fs::read(&cp).unwrap(),
            cp_bytes,
            "a refused run changed the checkpoint"
        );
        assert!(!out.exists());
    }
    for (flag, value, why) in [
        ("--integrator", "bdpt", "integrator (path vs bdpt)"),
        ("--resolution", "16x12", "resolution (32x24 vs 16x12)"),
    ] {
        let mut args: Vec<String> = resumable.clone();
        let i = args.iter().position(|a| a == flag).unwrap();
        args[i + 1] = value.into();
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        run_refused(&args, &[s(&cp), why]);
        assert_eq!(std::fs::read(&cp).unwrap(), cp_bytes);
        assert!(!out.exists());
    }

    // second run: resumes, then SIGTERM
    let mut child = spawn(&resumable);
    let pid = child.id();
    wait_until(&mut child, "the resumed render to get going", |_| {
        cpu_seconds(pid) >= 0.3
    });
    signal(&child, "TERM");
    let o = child.wait_with_output().unwrap();
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(130), "SIGTERM: {}\n{err}", o.status);
    assert!(
        err.contains(&format!("resuming from {} at sample {n1}", cp.display())),
        "{err}"
    );
    assert!(cp.exists() && !out.exists());
    let n2 = next_sample(&cp);
    assert!(
        n2 >= n1 && n2 < SPP,
        "second checkpoint at {n2}, first at {n1}"
    );

    // third run: finishes; the scene is the same file spelled another way (as when a checkpoint moves to
    // another machine or folder): it is the scene's content that must match
    let respelled =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/../scenes/point-caustic.json");
    let mut args: Vec<&str> = resumable.iter().map(String::as_str).collect();
    args[1] = s(&respelled);
    let err = stderr_of(&run_ok(&args));
    assert!(err.contains(&format!("at sample {n2}")), "{err}");
    assert!(!cp.exists(), "the checkpoint outlived the finished render");

    // the same command without interruptions
    let mut args: Vec<&str> = base.to_vec();
    args.extend(["--spp", &spp, "-o", s(&full)]);
    run_ok(&args);

    let (r, f) = (exr(&out), exr(&full));
    for key in [
        "veach.sample_range",
        "veach.spp",
        "veach.batches",
        "veach.batch_samples",
        "veach.pass_spp",
        "veach.light_paths",
    ] {
        assert_eq!(meta(&r, key), meta(&f, key), "{key}");
    }
    assert!(r.meta("veach.next_sample").is_none());
    // path tracing: every pass is the same computation, so the image is bit for bit the same
    for name in ["", "acc.sum.hi", "acc.sum.lo", "acc.count"] {
        let (a, b) = (layer(&r, name), layer(&f, name));
        let same = a
            .iter()
            .zip(b)
            .all(|(x, y)| x.to_array().map(f32::to_bits) == y.to_array().map(f32::to_bits));
        assert!(
            same,
            "layer '{name}' of the resumed render differs from the uninterrupted one"
        );
    }
    // the squares of the batch means went through the checkpoint's hi + lo pairs (~48 bits)
    let (rv, i) = max_rel_diff(&f64s(layer(&r, "variance")), &f64s(layer(&f, "variance")));
    assert!(rv <= 1e-6, "the variance differs by {rv:.3e} at pixel {i}");
}

// ---------------------------------------------------------------------------------------------------------
// 6. an interrupted `veach render` writes what it has

/// A diffuse floor under a point light seen from above: direct light only, so every pixel is known to a
/// fraction of a percent after a few hundred samples.
const LIT_FLOOR: &str = r#"{
 "camera": {"position": [0, 3, 0], "look_at": [0, 0, 0], "up": [0, 0, -1], "fov": 50, "resolution": [64, 48]},
 "render": {"integrator": "path", "spp": 16, "max_depth": 4, "seed": 0},
 "materials": {"floor": {"type": "diffuse", "albedo": [0.8, 0.6, 0.4]}},
 "shapes": [{"type": "quad", "name": "floor", "corner": [-20, 0, 20], "edge_u": [40, 0, 0],
             "edge_v": [0, 0, -40], "material": "floor"}],
 "lights": [{"type": "point", "position": [0.5, 1.5, 0.3], "intensity": [4, 4, 4]}]
}"#;

fn spp_range(img: &ExrImage) -> (u32, u32) {
    let v = meta(img, "veach.spp");
    match v.split_once('-') {
        Some((a, b)) => (a.parse().unwrap(), b.parse().unwrap()),
        None => (v.parse().unwrap(), v.parse().unwrap()),
    }
}

#[test]
fn interrupted_render_writes_the_partial_image_normalized_by_its_samples() {
    let _g = serial();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = d.join("lit-floor.json");
    std::fs::write(&sc, LIT_FLOOR).unwrap();
    let (part, full) = (d.join("part.exr"), d.join("full.exr"));
    // 8192 spp of 3072 pixels in passes of 341 spp: ~7 s of CPU time; interrupted after ~1 s of it
    let mut child = Command::new(env!("CARGO_BIN_EXE_veach"))
        .args(["render", s(&sc), "--spp", "8192", "-q", "-o", s(&part)])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    wait_until(&mut child, "a few passes", |_| cpu_seconds(pid) >= 1.2);
    signal(&child, "INT");
    let o = child.wait_with_output().unwrap();
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(130), "{}\n{err}", o.status);
    assert!(err.contains("PARTIAL (interrupted)"), "{err}");
    assert!(
        part.exists() && part.with_extension("png").exists(),
        "{err}"
    );
    let p = exr(&part);
    assert_eq!(meta(&p, "veach.partial"), "true");
    let (lo, hi) = spp_range(&p);
    assert!(
        lo >= 1 && hi < 8192,
        "the interrupted render holds {lo}-{hi} spp"
    );

    run_ok(&["render", s(&sc), "--spp", "256", "-q", "-o", s(&full)]);
    let f = exr(&full);
    assert_eq!(meta(&f, "veach.partial"), "false");
    assert_eq!(meta(&f, "veach.spp"), "256");
    // every pixel is its own mean: pixels of the unfinished pass hold one pass more than the others, and a
    // division by the requested (or any other) sample count would be off by a pass (≥ 5 %) or more; the noise
    // here is ~0.1 %
    let (a, b) = (layer(&p, ""), layer(&f, ""));
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        for c in 0..3 {
            assert!(
                y[c] > 0.0 && ((x[c] - y[c]) / y[c]).abs() < 0.02,
                "pixel {i}: the partial render gives {x}, the complete one {y} ({lo}-{hi} spp)"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------------------
// 3. metrics by hand

fn write_rgb(path: &Path, w: u32, h: u32, px: &[Rgb]) {
    write_exr(
        path,
        w,
        h,
        &[ExrLayer {
            name: "",
            pixels: px,
        }],
        &[],
    )
    .unwrap();
}

fn read_png(path: &Path) -> (u32, u32, Vec<u8>) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let info = r.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb, "{}", path.display());
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

#[test]
fn diff_metrics_equal_hand_computed_values() {
    let _g = serial();
    let dir = tempfile::tempdir().unwrap();
    let (pa, pb, map) = (
        dir.path().join("a.exr"),
        dir.path().join("b.exr"),
        dir.path().join("map.png"),
    );
    // reference b + 0.01 is 1, 0.1, 2 | 0.01, 0.5, 1 | 0.51 ×3
    let b = [
        Rgb::new(0.99, 0.09, 1.99),
        Rgb::new(0.0, 0.49, 0.99),
        Rgb::splat(0.5),
    ];
    let a = [
        Rgb::new(1.49, 0.09, 0.99),
        Rgb::new(0.1, 0.49, 0.79),
        Rgb::splat(0.5),
    ];
    write_rgb(&pa, 3, 1, &a);
    write_rgb(&pb, 3, 1, &b);
    let o = run_ok(&["diff", s(&pa), s(&pb), "--json", "-o", s(&map)]);
    let m: serde_json::Value = serde_json::from_slice(&o.stdout).expect("diff --json prints JSON");
    // errors: 0.5, 0, −1 | 0.1, 0, −0.2 | 0, 0, 0 over 9 values
    let expected = [
        ("mse", (0.25 + 1.0 + 0.01 + 0.04) / 9.0),
        // 0.25/1² + 1/2² + 0.01/0.01² + 0.04/1²
        ("rel_mse", (0.25 + 0.25 + 100.0 + 0.04) / 9.0),
        ("mae", (0.5 + 1.0 + 0.1 + 0.2) / 9.0),
        (
            "mean_a",
            (1.49 + 0.09 + 0.99 + 0.1 + 0.49 + 0.79 + 1.5) / 9.0,
        ),
        ("mean_b", (0.99 + 0.09 + 1.99 + 0.49 + 0.99 + 1.5) / 9.0),
    ];
    for (k, want) in expected {
        let got = m[k].as_f64().unwrap_or_else(|| panic!("no {k} in {m}"));
        // the inputs are f32: a few 1e-8 relative
        assert!(
            (got - want).abs() <= 1e-6 * want.abs(),
            "{k}: {got} vs {want} by hand"
        );
    }
    // the metric is not symmetric: the reference is the second image
    let o = run_ok(&["diff", s(&pb), s(&pa), "--json"]);
    let m2: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rel_swapped = (0.25 / 1.5f64.powi(2)
        + 1.0 / 1.0f64.powi(2)
        + 0.01 / 0.11f64.powi(2)
        + 0.04 / 0.8f64.powi(2))
        / 9.0;
    let got = m2["rel_mse"].as_f64().unwrap();
    assert!(
        (got - rel_swapped).abs() <= 1e-6 * rel_swapped,
        "{got} vs {rel_swapped}"
    );
    assert_eq!(m2["mse"], m["mse"]);

    // the false-colour map: per-pixel relative error (1/6, 33.35, 0) on a log scale 1e-4 … 10
    let (w, h, px) = read_png(&map);
    assert_eq!((w, h), (3, 1));
    let rgb = |i: usize| [px[3 * i] as i32, px[3 * i + 1] as i32, px[3 * i + 2] as i32];
    let near = |got: [i32; 3], want: [i32; 3]| (0..3).all(|c| (got[c] - want[c]).abs() <= 1);
    // zero error: the darkest stop (sRGB 0.0015, 0.0005, 0.0139); above 10: the brightest (0.9884, 0.9984, 0.6449)
    assert!(near(rgb(2), [0, 0, 4]), "{:?}", rgb(2));
    assert!(near(rgb(1), [252, 255, 164]), "{:?}", rgb(1));
    // 1/6 sits at t = ln(1/6 / 1e-4) / ln(1e5) = 0.644: between the 3rd and 4th stops
    // (0.5783, 0.1480, 0.4044) · 0.4225 + (0.8650, 0.3168, 0.2261) · 0.5775 = (0.744, 0.246, 0.301)
    assert!(near(rgb(0), [190, 63, 77]), "{:?}", rgb(0));

    // images of different sizes are refused
    let pc = dir.path().join("c.exr");
    write_rgb(&pc, 1, 3, &a);
    run_refused(&["diff", s(&pa), s(&pc)], &[s(&pa), s(&pc), "3x1", "1x3"]);
}

// ---------------------------------------------------------------------------------------------------------
// 4. compare

#[test]
fn compare_writes_every_promised_file_and_refuses_foreign_references() {
    let _g = serial();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = scene_file("point-caustic.json");
    let refp = d.join("ref.exr");
    run_ok(&[
        "reference",
        s(&sc),
        "--spp",
        "64",
        "--resolution",
        "16x12",
        "-o",
        s(&refp),
        "-q",
    ]);
    let out = d.join("cmp");
    run_ok(&[
        "compare",
        s(&sc),
        "--reference",
        s(&refp),
        "--integrators",
        "path,bdpt,light",
        "--spp",
        "8",
        "--steps",
        "3",
        "--out",
        s(&out),
        "-q",
    ]);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    for k in [
        "scene",
        "reference",
        "resolution",
        "mode",
        "budget",
        "scene_load_time_s",
        "seed",
        "metric",
        "integrators",
    ] {
        assert!(report.get(k).is_some(), "report.json lacks {k}: {report}");
    }
    assert_eq!(report["resolution"], serde_json::json!([16, 12]));
    assert_eq!(report["mode"], "equal-spp");
    assert_eq!(report["budget"], serde_json::json!({"spp": 8}));
    assert_eq!(report["reference"], s(&refp));
    let reference = exr(&refp);
    assert_ne!(
        report["seed"].as_u64().unwrap(),
        meta(&reference, "veach.seed").parse::<u64>().unwrap(),
        "compare reused the reference's seed"
    );
    let list = report["integrators"].as_array().unwrap();
    let names: Vec<&str> = list
        .iter()
        .map(|r| r["integrator"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["path", "bdpt", "light"]);
    let csv = std::fs::read_to_string(out.join("report.csv")).unwrap();
    let mut rows = csv.lines();
    assert_eq!(
        rows.next(),
        Some("integrator,step,time_s,spp,mse,rel_mse,efficiency")
    );
    let rows: Vec<Vec<&str>> = rows.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 9, "{csv}");
    for r in list {
        let name = r["integrator"].as_str().unwrap();
        for k in [
            "steps",
            "rays",
            "final_image",
            "error_map",
            "efficiency_ratio_to_path",
        ] {
            assert!(r.get(k).is_some(), "{name} lacks {k}: {r}");
        }
        assert!(r["rays"].as_u64().unwrap() > 0);
        let steps = r["steps"].as_array().unwrap();
        let spps: Vec<u64> = steps.iter().map(|s| s["spp"].as_u64().unwrap()).collect();
        assert_eq!(spps, [2, 4, 8], "{name}: the budgets 8/4, 8/2, 8");
        for (i, st) in steps.iter().enumerate() {
            for k in [
                "time_s",
                "spp",
                "mse",
                "rel_mse",
                "mae",
                "mean_a",
                "mean_b",
                "efficiency",
            ] {
                assert!(st[k].is_number(), "{name} step {i} lacks {k}: {st}");
            }
            let row = rows
                .iter()
                .find(|r| r[0] == name && r[1] == i.to_string())
                .unwrap_or_else(|| panic!("report.csv has no row {name},{i}"));
            assert_eq!(row[3], st["spp"].to_string());
            let rel: f64 = row[5].parse().unwrap();
            let want = st["rel_mse"].as_f64().unwrap();
            assert!(
                (rel - want).abs() <= 1e-6 * want,
                "{name},{i}: {rel} vs {want}"
            );
            let t = st["time_s"].as_f64().unwrap();
            let eff = st["efficiency"].as_f64().unwrap();
            assert!(
                (eff * want * t - 1.0).abs() < 1e-9,
                "efficiency = 1 / (relMSE · time)"
            );
        }
        // the files named in the report
        assert_eq!(r["final_image"], format!("{name}.exr"));
        assert_eq!(r["error_map"], format!("error-{name}.png"));
        let img = exr(&out.join(format!("{name}.exr")));
        assert_eq!((img.width, img.height), (16, 12));
        assert_eq!(meta(&img, "veach.integrator"), name);
        assert_eq!(read_png(&out.join(format!("{name}.png"))).0, 16);
        let (w, h, _) = read_png(&out.join(format!("error-{name}.png")));
        assert_eq!((w, h), (16, 12));
        // the last step measures the image written
        let m = veach::metrics::compare(layer(&img, ""), layer(&reference, ""), None);
        let last = steps.last().unwrap();
        assert!(
            (m.rel_mse - last["rel_mse"].as_f64().unwrap()).abs() <= 1e-12 * m.rel_mse,
            "{name}: the final image's relMSE is {} but the report says {}",
            m.rel_mse,
            last["rel_mse"]
        );
    }
    assert_eq!(list[0]["efficiency_ratio_to_path"], 1.0);
    let svg = std::fs::read_to_string(out.join("convergence.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("path") && svg.contains("bdpt"));
    let (w, h, _) = read_png(&out.join("convergence.png"));
    assert!(w > 100 && h > 100);

    // refusals: another resolution, another scene, not a reference; nothing written
    let never = d.join("never");
    let cmp = |reference: &Path, scene: &Path, extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = [
            "compare",
            s(scene),
            "--reference",
            s(reference),
            "--spp",
            "4",
            "--out",
            s(&never),
            "-q",
        ]
        .iter()
        .map(|a| a.to_string())
        .collect();
        v.extend(extra.iter().map(|a| a.to_string()));
        v
    };
    let refused = |args: Vec<String>, must: &[&str]| {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        run_refused(&args, must);
        assert!(
            !never.exists(),
            "a refused compare created {}",
            never.display()
        );
    };
    refused(
        cmp(&refp, &sc, &["--resolution", "32x24"]),
        &[s(&refp), "16x12", "32x24"],
    );
    let other = other_scene(d);
    refused(
        cmp(&refp, &other, &[]),
        &[s(&refp), s(&other), "another scene"],
    );
    let plain = d.join("plain.exr");
    write_rgb(&plain, 16, 12, layer(&reference, ""));
    refused(cmp(&plain, &sc, &[]), &[s(&plain), "not a veach reference"]);
    // a plain image is accepted on request, but still only at its own resolution
    refused(
        cmp(&plain, &sc, &["--any-reference"]),
        &[s(&plain), "16x12", "256x192"],
    );
}

#[test]
fn bdpt_is_more_efficient_than_path_on_the_point_light_caustic() {
    let _g = serial();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = scene_file("point-caustic.json");
    let refp = d.join("ref.exr");
    run_ok(&[
        "reference",
        s(&sc),
        "--spp",
        "1024",
        "--resolution",
        "48x36",
        "--integrator",
        "bdpt",
        "-o",
        s(&refp),
        "-q",
    ]);
    let out = d.join("cmp");
    run_ok(&[
        "compare",
        s(&sc),
        "--reference",
        s(&refp),
        "--integrators",
        "path,bdpt",
        "--time",
        "1.5",
        "--steps",
        "2",
        "--out",
        s(&out),
        "-q",
    ]);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["mode"], "equal-time");
    let list = report["integrators"].as_array().unwrap();
    let bdpt = list.iter().find(|r| r["integrator"] == "bdpt").unwrap();
    let ratio = bdpt["efficiency_ratio_to_path"].as_f64().unwrap();
    // the path tracer cannot reach the point light through the glass (the caustic is missing, an error that
    // time does not reduce); BDPT's light tracing renders it: several-fold, robust to a busy machine
    assert!(
        ratio > 1.0,
        "bdpt is {ratio:.2}x as efficient as path on the point-light caustic: {report}"
    );
    for r in list {
        let t = r["steps"].as_array().unwrap().last().unwrap()["time_s"]
            .as_f64()
            .unwrap();
        assert!(
            (1.0..3.0).contains(&t),
            "{}: rendered {t} s of a 1.5 s budget",
            r["integrator"]
        );
    }
}

// ---------------------------------------------------------------------------------------------------------
// 5. error bars against the spread of independent renders

/// Σ_i w_i (obs_i − est_i) and Σ_i w_i est_i over the pixels of `pixels` (and channels), from the renders
/// `keep`: est is the mean of the renders' variance estimates, obs the sample variance of their images.
fn weighted_spread(
    imgs: &[Vec<Rgb>],
    vars: &[Vec<Rgb>],
    weight: &[f64],
    pixels: &[usize],
    keep: &[usize],
) -> (f64, f64) {
    let n = keep.len() as f64;
    let (mut d, mut e) = (0.0, 0.0);
    for &i in pixels {
        for c in 0..3 {
            let est = keep.iter().map(|&k| vars[k][i][c] as f64).sum::<f64>() / n;
            let mean = keep.iter().map(|&k| imgs[k][i][c] as f64).sum::<f64>() / n;
            let obs = keep
                .iter()
                .map(|&k| (imgs[k][i][c] as f64 - mean).powi(2))
                .sum::<f64>()
                / (n - 1.0);
            d += weight[i] * (obs - est);
            e += weight[i] * est;
        }
    }
    (d, e)
}

/// Renders `seeds` independent films (different seeds) and checks, over the whole image and over each
/// quadrant, that the per-pixel variance estimates (batch means) agree with the sample variance of the
/// images across the renders. Both are unbiased estimates of each pixel's Var, so D = Σ_i w_i (obs_i − est_i)
/// has mean 0 for any weights fixed in advance. The weights 1 / v_i, with v_i the variance estimated by 4
/// more renders of other seeds, give every pixel a similar say (a few bright, noisy pixels would otherwise
/// decide); the standard error of D comes from a jackknife over the renders, which holds however the pixels
/// are correlated (splats of one light path land in many pixels) and however heavy their tails.
/// Many renders of few samples (16 batches of one sample) make the test sharp: the sample variance of S
/// images is the noisier side (relative error √(2 / (S − 1)) per pixel). With the renders below the
/// standard error is about 1 %, so an estimate off by the batch normalization (P instead of P − 1: 6.7 %)
/// fails by ≥ 6 standard errors, one that leaves the splats out of the batches by dozens.
fn variance_matches_spread(scene: &Scene, kind: IntegratorKind, seeds: u64, spp: u32, pass: u32) {
    let render_all = |n: u64, base: u64| -> (Vec<Vec<Rgb>>, Vec<Vec<Rgb>>) {
        let films: Vec<Film> = (0..n)
            .map(|k| render_range(scene, kind, 0, spp, pass, base + 17 * k))
            .collect();
        assert!(films.iter().all(|f| f.batches == spp / pass));
        (
            films.iter().map(Film::image).collect(),
            films.iter().map(Film::variance_of_mean).collect(),
        )
    };
    let (imgs, vars) = render_all(seeds, 1000);
    let (_, pilot) = render_all(4, 900_001);
    let npix = imgs[0].len();
    let weight: Vec<f64> = (0..npix)
        .map(|i| {
            let v = (0..4)
                .map(|k| pilot[k][i].element_sum() as f64)
                .sum::<f64>();
            if v > 0.0 {
                1.0 / v
            } else {
                0.0
            }
        })
        .collect();
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let all: Vec<usize> = (0..npix).collect();
    let regions: Vec<(&str, Vec<usize>)> = vec![
        ("image", all.clone()),
        (
            "top left",
            all.iter()
                .copied()
                .filter(|i| i % w < w / 2 && i / w < h / 2)
                .collect(),
        ),
        (
            "top right",
            all.iter()
                .copied()
                .filter(|i| i % w >= w / 2 && i / w < h / 2)
                .collect(),
        ),
        (
            "bottom left",
            all.iter()
                .copied()
                .filter(|i| i % w < w / 2 && i / w >= h / 2)
                .collect(),
        ),
        (
            "bottom right",
            all.iter()
                .copied()
                .filter(|i| i % w >= w / 2 && i / w >= h / 2)
                .collect(),
        ),
    ];
    let renders: Vec<usize> = (0..seeds as usize).collect();
    for (region, pixels) in &regions {
        let (d, e) = weighted_spread(&imgs, &vars, &weight, pixels, &renders);
        assert!(e > 0.0, "{kind:?} {region}: no variance estimated");
        let jack: Vec<f64> = renders
            .iter()
            .map(|&k| {
                let keep: Vec<usize> = renders.iter().copied().filter(|&j| j != k).collect();
                weighted_spread(&imgs, &vars, &weight, pixels, &keep).0
            })
            .collect();
        let s = seeds as f64;
        let jm = jack.iter().sum::<f64>() / s;
        let se = ((s - 1.0) / s * jack.iter().map(|x| (x - jm).powi(2)).sum::<f64>()).sqrt();
        let (ratio, rel_se) = (1.0 + d / e, se / e);
        eprintln!("{kind:?} {region}: spread / estimate = {ratio:.3} ± {rel_se:.3}");
        assert!(
            d.abs() <= 4.0 * se,
            "{kind:?} {region}: {seeds} renders spread {ratio:.3} times as much as their error bars say \
             (± {rel_se:.3}: {:.1} standard errors)",
            d.abs() / se
        );
        if *region == "image" {
            assert!(
                rel_se <= 0.015,
                "{kind:?}: too few pixels or renders for a sharp test (± {rel_se:.3})"
            );
        }
    }
}

#[test]
fn error_bars_match_the_spread_of_independent_path_renders() {
    let _g = serial();
    let scene = common::scenes::small_cornell(24, true, true);
    variance_matches_spread(&scene, IntegratorKind::Path, 64, 16, 1);
}

#[test]
fn error_bars_match_the_spread_of_independent_bdpt_and_light_renders() {
    let _g = serial();
    // splats land anywhere on the film: they must enter each batch's estimate
    let scene = common::scenes::small_cornell(24, true, true);
    variance_matches_spread(&scene, IntegratorKind::Bdpt, 32, 16, 1);
    variance_matches_spread(&scene, IntegratorKind::Light, 64, 16, 1);
}

/// `veach compare` of `scene` against `reference` at 2 spp in one step, into the folder `out`.
fn quick_compare(scene: &Path, reference: &Path, out: &Path) -> Output {
    run(&[
        "compare",
        s(scene),
        "--reference",
        s(reference),
        "--spp",
        "2",
        "--steps",
        "1",
        "--out",
        s(out),
        "-q",
    ])
}

/// A copy of the Cornell box in `d` (its walls, blocks and light are OBJ files, which the scene hash covers).
fn mesh_scene_copy(d: &Path) -> PathBuf {
    std::fs::create_dir(d.join("cornell-box")).unwrap();
    for f in ["white.obj", "red.obj", "green.obj", "light.obj"] {
        std::fs::copy(
            scene_file("cornell-box").join(f),
            d.join("cornell-box").join(f),
        )
        .unwrap();
    }
    let sc = d.join("cornell-box.json");
    std::fs::copy(scene_file("cornell-box.json"), &sc).unwrap();
    sc
}

/// A part written before meshes and textures were hashed (its scene hash covers the scene file alone) merges
/// with newer parts of the same scene file, which record that hash too; the union says what it can vouch
/// for (the scene-file hash, so `compare` warns) and `merge` warns, naming the old part. Parts whose full
/// hashes differ, or an old part of another scene file, are refused.
#[test]
fn a_part_hashed_by_its_scene_file_alone_merges_with_newer_parts() {
    let _g = serial();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = mesh_scene_copy(d);
    let file_hash = veach::reference::hash_bytes(&std::fs::read(&sc).unwrap());
    let part = |range: &str| {
        let out = d.join(format!("part-{range}.exr"));
        run_ok(&[
            "reference",
            s(&sc),
            "--sample-range",
            range,
            "--resolution",
            "16x16",
            "-o",
            s(&out),
            "-q",
        ]);
        out
    };
    let (a, b, c) = (part("0..2"), part("2..4"), part("4..6"));
    // new parts record the scene-file hash beside the full one
    let ra = Reference::load(&a).unwrap();
    assert_eq!(meta(&exr(&a), "veach.scene_file_hash"), file_hash);
    assert_ne!(ra.identity.scene_hash, file_hash);
    // `a` as written before the meshes were hashed
    let mut old = ra.clone();
    old.identity.scene_hash = file_hash.clone();
    old.identity.scene_file_hash = None;
    let old_path = d.join("old.exr");
    old.save(&old_path).unwrap();

    let new_merged = d.join("new-merged.exr");
    let o = run_ok(&["merge", s(&a), s(&b), "-o", s(&new_merged)]);
    assert!(!stderr_of(&o).contains("warning"), "{}", stderr_of(&o));
    let full = Reference::load(&new_merged).unwrap();
    assert_eq!(full.identity.scene_hash, ra.identity.scene_hash);

    for order in [[&old_path, &b], [&b, &old_path]] {
        let out = d.join("merged.exr");
        let _ = std::fs::remove_file(&out);
        let o = run_ok(&["merge", s(order[0]), s(order[1]), "-o", s(&out)]);
        let e = stderr_of(&o);
        assert!(
            e.contains("warning") && e.contains(s(&old_path)) && !e.contains(s(&b)),
            "{e}"
        );
        let m = Reference::load(&out).unwrap();
        assert_eq!(m.identity.scene_hash, file_hash);
        assert_eq!(
            m.identity.scene_file_hash.as_deref(),
            Some(file_hash.as_str())
        );
        assert_eq!(m.ranges, SampleRanges::single(0, 4));
        // the same samples as the merge of the new parts (sums in another order: rounding only)
        let (r, i) = max_rel_diff(&d64s(&m.film.sum), &d64s(&full.film.sum));
        assert!(r < 1e-12, "pixel {i} differs by {r:e}");
        assert_eq!(m.film.count, full.film.count);
        assert_eq!(m.film.batches, full.film.batches);
    }
    // the union can be merged again with a newer part, and `compare` says what it could not check
    let merged = d.join("merged.exr");
    let all = d.join("all.exr");
    run_ok(&["merge", s(&merged), s(&c), "-o", s(&all)]);
    let o = quick_compare(&sc, &all, &d.join("cmp"));
    assert!(o.status.success(), "{}", stderr_of(&o));
    assert!(
        stderr_of(&o).contains("meshes and textures"),
        "{}",
        stderr_of(&o)
    );

    // refused: two new parts whose full hashes differ (a mesh changed between them), and an old part of
    // another scene file; nothing written
    let mut edited = Reference::load(&b).unwrap();
    edited.identity.scene_hash = "00000000deadbeef".into();
    let edited_path = d.join("edited.exr");
    edited.save(&edited_path).unwrap();
    let mut foreign = old.clone();
    foreign.identity.scene_hash = "0123456789abcdef".into();
    foreign.ranges = SampleRanges::single(2, 4);
    let foreign_path = d.join("foreign.exr");
    foreign.save(&foreign_path).unwrap();
    let never = d.join("never.exr");
    for bad in [&edited_path, &foreign_path] {
        run_refused(
            &["merge", s(&a), s(bad), "-o", s(&never)],
            &[s(&a), s(bad), "scene"],
        );
        assert!(!never.exists());
    }
    // an old part cannot tell the two new ones apart, but they can: refused with the old part between them
    run_refused(
        &[
            "merge",
            s(&c),
            s(&old_path),
            s(&edited_path),
            "-o",
            s(&never),
        ],
        &[s(&c), s(&edited_path), "scene"],
    );
    assert!(!never.exists());
}

/// A reference names its scene by a hash of the scene file **and** of the meshes and textures it names: a
/// changed mesh file is another scene for `veach compare` and for resuming a checkpoint, while references
/// written before those files were hashed (their hash covers the scene file alone) are still accepted, with
/// a warning that says what could not be checked.
#[test]
fn a_changed_mesh_file_is_another_scene() {
    let _g = serial();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = mesh_scene_copy(d);
    let scene_bytes = std::fs::read(&sc).unwrap();

    // the committed references name their scenes with the full hash (in the manifest and in their EXR
    // headers); a scene without other files hashes as before the other files were hashed
    let manifest: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("references/manifest.json"),
        )
        .unwrap(),
    )
    .unwrap();
    for r in manifest["references"].as_array().unwrap() {
        let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join(r["scene"].as_str().unwrap());
        let stored = r["scene_hash"].as_str().unwrap();
        let (_, inputs) = veach::cli::load_scene_with_inputs(&scene, None, &[]).unwrap();
        let h = veach::cli::SceneHash::new(&scene, &[], &inputs).unwrap();
        assert_eq!(h.hash, stored, "{}", scene.display());
        let exr = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("references")
            .join(r["file"].as_str().unwrap());
        assert_eq!(Reference::load(&exr).unwrap().identity.scene_hash, stored);
        assert_eq!(
            h.legacy,
            veach::reference::hash_bytes(&std::fs::read(&scene).unwrap())
        );
        assert_eq!(
            h.hash == h.legacy,
            inputs.is_empty(),
            "{}: {inputs:?}",
            scene.display()
        );
    }
    let (_, inputs) = veach::cli::load_scene_with_inputs(&sc, None, &[]).unwrap();
    let names: Vec<String> = inputs
        .iter()
        .map(|p| p.strip_prefix(d).unwrap().display().to_string())
        .collect();
    assert_eq!(
        names,
        [
            "cornell-box/white.obj",
            "cornell-box/red.obj",
            "cornell-box/green.obj",
            "cornell-box/light.obj"
        ]
    );

    let refp = d.join("ref.exr");
    run_ok(&[
        "reference",
        s(&sc),
        "--spp",
        "2",
        "--resolution",
        "16x16",
        "-o",
        s(&refp),
        "-q",
    ]);
    let compare = |reference: &Path| quick_compare(&sc, reference, &d.join("cmp"));
    let o = compare(&refp);
    assert!(o.status.success(), "{}", stderr_of(&o));
    assert!(!stderr_of(&o).contains("warning"), "{}", stderr_of(&o));
    // checkpoints at sample 2 of 0..4, made from the reference, with a given scene hash
    let cp = d.join("cp.exr");
    let stored_hash = Reference::load(&refp).unwrap().identity.scene_hash;
    let make_checkpoint = |hash: &str| {
        let mut r = Reference::load(&refp).unwrap();
        r.identity.scene_hash = hash.into();
        r.extra = vec![
            ("veach.next_sample".into(), "2".into()),
            ("veach.target_end".into(), "4".into()),
        ];
        r.save(&cp).unwrap();
    };
    let resume = || {
        run(&[
            "reference",
            s(&sc),
            "--spp",
            "4",
            "--resolution",
            "16x16",
            "--checkpoint",
            s(&cp),
            "-o",
            s(&d.join("cp-out.exr")),
            "-q",
        ])
    };
    make_checkpoint(&stored_hash);
    let o = resume();
    assert!(o.status.success(), "{}", stderr_of(&o));
    assert!(stderr_of(&o).contains("resuming"), "{}", stderr_of(&o));
    assert!(!stderr_of(&o).contains("warning"), "{}", stderr_of(&o));

    // a reference and a checkpoint of the same scene written before meshes were hashed: accepted, with
    // the warning
    let legacy_hash = veach::reference::hash_bytes(&scene_bytes);
    assert_ne!(legacy_hash, stored_hash);
    let mut legacy = Reference::load(&refp).unwrap();
    legacy.identity.scene_hash = legacy_hash.clone();
    let legacy_path = d.join("legacy.exr");
    legacy.save(&legacy_path).unwrap();
    let o = compare(&legacy_path);
    assert!(o.status.success(), "{}", stderr_of(&o));
    let e = stderr_of(&o);
    assert!(
        e.contains("warning") && e.contains(s(&legacy_path)) && e.contains("meshes and textures"),
        "{e}"
    );
    make_checkpoint(&legacy_hash);
    let o = resume();
    assert!(o.status.success(), "{}", stderr_of(&o));
    let e = stderr_of(&o);
    assert!(
        e.contains("resuming") && e.contains("warning") && e.contains(s(&cp)),
        "{e}"
    );

    // one byte more in one mesh file: another scene, for compare and for the checkpoint; nothing written
    let mut obj = std::fs::read(d.join("cornell-box/red.obj")).unwrap();
    obj.extend_from_slice(b"\n# edited\n");
    std::fs::write(d.join("cornell-box/red.obj"), obj).unwrap();
    let _ = std::fs::remove_dir_all(d.join("cmp"));
    let o = compare(&refp);
    assert_eq!(o.status.code(), Some(1), "{}", stderr_of(&o));
    let e = stderr_of(&o);
    assert!(
        e.contains("another scene") && e.contains(s(&refp)) && e.contains("4 file(s)"),
        "{e}"
    );
    assert!(
        !d.join("cmp").exists(),
        "a refused compare wrote its folder"
    );
    make_checkpoint(&stored_hash);
    let before = std::fs::read(&cp).unwrap();
    let o = resume();
    assert_eq!(o.status.code(), Some(1), "{}", stderr_of(&o));
    assert!(
        stderr_of(&o).contains("another render"),
        "{}",
        stderr_of(&o)
    );
    assert_eq!(
        std::fs::read(&cp).unwrap(),
        before,
        "the refused resume changed the checkpoint"
    );
}
