//! The JSON scene parser on arbitrary bytes: any input must give a scene or a `SceneError`, never a panic,
//! a hang or an unbounded allocation. File references resolve against an empty folder, so the loaders of
//! referenced files (OBJ, PLY, textures) are reached only through their error paths here; they have
//! targets of their own.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path: PathBuf = std::env::temp_dir().join("veach-fuzz-empty").join("scene.json");
    let _ = veach::scene_file::load_json_str(text, &path);
});
