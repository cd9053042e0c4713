//! The `usanet` binary: `scene info` JSON and error exits.

use std::process::Command;

fn usanet() -> Command {
    Command::new(env!("CARGO_BIN_EXE_usanet"))
}

#[test]
fn scene_info_json_has_the_documented_keys() {
    let dataset = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/apartment/apartment_1.scene_dataset_config.json"
    );
    let out = usanet()
        .args(["scene", "info", dataset, "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in ["objects", "triangles", "bbox_min", "bbox_max", "floor_z"] {
        assert!(v.get(key).is_some(), "missing `{key}`");
    }
    let objects = v["objects"].as_array().unwrap();
    assert!(objects.len() > 20);
    for o in objects {
        for key in [
            "name",
            "label",
            "description",
            "triangles",
            "bbox_min",
            "bbox_max",
        ] {
            assert!(o.get(key).is_some(), "object missing `{key}`: {o}");
        }
    }
    let total: u64 = objects
        .iter()
        .map(|o| o["triangles"].as_u64().unwrap())
        .sum();
    assert_eq!(total, v["triangles"].as_u64().unwrap());
    assert_eq!(v["floor_z"].as_f64(), Some(0.0));
    assert!(objects.iter().any(|o| o["label"] == "refrigerator"));
}

#[test]
fn scene_info_errors_exit_nonzero_with_the_file_named() {
    let out = usanet()
        .args(["scene", "info", "/nonexistent/room.glb"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nonexistent/room.glb"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}
