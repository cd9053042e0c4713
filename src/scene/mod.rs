//! Scenes: the scene model, loaders (glTF/GLB, Habitat scene datasets), the procedural
//! apartment generator and exact ground-truth queries.
//!
//! Entry points: [`load_scene`] (any supported format), [`Scene`], [`GroundTruth`].

mod content_key;
mod error;
mod floor;
pub mod generate;
mod glb_writer;
mod gltf_loader;
mod ground_truth;
pub mod habitat;
mod label;
mod load;
mod mesh;
mod model;
mod object;

pub use self::error::SceneError;
pub use self::floor::FloorProfile;
pub use self::glb_writer::{GlbNode, glb_bytes, vertex_normals, write_glb, y_up_from_z_up};
pub use self::gltf_loader::{GltfObject, load_gltf_scene, read_gltf, read_gltf_bytes};
pub use self::ground_truth::{GroundTruth, RayHit, SurfaceDistance};
pub use self::label::{STRUCTURAL_LABELS, is_structural, label_from_name};
pub use self::load::load_scene;
pub use self::mesh::{Material, Mesh, Texture};
pub use self::model::{Scene, SceneRoom};
pub use self::object::SceneObject;
