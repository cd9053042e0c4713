//! Fuzzes the Habitat loader's JSON: the input split at the first two zero bytes becomes the
//! `*.scene_instance.json`, an `*.object_config.json` and the `*.scene_dataset_config.json`
//! of a small dataset (the object's default asset is a tiny valid glTF; a part left empty
//! keeps a valid default). Loading the instance must give a scene or a typed error, never a
//! panic.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;

const OBJECT: &str = r#"{"render_asset":"tri.gltf"}"#;
const DATASET: &str = r#"{"objects":{"paths":{".json":["."]}},"stages":{"paths":{".json":["."]}}}"#;

fn dataset() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = tempfile::tempdir().map(|d| d.keep()).unwrap_or_else(|_| std::env::temp_dir());
        let tri: Vec<u8> = [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
            .iter()
            .flat_map(|f| f.to_le_bytes())
            .collect();
        let _ = std::fs::write(dir.join("tri.bin"), &tri);
        let _ = std::fs::write(
            dir.join("tri.gltf"),
            r#"{"asset":{"version":"2.0"},"buffers":[{"uri":"tri.bin","byteLength":36}],
               "bufferViews":[{"buffer":0,"byteLength":36}],
               "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}],
               "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
               "nodes":[{"name":"tri","mesh":0}],"scenes":[{"nodes":[0]}]}"#,
        );
        dir
    })
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let mut parts = text.splitn(3, '\0');
    let instance = parts.next().unwrap_or_default();
    let object = parts.next().filter(|s| !s.is_empty()).unwrap_or(OBJECT);
    let config = parts.next().filter(|s| !s.is_empty()).unwrap_or(DATASET);
    let dir = dataset();
    let path = dir.join("fuzz.scene_instance.json");
    if std::fs::write(dir.join("tri.object_config.json"), object).is_ok()
        && std::fs::write(dir.join("f.scene_dataset_config.json"), config).is_ok()
        && std::fs::write(&path, instance).is_ok()
    {
        let _ = usanet::scene::load_scene(&path, None);
    }
});
