//! [`rollout`]: run a policy for a number of episodes and report success, SPL and collisions.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::error::Result;
use crate::physics::RobotPose;

use super::action::{Action, ActionMode, DiscreteAction};
use super::demonstrations::expert_or_stop;
use super::episodes::EpisodeSet;
use super::error::EnvError;
use super::goal::{EpisodeChoice, ResetOptions};
use super::nav_env::NavEnv;
use super::spec::EnvSpec;

/// The policy of a [`rollout`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RolloutPolicy {
    /// Follows the plan of the env's expert planner ([`NavEnv::expert_plan`]) with
    /// [`expert_action`], stops within the success distance.
    Expert,
    /// Uniformly random motion actions (never stops on purpose): forward/left/right, or
    /// velocities uniform within the limits, waypoints within 1 m per axis (see
    /// [`random_action`]).
    Random,
}

impl RolloutPolicy {
    /// `expert` or `random`.
    pub fn name(self) -> &'static str {
        match self {
            RolloutPolicy::Expert => "expert",
            RolloutPolicy::Random => "random",
        }
    }
}

/// One episode of a [`RolloutReport`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRow {
    /// The episode's reset seed.
    pub seed: u64,
    /// The goal text.
    pub goal_text: String,
    /// Whether it ended with a successful stop.
    pub success: bool,
    /// SPL of the episode: `success * l / max(p, l)` ([`super::spl`]).
    pub spl: f64,
    /// Soft SPL of the episode ([`super::soft_spl`]).
    #[serde(default)]
    pub soft_spl: f64,
    /// Steps taken.
    pub steps: u32,
    /// Steps with a contact.
    pub collisions: u32,
    /// Contacts reported (every hit).
    pub contacts: u32,
    /// Shortest geodesic path length from the start `l`, metres.
    pub start_geodesic_m: f32,
    /// Length of the path driven `p`, metres.
    pub path_length_m: f32,
    /// Summed reward.
    pub total_reward: f64,
    /// The expert found no plan and stopped.
    pub expert_gave_up: bool,
    /// Why the expert gave up (the planning error), when it did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expert_error: Option<String>,
    /// The true start pose `[x, y, yaw]` (metres, radians).
    #[serde(default)]
    pub start_pose: [f32; 3],
    /// The episode's id in its [`EpisodeSet`] ([`rollout_episodes`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub episode_id: Option<String>,
}

/// The result of a [`rollout`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RolloutReport {
    /// The env id.
    pub env: String,
    /// `expert` or `random`.
    pub policy: String,
    /// Which planner the expert followed (for `random`: none).
    pub planner: String,
    /// Number of episodes.
    pub episodes: usize,
    /// Fraction of episodes that ended with a successful stop.
    pub success: f64,
    /// Success weighted by path length (Anderson et al. 2018), mean over episodes.
    pub spl: f64,
    /// Habitat-Lab's soft SPL (progress weighted by path length), mean over episodes.
    #[serde(default)]
    pub soft_spl: f64,
    /// Steps with a contact / all steps.
    pub collision_rate: f64,
    /// Episodes with at least one contact / all episodes.
    pub contact_episode_rate: f64,
    /// Mean steps per episode.
    pub mean_steps: f64,
    /// Episodes in which the expert found no plan and stopped.
    pub expert_gave_up: usize,
    /// The map cache entry of a map-based expert (key, folder, reused).
    pub map_cache: Option<super::map_expert::MapCacheEntry>,
    /// One row per episode.
    pub rows: Vec<EpisodeRow>,
}

/// Runs `policy` in a fresh env of `spec` for `episodes` episodes (episode `i` reset with
/// seed `seed + i`; the random policy's generator is seeded from `seed`).
///
/// # Errors
/// Env building, reset, step and planning errors.
pub fn rollout(
    spec: &EnvSpec,
    policy: RolloutPolicy,
    episodes: usize,
    seed: u64,
) -> Result<RolloutReport> {
    let mut env = NavEnv::new(spec.clone())?;
    rollout_env(&mut env, policy, episodes, seed, &crate::progress::Silent)
}

/// As [`rollout`] on an existing env, advancing `bar` by one per episode.
///
/// # Errors
/// Reset, step and planning errors.
pub fn rollout_env(
    env: &mut NavEnv,
    policy: RolloutPolicy,
    episodes: usize,
    seed: u64,
    bar: &dyn crate::progress::Progress,
) -> Result<RolloutReport> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let mut rows = Vec::with_capacity(episodes);
    bar.set_total(episodes as u64);
    for i in 0..episodes {
        let ep_seed = seed.wrapping_add(i as u64);
        rows.push(run_episode(
            env,
            policy,
            &mut rng,
            ep_seed,
            &ResetOptions::default(),
        )?);
        bar.advance(1);
    }
    Ok(report(env, policy, rows))
}

/// As [`rollout_env`] on the episodes of `set`, each run once in order (reset with its
/// recorded seed, else `seed + i`, and replayed through [`ResetOptions::episode`]); the rows
/// carry the episodes' ids.
///
/// # Errors
/// Reset (including a set's scene or goal that does not resolve), step and planning errors.
pub fn rollout_episodes(
    env: &mut NavEnv,
    policy: RolloutPolicy,
    set: &EpisodeSet,
    seed: u64,
    bar: &dyn crate::progress::Progress,
) -> Result<RolloutReport> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let mut rows = Vec::with_capacity(set.len());
    bar.set_total(set.len() as u64);
    for (i, ep) in set.episodes.iter().enumerate() {
        let ep_seed = ep.info.seed.unwrap_or(seed.wrapping_add(i as u64));
        let opts = ResetOptions {
            episode: Some(EpisodeChoice::Episode(Box::new(ep.clone()))),
            ..ResetOptions::default()
        };
        let mut row = run_episode(env, policy, &mut rng, ep_seed, &opts)?;
        row.episode_id = Some(ep.episode_id.clone());
        rows.push(row);
        bar.advance(1);
    }
    Ok(report(env, policy, rows))
}

/// Resets with `ep_seed` and `opts` and runs `policy` to the episode's end.
fn run_episode(
    env: &mut NavEnv,
    policy: RolloutPolicy,
    rng: &mut ChaCha8Rng,
    ep_seed: u64,
    opts: &ResetOptions,
) -> Result<EpisodeRow> {
    let mode = env.spec().action_mode;
    let motion = env.spec().motion;
    {
        env.reset(Some(ep_seed), opts)?;
        let mut total_reward = 0.0f64;
        let mut gave_up = false;
        let mut expert_error = None;
        let start_pose = env
            .info()
            .ok_or(EnvError::NeedsReset("before reset"))?
            .true_pose;
        let info = loop {
            let action = match policy {
                RolloutPolicy::Expert => {
                    let (action, error) = expert_or_stop(env)?;
                    if error.is_some() {
                        gave_up = true;
                        expert_error = error;
                    }
                    action
                }
                RolloutPolicy::Random => {
                    let pose = env.pose().ok_or(EnvError::NeedsReset("before reset"))?;
                    // Waypoints off the scene's floor bounds are redrawn.
                    let mut a = random_action(mode, &motion, pose, rng)?;
                    for _ in 0..100 {
                        if env.check_action(&a).is_ok() {
                            break;
                        }
                        a = random_action(mode, &motion, pose, rng)?;
                    }
                    a
                }
            };
            let s = env.step(&action)?;
            total_reward += f64::from(s.reward);
            if s.terminated || s.truncated {
                break s.info;
            }
        };
        Ok(EpisodeRow {
            seed: ep_seed,
            goal_text: info.goal_text.clone(),
            success: info.success,
            spl: f64::from(info.spl),
            soft_spl: f64::from(info.soft_spl),
            steps: info.episode_step,
            collisions: info.collisions,
            contacts: info.contacts,
            start_geodesic_m: info.start_geodesic_m,
            path_length_m: info.path_length_m,
            total_reward,
            expert_gave_up: gave_up,
            expert_error,
            start_pose,
            episode_id: None,
        })
    }
}

/// The report of `rows`.
fn report(env: &NavEnv, policy: RolloutPolicy, rows: Vec<EpisodeRow>) -> RolloutReport {
    let planner = match policy {
        RolloutPolicy::Expert => env.expert_planner_name(),
        RolloutPolicy::Random => "none".into(),
    };
    RolloutReport::from_rows(env, policy.name(), planner, rows)
}

impl RolloutReport {
    /// The report of `rows` run in `env` by `policy` following `planner`: success, SPL, soft
    /// SPL and the collision figures as means over the rows, and the env's map cache entry.
    pub fn from_rows(env: &NavEnv, policy: &str, planner: String, rows: Vec<EpisodeRow>) -> Self {
        let episodes = rows.len();
        let n = episodes.max(1) as f64;
        let steps: u64 = rows.iter().map(|r| u64::from(r.steps)).sum();
        let collision_steps: u64 = rows.iter().map(|r| u64::from(r.collisions)).sum();
        Self {
            env: env.spec().id.clone(),
            policy: policy.into(),
            planner,
            episodes,
            success: rows.iter().filter(|r| r.success).count() as f64 / n,
            spl: rows.iter().map(|r| r.spl).sum::<f64>() / n,
            soft_spl: rows.iter().map(|r| r.soft_spl).sum::<f64>() / n,
            collision_rate: if steps > 0 {
                collision_steps as f64 / steps as f64
            } else {
                0.0
            },
            contact_episode_rate: rows.iter().filter(|r| r.collisions > 0).count() as f64 / n,
            mean_steps: steps as f64 / n,
            expert_gave_up: rows.iter().filter(|r| r.expert_gave_up).count(),
            map_cache: env.context().map_cache().cloned(),
            rows,
        }
    }
}

/// A uniformly random motion action of `mode` (never a stop); waypoints are uniform in the
/// 2 m x 2 m square centred on `pose`.
///
/// # Errors
/// Never in practice (the discrete index is always valid).
pub fn random_action(
    mode: ActionMode,
    motion: &super::motion::MotionConfig,
    pose: RobotPose,
    rng: &mut impl Rng,
) -> Result<Action, EnvError> {
    Ok(match mode {
        ActionMode::Discrete => {
            Action::Discrete(DiscreteAction::from_index(rng.random_range(1..4))?)
        }
        ActionMode::Continuous => Action::Velocity {
            linear_mps: rng.random_range(-1.0..=1.0) * motion.max_linear_mps,
            angular_radps: rng.random_range(-1.0..=1.0) * motion.max_angular_radps,
            stop: false,
        },
        ActionMode::Waypoint => Action::Waypoint {
            x_m: pose.x + rng.random_range(-1.0..=1.0),
            y_m: pose.y + rng.random_range(-1.0..=1.0),
            stop: false,
        },
    })
}
