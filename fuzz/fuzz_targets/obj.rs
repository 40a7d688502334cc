//! Fuzz target: checks::obj (its contract is stated there).
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::obj(data));
