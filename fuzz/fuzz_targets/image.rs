//! Fuzz target: prtref::fuzz_checks::image (its contract is stated there).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| prtref::fuzz_checks::image(data));
