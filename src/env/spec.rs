//! [`EnvSpec`]: the declarative environment config, one `envs/*.toml` file per registered id.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::embed::EncoderConfig;
use crate::eval::PhrasingSet;
use crate::language::ResolverConfig;
use crate::physics::RobotConfig;

use super::action::ActionMode;
use super::error::EnvError;
use super::house_split::HousesSpec;
use super::map_expert::ExpertSpec;
use super::motion::MotionConfig;

/// The head camera. Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorSpec {
    /// Image width, pixels [128].
    pub width: u32,
    /// Image height, pixels [128].
    pub height: u32,
    /// Depth below this is invalid (reported as 0), metres [0.3: the D435's useful minimum].
    pub min_depth_m: f32,
    /// Depth beyond this (and no hit) is clipped to it, metres [5.0: Habitat's ObjectNav].
    pub max_depth_m: f32,
    /// Camera pitch, degrees, positive up [-20].
    pub pitch_deg: f32,
    /// Noise preset: `none`, `realsense` or `realsense_bad_pose` [`none`].
    pub noise: String,
    /// Add the `semantic` observation: the instance id of the object seen at each pixel
    /// (`SceneObject::instance_id`, 0 = nothing) [false].
    pub semantic: bool,
    /// Add the `class` observation: the category id of the object seen at each pixel, through
    /// the scene's lexicon ([`super::ClassTable`], 0 = nothing) [false].
    pub class: bool,
}

impl Default for SensorSpec {
    fn default() -> Self {
        Self {
            width: 128,
            height: 128,
            min_depth_m: 0.3,
            max_depth_m: 5.0,
            pitch_deg: -20.0,
            noise: "none".into(),
            semantic: false,
            class: false,
        }
    }
}

/// Reward weights. Defaults in brackets. The reward of a step is
/// `progress_weight * (d_before - d_after) - time_penalty - collision_penalty * [contact]
/// + success_bonus * [success]`, `d` the geodesic distance to the goal region.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardConfig {
    /// Weight of geodesic progress, per metre [1.0].
    pub progress_weight: f32,
    /// Bonus for a successful stop [2.5, Habitat's].
    pub success_bonus: f32,
    /// Penalty for a step with any contact [0.01].
    pub collision_penalty: f32,
    /// Penalty per step [0.01, Habitat's slack reward].
    pub time_penalty: f32,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            progress_weight: 1.0,
            success_bonus: 2.5,
            collision_penalty: 0.01,
            time_penalty: 0.01,
        }
    }
}

/// Environment variable naming the usanet data folder ([`EnvSpec::data_dir`]).
pub const DATA_DIR_VAR: &str = "USANET_DATA";

/// Environment variable naming extra env spec folders, searched before the shipped one
/// ([`EnvSpec::search_dirs`]).
pub const ENVS_DIR_VAR: &str = "USANET_ENVS_DIR";

/// `(path, spec)` of every `*.toml` file in `dir`, by file name.
///
/// # Errors
/// [`EnvError::SpecDir`] when `dir` cannot be read; as [`EnvSpec::from_file`] for the first bad
/// file.
fn spec_files(dir: &Path) -> Result<Vec<(PathBuf, EnvSpec)>, EnvError> {
    let entries = std::fs::read_dir(dir).map_err(|source| EnvError::SpecDir {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    paths.sort();
    paths
        .into_iter()
        .map(|p| EnvSpec::from_file(&p).map(|s| (p, s)))
        .collect()
}

/// [`EnvSpec::data_dir`] from its inputs: the variable's value, the running executable, the
/// build checkout and the home folder.
fn data_dir_from(
    var: Option<PathBuf>,
    exe: Option<PathBuf>,
    checkout: &Path,
    home: Option<PathBuf>,
) -> PathBuf {
    if let Some(dir) = var.filter(|d| !d.as_os_str().is_empty()) {
        return dir;
    }
    let installed = exe
        .as_deref()
        .and_then(Path::parent)
        .and_then(Path::parent)
        .map(|prefix| prefix.join("share").join("usanet"));
    if let Some(dir) = installed.filter(|d| d.join("envs").is_dir()) {
        return dir;
    }
    if checkout.join("envs").is_dir() {
        return checkout.to_path_buf();
    }
    home.map_or_else(
        || PathBuf::from("usanet-data"),
        |h| h.join(".local").join("share").join("usanet"),
    )
}

/// The task: goals and success. Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TaskSpec {
    /// Success when stopping within this distance of the goal object's surface, metres [1.0].
    pub success_distance_m: f32,
    /// Goal text templates; `{label}` and `{description}` are replaced (templates with
    /// `{description}` are used only for objects that have one) [`go to the {label}`,
    /// `find the {label}`, `navigate to the {label}`, `find the {description}`].
    pub templates: Vec<String>,
    /// Labels never used as goals (besides [`super::STRUCTURAL_LABELS`]) [empty].
    pub excluded_labels: Vec<String>,
    /// Cell size of the navigation grid (geodesic distances, starts), metres [0.1].
    pub grid_cell_m: f32,
    /// Fixed goal text for every episode (unless reset options give one) [none: sampled].
    pub goal: Option<String>,
    /// A fixed episode set ([`super::EpisodeSet`], Habitat's gzipped JSON, e.g. from
    /// `usanet episodes generate`); relative to the spec file. Resets without an episode
    /// option then walk it in order (a reset with a seed `s` restarts at episode
    /// `s mod len`) [none: episodes are sampled].
    pub episodes_file: Option<PathBuf>,
    /// How goal texts are resolved to the scene's objects ([`crate::language`]) [its
    /// defaults: lexicon on].
    pub resolver: ResolverConfig,
    /// Draw sampled goal texts from a shipped phrasing set instead of `templates`: `"train"`
    /// (`assets/queries/paraphrases.jsonl`) or `"heldout"` (`paraphrases-heldout.jsonl`, for
    /// measuring generalisation to phrasings a policy never saw); a class the set has no
    /// phrasing for falls back to `templates` [none: `templates`].
    pub phrasings: Option<PhrasingSet>,
    /// How many stop actions in a row end an episode: `1` is Habitat's STOP; with `k > 1` the
    /// first `k - 1` stops of a streak keep the robot where it is (a step with the time
    /// penalty and no motion) and only the `k`-th ends the episode, so stopping is held on
    /// purpose, not drawn by chance (a random policy stops with probability `p^k` a step) [1].
    pub stop_hold_steps: u32,
    /// End the episode with success as soon as a step brings the robot within
    /// `success_distance_m` of the goal (the success bonus paid then), without a stop; a stop
    /// still ends the episode as before [false: success needs a stop, as in Habitat].
    pub success_on_arrival: bool,
}

impl TaskSpec {
    /// Whether `label` is one of [`Self::excluded_labels`] (case-insensitive).
    pub fn excludes(&self, label: &str) -> bool {
        let label = label.to_lowercase();
        self.excluded_labels
            .iter()
            .any(|l| l.to_lowercase() == label)
    }
}

impl Default for TaskSpec {
    fn default() -> Self {
        Self {
            success_distance_m: 1.0,
            templates: vec![
                "go to the {label}".into(),
                "find the {label}".into(),
                "navigate to the {label}".into(),
                "find the {description}".into(),
            ],
            excluded_labels: Vec::new(),
            grid_cell_m: 0.1,
            goal: None,
            episodes_file: None,
            resolver: ResolverConfig::default(),
            phrasings: None,
            stop_hold_steps: 1,
            success_on_arrival: false,
        }
    }
}

/// Where the scene comes from.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneSpec {
    /// Path of the scene (any format [`crate::scene::load_scene`] reads); relative paths are
    /// relative to the spec file's directory. `None`: the user must give one
    /// ([`EnvSpec::with_scene`]).
    pub path: Option<PathBuf>,
    /// Scene name inside a dataset [none: the only/first one].
    pub name: Option<String>,
    /// Where an episode's scene is looked up when the path its file gives does not exist (as
    /// Habitat's `scenes_dir`): the episode's path below this folder, then its file name
    /// there; relative to the spec file's directory [none].
    pub scenes_dir: Option<PathBuf>,
    /// Generated houses instead of a scene file (`[scene.houses]`): resets draw houses of a
    /// split ([`super::HousesSpec`]); `path` is then ignored [none].
    pub houses: Option<HousesSpec>,
}

/// A registered environment. Every field but `id` has a default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvSpec {
    /// The id, e.g. `LangNav-v0` (Python registers it as `usanet/LangNav-v0`).
    pub id: String,
    /// The scene.
    pub scene: SceneSpec,
    /// The head camera.
    pub sensor: SensorSpec,
    /// Discrete or continuous actions [discrete].
    pub action_mode: ActionMode,
    /// Motion of the robot.
    pub motion: MotionConfig,
    /// Reward weights.
    pub reward: RewardConfig,
    /// Goals and success.
    pub task: TaskSpec,
    /// Episodes are truncated after this many steps [500, Habitat's].
    pub max_episode_steps: u32,
    /// The robot's collider [Stretch-sized cylinder].
    pub robot: RobotConfig,
    /// Seed of the first episode when `reset` gets no seed [0].
    pub seed: u64,
    /// The goal text encoder, a table tagged by `type`: `minilm` (all-MiniLM-L6-v2 from
    /// `~/.cache/usanet/models`, fetched on first use, 384-d) or `hashed` (the weight-free
    /// n-gram fallback, 384-d, which follows spelling rather than meaning; building an env with
    /// it logs [`super::encoder_warning`]) [minilm].
    pub encoder: EncoderConfig,
    /// The expert's planner source and map settings (`[expert]`, `source = "ground_truth"` or
    /// `"map"`) [ground_truth].
    pub expert: ExpertSpec,
}

impl Default for EnvSpec {
    fn default() -> Self {
        Self {
            id: "LangNav-v0".into(),
            scene: SceneSpec::default(),
            sensor: SensorSpec::default(),
            action_mode: ActionMode::Discrete,
            motion: MotionConfig::default(),
            reward: RewardConfig::default(),
            task: TaskSpec::default(),
            max_episode_steps: 500,
            robot: RobotConfig::default(),
            seed: 0,
            encoder: EncoderConfig::default(),
            expert: ExpertSpec::default(),
        }
    }
}

impl EnvSpec {
    /// Reads a spec file; a relative `scene.path` or `task.episodes_file` is made relative to
    /// the file's directory. Every error names the file (the CLI and the Python package read
    /// spec files through this).
    ///
    /// # Errors
    /// [`EnvError::SpecIo`], or [`EnvError::SpecParse`] naming the field (an invalid value
    /// as [`EnvError::InvalidSpec`] words it, with the file).
    pub fn from_file(path: &Path) -> Result<Self, EnvError> {
        let text = std::fs::read_to_string(path).map_err(|source| EnvError::SpecIo {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text, path).map_err(|e| match e {
            EnvError::InvalidSpec {
                id,
                field,
                value,
                expected,
            } => EnvError::SpecParse {
                path: path.to_path_buf(),
                message: format!("env `{id}`: field `{field}` = {value}: expected {expected}"),
            },
            other => other,
        })
    }

    /// Parses the text of a spec file read from `path` (which names it in errors and anchors
    /// its relative paths), as [`EnvSpec::from_file`] does.
    ///
    /// # Errors
    /// [`EnvError::SpecParse`] (naming the field) or [`EnvError::InvalidSpec`].
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, EnvError> {
        let parse_error = |message: String| EnvError::SpecParse {
            path: path.to_path_buf(),
            message,
        };
        let table: toml::Table = toml::from_str(text).map_err(|e| parse_error(e.to_string()))?;
        // Every field but `id` has a default: a file without one must not become LangNav-v0.
        if !table.get("id").is_some_and(toml::Value::is_str) {
            return Err(parse_error(
                "expected a top-level `id = \"...\"` (the env's id, e.g. \"LangNav-v0\")".into(),
            ));
        }
        let mut spec: EnvSpec = toml::from_str(text).map_err(|e| parse_error(e.to_string()))?;
        if let (Some(p), Some(dir)) = (&spec.scene.path, path.parent())
            && p.is_relative()
        {
            spec.scene.path = Some(dir.join(p));
        }
        if let (Some(p), Some(dir)) = (&spec.scene.scenes_dir, path.parent())
            && p.is_relative()
        {
            spec.scene.scenes_dir = Some(dir.join(p));
        }
        if let (Some(p), Some(dir)) = (&spec.expert.map_dir, path.parent())
            && p.is_relative()
        {
            spec.expert.map_dir = Some(dir.join(p));
        }
        if let (Some(p), Some(dir)) = (&spec.task.episodes_file, path.parent())
            && p.is_relative()
        {
            spec.task.episodes_file = Some(dir.join(p));
        }
        spec.validate()?;
        Ok(spec)
    }

    /// Every spec (`*.toml`) in `dir`, sorted by id.
    ///
    /// # Errors
    /// As [`EnvSpec::from_file`], for the first bad file.
    pub fn all_in(dir: &Path) -> Result<Vec<Self>, EnvError> {
        let mut specs: Vec<Self> = spec_files(dir)?.into_iter().map(|(_, s)| s).collect();
        specs.sort_by(|a, b| a.id.cmp(&b.id));
        Ok(specs)
    }

    /// The spec with this id in `dir` ([`EnvSpec::locate`] in that folder alone).
    ///
    /// # Errors
    /// As [`EnvSpec::locate`].
    pub fn find(id: &str, dir: &Path) -> Result<Self, EnvError> {
        Self::from_file(&Self::locate(id, &[dir.to_path_buf()])?)
    }

    /// The folders an env id is looked up in: those of `$USANET_ENVS_DIR` ([`ENVS_DIR_VAR`],
    /// separated as `PATH` is), in order, then `shipped`. The CLI passes
    /// [`EnvSpec::shipped_dir`], the Python package its own `usanet/data/envs`.
    pub fn search_dirs(shipped: &Path) -> Vec<PathBuf> {
        let mut dirs: Vec<PathBuf> = std::env::var_os(ENVS_DIR_VAR)
            .map(|v| {
                std::env::split_paths(&v)
                    .filter(|p| !p.as_os_str().is_empty())
                    .collect()
            })
            .unwrap_or_default();
        dirs.push(shipped.to_path_buf());
        dirs
    }

    /// The spec file `id_or_path` names: a path ending in `.toml`, as it is; else an id, with
    /// or without the `usanet/` prefix, looked up in `dirs` in order (the first folder holding
    /// a spec of that id wins). The one lookup rule of the CLI and the Python package.
    ///
    /// # Errors
    /// [`EnvError::SpecIo`] for a `.toml` path that is no file, [`EnvError::SpecDir`] for a folder
    /// that cannot be read;
    /// [`EnvError::UnknownEnv`] listing the folders searched and the ids found; a spec file's
    /// own error.
    pub fn locate(id_or_path: &str, dirs: &[PathBuf]) -> Result<PathBuf, EnvError> {
        let as_path = Path::new(id_or_path);
        if as_path.extension().is_some_and(|e| e == "toml") {
            if !as_path.is_file() {
                return Err(EnvError::SpecIo {
                    path: as_path.to_path_buf(),
                    source: std::io::Error::new(
                        std::io::ErrorKind::NotFound,
                        "the file does not exist",
                    ),
                });
            }
            return Ok(as_path.to_path_buf());
        }
        let want = id_or_path.strip_prefix("usanet/").unwrap_or(id_or_path);
        let mut known = Vec::new();
        for dir in dirs {
            for (path, spec) in spec_files(dir)? {
                if spec.id == want {
                    return Ok(path);
                }
                known.push(spec.id);
            }
        }
        Err(EnvError::UnknownEnv {
            id: want.into(),
            dirs: dirs
                .iter()
                .map(|d| format!("`{}`", d.display()))
                .collect::<Vec<_>>()
                .join(", "),
            known: known.join(", "),
        })
    }

    /// The directory of the shipped specs: `envs/` of [`Self::data_dir`].
    pub fn shipped_dir() -> PathBuf {
        Self::data_dir().join("envs")
    }

    /// The usanet data folder (holding `envs/` and the `assets/` its specs name):
    /// `$USANET_DATA` ([`DATA_DIR_VAR`]) when set; else `<executable's folder>/../share/usanet`
    /// when it holds `envs/` (an installed layout: copy the repository's `envs/` and `assets/`
    /// there); else the checkout the crate was built from, when it still exists (a development
    /// build); else `$USANET_DATA`'s documented default, `~/.local/share/usanet`, written from
    /// the copy of `envs/` and `assets/` the binary carries the first time it is needed
    /// ([`super::install_embedded_data`]; delete the folder to refresh it after an upgrade).
    /// When that write fails, the folder is returned all the same, and reading a spec from it
    /// fails naming the file.
    pub fn data_dir() -> PathBuf {
        let dir = data_dir_from(
            std::env::var_os(DATA_DIR_VAR).map(PathBuf::from),
            std::env::current_exe().ok(),
            Path::new(env!("CARGO_MANIFEST_DIR")),
            std::env::var_os("HOME").map(PathBuf::from),
        );
        if !dir.join("envs").is_dir() && std::env::var_os(DATA_DIR_VAR).is_none() {
            // The error resurfaces, with the file's name, when a spec is read from `dir`.
            let _ = super::install_embedded_data(&dir);
        }
        dir
    }

    /// The same spec with the scene at `path` (and optional dataset scene `name`).
    pub fn with_scene(mut self, path: impl Into<PathBuf>, name: Option<String>) -> Self {
        self.scene.path = Some(path.into());
        self.scene.name = name;
        self
    }

    /// The same spec with another seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Checks every numeric field.
    ///
    /// # Errors
    /// [`EnvError::InvalidSpec`] naming the field.
    pub fn validate(&self) -> Result<(), EnvError> {
        let bad = |field: &'static str, value: String, expected: &str| EnvError::InvalidSpec {
            id: self.id.clone(),
            field,
            value,
            expected: expected.into(),
        };
        if let Some(houses) = &self.scene.houses {
            houses.validate(&self.id)?;
        }
        if let Some(message) = self.task.resolver.problem() {
            return Err(bad("task.resolver", message, "finite weights >= 0"));
        }
        if !(1..=1000).contains(&self.task.stop_hold_steps) {
            return Err(bad(
                "task.stop_hold_steps",
                self.task.stop_hold_steps.to_string(),
                "an integer in 1..=1000 (1: a single stop ends the episode)",
            ));
        }
        if let Some(Err(e)) = self.task.phrasings.map(PhrasingSet::queries) {
            return Err(bad(
                "task.phrasings",
                e.to_string(),
                "a well-formed shipped set",
            ));
        }
        let s = &self.sensor;
        if s.width == 0 || s.height == 0 || s.width > 4096 || s.height > 4096 {
            return Err(bad(
                "sensor.width/height",
                format!("{}x{}", s.width, s.height),
                "1..=4096 pixels each",
            ));
        }
        if !(s.min_depth_m.is_finite()
            && s.max_depth_m.is_finite()
            && s.min_depth_m >= 0.0
            && s.max_depth_m > s.min_depth_m)
        {
            return Err(bad(
                "sensor.min_depth_m/max_depth_m",
                format!("{}..{}", s.min_depth_m, s.max_depth_m),
                "0 <= min < max, finite",
            ));
        }
        if !s.pitch_deg.is_finite() || s.pitch_deg.abs() >= 90.0 {
            return Err(bad(
                "sensor.pitch_deg",
                s.pitch_deg.to_string(),
                "a finite angle in (-90, 90)",
            ));
        }
        crate::sensor::NoiseConfig::preset(&s.noise).map_err(|_| {
            bad(
                "sensor.noise",
                s.noise.clone(),
                "none, realsense or realsense_bad_pose",
            )
        })?;
        self.motion
            .validate()
            .map_err(|(field, value, expected)| bad(field, value, expected))?;
        let r = &self.reward;
        for (field, v) in [
            ("reward.progress_weight", r.progress_weight),
            ("reward.success_bonus", r.success_bonus),
            ("reward.collision_penalty", r.collision_penalty),
            ("reward.time_penalty", r.time_penalty),
        ] {
            if !v.is_finite() {
                return Err(bad(field, v.to_string(), "a finite number"));
            }
        }
        let t = &self.task;
        if !(t.success_distance_m.is_finite() && t.success_distance_m > 0.0) {
            return Err(bad(
                "task.success_distance_m",
                t.success_distance_m.to_string(),
                "a positive distance",
            ));
        }
        if !(t.grid_cell_m.is_finite() && t.grid_cell_m >= 0.02 && t.grid_cell_m <= 1.0) {
            return Err(bad(
                "task.grid_cell_m",
                t.grid_cell_m.to_string(),
                "0.02..=1.0 m",
            ));
        }
        if t.templates.is_empty()
            || t.templates
                .iter()
                .any(|x| !x.contains("{label}") && !x.contains("{description}"))
        {
            return Err(bad(
                "task.templates",
                format!("{:?}", t.templates),
                "at least one template, each containing {label} or {description}",
            ));
        }
        if self.max_episode_steps == 0 {
            return Err(bad("max_episode_steps", "0".into(), "at least 1"));
        }
        self.robot
            .validate()
            .map_err(|e| bad("robot", format!("{:?}", self.robot), &e))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh folder under the system temp dir (no tempfile dependency).
    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("usanet-spec-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn data_dir_prefers_the_variable_then_the_installed_layout_then_the_checkout() {
        let root = scratch("data-dir");
        let (prefix, checkout) = (root.join("prefix"), root.join("checkout"));
        let exe = prefix.join("bin").join("usanet");
        std::fs::create_dir_all(exe.parent().unwrap()).unwrap();
        std::fs::create_dir_all(checkout.join("envs")).unwrap();
        let home = Some(root.join("home"));
        let var = Some(root.join("mine"));
        assert_eq!(
            data_dir_from(var.clone(), Some(exe.clone()), &checkout, home.clone()),
            root.join("mine")
        );
        // No installed data yet: the checkout.
        assert_eq!(
            data_dir_from(None, Some(exe.clone()), &checkout, home.clone()),
            checkout
        );
        let installed = prefix.join("share").join("usanet");
        std::fs::create_dir_all(installed.join("envs")).unwrap();
        assert_eq!(
            data_dir_from(None, Some(exe.clone()), &checkout, home.clone()),
            installed
        );
        // The checkout removed and nothing installed: the documented default.
        std::fs::remove_dir_all(&installed).unwrap();
        std::fs::remove_dir_all(&checkout).unwrap();
        assert_eq!(
            data_dir_from(Some(PathBuf::new()), Some(exe), &checkout, home),
            root.join("home")
                .join(".local")
                .join("share")
                .join("usanet")
        );
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn stop_hold_steps_is_checked() {
        let mut spec = EnvSpec::find("LangNav-v0", &EnvSpec::shipped_dir()).unwrap();
        spec.task.stop_hold_steps = 0;
        let e = spec.validate().unwrap_err().to_string();
        assert!(e.contains("task.stop_hold_steps"), "{e}");
        spec.task.stop_hold_steps = 3;
        spec.validate().unwrap();
    }
}
