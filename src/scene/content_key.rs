//! [`Scene::content_key`]: the [`ArtefactKey`] of what a scene's captures and maps are made
//! from.
//!
//! The scene is hashed by content (every object's name, label, description, instance id and
//! pose, every mesh's vertices, triangles, UVs, colours and material, textures included, and
//! the semantic lexicon), not by path, so moving a scene keeps its stored artefacts and
//! editing one file of it invalidates them.

use crate::store::{ArtefactKey, KeyHasher};

use super::{Mesh, Scene};

fn put_mesh(h: &mut KeyHasher, m: &Mesh) {
    h.put_f32s(m.positions.iter().flat_map(|p| p.to_array()));
    let mut tri = Vec::with_capacity(m.triangles.len() * 12);
    for t in &m.triangles {
        for i in t {
            tri.extend_from_slice(&i.to_le_bytes());
        }
    }
    h.put(&tri);
    match &m.uvs {
        Some(uv) => h.put_f32s(uv.iter().flat_map(|p| p.to_array())),
        None => h.marker(),
    }
    match &m.colors {
        Some(c) => h.put_f32s(c.iter().flat_map(|p| p.to_array())),
        None => h.marker(),
    }
    h.put_f32s(m.material.base_color.to_array().into_iter());
    match &m.material.base_color_texture {
        Some(t) => {
            h.put_u64(u64::from(t.width));
            h.put_u64(u64::from(t.height));
            h.put(&t.rgba8);
        }
        None => h.marker(),
    }
}

impl Scene {
    /// The key of this scene's content (see the module docs): equal for equal content
    /// wherever the scene was loaded from.
    pub fn content_key(&self) -> ArtefactKey {
        let mut h = KeyHasher::new("scene");
        h.put_u64(self.objects.len() as u64);
        for o in &self.objects {
            h.put_str(&o.name);
            h.put_str(&o.label);
            h.put_opt_str(o.description.as_deref());
            h.put_u64(u64::from(o.instance_id));
            h.put_f32s(o.world_from_object.to_cols_array().into_iter());
            h.put_u64(o.meshes.len() as u64);
            for m in &o.meshes {
                put_mesh(&mut h, m);
            }
        }
        h.put_u64(self.semantic_lexicon.len() as u64);
        for (id, name) in &self.semantic_lexicon {
            h.put_u64(u64::from(*id));
            h.put_str(name);
        }
        h.finish()
    }
}

#[cfg(test)]
mod tests {
    use crate::math::{Mat4, Vec3};
    use crate::scene::{Mesh, Scene, SceneObject};

    fn scene() -> Scene {
        let mesh = Mesh::new(vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 1, 2]]);
        Scene::from_objects(vec![SceneObject {
            name: "table_1".into(),
            label: "table".into(),
            description: None,
            instance_id: 1,
            meshes: vec![mesh],
            world_from_object: Mat4::IDENTITY,
        }])
    }

    #[test]
    fn content_key_is_stable_and_content_sensitive() {
        let a = scene().content_key();
        assert_eq!(a, scene().content_key());
        let mut moved = scene();
        moved.source = Some("/elsewhere/scene.glb".into());
        assert_eq!(a, moved.content_key(), "the path is not content");
        let mut s = scene();
        s.objects[0].meshes[0].positions[1].x += 1e-6;
        assert_ne!(a, s.content_key());
        let mut s = scene();
        s.objects[0].label = "desk".into();
        assert_ne!(a, s.content_key());
        let mut s = scene();
        s.objects[0].description = Some(String::new());
        assert_ne!(a, s.content_key(), "None differs from an empty text");
        let mut s = scene();
        s.objects[0].world_from_object = Mat4::from_translation(Vec3::X);
        assert_ne!(a, s.content_key(), "an object's pose is content");
        let mut s = scene();
        s.semantic_lexicon.insert(1, "table".into());
        assert_ne!(a, s.content_key());
    }
}
