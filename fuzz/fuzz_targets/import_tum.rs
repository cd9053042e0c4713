//! Fuzzes the TUM RGB-D importer's lists: the input split at the first two zero bytes becomes
//! `rgb.txt`, `depth.txt` and `groundtruth.txt` beside one valid 4x4 frame; never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(dir) = tempfile::tempdir() else { return };
    let root = dir.path();
    let mut parts = data.splitn(3, |&b| b == 0);
    let files = ["rgb.txt", "depth.txt", "groundtruth.txt"];
    for name in files {
        let _ = std::fs::write(root.join(name), parts.next().unwrap_or_default());
    }
    let _ = std::fs::create_dir(root.join("rgb"));
    let _ = std::fs::create_dir(root.join("depth"));
    let _ = image::RgbImage::new(4, 4).save(root.join("rgb/1.png"));
    let depth: image::ImageBuffer<image::Luma<u16>, Vec<u16>> =
        image::ImageBuffer::from_pixel(4, 4, image::Luma([5000]));
    let _ = depth.save(root.join("depth/1.png"));
    let options = usanet::import::ImportOptions {
        max_frames: Some(4),
        ..Default::default()
    };
    let _ = usanet::import::import_tum(root, &root.join("out"), &options);
});
