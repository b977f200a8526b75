//! Scene files. `.json` is veach's own format (see docs/scene-format.md). Errors name the file, the JSON
//! path of the offending value and, where the parser knows it, the line and column.

mod json;
mod locate;
mod obj;
pub mod ply;

use crate::scene::Scene;
use std::fmt;
use std::path::{Path, PathBuf};

/// A scene that could not be loaded: where and why.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    pub file: PathBuf,
    /// JSON path of the value at fault, e.g. `shapes[3].material` (empty for the whole document).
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
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("json") => json::load(path),
        _ => Err(SceneError {
            file: path.to_path_buf(),
            path: String::new(),
            line: None,
            column: None,
            message: "unknown scene format: expected a .json file".into(),
        }),
    }
}

/// Parses a JSON scene from a string; `path` names it in errors and anchors relative file paths.
pub fn load_json_str(text: &str, path: &Path) -> Result<(Scene, Warnings), SceneError> {
    json::load_str(text, path)
}
