//! Fuzzes the Record3D importer: any bytes as an `.r3d` file must import or give a typed
//! error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(dir) = tempfile::tempdir() else { return };
    let input = dir.path().join("scan.r3d");
    if std::fs::write(&input, data).is_err() {
        return;
    }
    let options = usanet::import::ImportOptions {
        max_frames: Some(4),
        ..Default::default()
    };
    let _ = usanet::import::import_r3d(&input, &dir.path().join("out"), &options);
});
