//! Fuzzes the episodes file reader (gzipped or plain JSON, Habitat's ObjectNav layout): any
//! bytes must give an episode set or a typed error, never a panic.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = usanet::env::EpisodeSet::from_bytes(data, Path::new("/nonexistent/fuzz.json.gz"));
});
