//! Scene files. `.json` is veach's own format (see docs/scene-format.md), `.xml` a Mitsuba 3 scene (the
//! subset in docs/mitsuba.md). Errors name the file, the place of the offending value (a JSON path, or an
//! XML element such as `<shape type="obj">`) and, where the parser knows it, the line and column.

mod json;
mod locate;
pub mod mitsuba;
pub mod obj;
pub mod ply;
mod shared;

pub use obj::{load_obj, parse_obj, ObjError, ObjMesh};

use crate::scene::Scene;
use std::cell::RefCell;
use std::fmt;
use std::path::{Path, PathBuf};

thread_local! {
    /// The files read by the scene load under way on this thread, when [`load_with_inputs`] records them.
    static INPUTS: RefCell<Option<Vec<PathBuf>>> = const { RefCell::new(None) };
}

/// Notes that the scene being loaded is made from `path` too (a mesh, a texture, an included XML file), so
/// that [`load_with_inputs`] can name it. Does nothing outside such a load.
pub(crate) fn note_input(path: &Path) {
    INPUTS.with(|i| {
        if let Some(v) = i.borrow_mut().as_mut() {
            if !v.iter().any(|p| p == path) {
                v.push(path.to_path_buf());
            }
        }
    });
}

/// [`load_with`], and the other files the scene is made from: meshes, textures and included XML files, each
/// once, in the order they were first read (as the scene file names them, joined to its folder). A reference
/// render hashes them with the scene file, so that a changed mesh is a changed scene.
pub fn load_with_inputs(
    path: &Path,
    defines: &[(String, String)],
) -> Result<(Scene, Warnings, Vec<PathBuf>), SceneError> {
    let outer = INPUTS.with(|i| i.replace(Some(Vec::new())));
    let loaded = load_with(path, defines);
    let inputs = INPUTS.with(|i| i.replace(outer)).unwrap_or_default();
    loaded.map(|(scene, warnings)| (scene, warnings, inputs))
}

/// A scene that could not be loaded: where and why.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    pub file: PathBuf,
    /// JSON path of the value at fault, e.g. `shapes[3].material`, or the XML element, e.g.
    /// `<shape type="obj">` (empty for the whole document).
    pub path: String,
    pub line: Option<usize>,
    pub column: Option<usize>,
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
            if let Some(c) = self.column {
                write!(f, ":{c}")?;
            }
        }
        if !self.path.is_empty() {
            write!(f, ": {}", self.path)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for SceneError {}

/// Warnings collected while loading (e.g. degenerate triangles dropped).
pub type Warnings = Vec<String>;

/// Loads a scene, choosing the format by extension.
pub fn load(path: &Path) -> Result<(Scene, Warnings), SceneError> {
    load_with(path, &[])
}

/// Loads a scene with `-D NAME=VALUE` parameters (`$NAME` substitution, Mitsuba XML only).
pub fn load_with(
    path: &Path,
    defines: &[(String, String)],
) -> Result<(Scene, Warnings), SceneError> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    let fail = |message: String| SceneError {
        file: path.to_path_buf(),
        path: String::new(),
        line: None,
        column: None,
        message,
    };
    match ext.as_deref() {
        Some("json") if !defines.is_empty() => Err(fail(
            "-D NAME=VALUE sets parameters of Mitsuba XML scenes; this is a JSON scene".into(),
        )),
        Some("json") => json::load(path),
        Some("xml") => mitsuba::load(path, defines),
        _ => Err(fail(
            "unknown scene format: expected a .json (veach) or .xml (Mitsuba 3) file".into(),
        )),
    }
}

/// Parses a JSON scene from a string; `path` names it in errors and anchors relative file paths.
pub fn load_json_str(text: &str, path: &Path) -> Result<(Scene, Warnings), SceneError> {
    json::load_str(text, path)
}

/// Parses a Mitsuba 3 XML scene from a string; `path` names it in errors and anchors relative file paths.
pub fn load_xml_str(
    text: &str,
    path: &Path,
    defines: &[(String, String)],
) -> Result<(Scene, Warnings), SceneError> {
    mitsuba::load_str(text, path, defines)
}
