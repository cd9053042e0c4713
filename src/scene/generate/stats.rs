//! Dataset statistics of generated scenes, as ProcTHOR reports its houses': rooms, hallways,
//! floor area, doors, objects, categories and distinct colours per scene ([`SceneStats`]).

use std::collections::BTreeSet;

use super::generator::GeneratedScene;

/// What one generated scene holds.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneStats {
    /// Scene name (`apartment_7`).
    pub name: String,
    /// Its preset's name.
    pub preset: &'static str,
    /// Rooms, hallways counted.
    pub rooms: usize,
    /// Hallways (corridors, [`super::RoomKind::Hallway`]) among the rooms: 0 or 1.
    pub hallways: usize,
    /// Floor area, the sum of the rooms' rectangles between wall centre lines, m².
    pub floor_area_m2: f32,
    /// Door openings.
    pub doors: usize,
    /// Objects (furniture and what stands on it).
    pub objects: usize,
    /// The distinct object categories (labels), sorted.
    pub categories: Vec<String>,
    /// Distinct material colours of stage and objects (quantised to 1/64).
    pub colours: usize,
}

impl GeneratedScene {
    /// The scene's [`SceneStats`].
    pub fn stats(&self) -> SceneStats {
        let categories: BTreeSet<String> = self.objects.iter().map(|o| o.label.clone()).collect();
        let meshes = self
            .stage
            .iter()
            .flat_map(|p| &p.meshes)
            .chain(self.objects.iter().flat_map(|o| &o.meshes));
        let colours: BTreeSet<[i32; 3]> = meshes
            .map(|m| {
                let c = m.material.base_color;
                [0, 1, 2].map(|k| (c[k] * 64.0).round() as i32)
            })
            .collect();
        SceneStats {
            name: self.name.clone(),
            preset: self.config.preset.name(),
            rooms: self.layout.rooms.len(),
            hallways: self
                .layout
                .rooms
                .iter()
                .filter(|r| r.kind == super::RoomKind::Hallway)
                .count(),
            floor_area_m2: self.layout.rooms.iter().map(|r| r.rect.area()).sum(),
            doors: self.layout.doors.len(),
            objects: self.objects.len(),
            categories: categories.into_iter().collect(),
            colours: colours.len(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{GeneratorConfig, Preset, generate};

    #[test]
    fn stats_count_what_the_scene_holds() {
        let g = generate(&GeneratorConfig::new(Preset::Kitchen, 2)).unwrap();
        let s = g.stats();
        assert_eq!(s.rooms, g.layout.rooms.len());
        assert_eq!(s.objects, g.objects.len());
        assert!(s.categories.iter().any(|c| c == "refrigerator"));
        let area: f32 = g.layout.outer.area();
        assert!(
            (s.floor_area_m2 - area).abs() < 1e-3 * area,
            "{} vs {area}",
            s.floor_area_m2
        );
        assert!(s.colours >= 3);
        assert_eq!(s.hallways, 0);
        let seed = (0..20).find(|&s| Preset::House.has_hallway(s)).unwrap();
        let h = generate(&GeneratorConfig::new(Preset::House, seed)).unwrap();
        assert_eq!(h.stats().hallways, 1);
        assert!(h.layout.rooms.iter().any(|r| r.name == "hallway"));
    }
}
