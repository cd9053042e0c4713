//! Every real third-party scene in `../shared/real-scenes/`.

use usanet::math::{Vec3, z_up_from_y_up};
use usanet::scene::{GroundTruth, SceneError, load_scene, read_gltf};

use crate::common::{assert_close, habitat_assets, real_scene};

/// habitat-sim's own test expects the stage at [1.1,2.2,3.3] and the objects at
/// [0.1,0.2,0.3] and [0.3,0.4,0.5] (Habitat's Y-up frame).
#[test]
fn dataset_0_positions_match_habitat_sim() {
    let Some(assets) = habitat_assets() else {
        return;
    };
    let dataset = assets.join("dataset_tests/dataset_0/test_dataset_0.scene_dataset_config.json");
    let scene = load_scene(&dataset, Some("dataset_test_scene")).unwrap();
    assert_eq!(scene.objects.len(), 3);
    let names: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "modified_test_stage",
            "dataset_test_object1",
            "dataset_test_object2"
        ]
    );
    let z = z_up_from_y_up();
    let expect = [[1.1, 2.2, 3.3], [0.1, 0.2, 0.3], [0.3, 0.4, 0.5]];
    for (o, e) in scene.objects.iter().zip(expect) {
        let t = o.world_from_object.w_axis.truncate();
        assert_close(t, z.transform_point3(Vec3::from(e)), 1e-6);
    }
    // Vertices: object 1 is its GLB placed at the translation (asset_local origin).
    let raw = read_gltf(&assets.join("dataset_tests/dataset_0/objects/dataset_test_object1.glb"))
        .unwrap();
    let raw_first = raw[0].meshes[0].positions[0];
    let expected = z.transform_point3(raw_first + Vec3::new(0.1, 0.2, 0.3));
    assert_close(scene.objects[1].meshes[0].positions[0], expected, 1e-5);
    // The stage template `modified_test_stage` is the stage config (scale [2,2,2]) with the
    // dataset's override `scale: [1,1,1]`: the override wins.
    let raw_stage =
        read_gltf(&assets.join("dataset_tests/dataset_0/stages/dataset_test_stage.glb")).unwrap();
    let p = raw_stage[0].meshes[0].positions[0];
    assert_close(
        scene.objects[0].meshes[0].positions[0],
        z.transform_point3(p + Vec3::new(1.1, 2.2, 3.3)),
        1e-4,
    );
    // The same scene through its instance file (dataset found by walking up).
    let via_instance = load_scene(
        &assets.join("dataset_tests/dataset_0/scenes/dataset_test_scene.scene_instance.json"),
        None,
    )
    .unwrap();
    assert_eq!(via_instance.objects, scene.objects);
}

#[test]
fn dataset_1_missing_templates_are_named() {
    let Some(assets) = habitat_assets() else {
        return;
    };
    let instance = assets
        .join("dataset_tests/dataset_1/scenes/scene_0/dataset_test_scene_0.scene_instance.json");
    let err = load_scene(&instance, None).unwrap_err();
    assert!(matches!(err, SceneError::MissingReference { .. }), "{err}");
    let msg = err.to_string();
    assert!(msg.contains("modified_test_stage"), "{msg}");
    assert!(
        msg.contains("modified_test_stage_0"),
        "the hint lists existing templates: {msg}"
    );
}

#[test]
fn dataset_1_nested_globs_find_templates() {
    let Some(assets) = habitat_assets() else {
        return;
    };
    // A scene written for dataset_1's nested "objects/*" and "stages/*" globs.
    let dir = tempfile::tempdir().unwrap();
    let ds1 = assets.join("dataset_tests/dataset_1");
    let cfg = format!(
        r#"{{"stages": {{"paths": {{".json": ["{0}/stages/*"]}}}},
            "objects": {{"paths": {{".json": ["{0}/objects/*"]}}}},
            "articulated_objects": {{"paths": {{".urdf": ["{1}/*"]}}}},
            "scene_instances": {{"paths": {{".json": ["scenes"]}}}}}}"#,
        ds1.display(),
        assets.join("urdf").display()
    );
    std::fs::write(dir.path().join("t.scene_dataset_config.json"), cfg).unwrap();
    std::fs::create_dir(dir.path().join("scenes")).unwrap();
    std::fs::write(
        dir.path().join("scenes/s.scene_instance.json"),
        r#"{"stage_instance": {"template_name": "dataset_test_stage_1"},
            "object_instances": [
              {"template_name": "dataset_test_object2_1", "translation": [1, 0, 0],
               "rotation": [0.7071068, 0, 0.7071068, 0], "translation_origin": "asset_local",
               "motion_type": "STATIC"}],
            "articulated_object_instances": [
              {"template_name": "fridge", "translation": [2, 0, -1], "motion_type": "STATIC"}]}"#,
    )
    .unwrap();
    let scene = load_scene(&dir.path().join("t.scene_dataset_config.json"), Some("s")).unwrap();
    assert_eq!(scene.objects.len(), 3);
    // rotation [w,x,y,z] = 90 degrees about Habitat's Y (up) = about our Z.
    let r = scene.objects[1].world_from_object;
    assert_close(r.transform_vector3(Vec3::X), Vec3::new(0.0, 1.0, 0.0), 1e-5);
    assert_close(r.w_axis.truncate(), Vec3::new(1.0, 0.0, 0.0), 1e-6);

    // The URDF fridge: body + two doors at the zero joint pose, upright (~1.9 m tall).
    let fridge = &scene.objects[2];
    assert_eq!(fridge.label, "refrigerator");
    assert!(fridge.meshes.len() >= 3, "body, top door, bottom door");
    let (lo, hi) = fridge.bounds().unwrap();
    let size = hi - lo;
    assert!(size.z > 1.7 && size.z < 2.1, "fridge height {size:?}");
    assert!(size.x < 1.0 && size.y < 1.0, "fridge footprint {size:?}");
    // Placed at Habitat (2, 0, -1) = our (2, 1, 0).
    let centre = (lo + hi) * 0.5;
    assert!(
        (centre.x - 2.0).abs() < 0.5 && (centre.y - 1.0).abs() < 0.5,
        "{centre:?}"
    );
}

#[test]
fn z_up_stage_config_keeps_file_coordinates() {
    let Some(assets) = habitat_assets() else {
        return;
    };
    let scene = load_scene(&assets.join("scenes/simple_room.stage_config.json"), None).unwrap();
    let raw = read_gltf(&assets.join("scenes/simple_room.glb")).unwrap();
    // up [0,0,1], front [0,1,0]: the asset is authored Z-up, which is usanet's frame, so the
    // loaded vertices equal the file's own coordinates.
    let raw_first = raw[0].meshes[0].positions[0];
    assert_close(scene.objects[0].meshes[0].positions[0], raw_first, 1e-5);
    let (lo, hi) = scene.bounds().unwrap();
    assert!(
        hi.z - lo.z < 2.5 && hi.x - lo.x > 10.0,
        "room is wide and low: {lo:?} {hi:?}"
    );
}

#[test]
fn replicacad_chair_label_from_node_name() {
    let Some(assets) = habitat_assets() else {
        return;
    };
    let scene = load_scene(&assets.join("objects/chair.glb"), None).unwrap();
    assert_eq!(scene.objects.len(), 1);
    assert_eq!(scene.objects[0].name, "frl_apartment_chair_05");
    assert_eq!(scene.objects[0].label, "chair");
    assert_eq!(scene.objects[0].triangle_count(), 1008);
    let via_config = load_scene(&assets.join("objects/chair.object_config.json"), None).unwrap();
    assert_eq!(via_config.objects[0].label, "chair");
    assert_eq!(via_config.objects[0].meshes, scene.objects[0].meshes);
}

#[test]
fn webxr_rooms_are_y_up_with_known_floors() {
    for (rel, floor, size) in [
        (
            "webxr-samples/media/gltf/garage/garage.gltf",
            0.0,
            [7.0, 7.5, 3.0],
        ),
        (
            "webxr-samples/media/gltf/home-theater/home-theater.gltf",
            -1.52,
            [6.0, 7.0, 3.3],
        ),
    ] {
        let Some(path) = real_scene(rel) else { return };
        let scene = load_scene(&path, None).unwrap();
        let (lo, hi) = scene.bounds().unwrap();
        let ext = hi - lo;
        assert!((lo.z - floor).abs() < 0.1, "{rel}: lowest point {lo:?}");
        assert!((ext.z - size[2]).abs() < 0.5, "{rel}: height {ext:?}");
        let (a, b) = (ext.x.max(ext.y), ext.x.min(ext.y));
        assert!(
            (a - size[0].max(size[1])).abs() < 0.8 && (b - size[0].min(size[1])).abs() < 0.8,
            "{rel}: {ext:?}"
        );
        let gt = GroundTruth::new(&scene).unwrap();
        // Looking straight down from 1 m above the floor at the room centre hits the floor.
        let c = (lo + hi) * 0.5;
        let hit = gt.cast_ray(Vec3::new(c.x, c.y, gt.floor_z() + 1.0), Vec3::NEG_Z, 10.0);
        assert!(hit.is_some(), "{rel}: no floor below the centre");
    }
}
