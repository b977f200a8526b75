//! The command line on bad scene files: each must make `veach render` exit with a non-zero status, print one
//! line `error: FILE:LINE:COL: JSON.PATH: message` (the place where the loader knows it) and write nothing:
//! the output folder stays as it was, and an existing output file is neither truncated nor replaced. A valid
//! minimal scene renders and writes both the EXR and its PNG preview.
use std::path::{Path, PathBuf};
use std::process::Command;

const CAMERA: &str = r#""camera": { "position": [0, 1, 4], "look_at": [0, 0.5, 0], "fov": 40, "resolution": [16, 12] }"#;
const MATERIALS: &str =
    r#""materials": { "white": { "type": "diffuse", "albedo": [0.7, 0.7, 0.7] } }"#;
const QUAD: &str = r#"{ "type": "quad", "corner": [-1, 0, -1], "edge_u": [2, 0, 0], "edge_v": [0, 0, 2], "material": "white" }"#;

const LIGHTS: &str =
    r#""lights": [ { "type": "point", "position": [0, 2, 1], "intensity": [2, 2, 2] } ]"#;

/// A scene from its top-level members, one per line.
fn scene(members: &[&str]) -> String {
    format!("{{\n  {}\n}}\n", members.join(",\n  "))
}

fn shapes(list: &[&str]) -> String {
    format!("\"shapes\": [\n    {}\n  ]", list.join(",\n    "))
}

struct Case {
    name: &'static str,
    text: String,
    /// Other files beside the scene: (name, bytes).
    files: Vec<(&'static str, Vec<u8>)>,
    /// The JSON path the message must name.
    path: &'static str,
    /// Text in the scene whose line the message must give, with a column inside it; None where the loader
    /// cannot know the place.
    anchor: Option<&'static str>,
    /// Words the message must contain.
    says: &'static [&'static str],
}

fn cases() -> Vec<Case> {
    let sphere_gold =
        r#"{ "type": "sphere", "center": [0, 1, 0], "radius": 0.3, "material": "gold" }"#;
    let obj = |file: &str| format!(r#"{{ "type": "obj", "file": "{file}", "material": "white" }}"#);
    vec![
        Case {
            name: "unknown field",
            text: scene(&[
                r#""camera": { "position": [0, 1, 4], "look_at": [0, 0.5, 0], "fovv": 40, "resolution": [16, 12] }"#,
            ]),
            files: vec![],
            path: "camera.fovv",
            anchor: Some(r#""fovv": 40"#),
            says: &["unknown field", "fovv"],
        },
        Case {
            name: "missing required field",
            text: scene(&[
                CAMERA,
                MATERIALS,
                &shapes(&[
                    r#"{ "type": "quad", "corner": [-1, 0, -1], "edge_u": [2, 0, 0], "edge_v": [0, 0, 2] }"#,
                ]),
            ]),
            files: vec![],
            path: "shapes[0]",
            anchor: Some(
                r#"{ "type": "quad", "corner": [-1, 0, -1], "edge_u": [2, 0, 0], "edge_v": [0, 0, 2] }"#,
            ),
            says: &["missing field", "material"],
        },
        Case {
            name: "wrong type",
            text: scene(&[
                r#""camera": { "position": [0, 1, 4], "look_at": [0, 0.5, 0], "fov": "wide", "resolution": [16, 12] }"#,
            ]),
            files: vec![],
            path: "camera.fov",
            anchor: Some(r#""wide""#),
            says: &["invalid type", "wide"],
        },
        Case {
            // inside a shape (an object tagged by "type"), the message names the field and points at it
            name: "wrong type in a shape",
            text: scene(&[
                CAMERA,
                MATERIALS,
                &shapes(&[
                    r#"{ "type": "sphere", "center": [0, 1, 0], "radius": "big", "material": "white" }"#,
                ]),
            ]),
            files: vec![],
            path: "shapes[0].radius",
            anchor: Some(r#""big""#),
            says: &["invalid type", "big"],
        },
        Case {
            name: "non-finite number",
            text: scene(&[
                r#""camera": { "position": [0, 1e39, 4], "look_at": [0, 0.5, 0], "fov": 40, "resolution": [16, 12] }"#,
            ]),
            files: vec![],
            path: "camera.position[1]",
            anchor: Some("1e39"),
            says: &["not finite"],
        },
        Case {
            name: "non-finite number in a shape",
            text: scene(&[
                CAMERA,
                MATERIALS,
                &shapes(&[
                    r#"{ "type": "sphere", "center": [0, 1e39, 0], "radius": 0.3, "material": "white" }"#,
                ]),
            ]),
            files: vec![],
            path: "shapes[0].center[1]",
            anchor: Some("1e39"),
            says: &["1e39", "not finite"],
        },
        Case {
            name: "unknown material name",
            text: scene(&[CAMERA, MATERIALS, &shapes(&[QUAD, sphere_gold])]),
            files: vec![],
            path: "shapes[1].material",
            anchor: Some(r#""gold""#),
            says: &["unknown material", "gold"],
        },
        Case {
            name: "missing OBJ file",
            text: scene(&[CAMERA, MATERIALS, &shapes(&[&obj("meshes/bunny.obj")])]),
            files: vec![],
            path: "shapes[0].file",
            anchor: Some(r#""meshes/bunny.obj""#),
            says: &["bunny.obj", "no such file"],
        },
        Case {
            name: "binary garbage as OBJ",
            text: scene(&[CAMERA, MATERIALS, &shapes(&[&obj("garbage.obj")])]),
            files: vec![(
                "garbage.obj",
                b"\x00\x01\x02garbage\xff\xfe\x80\n\x7f".to_vec(),
            )],
            path: "shapes[0].file",
            anchor: Some(r#""garbage.obj""#),
            says: &["garbage.obj", "OBJ"],
        },
        Case {
            name: "OBJ without faces",
            text: scene(&[CAMERA, MATERIALS, &shapes(&[&obj("notes.obj")])]),
            files: vec![("notes.obj", b"this is not a mesh\nv 1 2 3\n".to_vec())],
            path: "shapes[0].file",
            anchor: Some(r#""notes.obj""#),
            says: &["notes.obj", "no faces"],
        },
        Case {
            name: "OBJ face index out of range",
            text: scene(&[CAMERA, MATERIALS, &shapes(&[&obj("bad.obj")])]),
            files: vec![("bad.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n".to_vec())],
            path: "shapes[0].file",
            anchor: Some(r#""bad.obj""#),
            says: &["bad.obj", "index"],
        },
        Case {
            name: "invalid JSON syntax",
            text: scene(&[
                CAMERA,
                r#""materials": { "white": { "type": "diffuse" "albedo": [0.7, 0.7, 0.7] } }"#,
            ]),
            files: vec![],
            path: "materials.white",
            anchor: Some(r#""albedo""#),
            says: &["expected"],
        },
        Case {
            name: "unknown shape type",
            text: scene(&[
                CAMERA,
                MATERIALS,
                &shapes(&[r#"{ "type": "torus", "center": [0, 1, 0], "material": "white" }"#]),
            ]),
            files: vec![],
            path: "shapes[0].type",
            anchor: Some(r#""torus""#),
            says: &["unknown variant", "torus"],
        },
    ]
}

/// (line, column), 1-based, of byte offset `at` of `text`.
fn line_col(text: &str, at: usize) -> (usize, usize) {
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    (line, at - before.rfind('\n').map_or(0, |p| p + 1) + 1)
}

/// Whether (line, col) points into `anchor`, from its first character to just past its last.
fn points_at(text: &str, anchor: &str, line: usize, col: usize) -> bool {
    let at = text
        .find(anchor)
        .unwrap_or_else(|| panic!("anchor {anchor} not in the scene"));
    assert_eq!(
        text.matches(anchor).count(),
        1,
        "anchor {anchor} is ambiguous"
    );
    let (l, first) = line_col(text, at);
    line == l && (first..=first + anchor.len()).contains(&col)
}

fn veach() -> Command {
    Command::new(env!("CARGO_BIN_EXE_veach"))
}

/// Every file below `dir`, with its contents.
fn listing(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            let bytes = std::fs::read(&p).unwrap();
            (p, bytes)
        })
        .collect();
    out.sort();
    out
}

#[test]
fn bad_scenes_fail_with_one_precise_message_and_write_nothing() {
    for case in cases() {
        let dir = tempfile::tempdir().unwrap();
        let scene_path = dir.path().join("scene.json");
        std::fs::write(&scene_path, &case.text).unwrap();
        for (name, bytes) in &case.files {
            std::fs::write(dir.path().join(name), bytes).unwrap();
        }
        let out_dir = dir.path().join("out");
        std::fs::create_dir(&out_dir).unwrap();
        let keep = out_dir.join("keep.exr");
        std::fs::write(&keep, b"an earlier render").unwrap();
        let before = listing(&out_dir);
        // once onto an existing output file, once onto a new one
        for target in [keep.clone(), out_dir.join("new.exr")] {
            let out = veach()
                .arg("render")
                .arg(&scene_path)
                .arg("-o")
                .arg(&target)
                .args(["--spp", "1", "--quiet"])
                .output()
                .unwrap();
            let what = format!("{} (output {})", case.name, target.display());
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert!(!out.status.success(), "{what}: exit status {}", out.status);
            let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
            assert_eq!(
                lines.len(),
                1,
                "{what}: expected one message, got:\n{stderr}"
            );
            let msg = lines[0];
            let head = format!("error: {}", scene_path.display());
            assert!(
                msg.starts_with(&head),
                "{what}: {msg:?} does not start with {head:?}"
            );
            let rest = &msg[head.len()..];
            let after_place = match case.anchor {
                Some(anchor) => {
                    // ":LINE:COL: " right after the file name
                    let mut it = rest.splitn(4, ':');
                    let (empty, l, c) = (it.next(), it.next(), it.next());
                    assert_eq!(empty, Some(""), "{what}: {msg:?}");
                    let l: usize = l
                        .and_then(|l| l.parse().ok())
                        .unwrap_or_else(|| panic!("{what}: no line number in {msg:?}"));
                    let c: usize = c
                        .and_then(|c| c.parse().ok())
                        .unwrap_or_else(|| panic!("{what}: no column number in {msg:?}"));
                    assert!(
                        points_at(&case.text, anchor, l, c),
                        "{what}: {msg:?} points at {l}:{c}, not at {anchor}"
                    );
                    it.next().unwrap_or("")
                }
                None => rest.strip_prefix(':').unwrap_or(rest),
            };
            let path = format!(" {}: ", case.path);
            assert!(
                after_place.starts_with(&path),
                "{what}: {msg:?} does not name the JSON path {:?} after the place",
                case.path
            );
            for word in case.says {
                assert!(msg.contains(word), "{what}: {msg:?} does not say {word:?}");
            }
            assert_eq!(
                listing(&out_dir),
                before,
                "{what}: the output folder changed (files written or the existing output touched)"
            );
        }
    }
}

#[test]
fn unreadable_scene_and_missing_output_folder_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nowhere.json");
    let out = veach()
        .arg("render")
        .arg(&missing)
        .arg("-o")
        .arg(dir.path().join("x.exr"))
        .arg("-q")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.starts_with(&format!("error: {}: ", missing.display()))
            && stderr.contains("cannot read"),
        "{stderr}"
    );
    // a valid scene with an output folder that does not exist: refused before rendering
    let scene_path = dir.path().join("ok.json");
    std::fs::write(
        &scene_path,
        scene(&[CAMERA, MATERIALS, &shapes(&[QUAD]), LIGHTS]),
    )
    .unwrap();
    let out = veach()
        .arg("render")
        .arg(&scene_path)
        .arg("-o")
        .arg(dir.path().join("no/such/folder/x.exr"))
        .arg("-q")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.starts_with("error: ") && stderr.contains("does not exist"),
        "{stderr}"
    );
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "only the scene file remains: {names:?}");
}

#[test]
fn a_valid_minimal_scene_writes_exr_and_png() {
    let dir = tempfile::tempdir().unwrap();
    let scene_path = dir.path().join("minimal.json");
    std::fs::write(
        &scene_path,
        scene(&[CAMERA, MATERIALS, &shapes(&[QUAD]), LIGHTS]),
    )
    .unwrap();
    let out_dir = dir.path().join("out");
    std::fs::create_dir(&out_dir).unwrap();
    let exr = out_dir.join("minimal.exr");
    let out = veach()
        .arg("render")
        .arg(&scene_path)
        .arg("-o")
        .arg(&exr)
        .args(["--spp", "4", "--quiet", "--threads", "2"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit status {}: {stderr}", out.status);
    assert!(!stderr.contains("error"), "{stderr}");
    // exactly the two images, no temporary files left behind
    let mut names: Vec<String> = std::fs::read_dir(&out_dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["minimal.exr", "minimal.png"]);
    let exr_bytes = std::fs::read(&exr).unwrap();
    assert_eq!(
        &exr_bytes[..4],
        &[0x76, 0x2f, 0x31, 0x01],
        "not an OpenEXR file"
    );
    let png = std::fs::read(out_dir.join("minimal.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "not a PNG file");
    let (w, h) = (
        u32::from_be_bytes(png[16..20].try_into().unwrap()),
        u32::from_be_bytes(png[20..24].try_into().unwrap()),
    );
    assert_eq!((w, h), (16, 12), "PNG size");
    // the EXR holds the render: 16 × 12 RGB pixels, lit somewhere
    let img = exr::prelude::read_first_rgba_layer_from_file(
        &exr,
        |res, _| vec![[0f32; 3]; res.width() * res.height()],
        |px: &mut Vec<[f32; 3]>, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            px[pos.y() * 16 + pos.x()] = [r, g, b];
        },
    )
    .unwrap();
    let size = img.layer_data.size;
    assert_eq!((size.width(), size.height()), (16, 12), "EXR size");
    let pixels = &img.layer_data.channel_data.pixels;
    assert!(pixels
        .iter()
        .all(|p| p.iter().all(|c| c.is_finite() && *c >= 0.0)));
    assert!(
        pixels.iter().any(|p| p[0] > 0.0),
        "the quad under the light is lit"
    );
}
