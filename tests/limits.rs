//! Absurd requests are refused before anything is rendered or allocated: resolution, samples per pixel,
//! depth, threads, and memory (the renderer estimates what it will hold and compares with what is
//! available). Each refusal exits with status 1, prints one `error: …` naming the limit, and writes nothing:
//! an earlier output file is left as it was. The memory estimate itself is checked against the peak
//! resident memory the operating system measures for real renders.
use std::path::Path;
use std::process::{Command, Output};

const SCENE: &str = r#"{
 "camera": {"position": [0, 1, 4], "look_at": [0, 0.5, 0], "fov": 40, "resolution": [16, 12]},
 "materials": {"white": {"type": "diffuse", "albedo": [0.7, 0.7, 0.7]}},
 "shapes": [{"type": "quad", "corner": [-1, 0, -1], "edge_u": [2, 0, 0], "edge_v": [0, 0, 2],
             "material": "white"}],
 "lights": [{"type": "point", "position": [0, 2, 1], "intensity": [2, 2, 2]}]
}"#;

fn veach(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_veach"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

fn listing(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// Runs `veach render SCENE -o out/keep.exr ARGS` and checks the refusal: status 1, one error line that
/// says every `says`, the output folder untouched.
fn refused(args: &[&str], env: &[(&str, &str)], says: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.json");
    std::fs::write(&scene, SCENE).unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    let keep = out.join("keep.exr");
    std::fs::write(&keep, b"an earlier render").unwrap();
    let before = listing(&out);
    let mut all = vec![
        "render",
        scene.to_str().unwrap(),
        "-o",
        keep.to_str().unwrap(),
        "-q",
    ];
    all.extend(args);
    let o = veach(&all, env);
    let err = String::from_utf8_lossy(&o.stderr);
    let what = format!("veach render {}", args.join(" "));
    assert_eq!(o.status.code(), Some(1), "{what}: {}\n{err}", o.status);
    let first = err.lines().next().unwrap_or("");
    assert!(first.starts_with("error: "), "{what}: {err}");
    for s in says {
        assert!(first.contains(s), "{what}: {first:?} does not say {s:?}");
    }
    assert!(!err.contains("panicked"), "{what}: {err}");
    assert_eq!(listing(&out), before, "{what}: the output folder changed");
}

#[test]
fn absurd_resolutions_are_refused() {
    refused(
        &["--resolution", "100000x100000"],
        &[],
        &["100000x100000", "outside 1x1 … 32768x32768"],
    );
    refused(&["--resolution", "0x10"], &[], &["0x10", "outside 1x1"]);
    refused(
        &["--resolution", "10xabc"],
        &[],
        &["--resolution", "bad height"],
    );
}

#[test]
fn absurd_sample_counts_are_refused() {
    refused(&["--spp", "0"], &[], &["--spp must be at least 1"]);
    // 2^40
    refused(
        &["--spp", "1099511627776"],
        &[],
        &["--spp 1099511627776 is too large", "4294967295"],
    );
    refused(
        &["--time", "-1"],
        &[],
        &["--time must be a positive number"],
    );
}

#[test]
fn absurd_depths_and_thread_counts_are_refused() {
    refused(
        &["--max-depth", "0"],
        &[],
        &["--max-depth", "between 1 and 1024", "got 0"],
    );
    refused(
        &["--max-depth", "1000000"],
        &[],
        &["--max-depth", "between 1 and 1024", "got 1000000"],
    );
    refused(
        &["--threads", "100000"],
        &[],
        &["100000 threads is too many", "1024"],
    );
}

#[test]
fn a_render_that_needs_more_memory_than_is_available_is_refused() {
    // 32768² pixels need about 107 GiB (film accumulators alone are 76 B a pixel): refused before the film is
    // allocated, where it used to abort on a failed allocation; the cap makes it independent of the machine
    refused(
        &["--resolution", "32768x32768", "--spp", "1"],
        &[("VEACH_MAX_MEMORY", "17179869184")],
        &["needs about", "GiB", "32768x32768", "available"],
    );
    // a small render under a tiny cap: refused too; with a generous cap it runs
    let small = [
        "--integrator",
        "bdpt",
        "--spp",
        "1",
        "--resolution",
        "64x64",
    ];
    refused(
        &small,
        &[("VEACH_MAX_MEMORY", "100000")],
        &["needs about", "available"],
    );
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.json");
    std::fs::write(&scene, SCENE).unwrap();
    let exr = dir.path().join("ok.exr");
    let mut args = vec![
        "render",
        scene.to_str().unwrap(),
        "-o",
        exr.to_str().unwrap(),
        "-q",
    ];
    args.extend(small);
    let o = veach(&args, &[("VEACH_MAX_MEMORY", "1000000000")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(exr.exists());
}

/// Peak resident memory (bytes) of `veach ARGS`: the smallest of two runs, since a peak can only be
/// inflated (e.g. by pages of the parent counted before exec), never deflated.
#[cfg(target_os = "linux")]
fn peak_rss(args: &[&str]) -> u64 {
    peak_rss_once(args).min(peak_rss_once(args))
}

/// Peak resident memory (bytes) of one run of `veach ARGS`, from the kernel's accounting of that one child
/// (wait4).
#[cfg(target_os = "linux")]
#[allow(clippy::zombie_processes)] // reaped by wait4, which std does not know about
fn peak_rss_once(args: &[&str]) -> u64 {
    let child = Command::new(env!("CARGO_BIN_EXE_veach"))
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut status = 0;
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = unsafe { libc::wait4(child.id() as i32, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as i32);
    assert!(
        libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
        "veach {args:?} failed"
    );
    usage.ru_maxrss as u64 * 1024 // kilobytes on Linux (getrusage(2))
}

/// The estimate against the measured peak: a render's memory beyond that of a tiny render of the same
/// scene is within 30 % of the estimate, for a film-only integrator and a splatting one with debug images.
#[cfg(target_os = "linux")]
#[test]
fn the_memory_estimate_matches_the_measured_peak() {
    use veach::integrators::{AuxRequest, IntegratorKind, IntegratorSettings};
    let dir = tempfile::tempdir().unwrap();
    let scene_path = dir.path().join("scene.json");
    std::fs::write(&scene_path, SCENE).unwrap();
    let (scene, _) = veach::scene_file::load(&scene_path).unwrap();
    let exr = dir.path().join("m.exr");
    let strat = dir.path().join("strategies");
    let base = peak_rss(&[
        "render",
        scene_path.to_str().unwrap(),
        "-o",
        exr.to_str().unwrap(),
        "-q",
        "--spp",
        "1",
        "--threads",
        "2",
        "--resolution",
        "8x8",
    ]);
    for (kind, res, extra) in [
        (IntegratorKind::Path, 768u32, vec![]),
        (
            IntegratorKind::Light,
            384,
            vec![
                "--strategies",
                strat.to_str().unwrap(),
                "--strategies-depth",
                "3",
            ],
        ),
    ] {
        let r = format!("{res}x{res}");
        let mut args = vec![
            "render",
            scene_path.to_str().unwrap(),
            "-o",
            exr.to_str().unwrap(),
            "-q",
            "--spp",
            "1",
            "--threads",
            "2",
            "--max-depth",
            "4",
            "--integrator",
            kind.name(),
            "--resolution",
            &r,
        ];
        args.extend(extra.iter().copied());
        let measured = peak_rss(&args).saturating_sub(base);
        let cam = scene.camera.with_resolution(res, res).unwrap();
        let mut sized = veach::scene_file::load(&scene_path).unwrap().0;
        sized.camera = cam;
        let settings = IntegratorSettings {
            kind,
            max_depth: 4,
            aux: AuxRequest {
                strategies_up_to: (!extra.is_empty()).then_some(3),
                per_depth: false,
            },
            ..Default::default()
        };
        let estimate = veach::render::estimate_memory(&sized, &settings, 2);
        let ratio = measured as f64 / estimate as f64;
        assert!(
            (0.7..1.3).contains(&ratio),
            "{}: measured {measured} B above a tiny render, estimated {estimate} B (ratio {ratio:.2})",
            kind.name()
        );
    }
}

/// Coordinates near the supported extent work: radiance does not change when a scene is scaled uniformly
/// (area-light radiance and reflectances are scale invariant), so the same scene at scale 2²⁷ ≈ 1.3e8 (camera 5.4e8 from the origin, edges up to 2.7e8)
/// (exact in binary floating point) renders, with the same seed, to the image of the unit scene up to
/// rounding: for every integrator, every pixel agrees within 1e-4 relative (measured: about 1e-7).
#[test]
fn a_scene_scaled_to_near_the_extent_renders_like_the_unit_scene() {
    use veach::integrators::{IntegratorKind, IntegratorSettings};
    use veach::render::{render, RenderSettings};
    let text = |k: f64| {
        let v = |x: f64, y: f64, z: f64| format!("[{}, {}, {}]", x * k, y * k, z * k);
        format!(
            r#"{{"camera": {{"position": {}, "look_at": {}, "fov": 40, "resolution": [16, 12]}},
 "materials": {{"white": {{"type": "diffuse", "albedo": [0.7, 0.7, 0.7]}}}},
 "shapes": [
  {{"type": "quad", "corner": {}, "edge_u": {}, "edge_v": {}, "material": "white"}},
  {{"type": "box", "min": {}, "max": {}, "material": "white"}},
  {{"type": "quad", "corner": {}, "edge_u": {}, "edge_v": {}, "material": "white",
    "emission": [5, 5, 5], "emission_two_sided": true}}]}}"#,
            v(0.0, 1.0, 4.0),
            v(0.0, 0.5, 0.0),
            v(-1.0, 0.0, -1.0),
            v(2.0, 0.0, 0.0),
            v(0.0, 0.0, 2.0),
            v(-0.3, 0.0, -0.3),
            v(0.3, 0.5, 0.3),
            v(-0.5, 2.0, -0.5),
            v(1.0, 0.0, 0.0),
            v(0.0, 0.0, 1.0),
        )
    };
    let load = |k: f64| {
        let (s, w) = veach::scene_file::load_json_str(&text(k), Path::new("scaled.json")).unwrap();
        assert!(w.is_empty(), "{w:?}");
        s
    };
    let (unit, big) = (load(1.0), load((1u64 << 27) as f64));
    for kind in [
        IntegratorKind::Path,
        IntegratorKind::Light,
        IntegratorKind::Bdpt,
    ] {
        let settings = RenderSettings {
            integrator: IntegratorSettings {
                kind,
                max_depth: 6,
                ..Default::default()
            },
            spp: 8,
            threads: 2,
            ..Default::default()
        };
        let a = render(&unit, &settings).unwrap();
        let b = render(&big, &settings).unwrap();
        assert_eq!(b.stats.bad.count, 0, "{}", kind.name());
        let (a, b) = (a.film.image(), b.film.image());
        assert!(
            a.iter().any(|p| p.max_element() > 0.0),
            "{}: black",
            kind.name()
        );
        for (i, (x, y)) in a.iter().zip(&b).enumerate() {
            let d = (*x - *y).abs().max_element();
            assert!(
                d <= 1e-4 * x.max_element().max(1e-3),
                "{}: pixel {i}: {x} at scale 1, {y} at scale 2^27",
                kind.name()
            );
        }
    }
}

/// A floor spanning the whole extent (corners at ±1e9, edges of 2e9): its triangles keep a finite area (no
/// "degenerate" drop, which is what an overflowing |e1 × e2|² looked like), and it renders lit and finite;
/// one step beyond the extent is refused.
#[test]
fn a_floor_spanning_the_extent_is_kept_and_beyond_it_is_refused() {
    use veach::integrators::{IntegratorKind, IntegratorSettings};
    use veach::render::{render, RenderSettings};
    let text = |half: &str, edge: &str| {
        format!(
            r#"{{"camera": {{"position": [0, 1e8, 4e8], "look_at": [0, 0, 0], "fov": 40, "resolution": [16, 12]}},
 "materials": {{"white": {{"type": "diffuse", "albedo": [0.7, 0.7, 0.7]}}}},
 "shapes": [{{"type": "quad", "corner": [-{half}, 0, -{half}], "edge_u": [{edge}, 0, 0], "edge_v": [0, 0, {edge}], "material": "white"}},
  {{"type": "sphere", "center": [0, 3e8, 0], "radius": 1e8, "material": "white", "emission": [4, 4, 4]}}]}}"#
        )
    };
    let (scene, w) =
        veach::scene_file::load_json_str(&text("1e9", "2e9"), Path::new("wide.json")).unwrap();
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(scene.triangle_count(), 2);
    for kind in [
        IntegratorKind::Path,
        IntegratorKind::Light,
        IntegratorKind::Bdpt,
    ] {
        let settings = RenderSettings {
            integrator: IntegratorSettings {
                kind,
                max_depth: 4,
                ..Default::default()
            },
            spp: 4,
            threads: 2,
            ..Default::default()
        };
        let out = render(&scene, &settings).unwrap();
        assert_eq!(out.stats.bad.count, 0, "{}", kind.name());
        let img = out.film.image();
        assert!(img.iter().all(|p| p.is_finite()), "{}", kind.name());
        assert!(
            img.iter().any(|p| p.max_element() > 0.0),
            "{}: black",
            kind.name()
        );
    }
    let e = veach::scene_file::load_json_str(&text("1.1e9", "2.2e9"), Path::new("wide.json"))
        .err()
        .expect("beyond the extent");
    assert_eq!(e.path, "shapes[0]");
    assert!(e.message.contains("outside the supported extent"), "{e}");
}
