//! Fuzzes the glTF/GLB reader: any bytes must give objects or a typed error, never a panic.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = usanet::scene::read_gltf_bytes(data, Path::new("/nonexistent/fuzz.glb"));
});
