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
            resolution: (24, 24),
            integrator: kind.name().into(),
            mis: "balance".into(),
            max_depth: 6,
            rr_depth: 1000,
            seed: 5,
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
