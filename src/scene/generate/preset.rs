//! Generator presets and the generator configuration.
//!
//! Entry points: [`Preset`], [`GeneratorConfig`], [`RoomKind`].

use std::str::FromStr;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::math::Vec2;

use super::error::GenerateError;

/// The most rooms a generated scene has, a hallway counted.
pub const MAX_ROOMS: usize = 10;

/// Salt of the stream that draws whether a scene has a hallway ([`Preset::has_hallway`]);
/// chosen so the shipped scenes (`assets/`: apartment 1, kitchen 2, office 1) draw none.
const HALLWAY_SALT: u64 = 0x4841_4c4c_5741_5955;

/// What kind of place to generate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// An apartment of four or five rooms: living room, kitchen, bedroom(s), bathroom, study;
    /// about a third of them (see [`Preset::hallway_probability`]) also have a hallway the
    /// bedrooms, bathroom and study open onto (five or six rooms, the hallway counted).
    #[default]
    Apartment,
    /// A kitchen with a dining room, sometimes a laundry room.
    Kitchen,
    /// An office floor: open-plan office, meeting room, break room, sometimes a private office;
    /// some offices have a corridor the meeting room, break room and private office open onto
    /// (three to five rooms, the corridor counted).
    Office,
    /// A studio: one open-plan room, sometimes with a bathroom.
    Studio,
    /// A house of five to ten rooms: living room, kitchen, dining room, bedrooms, bathrooms,
    /// sometimes a study and a laundry room; most houses have a hallway the bedrooms,
    /// bathrooms, study and laundry open onto (the hallway is one of the ten rooms at most).
    House,
}

impl Preset {
    /// Every preset.
    pub const ALL: [Preset; 5] = [
        Preset::Apartment,
        Preset::Kitchen,
        Preset::Office,
        Preset::Studio,
        Preset::House,
    ];

    /// The lower-case name (`apartment`, `kitchen`, `office`, `studio`, `house`).
    pub fn name(self) -> &'static str {
        match self {
            Preset::Apartment => "apartment",
            Preset::Kitchen => "kitchen",
            Preset::Office => "office",
            Preset::Studio => "studio",
            Preset::House => "house",
        }
    }

    /// The share of this preset's scenes with a hallway ([`RoomKind::Hallway`]): house 0.8,
    /// apartment 0.35, office 0.4, kitchen and studio 0.
    pub fn hallway_probability(self) -> f64 {
        match self {
            Preset::House => 0.8,
            Preset::Apartment => 0.35,
            Preset::Office => 0.4,
            Preset::Kitchen | Preset::Studio => 0.0,
        }
    }

    /// Whether the scene of `seed` has a hallway, drawn with
    /// [`Preset::hallway_probability`] from a stream of its own (the seed salted), so the
    /// draws of the plan and the furniture, and so every scene without a hallway, are what
    /// they were before hallways existed.
    pub fn has_hallway(self, seed: u64) -> bool {
        let p = self.hallway_probability();
        p > 0.0 && ChaCha8Rng::seed_from_u64(seed ^ HALLWAY_SALT).random_bool(p)
    }

    /// Random plan size (metres) and room kinds, largest room first; with `hallway`, the
    /// kinds end with [`RoomKind::Hallway`] (counted as a room) and the plan is sized for it.
    pub(crate) fn program<R: Rng>(self, rng: &mut R, hallway: bool) -> (Vec2, Vec<RoomKind>) {
        let (size, mut kinds) = self.rooms(rng, hallway);
        if hallway {
            kinds.push(RoomKind::Hallway);
        }
        (size, kinds)
    }

    /// The plan size and the room kinds without the hallway.
    fn rooms<R: Rng>(self, rng: &mut R, hallway: bool) -> (Vec2, Vec<RoomKind>) {
        let round = |v: f32| (v * 10.0).round() / 10.0;
        // A hallway takes some 1.4 m across the plan: deeper plans leave the rooms their size.
        let deeper = if hallway { 1.1 } else { 1.0 };
        match self {
            Preset::Apartment => {
                let five = rng.random_bool(0.5);
                let size = Vec2::new(
                    round(rng.random_range(9.5..12.0)),
                    round(rng.random_range(7.0..8.8) * deeper),
                );
                let mut kinds = vec![RoomKind::LivingRoom, RoomKind::Bedroom, RoomKind::Kitchen];
                if five {
                    kinds.push(if rng.random_bool(0.5) {
                        RoomKind::Study
                    } else {
                        RoomKind::Bedroom
                    });
                }
                kinds.push(RoomKind::Bathroom);
                (size, kinds)
            }
            Preset::Kitchen => {
                let three = rng.random_bool(0.4);
                let size = Vec2::new(
                    round(rng.random_range(if three { 8.0..9.5 } else { 6.5..8.0 })),
                    round(rng.random_range(5.0..6.2)),
                );
                let mut kinds = vec![RoomKind::Kitchen, RoomKind::DiningRoom];
                if three {
                    kinds.push(RoomKind::Laundry);
                }
                (size, kinds)
            }
            Preset::Office => {
                let four = rng.random_bool(0.5);
                let size = Vec2::new(
                    round(rng.random_range(10.0..13.0)),
                    round(rng.random_range(7.0..9.0) * deeper),
                );
                let mut kinds = vec![
                    RoomKind::OpenOffice,
                    RoomKind::MeetingRoom,
                    RoomKind::BreakRoom,
                ];
                if four {
                    kinds.push(RoomKind::Study);
                }
                (size, kinds)
            }
            Preset::Studio => {
                let bath = rng.random_bool(0.5);
                let size = Vec2::new(
                    round(rng.random_range(if bath { 6.5..8.0 } else { 5.0..6.5 })),
                    round(rng.random_range(4.5..5.8)),
                );
                let mut kinds = vec![RoomKind::LivingRoom];
                if bath {
                    kinds.push(RoomKind::Bathroom);
                }
                (size, kinds)
            }
            Preset::House => {
                let bedrooms = rng.random_range(1..=3);
                let bathrooms = rng.random_range(1..=2);
                let mut kinds = vec![RoomKind::LivingRoom, RoomKind::Kitchen];
                kinds.extend(std::iter::repeat_n(RoomKind::Bedroom, bedrooms));
                kinds.push(RoomKind::DiningRoom);
                if rng.random_bool(0.5) {
                    kinds.push(RoomKind::Study);
                }
                if rng.random_bool(0.4) {
                    kinds.push(RoomKind::Laundry);
                }
                kinds.extend(std::iter::repeat_n(RoomKind::Bathroom, bathrooms));
                if hallway && kinds.len() == MAX_ROOMS {
                    // The hallway is the tenth room: the laundry (or the study) gives way.
                    let drop = [RoomKind::Laundry, RoomKind::Study]
                        .into_iter()
                        .find_map(|k| kinds.iter().position(|&x| x == k));
                    if let Some(i) = drop {
                        kinds.remove(i);
                    }
                }
                // Some 11 m2 a room, the hallway counted as one.
                let rooms = kinds.len() + usize::from(hallway);
                let area = 11.0 * rooms as f32 * rng.random_range(0.95..1.2);
                let aspect = rng.random_range(1.2..1.5);
                let size = Vec2::new(round((area * aspect).sqrt()), round((area / aspect).sqrt()));
                (size, kinds)
            }
        }
    }
}

impl FromStr for Preset {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Preset::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| {
                format!(
                    "unknown preset `{s}` (expected apartment, kitchen, office, studio or house)"
                )
            })
    }
}

impl std::fmt::Display for Preset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What a room is used for; decides its furniture.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoomKind {
    /// Sofa, armchair, coffee table, TV, bookshelf, plants, lamp, rug.
    LivingRoom,
    /// Counters, sink, stove, refrigerator, wall cabinets, a small table.
    Kitchen,
    /// Dining table with chairs, sideboard, plant.
    DiningRoom,
    /// Bed, nightstands, wardrobe or closet with jackets, dresser.
    Bedroom,
    /// Bathtub, toilet, washbasin.
    Bathroom,
    /// Desk with computer and office chair, bookshelf, bicycle.
    Study,
    /// Rows of desks with computers and office chairs, filing cabinets, plants.
    OpenOffice,
    /// Conference table with chairs, whiteboard, TV.
    MeetingRoom,
    /// Kitchenette, table with chairs, sofa, refrigerator.
    BreakRoom,
    /// Washing machine, shelf, trash can.
    Laundry,
    /// A long narrow hallway (corridor) along the plan that other rooms open onto; at most a
    /// shoe rack, a plant, a lamp or a parked bicycle against one of its long walls, so it stays passable.
    Hallway,
}

impl RoomKind {
    /// The snake-case name (`living_room`).
    pub fn name(self) -> &'static str {
        match self {
            RoomKind::LivingRoom => "living_room",
            RoomKind::Kitchen => "kitchen",
            RoomKind::DiningRoom => "dining_room",
            RoomKind::Bedroom => "bedroom",
            RoomKind::Bathroom => "bathroom",
            RoomKind::Study => "study",
            RoomKind::OpenOffice => "open_office",
            RoomKind::MeetingRoom => "meeting_room",
            RoomKind::BreakRoom => "break_room",
            RoomKind::Laundry => "laundry_room",
            RoomKind::Hallway => "hallway",
        }
    }

    /// Whether the room belongs to the open, shared end of a plan with a hallway (living
    /// room, kitchen, dining room, open-plan office) rather than along the hallway.
    pub fn is_public(self) -> bool {
        matches!(
            self,
            RoomKind::LivingRoom | RoomKind::Kitchen | RoomKind::DiningRoom | RoomKind::OpenOffice
        )
    }
}

/// Configuration of the procedural scene generator. All lengths in metres.
///
/// ```
/// use usanet::scene::generate::{GeneratorConfig, Preset};
/// let config = GeneratorConfig::new(Preset::Office, 7);
/// assert_eq!(config.door_width_m, 1.0);
/// let json = serde_json::to_string(&config).unwrap();
/// assert!(json.contains("\"preset\":\"office\""));
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GeneratorConfig {
    /// What to generate. Default: [`Preset::Apartment`].
    pub preset: Preset,
    /// Random seed; the same seed gives byte-identical output. Default: 0.
    pub seed: u64,
    /// Height of walls (floor to ceiling). Default: 2.6.
    pub wall_height_m: f32,
    /// Wall thickness. Default: 0.1.
    pub wall_thickness_m: f32,
    /// Clear width of every door opening; must leave the robot room to pass
    /// (`>= max(0.9, 2 * robot_radius_m + 0.2)`). Default: 1.0.
    pub door_width_m: f32,
    /// Height of door openings (a lintel fills the wall above). Default: 2.1.
    pub door_height_m: f32,
    /// Radius of the robot's turning circle, used to keep every room reachable. Default: 0.28
    /// (Hello Robot's Stretch).
    pub robot_radius_m: f32,
    /// Height of the robot: geometry below this counts as an obstacle. Default: 1.4.
    pub robot_height_m: f32,
    /// Share of each room's optional furniture to place, in `[0, 1]`. Default: 1.0.
    pub furniture_density: f32,
}

impl Default for GeneratorConfig {
    fn default() -> Self {
        Self {
            preset: Preset::Apartment,
            seed: 0,
            wall_height_m: 2.6,
            wall_thickness_m: 0.1,
            door_width_m: 1.0,
            door_height_m: 2.1,
            robot_radius_m: 0.28,
            robot_height_m: 1.4,
            furniture_density: 1.0,
        }
    }
}

impl GeneratorConfig {
    /// The default configuration for `preset` and `seed`.
    pub fn new(preset: Preset, seed: u64) -> Self {
        Self {
            preset,
            seed,
            ..Self::default()
        }
    }

    /// Sets the furniture density.
    pub fn with_furniture_density(mut self, density: f32) -> Self {
        self.furniture_density = density;
        self
    }

    /// The scene name, `<preset>_<seed>`.
    pub fn scene_name(&self) -> String {
        format!("{}_{}", self.preset.name(), self.seed)
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`GenerateError::Config`] naming the first field out of range.
    pub fn validate(&self) -> Result<(), GenerateError> {
        let bad = |field: &str, message: String| {
            Err(GenerateError::Config {
                field: field.to_string(),
                message,
            })
        };
        let positive = [
            ("wall_height_m", self.wall_height_m),
            ("wall_thickness_m", self.wall_thickness_m),
            ("door_width_m", self.door_width_m),
            ("door_height_m", self.door_height_m),
            ("robot_radius_m", self.robot_radius_m),
            ("robot_height_m", self.robot_height_m),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, format!("expected a finite positive length, got {v}"));
            }
        }
        if self.wall_thickness_m > 0.5 {
            return bad(
                "wall_thickness_m",
                format!("expected at most 0.5, got {}", self.wall_thickness_m),
            );
        }
        let min_door = (2.0 * self.robot_radius_m + 0.2).max(0.9);
        if self.door_width_m < min_door {
            return bad(
                "door_width_m",
                format!(
                    "{} is too narrow for a robot of radius {} (need at least {min_door})",
                    self.door_width_m, self.robot_radius_m
                ),
            );
        }
        if self.door_width_m > 1.6 {
            return bad(
                "door_width_m",
                format!("expected at most 1.6, got {}", self.door_width_m),
            );
        }
        if self.door_height_m >= self.wall_height_m {
            return bad(
                "door_height_m",
                format!(
                    "{} must be below wall_height_m {}",
                    self.door_height_m, self.wall_height_m
                ),
            );
        }
        if self.wall_height_m < 2.3 || self.wall_height_m > 5.0 {
            return bad(
                "wall_height_m",
                format!("expected 2.3 to 5.0, got {}", self.wall_height_m),
            );
        }
        if self.robot_radius_m > 0.6 {
            return bad(
                "robot_radius_m",
                format!("expected at most 0.6, got {}", self.robot_radius_m),
            );
        }
        if !(0.0..=1.0).contains(&self.furniture_density) {
            return bad(
                "furniture_density",
                format!("expected a value in [0, 1], got {}", self.furniture_density),
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preset_names_round_trip() {
        for p in Preset::ALL {
            assert_eq!(p.name().parse::<Preset>().unwrap(), p);
            let json = serde_json::to_string(&p).unwrap();
            assert_eq!(json, format!("\"{}\"", p.name()));
        }
        assert!("castle".parse::<Preset>().unwrap_err().contains("castle"));
    }

    #[test]
    fn config_rejects_bad_fields_by_name() {
        assert!(GeneratorConfig::default().validate().is_ok());
        let c = GeneratorConfig {
            door_width_m: 0.7,
            ..GeneratorConfig::default()
        };
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("door_width_m")
        );
        let c = GeneratorConfig {
            wall_height_m: f32::NAN,
            ..GeneratorConfig::default()
        };
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("wall_height_m")
        );
        let c: Result<GeneratorConfig, _> = serde_json::from_str(r#"{"preset":"office","sed":3}"#);
        assert!(c.unwrap_err().to_string().contains("sed"));
        let c: GeneratorConfig = serde_json::from_str(r#"{"preset":"office","seed":3}"#).unwrap();
        assert_eq!(c, GeneratorConfig::new(Preset::Office, 3));
    }
}
