//! The procedural ReplicaCAD-like scene generator: seeded apartments, kitchens and offices
//! built from primitives, written as Habitat scene datasets.
//!
//! Entry points: [`GeneratorConfig`] + [`generate`] → [`GeneratedScene`] →
//! [`write_dataset`] (or [`GeneratedScene::to_scene`] for the in-memory [`crate::scene::Scene`]).
//!
//! ```
//! use usanet::scene::generate::{GeneratorConfig, Preset, generate};
//! let scene = generate(&GeneratorConfig::new(Preset::Kitchen, 1)).unwrap();
//! assert!(scene.objects.iter().any(|o| o.label == "refrigerator"));
//! ```

mod error;
mod furniture;
mod generator;
mod hallway;
mod layout;
mod palette;
mod parts;
mod placement;
mod preset;
mod primitives;
mod reachability;
mod stats;
mod writer;

pub use self::error::GenerateError;
pub use self::furniture::{Furniture, FurnitureKind};
pub use self::generator::{GeneratedObject, GeneratedScene, StagePart, generate, semantic_classes};
pub use self::hallway::{HALLWAY_CLEAR_M, HALLWAY_MIN_ASPECT, hallway_clear_width_m};
pub use self::layout::{Door, Layout, Rect, Room, Wall};
pub use self::palette::Color;
pub use self::placement::Placed;
pub use self::preset::{GeneratorConfig, MAX_ROOMS, Preset, RoomKind};
pub use self::primitives::{
    append, box_centered, cuboid, cylinder_between, cylinder_z, ellipsoid, frustum_between,
    rotate_z, sphere, torus, translate,
};
pub use self::reachability::OccupancyGrid;
pub use self::stats::SceneStats;
pub use self::writer::{DatasetPaths, write_dataset};
