//! Hand-written glTF files with known answers: hierarchy, TRS and matrix transforms,
//! indexed and non-indexed primitives, external `.bin`, extras labels.

use std::path::Path;

use usanet::math::Vec3;
use usanet::scene::{load_scene, read_gltf};

use crate::common::assert_close;

/// Writes `name.gltf` + `name.bin` with one triangle (non-indexed, 3 vertices) and one quad
/// (indexed, 4 vertices, 6 indices) and the given node JSON.
pub fn write_gltf(dir: &Path, name: &str, nodes: &str, scenes_nodes: &str) -> std::path::PathBuf {
    let tri: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let quad: [[f32; 3]; 4] = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 0.0, 1.0],
        [0.0, 0.0, 1.0],
    ];
    let idx: [u16; 6] = [0, 2, 1, 0, 3, 2];
    let mut bin = Vec::new();
    for p in tri.iter().chain(quad.iter()) {
        for c in p {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    for i in idx {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    std::fs::write(dir.join(format!("{name}.bin")), &bin).unwrap();
    let json = format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "buffers": [{{"uri": "{name}.bin", "byteLength": {len}}}],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 36}},
    {{"buffer": 0, "byteOffset": 36, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": 84, "byteLength": 12}}
  ],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]}},
    {{"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0,0,0], "max": [1,0,1]}},
    {{"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}}
  ],
  "materials": [{{"pbrMetallicRoughness": {{"baseColorFactor": [0.8, 0.1, 0.1, 1.0]}}}}],
  "meshes": [
    {{"name": "tri", "primitives": [{{"attributes": {{"POSITION": 0}}, "material": 0}}]}},
    {{"name": "quad", "primitives": [{{"attributes": {{"POSITION": 1}}, "indices": 2}}]}}
  ],
  "nodes": {nodes},
  "scenes": [{{"nodes": {scenes_nodes}}}],
  "scene": 0
}}"#,
        len = bin.len()
    );
    let path = dir.join(format!("{name}.gltf"));
    std::fs::write(&path, json).unwrap();
    path
}

#[test]
fn node_hierarchy_with_trs_and_matrix() {
    let dir = tempfile::tempdir().unwrap();
    // parent: translate (1,0,0), scale 2; child: matrix = rotation +90 deg about glTF Y
    // (x -> -z, z -> x) then translation (0,0,3) in column-major order.
    let nodes = r#"[
      {"name": "parent_group", "translation": [1, 0, 0], "scale": [2, 2, 2], "children": [1]},
      {"name": "frl_apartment_chair_05", "mesh": 0,
       "matrix": [0,0,-1,0, 0,1,0,0, 1,0,0,0, 0,0,3,1]},
      {"name": "rug", "mesh": 1, "extras": {"label": "carpet", "description": "a red rug"}}
    ]"#;
    let path = write_gltf(dir.path(), "h", nodes, "[0, 2]");
    let objects = read_gltf(&path).unwrap();
    assert_eq!(objects.len(), 2);
    // child local (1,0,0) -> rotated (0,0,-1) -> +(0,0,3) = (0,0,2) -> parent: *2 + (1,0,0) = (1,0,4)
    let tri = &objects[0].meshes[0];
    assert_eq!(objects[0].name, "frl_apartment_chair_05");
    assert_close(tri.positions[0], Vec3::new(1.0, 0.0, 6.0), 1e-6);
    assert_close(tri.positions[1], Vec3::new(1.0, 0.0, 4.0), 1e-6);
    assert_close(tri.positions[2], Vec3::new(1.0, 2.0, 6.0), 1e-6);
    assert_eq!(tri.triangles, vec![[0, 1, 2]]);
    assert!((tri.material.base_color.x - 0.8).abs() < 1e-6);
    let quad = &objects[1].meshes[0];
    assert_eq!(quad.triangles, vec![[0, 2, 1], [0, 3, 2]]);

    // As a scene: Y-up -> Z-up (x, y, z) -> (x, -z, y); labels from names and extras.
    let scene = load_scene(&path, None).unwrap();
    assert_eq!(scene.objects.len(), 2);
    assert_eq!(scene.objects[0].label, "chair");
    assert_eq!(scene.objects[1].label, "carpet");
    assert_eq!(scene.objects[1].description.as_deref(), Some("a red rug"));
    assert_eq!(
        scene
            .objects
            .iter()
            .map(|o| o.instance_id)
            .collect::<Vec<_>>(),
        vec![1, 2]
    );
    assert_close(
        scene.objects[0].meshes[0].positions[0],
        Vec3::new(1.0, -6.0, 0.0),
        1e-6,
    );
    assert_close(
        scene.objects[0].meshes[0].positions[2],
        Vec3::new(1.0, -6.0, 2.0),
        1e-6,
    );
    // The quad lies in the glTF y = 0 plane: in Z-up it is the floor z = 0.
    assert_eq!(scene.floor_z(), Some(0.0));
}

#[test]
fn labelled_node_groups_its_descendants() {
    let dir = tempfile::tempdir().unwrap();
    let nodes = r#"[
      {"name": "table_3", "extras": {"label": "dining table"}, "children": [1, 2]},
      {"name": "leg", "mesh": 0},
      {"name": "top", "mesh": 1, "translation": [0, 0.7, 0]}
    ]"#;
    let path = write_gltf(dir.path(), "g", nodes, "[0]");
    let scene = load_scene(&path, None).unwrap();
    assert_eq!(scene.objects.len(), 1);
    assert_eq!(scene.objects[0].name, "table_3");
    assert_eq!(scene.objects[0].label, "dining table");
    assert_eq!(scene.objects[0].triangle_count(), 3);
}
