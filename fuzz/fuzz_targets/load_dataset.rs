//! Fuzzes the dataset reader: the input split at the first zero byte becomes `manifest.json`
//! and `frames.jsonl` beside one valid 4x4 frame (`rgb/000000.png`, `depth/000000.png`,
//! `semantic/000000.png`); opening it and preparing it as training data must give data or a
//! typed error, never a panic.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;

fn dataset() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = tempfile::tempdir().map(|d| d.keep()).unwrap_or_else(|_| std::env::temp_dir());
        for sub in ["rgb", "depth", "semantic"] {
            let _ = std::fs::create_dir_all(dir.join(sub));
        }
        let _ = image::RgbImage::new(4, 4).save(dir.join("rgb/000000.png"));
        let depth: image::ImageBuffer<image::Luma<u16>, Vec<u16>> =
            image::ImageBuffer::from_pixel(4, 4, image::Luma([1000]));
        let _ = depth.save(dir.join("depth/000000.png"));
        let ids: image::ImageBuffer<image::Luma<u16>, Vec<u16>> =
            image::ImageBuffer::from_pixel(4, 4, image::Luma([1]));
        let _ = ids.save(dir.join("semantic/000000.png"));
        dir
    })
}

fuzz_target!(|data: &[u8]| {
    let dir = dataset();
    let mut parts = data.splitn(2, |&b| b == 0);
    let manifest = parts.next().unwrap_or_default();
    let frames = parts.next().unwrap_or_default();
    if std::fs::write(dir.join("manifest.json"), manifest).is_err()
        || std::fs::write(dir.join("frames.jsonl"), frames).is_err()
    {
        return;
    }
    let _ = usanet::map::InMemoryData::from_dataset(dir);
});
