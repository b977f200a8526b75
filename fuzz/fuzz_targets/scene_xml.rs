//! The Mitsuba 3 XML loader on arbitrary text: a scene or a `SceneError`, never a panic, a hang or an
//! unbounded allocation. `<include>` and mesh files resolve against an empty folder (error paths only).
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path: PathBuf = std::env::temp_dir().join("veach-fuzz-empty").join("scene.xml");
    let _ = veach::scene_file::load_xml_str(text, &path, &[]);
});
