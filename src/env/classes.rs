//! [`ClassTable`]: the category ids of a scene's objects, for the `class` observation.
//!
//! A category id names an object label. For a Habitat dataset scene the ids are those of
//! its semantic lexicon (`*semantic_lexicon.json`, [`crate::scene::Scene::semantic_lexicon`]),
//! matched by name (case-insensitive, `_` read as a space), as Habitat's semantic sensor maps
//! them; labels the lexicon lacks (and every label of a scene without one, e.g. a glTF file)
//! get the next free ids above the lexicon's largest, in label order. Id 0 is "no object"
//! (background, invalid pixels); a lexicon's own class 0, if any, shares it.

use std::collections::BTreeMap;

use crate::scene::Scene;

/// Category ids of a scene: id -> label and instance id -> category id.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ClassTable {
    labels: BTreeMap<u32, String>,
    by_instance: BTreeMap<u32, u32>,
}

/// A label for matching: lower case, `_` as a space, trimmed.
fn normalise(label: &str) -> String {
    label.trim().to_lowercase().replace('_', " ")
}

impl ClassTable {
    /// The table of `scene` (see the [module docs](self)).
    pub fn from_scene(scene: &Scene) -> Self {
        let mut labels = scene.semantic_lexicon.clone();
        let mut by_name: BTreeMap<String, u32> = BTreeMap::new();
        for (&id, name) in &labels {
            by_name.entry(normalise(name)).or_insert(id);
        }
        let mut missing: Vec<&str> = scene
            .objects
            .iter()
            .map(|o| o.label.as_str())
            .filter(|l| !by_name.contains_key(&normalise(l)))
            .collect();
        missing.sort_unstable();
        missing.dedup_by(|a, b| normalise(a) == normalise(b));
        let mut next = labels.keys().next_back().map_or(1, |m| m.saturating_add(1));
        for l in missing {
            labels.insert(next, l.to_string());
            by_name.insert(normalise(l), next);
            next = next.saturating_add(1);
        }
        let by_instance = scene
            .objects
            .iter()
            .map(|o| {
                let id = by_name.get(&normalise(&o.label)).copied().unwrap_or(0);
                (o.instance_id, id)
            })
            .collect();
        Self {
            labels,
            by_instance,
        }
    }

    /// Category id -> label (the lexicon's names; object labels for ids beyond it).
    pub fn labels(&self) -> &BTreeMap<u32, String> {
        &self.labels
    }

    /// The category id of an instance id (0 for 0 and unknown ids).
    pub fn class_of_instance(&self, instance_id: u32) -> u32 {
        self.by_instance.get(&instance_id).copied().unwrap_or(0)
    }

    /// Instance id -> category id, for every object of the scene.
    pub fn instances(&self) -> &BTreeMap<u32, u32> {
        &self.by_instance
    }

    /// The category id of a label (case-insensitive, `_` read as a space).
    pub fn class_id_of_label(&self, label: &str) -> Option<u32> {
        let l = normalise(label);
        self.labels
            .iter()
            .find(|(_, name)| normalise(name) == l)
            .map(|(&id, _)| id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::SceneObject;

    fn obj(id: u32, label: &str) -> SceneObject {
        SceneObject {
            name: format!("{label}_{id}"),
            label: label.into(),
            instance_id: id,
            ..Default::default()
        }
    }

    #[test]
    fn lexicon_ids_first_then_fresh_ids_in_label_order() {
        let mut scene = Scene::from_objects(vec![
            obj(1, "chair"),
            obj(2, "Kitchen_Counter"),
            obj(3, "vase"),
            obj(4, "chair"),
            obj(5, "apple"),
        ]);
        scene.semantic_lexicon = [(3, "chair".to_string()), (7, "kitchen counter".into())]
            .into_iter()
            .collect();
        let t = ClassTable::from_scene(&scene);
        assert_eq!(t.class_of_instance(1), 3);
        assert_eq!(t.class_of_instance(4), 3);
        assert_eq!(t.class_of_instance(2), 7);
        assert_eq!(t.class_of_instance(5), 8, "apple before vase");
        assert_eq!(t.class_of_instance(3), 9);
        assert_eq!(t.class_of_instance(0), 0);
        assert_eq!(t.labels()[&9], "vase");
        assert_eq!(t.class_id_of_label("kitchen_counter"), Some(7));
        // No lexicon: ids from 1.
        let t = ClassTable::from_scene(&Scene::from_objects(vec![obj(1, "b"), obj(2, "a")]));
        assert_eq!((t.class_of_instance(1), t.class_of_instance(2)), (2, 1));
    }
}
