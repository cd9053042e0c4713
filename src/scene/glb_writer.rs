//! A binary glTF 2.0 (GLB) writer for usanet meshes.
//!
//! Entry points: [`GlbNode`], [`glb_bytes`], [`write_glb`].
//!
//! The file holds one scene whose root nodes are the given [`GlbNode`]s; each node has one mesh
//! with one primitive per [`Mesh`] (POSITION, NORMAL, optional COLOR_0 / TEXCOORD_0, `u32`
//! indices, mode TRIANGLES) and a metallic-roughness material carrying the base colour factor.
//! Node `extras` hold `{"label": ..., "description": ...}` when given. usanet's Z-up
//! coordinates are converted to glTF's Y-up (`(x, y, z)` -> `(x, z, -y)`), so a loader that
//! applies [`crate::math::z_up_from_y_up`] gets the input back exactly. Normals are the
//! area-weighted averages of the adjacent face normals. Textured materials are rejected
//! (this writer has no image encoder).

use std::path::Path;

use serde::Serialize;

use crate::math::{Vec3, Vec4};

use super::error::SceneError;
use super::mesh::Mesh;

/// One node of a GLB file: a named object with its meshes (usanet frame, Z-up).
#[derive(Clone, Copy, Debug)]
pub struct GlbNode<'a> {
    /// The node name (becomes the object name when loaded).
    pub name: &'a str,
    /// Semantic label, written to `extras.label`.
    pub label: Option<&'a str>,
    /// Free-text description, written to `extras.description`.
    pub description: Option<&'a str>,
    /// The meshes, one glTF primitive each, in the node's local frame (Z-up, metres).
    pub meshes: &'a [Mesh],
}

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const TRIANGLES: u32 = 4;
const GLB_MAGIC: u32 = 0x4654_6C67;
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

#[derive(Serialize)]
struct Root {
    asset: Asset,
    scene: usize,
    scenes: Vec<SceneJson>,
    nodes: Vec<NodeJson>,
    meshes: Vec<MeshJson>,
    materials: Vec<MaterialJson>,
    accessors: Vec<AccessorJson>,
    #[serde(rename = "bufferViews")]
    buffer_views: Vec<BufferViewJson>,
    buffers: Vec<BufferJson>,
}

#[derive(Serialize)]
struct Asset {
    version: &'static str,
    generator: &'static str,
}

#[derive(Serialize)]
struct SceneJson {
    nodes: Vec<usize>,
}

#[derive(Serialize)]
struct Extras<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    label: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    description: Option<&'a str>,
}

#[derive(Serialize)]
struct NodeJson {
    name: String,
    mesh: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    extras: Option<serde_json::Value>,
}

#[derive(Serialize)]
struct MeshJson {
    name: String,
    primitives: Vec<PrimitiveJson>,
}

#[derive(Serialize)]
struct PrimitiveJson {
    attributes: std::collections::BTreeMap<&'static str, usize>,
    indices: usize,
    material: usize,
    mode: u32,
}

#[derive(Serialize)]
struct MaterialJson {
    name: String,
    #[serde(rename = "pbrMetallicRoughness")]
    pbr: PbrJson,
    #[serde(rename = "doubleSided")]
    double_sided: bool,
}

#[derive(Serialize)]
struct PbrJson {
    #[serde(rename = "baseColorFactor")]
    base_color_factor: [f32; 4],
    #[serde(rename = "metallicFactor")]
    metallic_factor: f32,
    #[serde(rename = "roughnessFactor")]
    roughness_factor: f32,
}

#[derive(Serialize)]
struct AccessorJson {
    #[serde(rename = "bufferView")]
    buffer_view: usize,
    #[serde(rename = "componentType")]
    component_type: u32,
    count: usize,
    #[serde(rename = "type")]
    kind: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    min: Option<Vec<f32>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    max: Option<Vec<f32>>,
}

#[derive(Serialize)]
struct BufferViewJson {
    buffer: usize,
    #[serde(rename = "byteOffset")]
    byte_offset: usize,
    #[serde(rename = "byteLength")]
    byte_length: usize,
    target: u32,
}

#[derive(Serialize)]
struct BufferJson {
    #[serde(rename = "byteLength")]
    byte_length: usize,
}

/// Converts a usanet (Z-up) point or direction to glTF's Y-up frame.
pub fn y_up_from_z_up(v: Vec3) -> Vec3 {
    Vec3::new(v.x, v.z, -v.y)
}

/// Area-weighted vertex normals of `mesh` (usanet frame); a vertex without a non-degenerate
/// adjacent triangle gets +Z.
pub fn vertex_normals(mesh: &Mesh) -> Vec<Vec3> {
    let mut normals = vec![Vec3::ZERO; mesh.positions.len()];
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
        // The cross product's length is twice the area: area weighting for free.
        let n = (b - a).cross(c - a);
        for &i in t {
            normals[i as usize] += n;
        }
    }
    normals
        .into_iter()
        .map(|n| n.try_normalize().unwrap_or(Vec3::Z))
        .collect()
}

struct BinBuilder {
    bin: Vec<u8>,
    views: Vec<BufferViewJson>,
    accessors: Vec<AccessorJson>,
}

impl BinBuilder {
    fn push(&mut self, bytes: &[u8], target: u32) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views.push(BufferViewJson {
            buffer: 0,
            byte_offset: self.bin.len(),
            byte_length: bytes.len(),
            target,
        });
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }

    fn floats(&mut self, values: &[f32], count: usize, kind: &'static str, bounds: bool) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.push(&bytes, ARRAY_BUFFER);
        let (min, max) = if bounds {
            let dim = values.len() / count.max(1);
            let mut lo = vec![f32::INFINITY; dim];
            let mut hi = vec![f32::NEG_INFINITY; dim];
            for chunk in values.chunks(dim) {
                for (k, &v) in chunk.iter().enumerate() {
                    lo[k] = lo[k].min(v);
                    hi[k] = hi[k].max(v);
                }
            }
            (Some(lo), Some(hi))
        } else {
            (None, None)
        };
        self.accessors.push(AccessorJson {
            buffer_view: view,
            component_type: FLOAT,
            count,
            kind,
            min,
            max,
        });
        self.accessors.len() - 1
    }
}

fn invalid(path: &Path, mesh: &str, message: impl Into<String>) -> SceneError {
    SceneError::InvalidMesh {
        path: path.to_path_buf(),
        mesh: mesh.to_string(),
        message: message.into(),
    }
}

/// Checks one mesh before writing; `path` only names the target in errors.
fn validate(path: &Path, name: &str, mesh: &Mesh) -> Result<(), SceneError> {
    if mesh.triangles.is_empty() {
        return Err(invalid(
            path,
            name,
            "no triangles (glTF accessors must not be empty)",
        ));
    }
    let n = mesh.positions.len();
    if let Some(t) = mesh
        .triangles
        .iter()
        .find(|t| t.iter().any(|&i| i as usize >= n))
    {
        return Err(invalid(
            path,
            name,
            format!("triangle {t:?} indexes past {n} vertices"),
        ));
    }
    if mesh.positions.iter().any(|p| !p.is_finite()) {
        return Err(invalid(path, name, "non-finite vertex position"));
    }
    if mesh.uvs.as_ref().is_some_and(|u| u.len() != n) {
        return Err(invalid(
            path,
            name,
            "uvs length differs from positions length",
        ));
    }
    if mesh.colors.as_ref().is_some_and(|c| c.len() != n) {
        return Err(invalid(
            path,
            name,
            "colors length differs from positions length",
        ));
    }
    if mesh.material.base_color_texture.is_some() {
        return Err(invalid(
            path,
            name,
            "base-colour textures are not supported by the GLB writer",
        ));
    }
    if !mesh.material.base_color.is_finite() {
        return Err(invalid(path, name, "non-finite base colour"));
    }
    Ok(())
}

/// The GLB file bytes for `nodes`. `path` is only used to name the file in errors.
///
/// # Errors
/// [`SceneError::InvalidMesh`] for an empty mesh, out-of-range indices, non-finite values,
/// attribute length mismatches or a textured material.
pub fn glb_bytes(path: &Path, nodes: &[GlbNode<'_>]) -> Result<Vec<u8>, SceneError> {
    let mut bin = BinBuilder {
        bin: Vec::new(),
        views: Vec::new(),
        accessors: Vec::new(),
    };
    let mut materials: Vec<(Vec4, MaterialJson)> = Vec::new();
    let mut meshes_json = Vec::new();
    let mut nodes_json = Vec::new();
    for node in nodes {
        if node.meshes.is_empty() {
            return Err(invalid(path, node.name, "node has no meshes"));
        }
        let mut primitives = Vec::new();
        for mesh in node.meshes {
            validate(path, node.name, mesh)?;
            let positions: Vec<f32> = mesh
                .positions
                .iter()
                .flat_map(|p| y_up_from_z_up(*p).to_array())
                .collect();
            let normals: Vec<f32> = vertex_normals(mesh)
                .into_iter()
                .flat_map(|n| y_up_from_z_up(n).to_array())
                .collect();
            let count = mesh.positions.len();
            let mut attributes = std::collections::BTreeMap::new();
            attributes.insert("POSITION", bin.floats(&positions, count, "VEC3", true));
            attributes.insert("NORMAL", bin.floats(&normals, count, "VEC3", false));
            if let Some(colors) = &mesh.colors {
                let values: Vec<f32> = colors.iter().flat_map(|c| c.to_array()).collect();
                attributes.insert("COLOR_0", bin.floats(&values, count, "VEC4", false));
            }
            if let Some(uvs) = &mesh.uvs {
                let values: Vec<f32> = uvs.iter().flat_map(|c| c.to_array()).collect();
                attributes.insert("TEXCOORD_0", bin.floats(&values, count, "VEC2", false));
            }
            let index_bytes: Vec<u8> = mesh
                .triangles
                .iter()
                .flatten()
                .flat_map(|i| i.to_le_bytes())
                .collect();
            let view = bin.push(&index_bytes, ELEMENT_ARRAY_BUFFER);
            bin.accessors.push(AccessorJson {
                buffer_view: view,
                component_type: UNSIGNED_INT,
                count: mesh.triangles.len() * 3,
                kind: "SCALAR",
                min: None,
                max: None,
            });
            let indices = bin.accessors.len() - 1;
            let color = mesh.material.base_color;
            let material = match materials.iter().position(|(c, _)| *c == color) {
                Some(i) => i,
                None => {
                    materials.push((
                        color,
                        MaterialJson {
                            name: format!("material_{}", materials.len()),
                            pbr: PbrJson {
                                base_color_factor: color.to_array(),
                                metallic_factor: 0.0,
                                roughness_factor: 0.8,
                            },
                            double_sided: false,
                        },
                    ));
                    materials.len() - 1
                }
            };
            primitives.push(PrimitiveJson {
                attributes,
                indices,
                material,
                mode: TRIANGLES,
            });
        }
        let extras = if node.label.is_some() || node.description.is_some() {
            let value = serde_json::to_value(Extras {
                label: node.label,
                description: node.description,
            })
            .map_err(|e| invalid(path, node.name, format!("extras: {e}")))?;
            Some(value)
        } else {
            None
        };
        meshes_json.push(MeshJson {
            name: node.name.to_string(),
            primitives,
        });
        nodes_json.push(NodeJson {
            name: node.name.to_string(),
            mesh: meshes_json.len() - 1,
            extras,
        });
    }
    while !bin.bin.len().is_multiple_of(4) {
        bin.bin.push(0);
    }
    let root = Root {
        asset: Asset {
            version: "2.0",
            generator: "usanet scene generator",
        },
        scene: 0,
        scenes: vec![SceneJson {
            nodes: (0..nodes_json.len()).collect(),
        }],
        nodes: nodes_json,
        meshes: meshes_json,
        materials: materials.into_iter().map(|(_, m)| m).collect(),
        accessors: bin.accessors,
        buffer_views: bin.views,
        buffers: vec![BufferJson {
            byte_length: bin.bin.len(),
        }],
    };
    let mut json = serde_json::to_vec(&root).map_err(|e| SceneError::Gltf {
        path: path.to_path_buf(),
        message: format!("cannot serialise JSON chunk: {e}"),
    })?;
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let total = 12 + 8 + json.len() + 8 + bin.bin.len();
    let too_big = |_| SceneError::Gltf {
        path: path.to_path_buf(),
        message: format!("file of {total} bytes exceeds the 4 GiB GLB limit"),
    };
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(&GLB_MAGIC.to_le_bytes());
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&u32::try_from(total).map_err(too_big)?.to_le_bytes());
    out.extend_from_slice(&u32::try_from(json.len()).map_err(too_big)?.to_le_bytes());
    out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
    out.extend_from_slice(&json);
    out.extend_from_slice(&u32::try_from(bin.bin.len()).map_err(too_big)?.to_le_bytes());
    out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
    out.extend_from_slice(&bin.bin);
    Ok(out)
}

/// Writes `nodes` as a GLB file at `path`.
///
/// # Errors
/// As [`glb_bytes`], plus [`SceneError::Io`] when the file cannot be written.
pub fn write_glb(path: &Path, nodes: &[GlbNode<'_>]) -> Result<(), SceneError> {
    let bytes = glb_bytes(path, nodes)?;
    crate::store::write_file(path, &bytes).map_err(|e| SceneError::io(&e.path, e.source))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::z_up_from_y_up;
    use crate::scene::Material;

    fn sample_mesh(offset: f32, color: [f32; 3]) -> Mesh {
        // A unit tetrahedron shifted along Y (Y must become -Z in the file).
        Mesh::new(
            vec![
                Vec3::new(0.0, offset, 0.0),
                Vec3::new(1.0, offset, 0.0),
                Vec3::new(0.0, offset + 1.0, 0.0),
                Vec3::new(0.0, offset, 1.0),
            ],
            vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        )
        .with_material(Material::from_rgb(color[0], color[1], color[2]))
    }

    #[test]
    fn gltf_crate_reads_back_names_extras_geometry_and_colours() {
        let meshes_a = vec![
            sample_mesh(2.0, [1.0, 0.0, 0.0]),
            sample_mesh(5.0, [0.0, 0.5, 1.0]),
        ];
        let meshes_b = vec![sample_mesh(-1.0, [1.0, 0.0, 0.0])];
        let nodes = [
            GlbNode {
                name: "chair_01",
                label: Some("chair"),
                description: Some("a red chair"),
                meshes: &meshes_a,
            },
            GlbNode {
                name: "thing",
                label: None,
                description: None,
                meshes: &meshes_b,
            },
        ];
        let bytes = glb_bytes(Path::new("test.glb"), &nodes).unwrap();
        assert_eq!(&bytes[0..4], b"glTF");
        assert_eq!(
            u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize,
            bytes.len()
        );
        let (doc, buffers, _) = gltf::import_slice(&bytes).unwrap();
        let gnodes: Vec<_> = doc.nodes().collect();
        assert_eq!(gnodes.len(), 2);
        assert_eq!(gnodes[0].name(), Some("chair_01"));
        let extras: serde_json::Value =
            serde_json::from_str(gnodes[0].extras().as_ref().unwrap().get()).unwrap();
        assert_eq!(extras["label"], "chair");
        assert_eq!(extras["description"], "a red chair");
        assert!(gnodes[1].extras().is_none());
        let to_z = z_up_from_y_up();
        for (node, meshes) in gnodes.iter().zip([&meshes_a, &meshes_b]) {
            let prims: Vec<_> = node.mesh().unwrap().primitives().collect();
            assert_eq!(prims.len(), meshes.len());
            for (prim, mesh) in prims.iter().zip(meshes.iter()) {
                let reader = prim.reader(|b| Some(&buffers[b.index()]));
                let pos: Vec<Vec3> = reader
                    .read_positions()
                    .unwrap()
                    .map(|p| to_z.transform_point3(Vec3::from_array(p)))
                    .collect();
                assert_eq!(pos, mesh.positions);
                let idx: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
                let tris: Vec<[u32; 3]> = idx.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
                assert_eq!(tris, mesh.triangles);
                for n in reader.read_normals().unwrap() {
                    assert!((Vec3::from_array(n).length() - 1.0).abs() < 1e-5);
                }
                let color = prim.material().pbr_metallic_roughness().base_color_factor();
                assert_eq!(Vec4::from_array(color), mesh.material.base_color);
            }
        }
        // The two red meshes share one material.
        assert_eq!(doc.materials().count(), 2);
    }

    #[test]
    fn flat_box_normals_are_face_normals() {
        let m = super::super::generate::cuboid(Vec3::ZERO, Vec3::ONE);
        let normals = vertex_normals(&m);
        for (i, t) in m.triangles.iter().enumerate() {
            let [a, b, c] = m.triangle(i);
            let face = (b - a).cross(c - a).normalize();
            for &v in t {
                assert!((normals[v as usize] - face).length() < 1e-6);
            }
        }
    }

    #[test]
    fn bad_meshes_are_typed_errors() {
        let empty = vec![Mesh::default()];
        let node = GlbNode {
            name: "empty",
            label: None,
            description: None,
            meshes: &empty,
        };
        let err = glb_bytes(Path::new("x.glb"), &[node]).unwrap_err();
        assert!(
            err.to_string().contains("x.glb") && err.to_string().contains("empty"),
            "{err}"
        );
        let bad = vec![Mesh::new(vec![Vec3::ZERO], vec![[0, 1, 2]])];
        let node = GlbNode {
            meshes: &bad,
            ..node
        };
        assert!(glb_bytes(Path::new("x.glb"), &[node]).is_err());
        let nan = vec![Mesh::new(vec![Vec3::NAN; 3], vec![[0, 1, 2]])];
        let node = GlbNode {
            meshes: &nan,
            ..node
        };
        assert!(glb_bytes(Path::new("x.glb"), &[node]).is_err());
    }
}
