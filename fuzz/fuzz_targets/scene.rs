//! Fuzz target: checks::scene_toml, with mesh and texture names resolved against
//! the repository's models/ (its contract is stated there).
#![no_main]

#[path = "../checks.rs"]
mod checks;

use std::path::Path;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    checks::scene_toml(data, &Path::new(env!("CARGO_MANIFEST_DIR")).join("../models"))
});
