//! The malformed-input corpus in tests/malformed/ (written by tests/malformed/generate.py): scene files with
//! wrong types, unknown fields, bad references, unrepresentable or huge numbers, bad resolutions; OBJ meshes
//! with bad indices, NaN or huge coordinates, degenerate or no triangles, binary garbage, garbage MTL files;
//! PNG and EXR textures that are truncated, empty, garbage, misnamed, huge or out of range. Each file is
//! loaded through the library (`veach::scene_file::load`) under a time limit, so a hang fails like a panic;
//! each must either load with the expected warning or fail with one message naming the file, the place
//! (line and column in the scene, the JSON path; in an OBJ file the line tobj was reading, or the object and
//! vertex of a bad value) and the problem. A few go through
//! the `veach` binary as well. Expected line numbers follow from the corpus layout (generate.py puts the
//! camera on line 2, render on 3, materials on 4, shapes on 5, lights on 6), not from veach.
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::mpsc;
use std::time::Duration;

/// How long one file may take to load.
const TIMEOUT: Duration = Duration::from_secs(20);

enum Outcome {
    /// Refused: the message must contain every substring.
    Error,
    /// Loaded with a warning containing every substring.
    Warning,
    /// Loaded without warnings.
    Clean,
}
use Outcome::*;

struct Row {
    file: &'static str,
    outcome: Outcome,
    /// `FILE:LINE:` (FILE relative to tests/malformed, the scene's), where known, with a text on that line
    /// at which the column must point.
    place: Option<(usize, &'static str)>,
    says: &'static [&'static str],
}

const fn row(
    file: &'static str,
    outcome: Outcome,
    place: Option<(usize, &'static str)>,
    says: &'static [&'static str],
) -> Row {
    Row {
        file,
        outcome,
        place,
        says,
    }
}

const OBJ_FILE: Option<(usize, &str)> = Some((5, "\"meshes/"));
const TEXTURE: Option<(usize, &str)> = Some((4, "\"textures/"));

#[rustfmt::skip]
const ROWS: &[Row] = &[
    // scene files
    row("scene-wrong-type.json", Error, Some((2, "\"wide\"")), &["camera.fov", "invalid type", "wide"]),
    row("scene-wrong-type-in-shape.json", Error, Some((5, "\"origin\"")), &["shapes[0].corner", "invalid type", "origin"]),
    row("scene-unknown-field.json", Error, Some((5, "\"colour\": 1")), &["shapes[0].colour", "unknown field `colour`"]),
    row("scene-unknown-top-level.json", Error, Some((3, "\"rendr\": {\"spp\": 1}")), &["rendr", "unknown field `rendr`"]),
    row("scene-bad-material-reference.json", Error, Some((5, "\"gold\"")), &["shapes[0].material", "unknown material \"gold\""]),
    row("scene-unknown-shape-type.json", Error, Some((5, "\"torus\"")), &["shapes[0].type", "unknown variant `torus`", "sphere"]),
    row("scene-missing-type.json", Error, Some((6, "{\"position\"")), &["lights[0]", "missing field `type`"]),
    row("scene-huge-number.json", Error, Some((6, "1e39")), &["lights[0].intensity[1]", "1e39", "not finite"]),
    row("scene-overflowing-number.json", Error, Some((2, "1e999")), &["camera.fov", "number out of range"]),
    row("scene-nan-literal.json", Error, Some((2, "NaN")), &["camera.fov", "JSON has no NaN"]),
    row("scene-huge-coordinate.json", Error, Some((5, "{\"type\": \"quad\"")), &["shapes[0]", "-1e30", "outside the supported extent", "1e9"]),
    row("scene-huge-after-transform.json", Error, Some((5, "[{\"scale\": 1e12}]")), &["shapes[0].transform", "1e12", "outside the supported extent"]),
    row("scene-overflowing-transform.json", Error, Some((5, "[{\"scale\": 1e20}]")), &["shapes[0].transform", "scales by too much", "determinant"]),
    row("scene-too-bright.json", Error, Some((6, "[2, 1e30, 2]")), &["lights[0].intensity", "1e30", "too bright", "1e15"]),
    row("scene-huge-light-position.json", Error, Some((6, "[0, 2e12, 1]")), &["lights[0].position", "2e12", "outside the supported extent"]),
    row("scene-negative-resolution.json", Error, Some((2, "-8")), &["camera.resolution[0]", "invalid value", "-8"]),
    row("scene-zero-resolution.json", Error, Some((2, "[0, 10]")), &["camera.resolution", "0x10 is outside 1x1 … 32768x32768"]),
    row("scene-absurd-resolution.json", Error, Some((2, "[100000, 100000]")), &["camera.resolution", "100000x100000 is outside"]),
    row("scene-zero-spp.json", Error, Some((3, "0}")), &["render.spp", "at least 1"]),
    row("scene-huge-spp.json", Error, Some((3, "1099511627776")), &["render.spp", "invalid value", "1099511627776"]),
    row("scene-absurd-depth.json", Error, Some((3, "1000000")), &["render.max_depth", "1000000 is outside 1 … 1024"]),
    row("scene-zero-radius.json", Error, Some((5, "0, \"material\"")), &["shapes[0].radius", "must be positive"]),
    row("scene-singular-transform.json", Error, Some((5, "[{\"scale\": [1, 0, 1]}]")), &["shapes[0].transform", "singular"]),
    row("scene-syntax-error.json", Error, Some((4, "\"albedo\"")), &["materials.white", "expected `,` or `}`"]),
    row("scene-truncated.json", Error, None, &["EOF while parsing"]),
    row("scene-deep-nesting.json", Error, None, &["lights[0]", "recursion limit exceeded"]),
    row("scene-empty.json", Error, None, &["the scene file is empty"]),
    row("scene-not-an-object.json", Error, None, &["not a JSON scene", "expected an object"]),
    row("scene-binary-garbage.json", Error, None, &["not a JSON scene", "not UTF-8", "line 1"]),
    // OBJ meshes, parsed by tobj: the scene's place (shapes[0].file), then the OBJ file's line where tobj
    // reports one. tobj checks face indices only when an object ends (at `o`/`g` or the end of the file),
    // so those rows name the line where the object ended; value checks after parsing name the object and
    // the vertex, numbered as tobj does in order of first use by the faces (`f 1 2 3` uses v 1, 2, 3).
    row("obj-index-out-of-range.json", Error, OBJ_FILE, &["shapes[0].file", "meshes/index-out-of-range.obj:4: ", "in the last object (ending at line 4, the end of the file)", "vertex position that does not exist"]),
    row("obj-index-before-object.json", Error, OBJ_FILE, &["meshes/index-before-object.obj:5: ", "in the object ending before line 5, `o second`", "vertex position that does not exist"]),
    row("obj-zero-index.json", Error, OBJ_FILE, &["meshes/zero-index.obj:4: ", "last object", "vertex position that does not exist", "index 0"]),
    row("obj-negative-index.json", Error, OBJ_FILE, &["meshes/negative-index.obj:4: ", "last object", "vertex position that does not exist", "negative index reaching before the first"]),
    row("obj-normal-index.json", Error, OBJ_FILE, &["meshes/normal-index.obj:5: ", "last object", "normal that does not exist"]),
    row("obj-overflowing-index.json", Error, OBJ_FILE, &["meshes/overflowing-index.obj:6: ", "last object", "tobj panicked", "index arithmetic overflows"]),
    row("obj-nan-coordinate.json", Error, OBJ_FILE, &["meshes/nan-coordinate.obj: ", "object `unnamed_object`: vertex 2 of 3", "position (1.0, NaN, 0.0)", "not finite"]),
    row("obj-inf-coordinate.json", Error, OBJ_FILE, &["meshes/inf-coordinate.obj: ", "object `unnamed_object`: vertex 3 of 3", "position (0.0, inf, 1.0)", "not finite"]),
    row("obj-huge-coordinate.json", Error, OBJ_FILE, &["meshes/huge-coordinate.obj: ", "object `unnamed_object`: vertex 2 of 3", "1e30", "outside the supported extent"]),
    row("obj-bad-number.json", Error, OBJ_FILE, &["meshes/bad-number.obj:2: ", "`v 1 0 zero`", "vertex position must be `v x y z`", "with numbers"]),
    row("obj-short-vertex.json", Error, OBJ_FILE, &["meshes/short-vertex.obj:2: ", "`v 1 0`", "vertex position must be `v x y z`"]),
    row("obj-comment-after-vertex.json", Error, OBJ_FILE, &["meshes/comment-after-vertex.obj:1: ", "`v 0 0 0 # origin`", "wrong count of numbers", "no comment after a statement"]),
    // tobj reads a face of 2 vertices as a line and drops it: the file has no faces left
    row("obj-short-face.json", Error, OBJ_FILE, &["meshes/short-face.obj: ", "no faces of 3 or more vertices in 4 line(s)", "faces of 1 or 2 vertices"]),
    row("obj-bad-corner.json", Error, OBJ_FILE, &["meshes/bad-corner.obj:4: ", "`f 1/1/1/1 2 3`", "face corner is not"]),
    row("obj-empty.json", Error, OBJ_FILE, &["meshes/empty.obj: ", "empty (0 bytes)"]),
    row("obj-no-faces.json", Error, OBJ_FILE, &["meshes/no-faces.obj: ", "no faces of 3 or more vertices in 4 line(s)"]),
    row("obj-binary-garbage.json", Error, OBJ_FILE, &["meshes/binary-garbage.obj:2: ", "not an OBJ text file", "not UTF-8"]),
    row("obj-text-garbage.json", Error, OBJ_FILE, &["meshes/text-garbage.obj: ", "no faces of 3 or more vertices in 2 line(s)"]),
    row("obj-missing-file.json", Error, OBJ_FILE, &["meshes/nowhere.obj: ", "no such file"]),
    row("obj-only-degenerate.json", Warning, None, &["obj-only-degenerate.json: shapes[0]: ", "all 2 triangle(s) are degenerate", "empty"]),
    row("obj-some-degenerate.json", Warning, None, &["obj-some-degenerate.json: shapes[0]: ", "dropped 1 degenerate triangle(s)", "of 2"]),
    row("obj-partial-normals.json", Warning, None, &["meshes/partial-normals.obj: ", "object `unnamed_object`", "only 1 of 3 vertices have normals", "ignored"]),
    // tobj ignores statements it does not know (here free-form curves) silently
    row("obj-unsupported.json", Clean, None, &[]),
    // materials are the scene's: an MTL file is never read, garbage, missing or one tobj's MTL parser
    // panics on
    row("obj-garbage-mtl.json", Clean, None, &[]),
    row("obj-missing-mtl.json", Clean, None, &[]),
    row("obj-short-colour-mtl.json", Clean, None, &[]),
    // textures
    row("texture-truncated-png.json", Error, TEXTURE, &["materials.white.albedo.texture", "textures/truncated.png: ", "truncated or corrupt"]),
    row("texture-truncated-exr.json", Error, TEXTURE, &["textures/truncated.exr: ", "truncated or corrupt"]),
    row("texture-empty-png.json", Error, TEXTURE, &["textures/empty.png: ", "empty (0 bytes)"]),
    row("texture-empty-exr.json", Error, TEXTURE, &["textures/empty.exr: ", "empty (0 bytes)"]),
    row("texture-garbage-png.json", Error, TEXTURE, &["textures/garbage.png: ", "not a PNG image"]),
    row("texture-garbage-exr.json", Error, TEXTURE, &["textures/garbage.exr: ", "not an OpenEXR image"]),
    row("texture-png-named-exr.json", Error, TEXTURE, &["textures/png-named.exr: ", "PNG image", "ends in .exr"]),
    row("texture-exr-named-png.json", Error, TEXTURE, &["textures/exr-named.png: ", "OpenEXR image", "ends in .png"]),
    row("texture-texture-bmp.json", Error, TEXTURE, &["textures/texture.bmp: ", "unsupported image format .bmp"]),
    row("texture-nan-exr.json", Error, TEXTURE, &["textures/nan.exr: ", "non-finite"]),
    row("texture-too-bright-exr.json", Error, TEXTURE, &["textures/too-bright.exr: ", "[0, 1]"]),
    row("texture-huge-exr.json", Error, TEXTURE, &["textures/huge.exr: ", "unsupported image size 100000x100000"]),
    row("texture-huge-png.json", Error, TEXTURE, &["textures/huge.png: ", "unsupported image size 100000x100000"]),
    row("texture-missing-png.json", Error, TEXTURE, &["textures/missing.png: ", "cannot open"]),
    row("environment-garbage-exr.json", Error, Some((6, "\"textures/")), &["lights[0].file", "textures/garbage.exr: ", "not an OpenEXR image"]),
    row("good-textures.json", Clean, None, &[]),
];

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/malformed")
}

/// Loads a scene on another thread; fails the test if it takes longer than [`TIMEOUT`] or panics.
fn load_with_timeout(path: &Path) -> Result<Vec<String>, String> {
    let (tx, rx) = mpsc::channel();
    let p = path.to_path_buf();
    std::thread::spawn(move || {
        let r = veach::scene_file::load(&p)
            .map(|(_, w)| w)
            .map_err(|e| e.to_string());
        let _ = tx.send(r);
    });
    match rx.recv_timeout(TIMEOUT) {
        Ok(r) => r,
        Err(mpsc::RecvTimeoutError::Timeout) => panic!("{}: loading hangs", path.display()),
        Err(mpsc::RecvTimeoutError::Disconnected) => panic!("{}: loading panicked", path.display()),
    }
}

/// Checks that `msg` starts with `FILE:LINE:COL: ` pointing into `anchor` on that line of the scene.
fn check_place(row: &Row, path: &Path, msg: &str, line: usize, anchor: &str) {
    let head = format!("{}:{line}:", path.display());
    assert!(
        msg.starts_with(&head),
        "{}: {msg:?} does not start with {head:?}",
        row.file
    );
    let col: usize = msg[head.len()..]
        .split(':')
        .next()
        .and_then(|c| c.parse().ok())
        .unwrap_or_else(|| panic!("{}: no column in {msg:?}", row.file));
    let text = std::fs::read_to_string(path).unwrap();
    let l = text.lines().nth(line - 1).unwrap();
    let at = l
        .find(anchor)
        .unwrap_or_else(|| panic!("{}: {anchor:?} not on line {line}", row.file));
    assert_eq!(
        l.matches(anchor).count(),
        1,
        "{}: ambiguous anchor",
        row.file
    );
    // columns count characters from 1
    let first = l[..at].chars().count() + 1;
    assert!(
        (first..=first + anchor.chars().count()).contains(&col),
        "{}: {msg:?} points at column {col}, not at {anchor:?} (columns {first}…)",
        row.file
    );
}

#[test]
fn every_malformed_file_is_refused_or_handled_with_a_precise_message() {
    let dir = corpus();
    // every scene of the corpus has a row, and every row a file
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".json"))
        .collect();
    files.sort();
    let mut rows: Vec<&str> = ROWS.iter().map(|r| r.file).collect();
    rows.sort();
    assert_eq!(files, rows, "corpus files and table rows differ");
    let mut failures = Vec::new();
    for row in ROWS {
        let path = dir.join(row.file);
        let result = load_with_timeout(&path);
        let check = |text: &str, failures: &mut Vec<String>| {
            for s in row.says {
                if !text.contains(s) {
                    failures.push(format!("{}: {text:?} does not say {s:?}", row.file));
                }
            }
        };
        match (&row.outcome, &result) {
            (Error, Err(msg)) => {
                assert_eq!(msg.lines().count(), 1, "{}: {msg:?}", row.file);
                let file_head = format!("{}:", path.display());
                assert!(
                    msg.starts_with(&file_head),
                    "{}: {msg:?} does not name the file",
                    row.file
                );
                if let Some((line, anchor)) = row.place {
                    check_place(row, &path, msg, line, anchor);
                }
                check(msg, &mut failures);
            }
            (Warning, Ok(warnings)) => {
                assert_eq!(warnings.len(), 1, "{}: {warnings:?}", row.file);
                check(&warnings[0], &mut failures);
            }
            (Clean, Ok(warnings)) => {
                assert!(warnings.is_empty(), "{}: {warnings:?}", row.file)
            }
            (_, r) => failures.push(format!("{}: unexpected result {r:?}", row.file)),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// `veach render` on a few of them: exit status 1, the library's message after `error: ` and nothing else
/// on stderr, nothing written;
/// or, for a handled file, the warning and a finite image.
#[test]
fn the_command_line_refuses_with_the_same_message_and_writes_nothing() {
    let dir = corpus();
    let out = tempfile::tempdir().unwrap();
    for file in [
        "obj-zero-index.json",
        "texture-truncated-png.json",
        "scene-huge-number.json",
        "scene-binary-garbage.json",
        "scene-huge-coordinate.json",
        // tobj panics inside; the panic's own message and backtrace must not precede veach's error
        "obj-overflowing-index.json",
    ] {
        let path = dir.join(file);
        let expected = load_with_timeout(&path).expect_err(file);
        let o = Command::new(env!("CARGO_BIN_EXE_veach"))
            .arg("render")
            .arg(&path)
            .arg("-o")
            .arg(out.path().join("x.exr"))
            .args(["-q", "--spp", "1"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{file}: {err}");
        assert_eq!(err.trim_end(), format!("error: {expected}"), "{file}");
        assert_eq!(
            std::fs::read_dir(out.path()).unwrap().count(),
            0,
            "{file}: files written"
        );
    }
    let path = dir.join("obj-some-degenerate.json");
    let exr = out.path().join("deg.exr");
    let o = Command::new(env!("CARGO_BIN_EXE_veach"))
        .arg("render")
        .arg(&path)
        .arg("-o")
        .arg(&exr)
        .args(["-q", "--spp", "2"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("warning: ") && err.contains("dropped 1 degenerate triangle(s)"),
        "{err}"
    );
    let img = veach::film::output::read_exr(&exr).unwrap();
    assert!(img.layer("").unwrap().iter().all(|p| p.is_finite()));
}

/// The bundled meshes load with the triangle and vertex counts of their files, counted independently with
/// awk: triangles = Σ (corners − 2) over the `f` lines (`awk '$1=="f"{t+=NF-3} END{print t}'`), vertices
/// = distinct corner words over the `f` lines (one mesh vertex per distinct `v//vn` corner).
#[test]
fn the_bundled_meshes_load_with_the_counts_of_their_files() {
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    // (file, triangles, vertices, has normals)
    let expected = [
        ("meshes/water.obj", 32768, 16641, true),
        ("cornell-box/white.obj", 26, 52, false),
        ("cornell-box/red.obj", 2, 4, false),
        ("cornell-box/green.obj", 2, 4, false),
        ("cornell-box/light.obj", 2, 4, false),
    ];
    for (file, triangles, vertices, normals) in expected {
        let loaded = veach::scene_file::load_obj(&scenes.join(file)).unwrap();
        assert!(loaded.warnings.is_empty(), "{file}: {:?}", loaded.warnings);
        let m = loaded.mesh;
        assert_eq!(m.indices.len(), triangles, "{file}: triangles");
        assert_eq!(m.positions.len(), vertices, "{file}: vertices");
        assert_eq!(
            m.normals.as_ref().map(|n| n.len()),
            normals.then_some(vertices),
            "{file}"
        );
        assert!(m.uvs.is_none(), "{file}: no `vt` in the file");
    }
}
