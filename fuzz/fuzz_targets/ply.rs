//! The PLY reader on arbitrary bytes (ASCII and binary headers alike): a mesh or an error message, never a
//! panic, a hang or an allocation beyond what the input could describe.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = veach::scene_file::ply::parse_ply(data);
});
