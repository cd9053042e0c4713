//! Fuzzes the `.npy` feature reader: any bytes must give a float32 array or a typed error,
//! never a panic.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(a) = usanet::import::parse_npy(data, Path::new("fuzz.npy")) {
        assert_eq!(a.data.len(), a.shape.iter().product::<usize>());
    }
});
