//! Fuzzes the env spec reader (`envs/*.toml`): any text must give a spec or a typed error,
//! never a panic.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let _ = usanet::env::EnvSpec::from_toml(text, Path::new("/nonexistent/fuzz.toml"));
});
