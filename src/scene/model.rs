//! The [`Scene`]: a set of labelled objects in one Z-up world frame.

use std::collections::BTreeMap;
use std::path::PathBuf;

use crate::math::{Vec2, Vec3};

use super::object::SceneObject;

/// An indoor scene: labelled objects with triangles in world coordinates (Z-up, right-handed,
/// metres).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Scene {
    /// The objects, in load order; `objects[i].instance_id` is unique.
    pub objects: Vec<SceneObject>,
    /// Where the scene was loaded from, if anywhere.
    pub source: Option<PathBuf>,
    /// The semantic lexicon of the Habitat dataset the scene came from (class id -> class
    /// name, the dataset's `*semantic_lexicon.json`); empty for other formats.
    pub semantic_lexicon: BTreeMap<u32, String>,
    /// The rooms, where the source knows them (the generator's, in a scene instance's
    /// `user_defined.rooms`; a glTF file's `<file>.rooms.json`); empty otherwise.
    pub rooms: Vec<SceneRoom>,
}

/// One room of a scene: a name such as `bedroom_2` and its floor rectangle (Z-up world).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneRoom {
    /// Its name, unique in the scene (`living_room`, `bedroom_2`).
    pub name: String,
    /// The rectangle's lower corner `(x, y)`, metres.
    pub min: Vec2,
    /// Its upper corner, metres.
    pub max: Vec2,
}

impl SceneRoom {
    /// What kind of room it is, in words: the name without a trailing `_<number>`, `_` read as
    /// a space (`bedroom_2` -> `bedroom`, `living_room` -> `living room`).
    pub fn kind(&self) -> String {
        let name = self.name.trim();
        let base = match name.rsplit_once('_') {
            Some((head, tail)) if !tail.is_empty() && tail.chars().all(|c| c.is_ascii_digit()) => {
                head
            }
            _ => name,
        };
        base.replace('_', " ").to_lowercase()
    }

    /// Whether `p` lies inside the rectangle (edges included).
    pub fn contains(&self, p: Vec2) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }

    /// Distance from `p` to the rectangle, metres (0 inside).
    pub fn distance(&self, p: Vec2) -> f32 {
        let dx = (self.min.x - p.x).max(p.x - self.max.x).max(0.0);
        let dy = (self.min.y - p.y).max(p.y - self.max.y).max(0.0);
        (dx * dx + dy * dy).sqrt()
    }
}

impl Scene {
    /// A scene from objects; instance ids are kept as given.
    pub fn from_objects(objects: Vec<SceneObject>) -> Self {
        Self {
            objects,
            source: None,
            semantic_lexicon: BTreeMap::new(),
            rooms: Vec::new(),
        }
    }

    /// Total number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.objects.iter().map(SceneObject::triangle_count).sum()
    }

    /// Axis-aligned bounds `(min, max)` of all geometry, or `None` for an empty scene.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        self.objects
            .iter()
            .filter_map(SceneObject::bounds)
            .reduce(|(a0, a1), (b0, b1)| (a0.min(b0), a1.max(b1)))
    }

    /// The object with this instance id.
    pub fn object_by_id(&self, instance_id: u32) -> Option<&SceneObject> {
        self.objects.iter().find(|o| o.instance_id == instance_id)
    }

    /// The distinct labels, sorted.
    pub fn labels(&self) -> Vec<String> {
        let mut labels: Vec<String> = self.objects.iter().map(|o| o.label.clone()).collect();
        labels.sort();
        labels.dedup();
        labels
    }

    /// The floor height (metres): the lowest height at which a large share of upward-facing
    /// surface lies.
    ///
    /// Upward-facing triangle area is binned in 2 cm bins; the floor bin is the lowest holding
    /// at least 20 % of the largest bin's area (so a thin rug or a low step does not win over
    /// the floor, while a table top above the floor never does). Within that bin the height
    /// (to 1 mm) with the most area is returned. `None` when the scene has no upward-facing
    /// surface.
    pub fn floor_z(&self) -> Option<f32> {
        use std::collections::BTreeMap;
        const BIN_MM: i64 = 20;
        let mut area_by_mm: BTreeMap<i64, f64> = BTreeMap::new();
        for mesh in self.objects.iter().flat_map(|o| &o.meshes) {
            for ([a, b, c], area) in mesh.upward_triangles() {
                let z_mm = ((a.z + b.z + c.z) / 3.0 * 1000.0).round() as i64;
                *area_by_mm.entry(z_mm).or_insert(0.0) += f64::from(area);
            }
        }
        let mut bins: BTreeMap<i64, f64> = BTreeMap::new();
        for (&mm, &a) in &area_by_mm {
            *bins.entry(mm.div_euclid(BIN_MM)).or_insert(0.0) += a;
        }
        let max = bins.values().cloned().fold(0.0, f64::max);
        if max <= 0.0 {
            return None;
        }
        let (&bin, _) = bins.iter().find(|&(_, &a)| a >= 0.2 * max)?;
        let (mm, _) = area_by_mm.range(bin * BIN_MM..(bin + 1) * BIN_MM).fold(
            (bin * BIN_MM, -1.0),
            |best, (&mm, &a)| {
                if a > best.1 { (mm, a) } else { best }
            },
        );
        Some(mm as f32 / 1000.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rooms_have_a_kind_and_a_rectangle() {
        let room = |name: &str| SceneRoom {
            name: name.into(),
            min: Vec2::new(0.0, 0.0),
            max: Vec2::new(4.0, 3.0),
        };
        assert_eq!(room("bedroom_2").kind(), "bedroom");
        assert_eq!(room("living_room").kind(), "living room");
        assert_eq!(room("Kitchen").kind(), "kitchen");
        assert_eq!(room("room_").kind(), "room ");
        let r = room("bathroom");
        assert!(r.contains(Vec2::new(4.0, 3.0)) && !r.contains(Vec2::new(4.1, 1.0)));
        assert_eq!(r.distance(Vec2::new(2.0, 1.0)), 0.0);
        assert!((r.distance(Vec2::new(7.0, 7.0)) - 5.0).abs() < 1e-6);
    }
}
