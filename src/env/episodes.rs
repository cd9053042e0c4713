//! Fixed episode sets in Habitat-Lab's ObjectNav dataset format: [`EpisodeSet`] (read, write,
//! generate), [`NavEpisode`] (one episode), replayed by `NavEnv::reset` through
//! [`super::ResetOptions::episode`] or the spec field `task.episodes_file`.
//!
//! # Format
//! Gzipped JSON (`*.json.gz`; plain JSON is read too), as Habitat's `ObjectNav-v1` writes it:
//! `{"episodes": [...], "goals_by_category": {...}, "category_to_task_category_id": {...},
//! "category_to_scene_annotation_category_id": {...}}`. Each episode holds `episode_id`,
//! `scene_id`, `scene_dataset_config`, `start_position`, `start_rotation`, `info`
//! (`geodesic_distance`, and `seed`: the reset seed it was drawn with), `object_category`,
//! `instruction.instruction_text` (the goal text, as Habitat's language tasks keep it) and
//! `goals` (empty in the file, as Habitat writes ObjectNav sets: the goals are those of
//! `goals_by_category["<basename of scene_id>_<object_category>"]`, each with `object_id`
//! (the instance id), `object_category`, `position` and `view_points`). An instance goal
//! ("the lamp next to the bed") names its object in `goal_object_id` (Habitat's
//! InstanceImageNav field) and keeps it in the episode's own `goals`; a room goal ("go to the
//! kitchen") names its room kind in `goal_room`, as does an instance goal of several objects
//! in one kind of room ("the plant in the bedroom").
//!
//! # Frames
//! Positions and rotations are in **Habitat's frame: Y-up, -Z forward** (the inverse of
//! [`crate::math::z_up_from_y_up`]): a usanet point `(x, y, z)` (Z-up) is written
//! `[x, z, -y]`; positions are on the floor (`y` = the floor height). Rotations are
//! quaternions `[x, y, z, w]` about +Y turning the agent's -Z forward axis to its heading: a
//! usanet yaw `psi` (counter-clockwise from +X) is the Habitat angle `psi - pi/2`. Yaw goes
//! through the quaternion in `f64`, so a written start pose reads back bit for bit.
//!
//! # Paths
//! `scene_id` is the dataset scene's name and `scene_dataset_config` the dataset's path, or,
//! for a scene file that is not in a dataset, `scene_id` is its path and
//! `scene_dataset_config` is `"default"`; a generated house ([`super::HouseId`]) has its name as
//! `scene_id` and [`super::HOUSES_DATASET`] as `scene_dataset_config`. Files hold paths relative to the episode file's
//! folder; in memory (after [`EpisodeSet::read`]) they are absolute.

use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::path::{Component, Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::math::Vec3;
use crate::physics::RobotPose;

use super::error::EnvError;
use super::house_split::HOUSES_DATASET;

/// The `scene_id` of episodes of an env whose scene has no path (built from a [`Scene`] in
/// memory): replayed in the env's current scene.
///
/// [`Scene`]: crate::scene::Scene
pub const IN_MEMORY_SCENE: &str = "<in-memory>";

/// The `scene_dataset_config` of a scene that is not part of a dataset (Habitat's value).
pub const DEFAULT_DATASET: &str = "default";

/// The agent state of a view point: a floor position and a heading.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentState {
    /// `[x, y, z]`, Habitat's Y-up frame, metres.
    pub position: [f32; 3],
    /// Quaternion `[x, y, z, w]` (Habitat's frame).
    pub rotation: [f64; 4],
}

/// A place from which the goal object counts as reached (Habitat's `ObjectViewLocation`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectViewLocation {
    /// Position and heading (facing the object's centre).
    pub agent_state: AgentState,
    /// Habitat's visible share of the object; usanet judges success by distance and does not
    /// compute it: always 0.
    #[serde(default)]
    pub iou: f32,
}

/// One goal object (Habitat's `ObjectGoal`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectGoal {
    /// The centre of the object's bounds, `[x, y, z]` in Habitat's frame, metres.
    pub position: [f32; 3],
    /// Habitat's goal radius (unused: `null`).
    #[serde(default)]
    pub radius: Option<f32>,
    /// The object's instance id (`SceneObject::instance_id`).
    pub object_id: u32,
    /// The object's name in its scene.
    #[serde(default)]
    pub object_name: String,
    /// The object's label.
    pub object_category: String,
    /// The centres of the free navigation cells within the success distance of the object.
    #[serde(default)]
    pub view_points: Vec<ObjectViewLocation>,
}

/// Free-form episode information.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct EpisodeInfo {
    /// Geodesic distance from the start to the goal region, metres.
    #[serde(default)]
    pub geodesic_distance: Option<f32>,
    /// The reset seed the episode was drawn with (`None` for episodes from elsewhere).
    #[serde(default)]
    pub seed: Option<u64>,
    /// The geodesic distance bin, `easy`, `medium` or `hard` (episodes of generated houses,
    /// [`super::house_episode_sets`]; absent elsewhere).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub difficulty: Option<String>,
    /// The goal split, `seen`, `synonyms` or `unseen` ([`super::GoalSplit`]; absent
    /// elsewhere).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal_split: Option<String>,
}

/// The goal text (Habitat's `InstructionData`).
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Instruction {
    /// The goal text.
    pub instruction_text: String,
}

/// One episode (Habitat's `ObjectGoalNavEpisode`); see the [module docs](self) for frames.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NavEpisode {
    /// The episode's id.
    pub episode_id: String,
    /// The dataset scene's name, or the scene file's path (see the module docs).
    pub scene_id: String,
    /// The dataset's path, or [`DEFAULT_DATASET`].
    #[serde(default = "default_dataset")]
    pub scene_dataset_config: String,
    /// Start position `[x, y, z]`, Habitat's Y-up frame, metres (on the floor).
    pub start_position: [f32; 3],
    /// Start rotation, quaternion `[x, y, z, w]` about +Y (Habitat's frame).
    pub start_rotation: [f64; 4],
    /// Geodesic distance and seed.
    #[serde(default)]
    pub info: EpisodeInfo,
    /// The goal class (label; `a|b` for a goal text naming several).
    pub object_category: String,
    /// The goal text (`None`: drawn from the spec's templates on replay).
    #[serde(default)]
    pub instruction: Option<Instruction>,
    /// The goals (empty in files for category goals: see [`EpisodeSet::goals_by_category`];
    /// an instance goal's own object is kept here, as Habitat's InstanceImageNav does).
    #[serde(default)]
    pub goals: Vec<ObjectGoal>,
    /// An instance goal's object ("the lamp next to the bed"; Habitat's InstanceImageNav
    /// field): success is within the success distance of this object alone, not of any
    /// object of `object_category` [absent: a category goal].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal_object_id: Option<u32>,
    /// A room kind (`kitchen`, `living room`): when `object_category` is that kind, a room
    /// goal ("go to the kitchen": success is stopping inside such a room); otherwise the
    /// objects of `object_category` inside such rooms ("the plant in the bedroom") [absent].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal_room: Option<String>,
}

fn default_dataset() -> String {
    DEFAULT_DATASET.into()
}

/// A set of episodes with their goals (Habitat's `ObjectNav-v1` dataset).
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct EpisodeSet {
    /// The episodes, in order.
    pub episodes: Vec<NavEpisode>,
    /// Goals keyed `"<basename of scene_id>_<object_category>"` ([`NavEpisode::goals_key`]).
    #[serde(default)]
    pub goals_by_category: BTreeMap<String, Vec<ObjectGoal>>,
    /// Category -> task category id (0-based, sorted by name), as Habitat requires.
    #[serde(default)]
    pub category_to_task_category_id: BTreeMap<String, u32>,
    /// Category -> the scene's category id (see [`super::SceneContext::class_table`]).
    #[serde(default)]
    pub category_to_scene_annotation_category_id: BTreeMap<String, u32>,
}

/// Habitat's Y-up point of a usanet (Z-up) point: `[x, z, -y]`.
pub fn habitat_from_usanet(p: Vec3) -> [f32; 3] {
    [p.x, p.z, -p.y]
}

/// The usanet (Z-up) point of a Habitat (Y-up) point: `(x, -z, y)`.
pub fn usanet_from_habitat(p: [f32; 3]) -> Vec3 {
    Vec3::new(p[0], -p[2], p[1])
}

/// Habitat's rotation `[x, y, z, w]` of a usanet yaw (radians, counter-clockwise from +X):
/// the rotation by `yaw - pi/2` about +Y.
pub fn habitat_rotation_from_yaw(yaw: f32) -> [f64; 4] {
    // sin and cos of (yaw - pi/2) / 2, from yaw / 2 (exact at yaw = 0).
    let (s, c) = (0.5 * f64::from(yaw)).sin_cos();
    let r = std::f64::consts::FRAC_1_SQRT_2;
    [0.0, (s - c) * r, 0.0, (c + s) * r]
}

/// The usanet yaw of a Habitat rotation `[x, y, z, w]`: the heading of the agent's -Z axis
/// projected on the floor, in `[-pi, pi)` (as the start sampler draws it).
pub fn yaw_from_habitat_rotation(q: [f64; 4]) -> f32 {
    let [x, y, z, w] = q;
    let mut yaw = if x == 0.0 && z == 0.0 {
        // About +Y only: the inverse of `habitat_rotation_from_yaw`.
        2.0 * (w + y).atan2(w - y)
    } else {
        // The rotated -Z axis, Habitat frame: -(third column of the rotation matrix); in
        // usanet (fx, -fz) on the floor.
        let fx = -2.0 * (x * z + w * y);
        let fz = -(1.0 - 2.0 * (x * x + y * y));
        (-fz).atan2(fx)
    };
    // Into the sampler's range [-PI_f32, PI_f32) (f32's PI lies above pi).
    let pi32 = f64::from(std::f32::consts::PI);
    let tau = std::f64::consts::TAU;
    if yaw > pi32 - 1e-9 {
        yaw -= tau;
    } else if yaw < -pi32 - 1e-9 {
        yaw += tau;
    }
    yaw as f32
}

impl NavEpisode {
    /// The true start pose in the usanet frame.
    pub fn start_pose(&self) -> RobotPose {
        let p = usanet_from_habitat(self.start_position);
        RobotPose::new(p.x, p.y, yaw_from_habitat_rotation(self.start_rotation))
    }

    /// The goal text, if the episode has one.
    pub fn goal_text(&self) -> Option<&str> {
        self.instruction
            .as_ref()
            .map(|i| i.instruction_text.as_str())
            .filter(|t| !t.trim().is_empty())
    }

    /// The scene to load: `(path, dataset scene name)`.
    pub fn scene(&self) -> (PathBuf, Option<String>) {
        if self.scene_dataset_config == DEFAULT_DATASET {
            (PathBuf::from(&self.scene_id), None)
        } else {
            (
                PathBuf::from(&self.scene_dataset_config),
                Some(self.scene_id.clone()),
            )
        }
    }

    /// Whether the episode's scene is the scene at `path` (`name` inside a dataset) by its id,
    /// wherever the episode file came from: the same dataset scene name (`scene_id`) in a
    /// dataset file of the same file name, or, for a scene outside a dataset, a scene file of
    /// the same file name. An env that holds that scene replays the episode on it instead of
    /// loading the episode's path (which may point into another checkout).
    pub fn names_scene(&self, path: &Path, name: Option<&str>) -> bool {
        let (own_path, own_name) = self.scene();
        own_name.as_deref() == name
            && own_path.file_name().is_some()
            && own_path.file_name() == path.file_name()
    }

    /// Habitat's key into [`EpisodeSet::goals_by_category`]:
    /// `"<basename of scene_id>_<object_category>"`.
    pub fn goals_key(&self) -> String {
        let base = Path::new(&self.scene_id)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| self.scene_id.clone());
        format!("{base}_{}", self.object_category)
    }

    /// Checks the fields `serde` cannot: finite positions, a unit quaternion, non-empty ids.
    ///
    /// # Errors
    /// [`EnvError::EpisodeFormat`] naming `source` and `field` (the episode's prefix).
    pub fn validate(&self, source: &Path, field: &str) -> Result<(), EnvError> {
        let bad = |name: &str, message: String| EnvError::EpisodeFormat {
            path: source.to_path_buf(),
            field: format!("{field}.{name}"),
            message,
        };
        if self.scene_id.trim().is_empty() {
            return Err(bad("scene_id", "expected a scene name or path".into()));
        }
        if self.object_category.trim().is_empty() {
            return Err(bad(
                "object_category",
                "expected the goal's label, got an empty string".into(),
            ));
        }
        if !self.start_position.iter().all(|v| v.is_finite()) {
            return Err(bad(
                "start_position",
                format!("{:?}: expected 3 finite numbers", self.start_position),
            ));
        }
        let q = self.start_rotation;
        let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !q.iter().all(|v| v.is_finite()) || (norm - 1.0).abs() > 1e-3 {
            return Err(bad(
                "start_rotation",
                format!("{q:?}: expected a unit quaternion [x, y, z, w]"),
            ));
        }
        Ok(())
    }

    /// Parses one episode from JSON (e.g. a reset option) and validates it; relative paths
    /// stay as given (relative to the working directory).
    ///
    /// # Errors
    /// [`EnvError::EpisodeFormat`] naming `source` and the field.
    pub fn from_json(text: &str, source: &Path) -> Result<Self, EnvError> {
        let value: Value = serde_json::from_str(text).map_err(|e| EnvError::EpisodeFormat {
            path: source.to_path_buf(),
            field: "<episode>".into(),
            message: e.to_string(),
        })?;
        let ep = parse_field::<NavEpisode>(value, source, "episode")?;
        ep.validate(source, "episode")?;
        Ok(ep)
    }
}

/// Deserializes `value` as `T`, naming `source` and `field` in errors.
fn parse_field<T: serde::de::DeserializeOwned>(
    value: Value,
    source: &Path,
    field: &str,
) -> Result<T, EnvError> {
    serde_json::from_value(value).map_err(|e| EnvError::EpisodeFormat {
        path: source.to_path_buf(),
        field: field.into(),
        message: e.to_string(),
    })
}

impl EpisodeSet {
    /// Reads a set (gzipped or plain JSON), validating every episode and goal; relative scene
    /// paths are made relative to the file's folder.
    ///
    /// # Errors
    /// [`EnvError::EpisodesIo`], or [`EnvError::EpisodeFormat`] naming the file and the field
    /// (`episodes[3].start_rotation`, ...).
    pub fn read(path: &Path) -> Result<Self, EnvError> {
        let io = |source| EnvError::EpisodesIo {
            path: path.to_path_buf(),
            source,
        };
        let bytes = std::fs::read(path).map_err(io)?;
        Self::from_bytes(&bytes, path)
    }

    /// Parses the bytes of an episodes file read from `path` (gzipped or plain JSON), as
    /// [`EpisodeSet::read`] does; `path` names it in errors and anchors relative scene paths.
    ///
    /// # Errors
    /// [`EnvError::EpisodeFormat`] naming the file and the field.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, EnvError> {
        let format = |field: &str, message: String| EnvError::EpisodeFormat {
            path: path.to_path_buf(),
            field: field.into(),
            message,
        };
        let text = if bytes.starts_with(&[0x1f, 0x8b]) {
            let mut s = String::new();
            flate2::read::GzDecoder::new(bytes)
                .read_to_string(&mut s)
                .map_err(|e| format("<gzip>", e.to_string()))?;
            s
        } else {
            String::from_utf8(bytes.to_vec()).map_err(|e| format("<file>", e.to_string()))?
        };
        let root: Value =
            serde_json::from_str(&text).map_err(|e| format("<json>", e.to_string()))?;
        let Value::Object(mut root) = root else {
            return Err(format("<root>", "expected a JSON object".into()));
        };
        let episodes = match root.remove("episodes") {
            Some(Value::Array(a)) => a,
            Some(_) => return Err(format("episodes", "expected an array".into())),
            None => return Err(format("episodes", "missing".into())),
        };
        let parent = path.parent().unwrap_or(Path::new(""));
        let dir = parent
            .canonicalize()
            .unwrap_or_else(|_| parent.to_path_buf());
        let dir = dir.as_path();
        let mut set = EpisodeSet::default();
        for (i, v) in episodes.into_iter().enumerate() {
            let field = format!("episodes[{i}]");
            let mut ep: NavEpisode = parse_field(v, path, &field)?;
            ep.validate(path, &field)?;
            if ep.scene_id != IN_MEMORY_SCENE && ep.scene_dataset_config != HOUSES_DATASET {
                if ep.scene_dataset_config == DEFAULT_DATASET {
                    ep.scene_id = join(dir, &ep.scene_id);
                } else {
                    ep.scene_dataset_config = join(dir, &ep.scene_dataset_config);
                }
            }
            set.episodes.push(ep);
        }
        match root.remove("goals_by_category") {
            None | Some(Value::Null) => {}
            Some(Value::Object(m)) => {
                for (key, v) in m {
                    let field = format!("goals_by_category.{key}");
                    let goals: Vec<ObjectGoal> = parse_field(v, path, &field)?;
                    set.goals_by_category.insert(key, goals);
                }
            }
            Some(_) => return Err(format("goals_by_category", "expected an object".into())),
        }
        for key in [
            "category_to_task_category_id",
            "category_to_scene_annotation_category_id",
        ] {
            let map = match root.remove(key) {
                None | Some(Value::Null) => BTreeMap::new(),
                Some(v) => parse_field(v, path, key)?,
            };
            if key == "category_to_task_category_id" {
                set.category_to_task_category_id = map;
            } else {
                set.category_to_scene_annotation_category_id = map;
            }
        }
        Ok(set)
    }

    /// Writes the set as gzipped JSON, atomically (a temporary file in the same folder,
    /// renamed over `path`); scene paths are written relative to `path`'s folder. The same
    /// set gives the same bytes.
    ///
    /// # Errors
    /// [`EnvError::EpisodesIo`].
    pub fn write(&self, path: &Path) -> Result<(), EnvError> {
        let io = |source| EnvError::EpisodesIo {
            path: path.to_path_buf(),
            source,
        };
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&dir).map_err(io)?;
        let mut out = self.clone();
        for ep in &mut out.episodes {
            if ep.scene_id != IN_MEMORY_SCENE && ep.scene_dataset_config != HOUSES_DATASET {
                if ep.scene_dataset_config == DEFAULT_DATASET {
                    ep.scene_id = relative_to(Path::new(&ep.scene_id), &dir);
                } else {
                    ep.scene_dataset_config =
                        relative_to(Path::new(&ep.scene_dataset_config), &dir);
                }
            }
        }
        let json = serde_json::to_vec(&out).map_err(|e| io(std::io::Error::other(e)))?;
        // No file name and mtime 0 in the gzip header: the bytes depend on the set only.
        let mut gz = flate2::GzBuilder::new()
            .mtime(0)
            .write(Vec::new(), flate2::Compression::default());
        gz.write_all(&json).map_err(io)?;
        let bytes = gz.finish().map_err(io)?;
        crate::store::write_file(path, &bytes).map_err(|e| EnvError::EpisodesIo {
            path: e.path,
            source: e.source,
        })?;
        Ok(())
    }

    /// The goals of an episode: its own `goals`, else those of
    /// [`EpisodeSet::goals_by_category`] under its [`NavEpisode::goals_key`].
    pub fn goals_of<'a>(&'a self, episode: &'a NavEpisode) -> &'a [ObjectGoal] {
        if !episode.goals.is_empty() {
            return &episode.goals;
        }
        self.goals_by_category
            .get(&episode.goals_key())
            .map_or(&[], Vec::as_slice)
    }

    /// The number of episodes.
    pub fn len(&self) -> usize {
        self.episodes.len()
    }

    /// Whether the set has no episode.
    pub fn is_empty(&self) -> bool {
        self.episodes.is_empty()
    }
}

/// `rel` joined to `dir` unless absolute, with `.` and `..` resolved lexically.
fn join(dir: &Path, rel: &str) -> String {
    let p = Path::new(rel);
    if p.is_absolute() {
        return rel.to_string();
    }
    normalise(&dir.join(p)).to_string_lossy().into_owned()
}

/// `path` with `.` and `..` components resolved lexically.
pub(crate) fn normalise(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                if !out.pop() {
                    out.push("..");
                }
            }
            c => out.push(c.as_os_str()),
        }
    }
    out
}

/// `path` relative to `dir` (both made canonical where they exist); absolute when they share
/// no prefix.
fn relative_to(path: &Path, dir: &Path) -> String {
    let canon = |p: &Path| {
        p.canonicalize()
            .unwrap_or_else(|_| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf()))
    };
    let (p, d) = (canon(path), canon(dir));
    let pc: Vec<Component> = p.components().collect();
    let dc: Vec<Component> = d.components().collect();
    let common = pc.iter().zip(&dc).take_while(|(a, b)| a == b).count();
    if common <= 1 {
        return p.to_string_lossy().into_owned();
    }
    let mut rel = PathBuf::new();
    for _ in common..dc.len() {
        rel.push("..");
    }
    for c in &pc[common..] {
        rel.push(c.as_os_str());
    }
    rel.to_string_lossy().into_owned()
}

/// View points at the floor points `centres` (usanet frame, at `floor_z`), each facing
/// `target` (usanet frame).
pub(crate) fn view_points(
    centres: impl Iterator<Item = crate::math::Vec2>,
    floor_z: f32,
    target: Vec3,
) -> Vec<ObjectViewLocation> {
    centres
        .map(|c| {
            let yaw = (target.y - c.y).atan2(target.x - c.x);
            ObjectViewLocation {
                agent_state: AgentState {
                    position: habitat_from_usanet(Vec3::new(c.x, c.y, floor_z)),
                    rotation: habitat_rotation_from_yaw(yaw),
                },
                iou: 0.0,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn yaw_survives_the_quaternion_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let pi = std::f32::consts::PI;
        for _ in 0..100_000 {
            let yaw: f32 = rng.random_range(-pi..pi);
            let back = yaw_from_habitat_rotation(habitat_rotation_from_yaw(yaw));
            assert_eq!(back.to_bits(), yaw.to_bits(), "{yaw} -> {back}");
        }
        for yaw in [
            -pi,
            0.0,
            0.5 * pi,
            -0.5 * pi,
            3.141_592_5,
            1e-3,
            -2e-3,
            0.25,
        ] {
            assert_eq!(
                yaw_from_habitat_rotation(habitat_rotation_from_yaw(yaw)),
                yaw
            );
        }
    }

    #[test]
    fn frames_follow_habitat() {
        // usanet yaw 0 faces +X: Habitat's agent turned -90 degrees about +Y (its -Z to +X).
        let q = habitat_rotation_from_yaw(0.0);
        let glam_q = glam_quat(q);
        let fwd = glam_q * Vec3::NEG_Z;
        assert!((fwd - Vec3::X).length() < 1e-6, "{fwd:?}");
        // usanet yaw +90 degrees faces +Y (usanet), which is Habitat's -Z.
        let fwd = glam_quat(habitat_rotation_from_yaw(std::f32::consts::FRAC_PI_2)) * Vec3::NEG_Z;
        assert!((fwd - Vec3::NEG_Z).length() < 1e-6, "{fwd:?}");
        // A general quaternion (tilted a little) gives its floor heading.
        let tilted =
            crate::math::Quat::from_rotation_y(0.3) * crate::math::Quat::from_rotation_x(0.01);
        let yaw = yaw_from_habitat_rotation([
            f64::from(tilted.x),
            f64::from(tilted.y),
            f64::from(tilted.z),
            f64::from(tilted.w),
        ]);
        assert!(
            (yaw - (0.3 + std::f32::consts::FRAC_PI_2)).abs() < 1e-4,
            "{yaw}"
        );
        // Points: the inverse of z_up_from_y_up.
        let m = crate::math::z_up_from_y_up();
        let p = Vec3::new(1.0, 2.0, 3.0);
        let h = habitat_from_usanet(p);
        assert_eq!(m.transform_point3(Vec3::from(h)), p);
        assert_eq!(usanet_from_habitat(h), p);
    }

    fn glam_quat(q: [f64; 4]) -> crate::math::Quat {
        crate::math::Quat::from_xyzw(q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32)
    }

    #[test]
    fn relative_paths() {
        assert_eq!(
            relative_to(Path::new("/a/b/c.json"), Path::new("/a/d")),
            "../b/c.json"
        );
        assert_eq!(
            relative_to(Path::new("/a/b/c.json"), Path::new("/a/b")),
            "c.json"
        );
    }
}
