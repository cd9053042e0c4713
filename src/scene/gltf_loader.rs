//! glTF 2.0 / GLB loading: node hierarchy, TRS and matrix transforms, primitives, materials.
//!
//! [`read_gltf`] returns the file's meshes in the file's own frame, grouped into objects;
//! [`load_gltf_scene`] turns a file into a [`Scene`] in the usanet Z-up frame.

use std::path::Path;
use std::sync::Arc;

use gltf::mesh::Mode;

use crate::math::{Mat4, Vec2, Vec3, Vec4, z_up_from_y_up};

use super::error::SceneError;
use super::label::label_from_name;
use super::mesh::{Material, Mesh, Texture};
use super::model::{Scene, SceneRoom};
use super::object::SceneObject;

/// One object of a glTF file: the meshes under a node, in the file's own frame and units.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfObject {
    /// The node's name (or its mesh's name, or `node_<index>` when unnamed).
    pub name: String,
    /// `extras.label` of the node, when present.
    pub label: Option<String>,
    /// `extras.description` of the node, when present.
    pub description: Option<String>,
    /// The meshes, transformed by the node hierarchy into the file's root frame.
    pub meshes: Vec<Mesh>,
}

/// Reads a `.glb` or `.gltf` file (external `.bin`, embedded data URIs and GLB blobs) into
/// objects, in the file's own frame (glTF: Y-up).
///
/// Grouping: a node whose `extras` carry a `label` makes one object of itself and all its
/// descendants; every other node with a mesh is an object of its own. Points and lines carry no
/// surface and are not loaded; strips and fans become triangle lists.
///
/// # Errors
/// [`SceneError`] naming the file and what is wrong: unreadable or malformed file, buffers or
/// accessors out of range, indices out of range, non-finite transforms or positions.
pub fn read_gltf(path: &Path) -> Result<Vec<GltfObject>, SceneError> {
    let bytes = std::fs::read(path).map_err(|e| SceneError::io(path, e))?;
    read_gltf_bytes(&bytes, path)
}

/// [`read_gltf`] on bytes already in memory; `path` names the file in errors and its folder
/// resolves external buffers and images.
///
/// # Errors
/// As [`read_gltf`].
pub fn read_gltf_bytes(bytes: &[u8], path: &Path) -> Result<Vec<GltfObject>, SceneError> {
    let gltf_err = |message: String| SceneError::Gltf {
        path: path.to_path_buf(),
        message,
    };
    // Validated in two steps: gltf's own validation indexes `accessors` with a primitive's
    // POSITION index unchecked (a panic on an out-of-range index), so the indices go first.
    let gltf::Gltf { document, blob } =
        gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| gltf_err(e.to_string()))?;
    validate_attribute_indices(document.as_json()).map_err(gltf_err)?;
    let document =
        gltf::Document::from_json(document.into_json()).map_err(|e| gltf_err(e.to_string()))?;
    validate_views(&document).map_err(gltf_err)?;
    let base = path.parent().unwrap_or_else(|| Path::new("."));
    for buffer in document.buffers() {
        if let gltf::buffer::Source::Uri(uri) = buffer.source()
            && !uri.starts_with("data:")
            && !base.join(uri).is_file()
        {
            return Err(SceneError::MissingReference {
                path: path.to_path_buf(),
                what: format!("buffers[{}].uri", buffer.index()),
                reference: uri.to_string(),
                hint: String::new(),
            });
        }
    }
    let buffers = gltf::import_buffers(&document, Some(base), blob).map_err(|e| match e {
        gltf::Error::Io(source) => SceneError::io(path, source),
        other => gltf_err(format!("buffer: {other}")),
    })?;
    validate_accessors(&document, &buffers).map_err(gltf_err)?;
    let images = gltf::import_images(&document, Some(base), &buffers)
        .map_err(|e| gltf_err(format!("image: {e}")))?;
    let textures: Vec<Arc<Texture>> = images.into_iter().map(|i| Arc::new(to_rgba8(i))).collect();

    let mut reader = Reader {
        path,
        buffers: &buffers,
        textures: &textures,
        objects: Vec::new(),
    };
    let roots: Vec<gltf::Node> = match document
        .default_scene()
        .or_else(|| document.scenes().next())
    {
        Some(scene) => scene.nodes().collect(),
        None => {
            let mut is_child = vec![false; document.nodes().len()];
            for n in document.nodes() {
                for c in n.children() {
                    is_child[c.index()] = true;
                }
            }
            document.nodes().filter(|n| !is_child[n.index()]).collect()
        }
    };
    for root in roots {
        reader.visit(&root, Mat4::IDENTITY, None, 0)?;
    }
    Ok(reader.objects)
}

/// Loads a glTF/GLB file as a scene, converting the glTF Y-up frame to Z-up.
///
/// Labels come from `extras.label` / `extras.description` when present, otherwise from the
/// object name ([`label_from_name`]). Instance ids are numbered from 1 in file order.
///
/// # Errors
/// As [`read_gltf`]; also when the file contains no triangles at all.
pub fn load_gltf_scene(path: &Path) -> Result<Scene, SceneError> {
    let objects = read_gltf(path)?;
    if objects.is_empty() {
        return Err(SceneError::InvalidMesh {
            path: path.to_path_buf(),
            mesh: "<all>".into(),
            message: "the file has no triangle meshes".into(),
        });
    }
    let to_world = z_up_from_y_up();
    let objects = objects
        .into_iter()
        .enumerate()
        .map(|(i, o)| {
            let mut meshes = o.meshes;
            for m in &mut meshes {
                m.transform(&to_world);
            }
            SceneObject {
                label: o.label.unwrap_or_else(|| label_from_name(&o.name)),
                name: o.name,
                description: o.description,
                instance_id: i as u32 + 1,
                meshes,
                world_from_object: to_world,
            }
        })
        .collect();
    Ok(Scene {
        objects,
        source: Some(path.to_path_buf()),
        semantic_lexicon: Default::default(),
        rooms: sidecar_rooms(path)?,
    })
}

/// The rooms of a glTF file from its sidecar `<file>.rooms.json`, when there is one:
/// `{"rooms": [{"name": "kitchen", "min": [x, z], "max": [x, z]}]}`, floor rectangles in the
/// file's own Y-up frame (x and z), converted to the Z-up world.
///
/// # Errors
/// [`SceneError::Json`] naming the sidecar when it is unreadable or malformed.
fn sidecar_rooms(path: &Path) -> Result<Vec<SceneRoom>, SceneError> {
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct File {
        rooms: Vec<RoomLine>,
    }
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct RoomLine {
        name: String,
        min: [f32; 2],
        max: [f32; 2],
    }
    let mut sidecar = path.as_os_str().to_owned();
    sidecar.push(".rooms.json");
    let sidecar = std::path::PathBuf::from(sidecar);
    if !sidecar.is_file() {
        return Ok(Vec::new());
    }
    let error = |message: String| SceneError::Json {
        path: sidecar.clone(),
        message,
    };
    let text = std::fs::read_to_string(&sidecar).map_err(|e| error(e.to_string()))?;
    let file: File = serde_json::from_str(&text).map_err(|e| {
        error(format!(
            "expected {{\"rooms\": [{{\"name\", \"min\": [x, z], \"max\": [x, z]}}]}}: {e}"
        ))
    })?;
    file.rooms
        .into_iter()
        .map(|r| {
            let ok = r.min.iter().chain(&r.max).all(|v| v.is_finite())
                && r.min[0] <= r.max[0]
                && r.min[1] <= r.max[1];
            if !ok {
                return Err(error(format!(
                    "room `{}`: expected finite bounds with min <= max",
                    r.name
                )));
            }
            // glTF (x, y, z) is (x, -z, y) in the Z-up world.
            Ok(SceneRoom {
                name: r.name,
                min: Vec2::new(r.min[0], -r.max[1]),
                max: Vec2::new(r.max[0], -r.min[1]),
            })
        })
        .collect()
}

/// Maximum node depth followed (guards against cyclic hierarchies in malformed files).
const MAX_DEPTH: usize = 64;

struct Reader<'a> {
    path: &'a Path,
    buffers: &'a [gltf::buffer::Data],
    textures: &'a [Arc<Texture>],
    objects: Vec<GltfObject>,
}

#[derive(serde::Deserialize, Default)]
struct NodeExtras {
    label: Option<String>,
    description: Option<String>,
}

impl Reader<'_> {
    fn visit(
        &mut self,
        node: &gltf::Node,
        parent: Mat4,
        group: Option<usize>,
        depth: usize,
    ) -> Result<(), SceneError> {
        let name = node
            .name()
            .map(str::to_string)
            .or_else(|| node.mesh().and_then(|m| m.name().map(str::to_string)))
            .unwrap_or_else(|| format!("node_{}", node.index()));
        if depth > MAX_DEPTH {
            return Err(SceneError::field(
                self.path,
                format!("nodes[{}]", node.index()),
                format!("node hierarchy deeper than {MAX_DEPTH} (cycle?)"),
            ));
        }
        let local = Mat4::from_cols_array_2d(&node.transform().matrix());
        if !local.is_finite() {
            return Err(SceneError::field(
                self.path,
                format!("nodes[{}] ({name}).transform", node.index()),
                "transform has non-finite values (NaN or infinity)",
            ));
        }
        let transform = parent * local;
        let extras: NodeExtras = match node.extras() {
            Some(raw) => serde_json::from_str(raw.get()).unwrap_or_default(),
            None => NodeExtras::default(),
        };
        let mut description = extras.description;
        let group = match (group, extras.label) {
            (None, Some(label)) => {
                self.objects.push(GltfObject {
                    name: name.clone(),
                    label: Some(label),
                    description: description.take(),
                    meshes: Vec::new(),
                });
                Some(self.objects.len() - 1)
            }
            (g, _) => g,
        };
        if let Some(mesh) = node.mesh() {
            let meshes = self.read_mesh(&mesh, &name, &transform)?;
            if !meshes.is_empty() {
                match group {
                    Some(g) => self.objects[g].meshes.extend(meshes),
                    None => self.objects.push(GltfObject {
                        name: name.clone(),
                        label: None,
                        description,
                        meshes,
                    }),
                }
            }
        }
        for child in node.children() {
            self.visit(&child, transform, group, depth + 1)?;
        }
        Ok(())
    }

    fn read_mesh(
        &self,
        mesh: &gltf::Mesh,
        node_name: &str,
        transform: &Mat4,
    ) -> Result<Vec<Mesh>, SceneError> {
        let mut out = Vec::new();
        for (pi, prim) in mesh.primitives().enumerate() {
            let what = format!("{node_name} (mesh {}, primitive {pi})", mesh.index());
            let bad = |message: String| SceneError::InvalidMesh {
                path: self.path.to_path_buf(),
                mesh: what.clone(),
                message,
            };
            if matches!(
                prim.mode(),
                Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip
            ) {
                continue;
            }
            check_accessor_types(&prim).map_err(bad)?;
            let reader = prim.reader(|b| self.buffers.get(b.index()).map(|d| &d.0[..]));
            let positions: Vec<Vec3> = reader
                .read_positions()
                .ok_or_else(|| bad("primitive has no POSITION attribute".into()))?
                .map(Vec3::from)
                .collect();
            if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
                return Err(bad(format!("POSITION[{i}] is not finite")));
            }
            let n = positions.len() as u32;
            let flat: Vec<u32> = match reader.read_indices() {
                Some(ix) => ix.into_u32().collect(),
                None => (0..n).collect(),
            };
            if let Some(&i) = flat.iter().find(|&&i| i >= n) {
                return Err(bad(format!("index {i} out of range for {n} vertices")));
            }
            let triangles = assemble(prim.mode(), &flat);
            if triangles.is_empty() {
                continue;
            }
            let material = prim.material();
            let pbr = material.pbr_metallic_roughness();
            let (texture, tex_set) = match pbr.base_color_texture() {
                Some(info) => (
                    self.textures.get(info.texture().source().index()).cloned(),
                    info.tex_coord(),
                ),
                None => (None, 0),
            };
            let uvs = match &texture {
                Some(_) => reader
                    .read_tex_coords(tex_set)
                    .map(|t| t.into_f32().map(Vec2::from).collect::<Vec<_>>()),
                None => None,
            };
            let colors = reader
                .read_colors(0)
                .map(|c| c.into_rgba_f32().map(Vec4::from).collect::<Vec<_>>());
            for (attr, len) in [
                ("TEXCOORD", uvs.as_ref().map(Vec::len)),
                ("COLOR_0", colors.as_ref().map(Vec::len)),
            ] {
                if let Some(len) = len.filter(|&l| l != positions.len()) {
                    return Err(bad(format!(
                        "{attr} has {len} values for {} vertices",
                        positions.len()
                    )));
                }
            }
            let mut m = Mesh {
                positions,
                triangles,
                uvs,
                colors,
                material: Material {
                    base_color: Vec4::from(pbr.base_color_factor()),
                    base_color_texture: texture,
                },
            };
            m.transform(transform);
            out.push(m);
        }
        Ok(out)
    }
}

/// Triangle lists from a primitive's (possibly strip or fan) index stream; degenerate
/// triangles of a strip's restart are dropped (they have no area).
fn assemble(mode: Mode, idx: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::TriangleStrip => (2..idx.len())
            .map(|i| {
                if i % 2 == 0 {
                    [idx[i - 2], idx[i - 1], idx[i]]
                } else {
                    [idx[i - 1], idx[i - 2], idx[i]]
                }
            })
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .collect(),
        Mode::TriangleFan => (2..idx.len())
            .map(|i| [idx[0], idx[i - 1], idx[i]])
            .collect(),
        _ => idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
    }
}

/// Every buffer view lies inside its buffer (checked before image decoding slices them).
fn validate_views(doc: &gltf::Document) -> Result<(), String> {
    for view in doc.views() {
        let end = view.offset().checked_add(view.length());
        if end.is_none_or(|e| e > view.buffer().length()) {
            return Err(format!(
                "bufferViews[{}]: offset {} + length {} exceeds buffer {} length {}",
                view.index(),
                view.offset(),
                view.length(),
                view.buffer().index(),
                view.buffer().length()
            ));
        }
    }
    Ok(())
}

/// Every primitive attribute names an existing accessor.
fn validate_attribute_indices(root: &gltf::json::Root) -> Result<(), String> {
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            for (semantic, index) in &prim.attributes {
                if index.value() >= root.accessors.len() {
                    return Err(format!(
                        "meshes[{m}].primitives[{p}].attributes.{}: accessor {} out of range \
                         ({} accessors)",
                        semantic.to_string(),
                        index.value(),
                        root.accessors.len()
                    ));
                }
            }
        }
    }
    Ok(())
}

/// The accessors a primitive is read from have the component types and dimensions the spec
/// allows (gltf's readers reach `unreachable!` or read past an element on any other).
fn check_accessor_types(prim: &gltf::Primitive) -> Result<(), String> {
    use gltf::accessor::{DataType as T, Dimensions as D};
    use gltf::mesh::Semantic;
    let check = |acc: gltf::Accessor, what: &str, types: &[T], dims: &[D]| {
        if types.contains(&acc.data_type()) && dims.contains(&acc.dimensions()) {
            Ok(())
        } else {
            Err(format!(
                "{what}: accessors[{}] is {:?} {:?}, expected one of {types:?} x {dims:?}",
                acc.index(),
                acc.data_type(),
                acc.dimensions()
            ))
        }
    };
    if let Some(acc) = prim.indices() {
        check(acc, "indices", &[T::U8, T::U16, T::U32], &[D::Scalar])?;
    }
    for (semantic, acc) in prim.attributes() {
        match semantic {
            Semantic::Positions => check(acc, "POSITION", &[T::F32], &[D::Vec3])?,
            Semantic::TexCoords(_) => {
                check(acc, "TEXCOORD", &[T::U8, T::U16, T::F32], &[D::Vec2])?;
            }
            Semantic::Colors(_) => {
                check(acc, "COLOR", &[T::U8, T::U16, T::F32], &[D::Vec3, D::Vec4])?;
            }
            _ => {}
        }
    }
    Ok(())
}

/// Every accessor lies inside its buffer view and the loaded buffer data.
fn validate_accessors(doc: &gltf::Document, buffers: &[gltf::buffer::Data]) -> Result<(), String> {
    for acc in doc.accessors() {
        if acc.sparse().is_some() {
            return Err(format!(
                "accessors[{}]: sparse accessors are not supported",
                acc.index()
            ));
        }
        let Some(view) = acc.view() else { continue };
        let elem = acc.size();
        let stride = view.stride().unwrap_or(elem);
        if stride < elem {
            return Err(format!(
                "accessors[{}]: bufferViews[{}].byteStride {stride} is less than the element \
                 size {elem}",
                acc.index(),
                view.index()
            ));
        }
        let count = acc.count();
        let span = if count == 0 {
            0
        } else {
            stride.saturating_mul(count - 1).saturating_add(elem)
        };
        let end = acc.offset().saturating_add(span);
        if end > view.length() {
            return Err(format!(
                "accessors[{}]: needs {end} bytes of bufferViews[{}] which has {}",
                acc.index(),
                view.index(),
                view.length()
            ));
        }
        let have = buffers.get(view.buffer().index()).map_or(0, |b| b.0.len());
        if view.offset().saturating_add(view.length()) > have {
            return Err(format!(
                "bufferViews[{}] extends past the loaded data of buffer {} ({have} bytes)",
                view.index(),
                view.buffer().index()
            ));
        }
    }
    Ok(())
}

/// Converts any decoded glTF image to RGBA8.
fn to_rgba8(image: gltf::image::Data) -> Texture {
    use gltf::image::Format;
    let px = (image.width as usize) * (image.height as usize);
    let src = &image.pixels;
    let mut rgba = Vec::with_capacity(px * 4);
    let (channels, bytes_per) = match image.format {
        Format::R8 => (1, 1),
        Format::R8G8 => (2, 1),
        Format::R8G8B8 => (3, 1),
        Format::R8G8B8A8 => (4, 1),
        Format::R16 => (1, 2),
        Format::R16G16 => (2, 2),
        Format::R16G16B16 => (3, 2),
        Format::R16G16B16A16 => (4, 2),
        Format::R32G32B32FLOAT => (3, 4),
        Format::R32G32B32A32FLOAT => (4, 4),
    };
    let read = |i: usize| -> u8 {
        match (bytes_per, image.format) {
            (1, _) => src.get(i).copied().unwrap_or(255),
            (2, _) => src.get(i * 2 + 1).copied().unwrap_or(255),
            _ => {
                let b = [0, 1, 2, 3].map(|k| src.get(i * 4 + k).copied().unwrap_or(0));
                (f32::from_le_bytes(b).clamp(0.0, 1.0) * 255.0).round() as u8
            }
        }
    };
    for p in 0..px {
        let c = |k: usize| read(p * channels + k);
        let (r, g, b, a) = match channels {
            1 => (c(0), c(0), c(0), 255),
            2 => (c(0), c(0), c(0), c(1)),
            3 => (c(0), c(1), c(2), 255),
            _ => (c(0), c(1), c(2), c(3)),
        };
        rgba.extend_from_slice(&[r, g, b, a]);
    }
    Texture {
        width: image.width,
        height: image.height,
        rgba8: rgba,
    }
}

/// Groups of meshes by object name, for callers that merge a whole file into one object.
pub(crate) fn merge_meshes(objects: Vec<GltfObject>) -> Vec<Mesh> {
    objects.into_iter().flat_map(|o| o.meshes).collect()
}

#[cfg(test)]
mod sidecar_tests {
    use super::*;

    #[test]
    fn a_sidecar_gives_rooms_in_the_z_up_world_and_bad_ones_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let glb = dir.path().join("flat.glb");
        assert!(sidecar_rooms(&glb).unwrap().is_empty());
        let sidecar = dir.path().join("flat.glb.rooms.json");
        std::fs::write(
            &sidecar,
            r#"{"rooms": [{"name": "kitchen", "min": [0.0, 1.0], "max": [3.5, 2.8]}]}"#,
        )
        .unwrap();
        let rooms = sidecar_rooms(&glb).unwrap();
        assert_eq!(rooms.len(), 1);
        // glTF z in [1.0, 2.8] is world y in [-2.8, -1.0].
        assert_eq!(rooms[0].min, Vec2::new(0.0, -2.8));
        assert_eq!(rooms[0].max, Vec2::new(3.5, -1.0));
        std::fs::write(
            &sidecar,
            r#"{"rooms": [{"name": "k", "min": [2, 0], "max": [1, 1]}]}"#,
        )
        .unwrap();
        let e = sidecar_rooms(&glb).unwrap_err().to_string();
        assert!(
            e.contains("flat.glb.rooms.json") && e.contains("min <= max"),
            "{e}"
        );
        std::fs::write(&sidecar, r#"{"room": []}"#).unwrap();
        let e = sidecar_rooms(&glb).unwrap_err().to_string();
        assert!(
            e.contains("flat.glb.rooms.json") && e.contains("expected"),
            "{e}"
        );
    }
}
