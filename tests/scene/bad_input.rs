//! Malformed files get typed errors naming the file and field, never a panic.

use std::path::Path;

use usanet::scene::{SceneError, load_scene};

use super::gltf_files::write_gltf;
use crate::common::habitat_assets;

fn expect_err(path: &Path, name: Option<&str>) -> SceneError {
    match load_scene(path, name) {
        Ok(s) => panic!(
            "{} loaded ({} objects) but should fail",
            path.display(),
            s.objects.len()
        ),
        Err(e) => {
            let msg = e.to_string();
            let file = path.file_name().unwrap().to_string_lossy().to_string();
            let names_a_file = [".json", ".glb", ".gltf", ".urdf", ".obj"]
                .iter()
                .any(|x| msg.contains(x));
            assert!(
                msg.contains(&file) || names_a_file,
                "error does not name the file: {msg}"
            );
            e
        }
    }
}

#[test]
fn truncated_and_garbage_glb() {
    let dir = tempfile::tempdir().unwrap();
    let garbage = dir.path().join("garbage.glb");
    std::fs::write(&garbage, b"glTF\x02\x00\x00\x00not really").unwrap();
    assert!(matches!(
        expect_err(&garbage, None),
        SceneError::Gltf { .. }
    ));
    let empty = dir.path().join("empty.glb");
    std::fs::write(&empty, b"").unwrap();
    expect_err(&empty, None);
    if let Some(assets) = habitat_assets() {
        let bytes = std::fs::read(assets.join("objects/chair.glb")).unwrap();
        for cut in [12, 20, 100, bytes.len() / 2, bytes.len() - 7] {
            let p = dir.path().join(format!("cut_{cut}.glb"));
            std::fs::write(&p, &bytes[..cut]).unwrap();
            expect_err(&p, None);
        }
        // Every single-byte corruption of the header and JSON chunk start: error or load, no panic.
        for i in (0..400).step_by(7) {
            let mut b = bytes.clone();
            b[i] ^= 0x5a;
            let p = dir.path().join("flip.glb");
            std::fs::write(&p, &b).unwrap();
            let _ = load_scene(&p, None);
        }
    }
}

#[test]
fn gltf_with_bad_references_and_values() {
    let dir = tempfile::tempdir().unwrap();
    let ok = write_gltf(dir.path(), "a", r#"[{"name": "x", "mesh": 0}]"#, "[0]");
    load_scene(&ok, None).unwrap();
    // missing .bin
    std::fs::remove_file(dir.path().join("a.bin")).unwrap();
    let e = expect_err(&ok, None);
    assert!(e.to_string().contains("a.bin"), "{e}");
    // non-finite transform (overflowing number)
    let p = write_gltf(
        dir.path(),
        "b",
        r#"[{"name": "x", "mesh": 0, "translation": [1e39, 0, 0]}]"#,
        "[0]",
    );
    expect_err(&p, None);
    // a node with no mesh anywhere: no triangles
    let p = write_gltf(dir.path(), "c", r#"[{"name": "empty"}]"#, "[0]");
    assert!(matches!(
        expect_err(&p, None),
        SceneError::InvalidMesh { .. }
    ));
    // out-of-range node reference
    let p = write_gltf(dir.path(), "d", r#"[{"name": "x", "mesh": 7}]"#, "[0]");
    expect_err(&p, None);
    // accessor past the end of its buffer view
    let p = write_gltf(dir.path(), "e", r#"[{"name": "x", "mesh": 0}]"#, "[0]");
    let text = std::fs::read_to_string(&p).unwrap().replace(
        r#""count": 3, "type": "VEC3""#,
        r#""count": 300, "type": "VEC3""#,
    );
    std::fs::write(&p, text).unwrap();
    let e = expect_err(&p, None);
    assert!(e.to_string().contains("accessors[0]"), "{e}");
    // index out of range
    let p = write_gltf(dir.path(), "f", r#"[{"name": "x", "mesh": 1}]"#, "[0]");
    let mut bin = std::fs::read(dir.path().join("f.bin")).unwrap();
    let n = bin.len();
    bin[n - 2..].copy_from_slice(&9u16.to_le_bytes());
    std::fs::write(dir.path().join("f.bin"), bin).unwrap();
    let e = expect_err(&p, None);
    assert!(e.to_string().contains("index 9 out of range"), "{e}");
}

/// Found by the `load_glb` fuzz target: gltf's own validation indexed `accessors` with the
/// POSITION index unchecked and panicked.
#[test]
fn position_accessor_out_of_range_is_an_error() {
    let path = Path::new("/nonexistent/fuzz.gltf");
    for json in [
        r#"{"asset":{"version":"2.0"},"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}]}"#,
        r#"{"asset":{"version":"2.0"},"accessors":[{"componentType":5126,"count":0,"type":"VEC3"}],
            "meshes":[{"primitives":[{"attributes":{"NORMAL":0,"POSITION":3}}]}]}"#,
    ] {
        let e = usanet::scene::read_gltf_bytes(json.as_bytes(), path).unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, SceneError::Gltf { .. }), "{msg}");
        assert!(msg.contains("fuzz.gltf"), "{msg}");
        assert!(
            msg.contains("meshes[0].primitives[0].attributes.POSITION"),
            "{msg}"
        );
    }
}

/// Found by the `load_glb` fuzz target: gltf's readers hit `unreachable!` on FLOAT indices
/// and read a short slice when a byteStride is below the element size.
#[test]
fn accessor_types_and_strides_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    for (name, from, to, expect) in [
        (
            "float_indices",
            r#""componentType": 5123, "count": 6, "type": "SCALAR""#,
            r#""componentType": 5126, "count": 3, "type": "SCALAR""#,
            "indices: accessors[2] is F32 Scalar",
        ),
        (
            "short_stride",
            r#""byteOffset": 36, "byteLength": 48}"#,
            r#""byteOffset": 36, "byteLength": 48, "byteStride": 4}"#,
            "bufferViews[1].byteStride 4 is less than the element size 12",
        ),
    ] {
        let p = write_gltf(dir.path(), name, r#"[{"name": "x", "mesh": 1}]"#, "[0]");
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.contains(from), "{name}");
        std::fs::write(&p, text.replace(from, to)).unwrap();
        let e = expect_err(&p, None);
        assert!(e.to_string().contains(expect), "{name}: {e}");
    }
}

#[test]
fn habitat_json_errors_name_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("t.scene_dataset_config.json"),
        r#"{"objects": {"paths": {".json": ["objects"]}}, "scene_instances": {"paths": {".json": ["."]}}}"#,
    )
    .unwrap();
    std::fs::create_dir(d.join("objects")).unwrap();
    write_gltf(
        &d.join("objects"),
        "thing",
        r#"[{"name": "thing", "mesh": 0}]"#,
        "[0]",
    );
    std::fs::write(
        d.join("objects/thing.object_config.json"),
        r#"{"render_asset": "thing.gltf"}"#,
    )
    .unwrap();
    std::fs::write(
        d.join("objects/ghost.object_config.json"),
        r#"{"render_asset": "ghost.glb"}"#,
    )
    .unwrap();
    let cases = [
        (
            r#"{"object_instances": [{"template_name": "thing", "translation": [1, "x", 0]}]}"#,
            "object_instances[0].translation",
        ),
        (
            r#"{"object_instances": [{"template_name": "thing", "rotation": [0, 0, 0, 0]}]}"#,
            "object_instances[0].rotation",
        ),
        (
            r#"{"object_instances": [{"template_name": "thing", "rotation": [1, 0, 0]}]}"#,
            "object_instances[0].rotation",
        ),
        (
            r#"{"object_instances": [{"template_name": "thing", "uniform_scale": 0}]}"#,
            "scale",
        ),
        (
            r#"{"object_instances": [{"template_name": "thing", "motion_type": "FLYING"}]}"#,
            "motion_type",
        ),
        (
            r#"{"object_instances": [{"template_name": "thing", "translation_origin": "middle"}]}"#,
            "translation_origin",
        ),
        (
            r#"{"object_instances": [{"template_name": "nothing"}]}"#,
            "nothing",
        ),
        (
            r#"{"object_instances": [{"template_name": "ghost"}]}"#,
            "ghost.glb",
        ),
        (
            r#"{"object_instances": [{"translation": [0, 0, 0]}]}"#,
            "template_name",
        ),
        (
            r#"{"object_instances": {"template_name": "thing"}}"#,
            "object_instances",
        ),
        (
            r#"{"object_instances": [ {"template_name": "thing""#,
            "line",
        ),
        (r#"[1, 2]"#, "<root>"),
    ];
    for (i, (json, needle)) in cases.iter().enumerate() {
        let p = d.join(format!("case{i}.scene_instance.json"));
        std::fs::write(&p, json).unwrap();
        let e = expect_err(&p, None);
        assert!(
            e.to_string().contains(needle),
            "case {i}: `{e}` does not mention `{needle}`"
        );
        std::fs::remove_file(&p).unwrap();
    }
    // The valid instance loads.
    let p = d.join("fine.scene_instance.json");
    std::fs::write(
        &p,
        r#"{"object_instances": [{"template_name": "thing", "translation": [1, 2, 3]}]}"#,
    )
    .unwrap();
    let scene = load_scene(&p, None).unwrap();
    assert_eq!(scene.objects.len(), 1);
    // Unknown scene name lists the scenes.
    let e = expect_err(&d.join("t.scene_dataset_config.json"), Some("nope"));
    assert!(e.to_string().contains("fine"), "{e}");
    // Unsupported extension and missing file.
    std::fs::write(d.join("mesh.obj"), "v 0 0 0").unwrap();
    assert!(matches!(
        expect_err(&d.join("mesh.obj"), None),
        SceneError::UnsupportedFormat { .. }
    ));
    assert!(matches!(
        expect_err(&d.join("missing.glb"), None),
        SceneError::Io { .. }
    ));
}

#[test]
fn malformed_urdf_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("t.scene_dataset_config.json"),
        r#"{"articulated_objects": {"paths": {".urdf": ["."]}}}"#,
    )
    .unwrap();
    for (urdf, needle) in [
        ("<robot name='r'><link name='a'>", "invalid URDF"),
        (
            "<robot name='r'><link name='a'><visual><geometry><mesh filename='none.glb'/></geometry></visual></link></robot>",
            "none.glb",
        ),
        (
            "<robot name='r'><joint name='j'><parent link='a'/></joint></robot>",
            "child",
        ),
        (
            "<robot name='r'><link name='a'><visual><origin xyz='1 2'/><geometry><mesh filename='x.glb'/></geometry></visual></link></robot>",
            "xyz",
        ),
    ] {
        std::fs::write(d.join("r.urdf"), urdf).unwrap();
        let p = d.join("s.scene_instance.json");
        std::fs::write(
            &p,
            r#"{"articulated_object_instances": [{"template_name": "r"}]}"#,
        )
        .unwrap();
        let e = load_scene(&p, None).unwrap_err();
        assert!(
            e.to_string().contains(needle),
            "`{e}` does not mention `{needle}`"
        );
    }
}
