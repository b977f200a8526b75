//! The OBJ loader (tobj behind veach's line-counting reader and value checks) on arbitrary bytes: a mesh
//! or an error, never a panic escaping, a hang or an unbounded allocation. MTL files are never read (the
//! loader's material callback opens nothing), so `mtllib` lines are covered here too.
//!
//! tobj's index arithmetic panics on absurd indices (overflow checks are on for tobj, as in the shipped
//! build); veach catches that panic and reports an error. libfuzzer-sys's panic hook would abort on the
//! caught panic too, so this target installs a silent hook: a panic that escapes `parse_obj` still aborts
//! the run, through libfuzzer-sys's own `catch_unwind` around the target.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::sync::Once;

static QUIET: Once = Once::new();

fuzz_target!(|data: &[u8]| {
    QUIET.call_once(|| std::panic::set_hook(Box::new(|_| {})));
    let _ = veach::scene_file::obj::parse_obj(data);
});
