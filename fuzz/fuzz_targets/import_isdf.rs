//! Fuzzes the iSDF importer: the input split at the first zero byte becomes `traj.txt` and the
//! camera JSON beside one valid 4x4 frame; never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(dir) = tempfile::tempdir() else { return };
    let root = dir.path();
    let mut parts = data.splitn(2, |&b| b == 0);
    let _ = std::fs::write(root.join("traj.txt"), parts.next().unwrap_or_default());
    let _ = std::fs::write(root.join("camera.json"), parts.next().unwrap_or_default());
    let _ = image::RgbImage::new(4, 4).save(root.join("frame000000.png"));
    let depth: image::ImageBuffer<image::Luma<u16>, Vec<u16>> =
        image::ImageBuffer::from_pixel(4, 4, image::Luma([1000]));
    let _ = depth.save(root.join("depth000000.png"));
    let options = usanet::import::ImportOptions {
        max_frames: Some(4),
        ..Default::default()
    };
    let _ = usanet::import::import_isdf(root, None, &root.join("out"), &options);
});
