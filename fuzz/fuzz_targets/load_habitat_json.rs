//! Fuzzes the Habitat scene-instance loader with arbitrary JSON text against a small dataset
//! (one object template whose asset is a tiny valid glTF): never a panic.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;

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
        let _ = std::fs::write(dir.join("tri.object_config.json"), r#"{"render_asset":"tri.gltf"}"#);
        let _ = std::fs::write(
            dir.join("f.scene_dataset_config.json"),
            r#"{"objects":{"paths":{".json":["."]}},"stages":{"paths":{".json":["."]}}}"#,
        );
        dir
    })
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let path = dataset().join("fuzz.scene_instance.json");
    if std::fs::write(&path, text).is_ok() {
        let _ = usanet::scene::load_scene(&path, None);
    }
});
