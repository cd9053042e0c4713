//! Expert demonstrations for imitation learning: [`record_demonstrations`] runs the env's
//! expert on every episode of a set and keeps its actions and true poses
//! ([`DemonstrationSet`], gzipped JSON). Observations are not stored by default: replaying an
//! episode's actions from its start (`reset(options={"episode": ...})`, then the actions in
//! order) renders them again, bit for bit ([`replay_demonstration`] checks the poses).
//! [`DemonstrationSet::write_observations`] stores them when asked (PNG per step).

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::action::{Action, ActionMode, DiscreteAction};
use super::episodes::{EpisodeSet, NavEpisode};
use super::error::{EnvError, Result};
use super::expert::expert_action;
use super::goal::{EpisodeChoice, ResetOptions};
use super::nav_env::NavEnv;
use super::observation::Observation;
use crate::math::Vec2;
use crate::plan::PlannedPath;

/// The `format` field of a demonstrations file.
pub const DEMONSTRATIONS_FORMAT: &str = "usanet-demonstrations-1";

/// An action as gymnasium holds it: a discrete action's index (0 stop, 1 forward, 2 left,
/// 3 right), or `[linear_mps, angular_radps, stop]` (continuous) / `[x_m, y_m, stop]`
/// (waypoint) with `stop` 0 or 1.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum GymAction {
    /// A discrete action's index.
    Index(u8),
    /// A continuous or waypoint action.
    Vector([f32; 3]),
}

impl GymAction {
    /// The gymnasium form of `action`.
    pub fn of(action: &Action) -> Self {
        let flag = |stop: bool| if stop { 1.0 } else { 0.0 };
        match *action {
            Action::Discrete(d) => Self::Index(d.index() as u8),
            Action::Velocity {
                linear_mps,
                angular_radps,
                stop,
            } => Self::Vector([linear_mps, angular_radps, flag(stop)]),
            Action::Waypoint { x_m, y_m, stop } => Self::Vector([x_m, y_m, flag(stop)]),
        }
    }

    /// The action of an env in `mode`.
    ///
    /// # Errors
    /// [`EnvError::InvalidAction`] when the form does not fit the mode.
    pub fn action(self, mode: ActionMode) -> Result<Action> {
        let invalid = |message: String| EnvError::InvalidAction(message);
        match (self, mode) {
            (Self::Index(i), ActionMode::Discrete) => {
                Ok(Action::Discrete(DiscreteAction::from_index(i64::from(i))?))
            }
            (Self::Vector([a, b, stop]), ActionMode::Continuous) => Ok(Action::Velocity {
                linear_mps: a,
                angular_radps: b,
                stop: stop != 0.0,
            }),
            (Self::Vector([a, b, stop]), ActionMode::Waypoint) => Ok(Action::Waypoint {
                x_m: a,
                y_m: b,
                stop: stop != 0.0,
            }),
            (form, mode) => Err(invalid(format!(
                "recorded action {form:?} does not fit the env's {mode:?} action mode"
            ))),
        }
    }
}

/// One expert trajectory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Demonstration {
    /// The episode (scene, start pose, goal category and text), as a reset replays it.
    pub episode: NavEpisode,
    /// The reset seed (sensor noise and the like are drawn from it).
    pub seed: u64,
    /// The expert's actions in gymnasium's form, in order; the last one ends the episode.
    pub actions: Vec<GymAction>,
    /// The true pose `[x, y, yaw]` before the first action and after each (one more than
    /// `actions`).
    pub poses: Vec<[f32; 3]>,
    /// Whether the episode ended with a successful stop.
    pub success: bool,
    /// SPL of the episode.
    pub spl: f32,
    /// The expert found no plan at some step and stopped there.
    pub expert_gave_up: bool,
}

/// Demonstrations of one env ([`DEMONSTRATIONS_FORMAT`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemonstrationSet {
    /// [`DEMONSTRATIONS_FORMAT`].
    pub format: String,
    /// The env id they were recorded in.
    pub env: String,
    /// The planner the expert followed.
    pub planner: String,
    /// The env's action mode (how [`Demonstration::actions`] read).
    pub action_mode: ActionMode,
    /// The trajectories, in the order of the episode set.
    pub demonstrations: Vec<Demonstration>,
}

/// The expert's action at the env's current step, or a stop when it finds no plan (then with
/// the planning error's text: it gave up, a failed episode). Rollouts and demonstrations
/// follow the same expert.
///
/// # Errors
/// Errors other than a failed plan.
pub fn expert_or_stop(env: &NavEnv) -> Result<(Action, Option<String>)> {
    match env.expert_action() {
        Ok(action) => Ok((action, None)),
        // No plan on the expert's grid (a map may close a passage): the expert stops.
        Err(e @ (EnvError::Plan(_) | EnvError::ExpertNoPath { .. })) => {
            let pose = env.pose().ok_or(EnvError::NeedsReset("before reset"))?;
            let none = PlannedPath {
                waypoints: Vec::new(),
                goal: Vec2::ZERO,
            };
            let spec = env.spec();
            Ok((
                expert_action(spec.action_mode, &spec.motion, pose, &none, true),
                Some(e.to_string()),
            ))
        }
        Err(e) => Err(e),
    }
}

fn replay_options(episode: &NavEpisode) -> ResetOptions {
    ResetOptions {
        episode: Some(EpisodeChoice::Episode(Box::new(episode.clone()))),
        ..ResetOptions::default()
    }
}

/// Records the expert on every episode of `set` (reset with the episode's recorded seed, else
/// `seed + i`), calling `on_step(i, t, observation)` for every observation (`t` = 0 after the
/// reset) and `progress` once per episode.
///
/// # Errors
/// Reset, step and planning errors (a failed plan is not one: the expert stops).
pub fn record_demonstrations(
    env: &mut NavEnv,
    set: &EpisodeSet,
    seed: u64,
    on_step: &mut dyn FnMut(usize, usize, &Observation) -> Result<()>,
    progress: &dyn crate::progress::Progress,
) -> Result<DemonstrationSet> {
    progress.set_total(set.len() as u64);
    let mut demonstrations = Vec::with_capacity(set.len());
    for (i, episode) in set.episodes.iter().enumerate() {
        let ep_seed = episode.info.seed.unwrap_or(seed.wrapping_add(i as u64));
        let mut ep = episode.clone();
        if ep.goals.is_empty() {
            ep.goals = set.goals_of(episode).to_vec();
        }
        let (obs, info) = env.reset(Some(ep_seed), &replay_options(&ep))?;
        on_step(i, 0, &obs)?;
        let mut poses = vec![info.true_pose];
        let mut actions = Vec::new();
        let mut gave_up = false;
        let last = loop {
            let (action, error) = expert_or_stop(env)?;
            gave_up |= error.is_some();
            let step = env.step(&action)?;
            actions.push(GymAction::of(&action));
            poses.push(step.info.true_pose);
            on_step(i, actions.len(), &step.observation)?;
            if step.terminated || step.truncated {
                break step.info;
            }
        };
        demonstrations.push(Demonstration {
            episode: ep,
            seed: ep_seed,
            actions,
            poses,
            success: last.success,
            spl: last.spl,
            expert_gave_up: gave_up,
        });
        progress.advance(1);
    }
    Ok(DemonstrationSet {
        format: DEMONSTRATIONS_FORMAT.into(),
        env: env.spec().id.clone(),
        planner: env.expert_planner_name(),
        action_mode: env.spec().action_mode,
        demonstrations,
    })
}

/// Replays `demo` in `env` (its episode, its seed, its actions), calling `on_step` as
/// [`record_demonstrations`] does, and checks that every true pose is the recorded one.
///
/// # Errors
/// [`EnvError::EpisodeFormat`] (field `demonstrations.poses[t]`) at the first pose that
/// differs (another env, scene or build), and reset or step errors.
pub fn replay_demonstration(
    env: &mut NavEnv,
    demo: &Demonstration,
    on_step: &mut dyn FnMut(usize, &Observation) -> Result<()>,
) -> Result<()> {
    let (obs, info) = env.reset(Some(demo.seed), &replay_options(&demo.episode))?;
    on_step(0, &obs)?;
    let differs = |t: usize, got: [f32; 3]| EnvError::EpisodeFormat {
        path: PathBuf::from("<demonstration>"),
        field: format!("demonstrations.poses[{t}]"),
        message: format!(
            "replay reached {got:?}, the recording says {:?} (another env, scene or build?)",
            demo.poses.get(t)
        ),
    };
    if demo.poses.first() != Some(&info.true_pose) {
        return Err(differs(0, info.true_pose));
    }
    let mode = env.spec().action_mode;
    for (t, action) in demo.actions.iter().enumerate() {
        let step = env.step(&action.action(mode)?)?;
        on_step(t + 1, &step.observation)?;
        if demo.poses.get(t + 1) != Some(&step.info.true_pose) {
            return Err(differs(t + 1, step.info.true_pose));
        }
    }
    Ok(())
}

impl DemonstrationSet {
    /// Writes the set as gzipped JSON, atomically; the same set gives the same bytes.
    ///
    /// # Errors
    /// [`EnvError::EpisodesIo`].
    pub fn write(&self, path: &Path) -> Result<()> {
        let io = |source| EnvError::EpisodesIo {
            path: path.to_path_buf(),
            source,
        };
        let json = serde_json::to_vec(self).map_err(|e| io(std::io::Error::other(e)))?;
        let mut gz = flate2::GzBuilder::new()
            .mtime(0)
            .write(Vec::new(), flate2::Compression::default());
        gz.write_all(&json).map_err(io)?;
        let bytes = gz.finish().map_err(io)?;
        if let Some(dir) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        crate::store::write_file(path, &bytes).map_err(|e| EnvError::EpisodesIo {
            path: e.path,
            source: e.source,
        })
    }

    /// Reads a set written by [`Self::write`] (gzipped or plain JSON).
    ///
    /// # Errors
    /// [`EnvError::EpisodesIo`], or [`EnvError::EpisodeFormat`] naming the file and what is
    /// wrong (not JSON, another `format`, a trajectory whose poses do not follow its actions).
    pub fn read(path: &Path) -> Result<Self> {
        let format = |field: &str, message: String| EnvError::EpisodeFormat {
            path: path.to_path_buf(),
            field: field.into(),
            message,
        };
        let bytes = std::fs::read(path).map_err(|source| EnvError::EpisodesIo {
            path: path.to_path_buf(),
            source,
        })?;
        let mut text = String::new();
        if bytes.starts_with(&[0x1f, 0x8b]) {
            flate2::read::GzDecoder::new(bytes.as_slice())
                .read_to_string(&mut text)
                .map_err(|e| format("<gzip>", e.to_string()))?;
        } else {
            text = String::from_utf8(bytes).map_err(|e| format("<file>", e.to_string()))?;
        }
        let value: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| format("<json>", e.to_string()))?;
        let found = value.get("format").and_then(serde_json::Value::as_str);
        if found != Some(DEMONSTRATIONS_FORMAT) {
            return Err(format(
                "format",
                format!("expected {DEMONSTRATIONS_FORMAT:?}, got {found:?}"),
            ));
        }
        let set: Self =
            serde_json::from_value(value).map_err(|e| format("<json>", e.to_string()))?;
        for (i, d) in set.demonstrations.iter().enumerate() {
            if d.poses.len() != d.actions.len() + 1 {
                return Err(format(
                    &format!("demonstrations[{i}].poses"),
                    format!(
                        "expected one pose more than the {} actions, got {}",
                        d.actions.len(),
                        d.poses.len()
                    ),
                ));
            }
        }
        Ok(set)
    }

    /// Stores every demonstration's observations under `dir`, re-rendered by replay:
    /// `dir/<i>/<t>_rgb.png` (8-bit RGB) and `dir/<i>/<t>_depth.png` (16-bit, millimetres),
    /// each written atomically.
    ///
    /// # Errors
    /// Replay errors ([`replay_demonstration`]) and [`EnvError::EpisodesIo`] for the files.
    pub fn write_observations(&self, env: &mut NavEnv, dir: &Path) -> Result<usize> {
        let mut written = 0;
        for (i, demo) in self.demonstrations.iter().enumerate() {
            let folder = dir.join(i.to_string());
            std::fs::create_dir_all(&folder).map_err(|source| EnvError::EpisodesIo {
                path: folder.clone(),
                source,
            })?;
            replay_demonstration(env, demo, &mut |t, obs| {
                write_observation(&folder, t, obs)?;
                written += 1;
                Ok(())
            })?;
        }
        Ok(written)
    }
}

/// Writes one observation's RGB and depth PNGs into `folder`.
fn write_observation(folder: &Path, t: usize, obs: &Observation) -> Result<()> {
    let encode = |path: PathBuf, image: image::DynamicImage| -> Result<()> {
        let mut bytes = Vec::new();
        image
            .write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Png,
            )
            .map_err(|e| EnvError::EpisodesIo {
                path: path.clone(),
                source: std::io::Error::other(e),
            })?;
        crate::store::write_file(&path, &bytes).map_err(|e| EnvError::EpisodesIo {
            path: e.path,
            source: e.source,
        })
    };
    let bad_size = |what: &str| EnvError::EpisodesIo {
        path: folder.join(format!("{t}_{what}.png")),
        source: std::io::Error::other(format!(
            "{what} buffer does not hold {}x{} pixels",
            obs.width, obs.height
        )),
    };
    let rgb = image::RgbImage::from_raw(obs.width, obs.height, obs.rgb.clone())
        .ok_or_else(|| bad_size("rgb"))?;
    encode(folder.join(format!("{t}_rgb.png")), rgb.into())?;
    let millimetres: Vec<u16> = obs
        .depth_m
        .iter()
        .map(|d| {
            if d.is_finite() {
                (d * 1000.0).round().clamp(0.0, f32::from(u16::MAX)) as u16
            } else {
                0
            }
        })
        .collect();
    let depth = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(
        obs.width,
        obs.height,
        millimetres,
    )
    .ok_or_else(|| bad_size("depth"))?;
    encode(
        folder.join(format!("{t}_depth.png")),
        image::DynamicImage::ImageLuma16(depth),
    )
}
