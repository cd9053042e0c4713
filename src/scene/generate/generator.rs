//! The generator entry point: a seeded layout, furnished, as a [`GeneratedScene`].
//!
//! Entry points: [`generate`], [`GeneratedScene`], [`GeneratedObject`], [`StagePart`],
//! [`semantic_classes`].

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::math::{Mat4, Quat, Vec3, z_up_from_y_up};
use crate::scene::{Mesh, Scene, SceneObject, SceneRoom};

use super::error::GenerateError;
use super::furniture::FurnitureKind;
use super::layout::{Layout, Rect};
use super::palette::{self, FLOOR, WALL, fixed};
use super::parts::Parts;
use super::placement::{Placed, furnish};
use super::preset::{GeneratorConfig, RoomKind};
use super::primitives::cuboid;

/// Layout attempts before giving up.
const LAYOUT_ATTEMPTS: usize = 500;
/// Smallest room side, metres.
const MIN_ROOM_M: f32 = 2.4;
/// Thickness of the floor and ceiling slabs, metres.
const SLAB_M: f32 = 0.05;

/// A part of the stage (the building): a room's floor, the walls or the ceiling, in world
/// coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct StagePart {
    /// Node name (`floor_kitchen`, `walls`, `ceiling`).
    pub name: String,
    /// Semantic label (`floor`, `wall`, `ceiling`).
    pub label: String,
    /// Description ("the grey tile floor of the bathroom").
    pub description: String,
    /// Geometry, world frame (Z-up).
    pub meshes: Vec<Mesh>,
}

/// One placed object: geometry in its local frame plus its pose.
#[derive(Clone, Debug, PartialEq)]
pub struct GeneratedObject {
    /// Unique name, also the template name and file stem (`refrigerator_01`).
    pub name: String,
    /// Semantic label (`refrigerator`).
    pub label: String,
    /// Description ("a tall white refrigerator with two doors, ...").
    pub description: String,
    /// Id of the label in [`semantic_classes`].
    pub semantic_id: u32,
    /// Name of the room it stands in.
    pub room: String,
    /// Geometry in the object's local frame (Z-up, origin on the floor under its centre).
    pub meshes: Vec<Mesh>,
    /// World position of the local origin (Z-up, metres).
    pub translation: Vec3,
    /// Rotation about +Z (radians).
    pub yaw: f32,
}

impl GeneratedObject {
    /// The world-from-object transform (rotation about Z, then translation).
    pub fn world_from_object(&self) -> Mat4 {
        Mat4::from_rotation_translation(Quat::from_rotation_z(self.yaw), self.translation)
    }

    /// The meshes transformed into the world frame.
    pub fn world_meshes(&self) -> Vec<Mesh> {
        let m = self.world_from_object();
        self.meshes
            .iter()
            .map(|mesh| {
                let mut mesh = mesh.clone();
                mesh.transform(&m);
                mesh
            })
            .collect()
    }
}

/// A generated scene: its layout, stage and objects.
#[derive(Clone, Debug, PartialEq)]
pub struct GeneratedScene {
    /// The configuration it was generated from.
    pub config: GeneratorConfig,
    /// Scene name (`apartment_7`).
    pub name: String,
    /// The floor plan.
    pub layout: Layout,
    /// Floors, walls and ceiling.
    pub stage: Vec<StagePart>,
    /// The furniture, in placement order.
    pub objects: Vec<GeneratedObject>,
}

/// The semantic classes of generated scenes as `(name, id)`, ids from 1: `floor`, `wall`,
/// `ceiling`, then every [`FurnitureKind`] label. The same for every scene.
pub fn semantic_classes() -> Vec<(String, u32)> {
    ["floor", "wall", "ceiling"]
        .into_iter()
        .chain(FurnitureKind::ALL.iter().map(|k| k.label()))
        .enumerate()
        .map(|(i, name)| (name.to_string(), i as u32 + 1))
        .collect()
}

fn semantic_id(label: &str) -> u32 {
    semantic_classes()
        .into_iter()
        .find(|(n, _)| n == label)
        .map_or(0, |(_, id)| id)
}

impl GeneratedScene {
    /// The stage name (`<scene>_stage`).
    pub fn stage_name(&self) -> String {
        format!("{}_stage", self.name)
    }

    /// The whole scene in world coordinates: stage parts first (instance ids from 1), then
    /// the objects in order, with the layout's rooms. As a loader would report it for the written dataset,
    /// `world_from_object` maps the Y-up asset frame of the written GLB to the world (the
    /// instance pose after [`z_up_from_y_up`]).
    pub fn to_scene(&self) -> Scene {
        let stage = self.stage.iter().map(|p| {
            (
                p.name.clone(),
                p.label.clone(),
                p.description.clone(),
                p.meshes.clone(),
                z_up_from_y_up(),
            )
        });
        let objects = self.objects.iter().map(|o| {
            (
                o.name.clone(),
                o.label.clone(),
                o.description.clone(),
                o.world_meshes(),
                o.world_from_object() * z_up_from_y_up(),
            )
        });
        let objects = stage
            .chain(objects)
            .enumerate()
            .map(
                |(i, (name, label, description, meshes, world_from_object))| SceneObject {
                    name,
                    label,
                    description: Some(description),
                    instance_id: i as u32 + 1,
                    meshes,
                    world_from_object,
                },
            )
            .collect();
        let mut scene = Scene::from_objects(objects);
        // The rooms, as the written dataset's `user_defined.rooms` gives them to the loader.
        scene.rooms = self
            .layout
            .rooms
            .iter()
            .map(|r| SceneRoom {
                name: r.name.clone(),
                min: r.rect.min,
                max: r.rect.max,
            })
            .collect();
        scene
    }

    /// Total triangles of stage and objects.
    pub fn triangle_count(&self) -> usize {
        let count = |m: &[Mesh]| m.iter().map(|m| m.triangles.len()).sum::<usize>();
        self.stage.iter().map(|p| count(&p.meshes)).sum::<usize>()
            + self.objects.iter().map(|o| count(&o.meshes)).sum::<usize>()
    }
}

/// Generates a scene from `config`; deterministic in `config` (same config, same scene, bit
/// for bit).
///
/// # Errors
/// [`GenerateError::Config`] for an invalid config, [`GenerateError::Layout`] if no layout
/// fits (not expected with the built-in presets).
pub fn generate(config: &GeneratorConfig) -> Result<GeneratedScene, GenerateError> {
    config.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let hallway = config.preset.has_hallway(config.seed);
    let mut layout = None;
    for _ in 0..LAYOUT_ATTEMPTS {
        let (size, kinds) = config.preset.program(&mut rng, hallway);
        if let Ok(l) = Layout::generate(&mut rng, config, size, &kinds, MIN_ROOM_M) {
            layout = Some(l);
            break;
        }
    }
    let layout = layout.ok_or_else(|| GenerateError::Layout {
        preset: config.preset.name().to_string(),
        seed: config.seed,
        attempts: LAYOUT_ATTEMPTS,
    })?;
    let placed = furnish(&mut rng, config, &layout);
    let stage = build_stage(&mut rng, config, &layout);
    let objects = name_objects(&layout, placed);
    Ok(GeneratedScene {
        config: config.clone(),
        name: config.scene_name(),
        layout,
        stage,
        objects,
    })
}

fn name_objects(layout: &Layout, placed: Vec<Placed>) -> Vec<GeneratedObject> {
    let mut counts: Vec<(&'static str, usize)> = Vec::new();
    let mut next_name = |label: &'static str| {
        let n = match counts.iter_mut().find(|(l, _)| *l == label) {
            Some((_, n)) => {
                *n += 1;
                *n
            }
            None => {
                counts.push((label, 1));
                1
            }
        };
        format!("{}_{n:02}", label.replace(' ', "_"))
    };
    let mut out = Vec::new();
    for p in placed {
        let room = layout.rooms[p.room].name.clone();
        let pieces = std::iter::once(&p.furniture).chain(p.furniture.attachments.iter());
        for f in pieces {
            let label = f.kind.label();
            out.push(GeneratedObject {
                name: next_name(label),
                label: label.to_string(),
                description: f.description.clone(),
                semantic_id: semantic_id(label),
                room: room.clone(),
                meshes: f.meshes.clone(),
                translation: p.position,
                yaw: p.yaw,
            });
        }
    }
    out
}

/// A room name for descriptions: `bedroom_2` -> `second bedroom`, `living_room` -> `living room`.
fn human(name: &str) -> String {
    const ORDINALS: [&str; 5] = ["first", "second", "third", "fourth", "fifth"];
    if let Some((base, n)) = name.rsplit_once('_')
        && let Ok(n) = n.parse::<usize>()
        && let Some(ord) = ORDINALS.get(n.wrapping_sub(1))
    {
        return format!("{ord} {}", base.replace('_', " "));
    }
    name.replace('_', " ")
}

fn build_stage<R: rand::Rng>(
    rng: &mut R,
    config: &GeneratorConfig,
    layout: &Layout,
) -> Vec<StagePart> {
    let t = config.wall_thickness_m;
    let h = config.wall_height_m;
    let mut parts = Vec::new();
    for room in &layout.rooms {
        let wet = matches!(
            room.kind,
            RoomKind::Bathroom | RoomKind::Kitchen | RoomKind::Laundry | RoomKind::BreakRoom
        );
        let finish = if wet {
            palette::pick(rng, &FLOOR[2..4])
        } else {
            palette::pick(rng, &[FLOOR[0], FLOOR[1], FLOOR[4]])
        };
        let r = room.rect;
        let mesh =
            cuboid(r.min.extend(-SLAB_M), r.max.extend(0.0)).with_material(finish.material());
        parts.push(StagePart {
            name: format!("floor_{}", room.name),
            label: "floor".to_string(),
            description: format!("the {} floor of the {}", finish.name, human(&room.name)),
            meshes: vec![mesh],
        });
    }
    let paint = palette::pick(rng, WALL);
    let mut walls = Parts::default();
    for piece in layout.wall_pieces(t) {
        walls.add(cuboid(piece.min.extend(0.0), piece.max.extend(h)), paint);
    }
    for door in &layout.doors {
        let o: Rect = door.opening(&layout.walls, t);
        walls.add(
            cuboid(o.min.extend(config.door_height_m), o.max.extend(h)),
            paint,
        );
    }
    parts.push(StagePart {
        name: "walls".to_string(),
        label: "wall".to_string(),
        description: format!(
            "{} painted walls, {:.1} m high, with {} door openings {:.2} m wide",
            paint.name,
            h,
            layout.doors.len(),
            config.door_width_m
        ),
        meshes: walls.finish(),
    });
    let outer = layout.outer.inflated(t / 2.0);
    let ceiling = cuboid(outer.min.extend(h), (outer.max).extend(h + SLAB_M))
        .with_material(fixed::CEILING.material());
    parts.push(StagePart {
        name: "ceiling".to_string(),
        label: "ceiling".to_string(),
        description: "a flat white ceiling".to_string(),
        meshes: vec![ceiling],
    });
    parts
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::generate::preset::Preset;

    #[test]
    fn room_names_read_naturally() {
        assert_eq!(human("bedroom_2"), "second bedroom");
        assert_eq!(human("living_room"), "living room");
        assert_eq!(human("laundry_room"), "laundry room");
    }

    #[test]
    fn semantic_ids_are_unique_and_match_labels() {
        let classes = semantic_classes();
        let mut ids: Vec<u32> = classes.iter().map(|c| c.1).collect();
        ids.dedup();
        assert_eq!(ids.len(), classes.len());
        let g = generate(&GeneratorConfig::new(Preset::Apartment, 2)).unwrap();
        for o in &g.objects {
            let (name, _) = classes.iter().find(|c| c.1 == o.semantic_id).unwrap();
            assert_eq!(name, &o.label);
            assert!(o.name.starts_with(&o.label.replace(' ', "_")));
        }
        // Instance ids run 1..=n over stage parts and objects.
        let scene = g.to_scene();
        let ids: Vec<u32> = scene.objects.iter().map(|o| o.instance_id).collect();
        assert_eq!(ids, (1..=scene.objects.len() as u32).collect::<Vec<_>>());
    }
}
