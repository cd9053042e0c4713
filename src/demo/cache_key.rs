//! [`CacheKey`]: a sha256 of a scene's content and of the configs a cached artefact depends on.
//!
//! The scene is hashed by content (every object's name, label, description, instance id and
//! every mesh's vertices, triangles, UVs, colours and material, textures included), not by
//! path, so moving a scene keeps its cache and editing one file of it invalidates it. Configs
//! are hashed through their JSON form (fields in declaration order, floats printed exactly).

use std::fmt;

use serde::Serialize;
use sha2::{Digest, Sha256};

use crate::scene::Scene;

use super::DemoError;

/// Bump when the meaning of a cached artefact changes without a config change (a new capture
/// or training algorithm), so that old entries are not reused.
pub const CACHE_FORMAT_VERSION: u32 = 1;

/// A hex sha256 naming one cached artefact.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, serde::Deserialize)]
pub struct CacheKey(String);

fn put(h: &mut Sha256, bytes: &[u8]) {
    h.update((bytes.len() as u64).to_le_bytes());
    h.update(bytes);
}

fn put_f32s(h: &mut Sha256, values: impl Iterator<Item = f32>) {
    let mut buf = Vec::new();
    for v in values {
        buf.extend_from_slice(&v.to_bits().to_le_bytes());
    }
    put(h, &buf);
}

impl CacheKey {
    /// The key of a scene's content.
    pub fn of_scene(scene: &Scene) -> Self {
        let mut h = Sha256::new();
        put(&mut h, b"usanet-demo-scene");
        h.update(CACHE_FORMAT_VERSION.to_le_bytes());
        h.update((scene.objects.len() as u64).to_le_bytes());
        for o in &scene.objects {
            put(&mut h, o.name.as_bytes());
            put(&mut h, o.label.as_bytes());
            match &o.description {
                Some(d) => put(&mut h, d.as_bytes()),
                None => h.update([0xff]),
            }
            h.update(o.instance_id.to_le_bytes());
            h.update((o.meshes.len() as u64).to_le_bytes());
            for m in &o.meshes {
                put_f32s(&mut h, m.positions.iter().flat_map(|p| p.to_array()));
                let mut tri = Vec::with_capacity(m.triangles.len() * 12);
                for t in &m.triangles {
                    for i in t {
                        tri.extend_from_slice(&i.to_le_bytes());
                    }
                }
                put(&mut h, &tri);
                match &m.uvs {
                    Some(uv) => put_f32s(&mut h, uv.iter().flat_map(|p| p.to_array())),
                    None => h.update([0xff]),
                }
                match &m.colors {
                    Some(c) => put_f32s(&mut h, c.iter().flat_map(|p| p.to_array())),
                    None => h.update([0xff]),
                }
                put_f32s(&mut h, m.material.base_color.to_array().into_iter());
                match &m.material.base_color_texture {
                    Some(t) => {
                        h.update(t.width.to_le_bytes());
                        h.update(t.height.to_le_bytes());
                        put(&mut h, &t.rgba8);
                    }
                    None => h.update([0xff]),
                }
            }
        }
        Self(hex(&h.finalize()))
    }

    /// The key of an artefact made by `stage` from this key's artefact with `config`.
    ///
    /// # Errors
    /// [`DemoError::InvalidConfig`] when `config` cannot be serialised (a non-finite float in a
    /// map key, say).
    pub fn derive(&self, stage: &'static str, config: &impl Serialize) -> Result<Self, DemoError> {
        let json = serde_json::to_string(config).map_err(|e| DemoError::InvalidConfig {
            field: stage,
            message: format!("cannot be hashed: {e}"),
        })?;
        let mut h = Sha256::new();
        put(&mut h, b"usanet-demo-stage");
        h.update(CACHE_FORMAT_VERSION.to_le_bytes());
        put(&mut h, self.0.as_bytes());
        put(&mut h, stage.as_bytes());
        put(&mut h, json.as_bytes());
        Ok(Self(hex(&h.finalize())))
    }

    /// The full hex digest.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The first 16 hex digits: the cache folder name.
    pub fn short(&self) -> &str {
        &self.0[..16]
    }
}

impl fmt::Display for CacheKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.short())
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;
    use crate::scene::{Mesh, SceneObject};

    fn scene() -> Scene {
        let mesh = Mesh::new(vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 1, 2]]);
        Scene::from_objects(vec![SceneObject {
            name: "table_1".into(),
            label: "table".into(),
            description: None,
            instance_id: 1,
            meshes: vec![mesh],
            world_from_object: crate::math::Mat4::IDENTITY,
        }])
    }

    #[test]
    fn sha256_of_known_bytes() {
        // Guards the hex encoding against a reordering bug: sha256("abc").
        let d = Sha256::digest(b"abc");
        assert_eq!(
            hex(&d),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn scene_key_is_stable_and_content_sensitive() {
        let a = CacheKey::of_scene(&scene());
        assert_eq!(a, CacheKey::of_scene(&scene()));
        let mut moved = scene();
        moved.source = Some("/elsewhere/scene.glb".into());
        assert_eq!(a, CacheKey::of_scene(&moved), "the path is not content");
        let mut s = scene();
        s.objects[0].meshes[0].positions[1].x += 1e-6;
        assert_ne!(a, CacheKey::of_scene(&s));
        let mut s = scene();
        s.objects[0].label = "desk".into();
        assert_ne!(a, CacheKey::of_scene(&s));
        let mut s = scene();
        s.objects[0].description = Some(String::new());
        assert_ne!(a, CacheKey::of_scene(&s), "None differs from an empty text");
    }

    #[test]
    fn derived_keys_follow_the_config() {
        let base = CacheKey::of_scene(&scene());
        let c = crate::sensor::CaptureConfig::default();
        let k = base.derive("capture", &c).unwrap();
        assert_eq!(k, base.derive("capture", &c.clone()).unwrap());
        assert_ne!(k, base.derive("map", &c).unwrap());
        let c2 = crate::sensor::CaptureConfig {
            frames: c.frames + 1,
            ..c.clone()
        };
        assert_ne!(k, base.derive("capture", &c2).unwrap());
        assert_eq!(k.short().len(), 16);
        assert!(k.as_str().starts_with(k.short()));
    }
}
