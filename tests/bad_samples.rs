//! Bad samples (NaN, infinite or negative contributions) never reach the film: each is charged to the
//! estimator that formed it (a path-tracer term, a BDPT strategy (s, t), a light-tracer splat), reported at the
//! end of the render with its first pixel and sample index, in the summary and in the EXR header, and that
//! sample can be replayed with `--pixel X,Y --sample I`.
//!
//! The NaN is injected by the hidden testing flag `--inject-nan KEY@X,Y,I`, which replaces the contribution
//! of one estimator at one sample by NaN. The scene is built so that the chosen estimators contribute at
//! the chosen pixel in every sample: a camera looking down at a large floor under a small two-sided area
//! light, fully in view, with nothing in between. With at most 2 segments, each of next-event estimation
//! (path), strategy (1, 2) and strategy (1, 1) (bdpt and light) forms exactly one contribution per sample.
use std::path::Path;
use std::process::Command;
use veach::film::output::read_exr;

const SCENE: &str = r#"{
 "camera": {"position": [0, 2, 3], "look_at": [0, 0, 0], "fov": 40, "resolution": [16, 12]},
 "materials": {"floor": {"type": "diffuse", "albedo": [0.5, 0.5, 0.5]}},
 "shapes": [
  {"type": "quad", "name": "floor", "corner": [-50, 0, 50], "edge_u": [100, 0, 0], "edge_v": [0, 0, -100],
   "material": "floor"},
  {"type": "quad", "name": "lamp", "corner": [-0.1, 0.8, -0.1], "edge_u": [0.2, 0, 0], "edge_v": [0, 0, 0.2],
   "material": "floor", "emission": [20, 20, 20], "emission_two_sided": true}
 ]
}"#;

/// A pixel of the bottom row: the floor just in front of the camera, far from the lamp's image.
const PIXEL: (u32, u32) = (3, 11);
const SAMPLE: u64 = 5;

fn veach(args: &[&str]) -> (bool, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_veach"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Renders with one NaN injected, then replays the sample; returns (summary, replay output).
fn render_with_nan(
    dir: &Path,
    integrator: &str,
    key: &str,
    expect_line: &str,
    attribute: &str,
) -> (String, String) {
    let scene = dir.join("floor.json");
    std::fs::write(&scene, SCENE).unwrap();
    let out = dir.join(format!("{integrator}-{key}.exr"));
    let inject = format!("{key}@{},{},{SAMPLE}", PIXEL.0, PIXEL.1);
    let common = [
        "--integrator",
        integrator,
        "--max-depth",
        "2",
        "--spp",
        "8",
        "-q",
        "--threads",
        "2",
        "--inject-nan",
        &inject,
    ];
    let mut args = vec!["render", s(&scene), "-o", s(&out)];
    args.extend(common);
    let (ok, _, err) = veach(&args);
    assert!(ok, "{err}");
    let what = format!("{integrator} with a NaN in {key}");
    // the summary: one line in total, one line for the estimator, naming pixel and sample
    let (x, y) = PIXEL;
    let total = format!("warning: 1 bad contribution (NaN, infinite or negative) rejected; the first at pixel ({x}, {y}), sample {SAMPLE}");
    assert!(err.contains(&total), "{what}: no total line in\n{err}");
    let per = format!(
        "warning:   {integrator}: {expect_line}: 1 bad contribution, the first at pixel ({x}, {y}), sample {SAMPLE} (replay: veach render {} --pixel {x},{y} --sample {SAMPLE})",
        scene.display()
    );
    assert!(err.contains(&per), "{what}: no line {per:?} in\n{err}");
    let per_lines = err.lines().filter(|l| l.starts_with("warning:   ")).count();
    assert_eq!(per_lines, 1, "{what}: one estimator only:\n{err}");
    // the EXR header
    let img = read_exr(&out).unwrap();
    assert_eq!(img.meta("veach.bad_samples"), Some("1"), "{what}");
    let want = format!("count=1 first_pixel={x},{y} first_sample={SAMPLE}");
    assert_eq!(
        img.meta(&format!("veach.bad_samples.{attribute}")),
        Some(want.as_str()),
        "{what}"
    );
    // the film stays finite and the sample itself is still counted (with the bad term left out)
    let px = img.layer("").unwrap();
    assert!(
        px.iter().all(|p| p.is_finite() && p.min_element() >= 0.0),
        "{what}: the film holds a non-finite or negative pixel"
    );
    assert!(
        px.iter().any(|p| p.max_element() > 0.0),
        "{what}: black image"
    );
    assert_eq!(img.meta("veach.spp"), Some("8"));
    // the replay of that pixel and sample shows the rejection
    let mut args = vec!["render", s(&scene), "--pixel", "3,11", "--sample", "5"];
    args.extend(common);
    let (ok, replay, err) = veach(&args);
    assert!(ok, "{err}");
    (err, replay)
}

#[test]
fn a_nan_in_one_estimator_is_charged_to_it_and_replayable() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (integrator, key, line, reject) in [
        (
            "path",
            "next_event",
            "next-event estimation (light sampling)",
            "next-event estimation (light sampling)",
        ),
        ("bdpt", "s1t2", "strategy (s=1, t=2)", "strategy (s=1, t=2)"),
        ("bdpt", "s1t1", "strategy (s=1, t=1)", "strategy (s=1, t=1)"),
        (
            "light",
            "s1t1",
            "splat of strategy (s=1, t=1)",
            "strategy (s=1, t=1)",
        ),
    ] {
        let (_, replay) = render_with_nan(d, integrator, key, line, key);
        let what = format!("replay of {integrator} with a NaN in {key}");
        assert!(
            replay.contains(&format!("{integrator} sample 5 of pixel (3, 11)")),
            "{what}:\n{replay}"
        );
        let rejected: Vec<&str> = replay.lines().filter(|l| l.contains("REJECTED")).collect();
        assert_eq!(rejected.len(), 1, "{what}:\n{replay}");
        assert!(
            rejected[0].contains(&format!("REJECTED {reject}: [NaN, NaN, NaN]")),
            "{what}: {}",
            rejected[0]
        );
        assert!(
            replay.contains(&format!("rejected: {integrator}: {line}: 1 bad contribution, the first at pixel (3, 11), sample 5")),
            "{what}:\n{replay}"
        );
    }
}

#[test]
fn without_a_fault_nothing_is_rejected() {
    // the same renders without injection: no bad samples, no per-estimator lines, attribute 0
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("floor.json");
    std::fs::write(&scene, SCENE).unwrap();
    for integrator in ["path", "light", "bdpt"] {
        let out = dir.path().join(format!("{integrator}.exr"));
        let (ok, _, err) = veach(&[
            "render",
            s(&scene),
            "-o",
            s(&out),
            "--integrator",
            integrator,
            "--spp",
            "4",
            "-q",
        ]);
        assert!(ok, "{err}");
        assert!(!err.contains("bad contribution"), "{integrator}: {err}");
        let img = read_exr(&out).unwrap();
        assert_eq!(img.meta("veach.bad_samples"), Some("0"));
    }
}

/// `veach reference` and `veach compare` report rejected samples as `render` does (a total, then one line
/// per estimator), each with the `veach render` command, with their integrator, resolution, seed, depths
/// and MIS heuristic, that replays the first of them: run with the same injected fault, it shows the
/// rejection at that pixel and sample.
#[test]
fn reference_and_compare_report_bad_samples_with_a_replay_command() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = d.join("floor.json");
    std::fs::write(&scene, SCENE).unwrap();
    let (x, y) = PIXEL;
    // runs the replay command of the one per-estimator line in `err`, with the fault injected again
    let replay = |err: &str, what: &str, inject: &str| -> String {
        let per: Vec<&str> = err
            .lines()
            .filter(|l| l.starts_with("warning:   "))
            .collect();
        assert_eq!(per.len(), 1, "{what}: one estimator only:\n{err}");
        let command = per[0]
            .split_once("(replay: veach ")
            .and_then(|(_, c)| c.strip_suffix(')'))
            .unwrap_or_else(|| panic!("{what}: no replay command in {:?}", per[0]));
        let mut args: Vec<&str> = command.split_whitespace().collect();
        args.extend(["--inject-nan", inject]);
        let (ok, out, e) = veach(&args);
        assert!(ok, "{what}: {command}: {e}");
        out
    };
    let total = format!("warning: 1 bad contribution (NaN, infinite or negative) rejected; the first at pixel ({x}, {y}), sample {SAMPLE}");

    let inject = format!("s1t2@{x},{y},{SAMPLE}");
    let refp = d.join("ref.exr");
    let (ok, _, err) = veach(&[
        "reference",
        s(&scene),
        "--integrator",
        "bdpt",
        "--max-depth",
        "2",
        "--spp",
        "8",
        "--seed",
        "3",
        "-o",
        s(&refp),
        "-q",
        "--inject-nan",
        &inject,
    ]);
    assert!(ok, "{err}");
    assert!(err.contains(&total), "reference: no total line in\n{err}");
    let per = format!(
        "warning:   bdpt: strategy (s=1, t=2): 1 bad contribution, the first at pixel ({x}, {y}), sample {SAMPLE} (replay: veach render {} --integrator bdpt --resolution 16x12 --seed 3 --max-depth 2 --rr-depth 5 --mis balance --pixel {x},{y} --sample {SAMPLE})",
        scene.display()
    );
    assert!(err.contains(&per), "reference: no line {per:?} in\n{err}");
    let out = replay(&err, "reference", &inject);
    assert!(
        out.contains(&format!("bdpt sample {SAMPLE} of pixel ({x}, {y})")),
        "{out}"
    );
    assert!(
        out.contains("REJECTED strategy (s=1, t=2): [NaN, NaN, NaN]"),
        "{out}"
    );

    // compare: the path tracer's next-event term; BDPT has no such estimator, so only path reports
    let inject = format!("next_event@{x},{y},{SAMPLE}");
    let (ok, _, err) = veach(&[
        "compare",
        s(&scene),
        "--reference",
        s(&refp),
        "--integrators",
        "path,bdpt",
        "--spp",
        "8",
        "--max-depth",
        "2",
        "--steps",
        "1",
        "--out",
        s(&d.join("cmp")),
        "-q",
        "--inject-nan",
        &inject,
    ]);
    assert!(ok, "{err}");
    assert!(err.contains(&total), "compare: no total line in\n{err}");
    assert_eq!(
        err.matches("bad contribution").count(),
        2,
        "compare:\n{err}"
    );
    // compare renders with a seed of its own (independent of the reference's): the replay names it
    let seed = err
        .split_once("--integrator path --resolution 16x12 --seed ")
        .and_then(|(_, rest)| rest.split_whitespace().next())
        .unwrap_or_else(|| panic!("compare: no path replay command in\n{err}"));
    assert!(seed.parse::<u64>().is_ok(), "{seed}");
    assert!(
        err.contains(&format!(
            "--seed {seed} --max-depth 2 --rr-depth 5 --mis power --pixel {x},{y} --sample {SAMPLE})"
        )),
        "compare:\n{err}"
    );
    let out = replay(&err, "compare", &inject);
    assert!(
        out.contains(&format!("path sample {SAMPLE} of pixel ({x}, {y})")),
        "{out}"
    );
    assert!(
        out.contains("REJECTED next-event estimation (light sampling): [NaN, NaN, NaN]"),
        "{out}"
    );
}
