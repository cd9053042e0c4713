//! [`rollout_mapping`]: episodes of the [`MappingAgent`], with the online map's quality at each
//! episode's end against the exact scene ([`MapQuality`]).

use std::sync::Arc;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::embed::Embedder;
use crate::env::{EnvError, EpisodeRow, NavEnv, ResetOptions, RolloutReport};
use crate::math::{Vec2, Vec3};

use super::{AgentError, CellState, MappingAgent, MappingAgentConfig};

/// Points of each kind an SDF error is measured on (at most).
const SDF_POINTS: usize = 4000;

/// The online map at the end of an episode, against the exact scene.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MapQuality {
    /// Mean |predicted - exact| signed distance, metres, over points of the explored area
    /// within 1 m of a surface: the surface cells seen and points 0.3 m and 0.9 m above the
    /// explored free cells.
    pub sdf_error_m: f64,
    /// Points the SDF error was measured on.
    pub sdf_points: usize,
    /// IoU of the drivable cells (free, farther than the robot's radius from every occupied
    /// and unknown cell) and the env's navigation grid, over the explored cells.
    pub navigable_iou: f64,
    /// Share of the surface cells seen (within 10 cm of a surface) whose predicted category
    /// is that of the nearest object.
    pub semantic_top1: f64,
    /// Explored floor (cells known free or occupied), m^2.
    pub explored_m2: f64,
}

/// One episode of a [`MappingReport`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MappingEpisode {
    /// The episode as the env's rollouts report it.
    pub row: EpisodeRow,
    /// The labels the agent resolved the goal text to.
    pub goal_labels: Vec<String>,
    /// Whether the map located the goal by the episode's end.
    pub goal_located: bool,
    /// The map at the episode's end.
    pub quality: MapQuality,
    /// Mean wall time per env step, milliseconds: the env's step and render, the mapper's
    /// carving and training, the agent's planning.
    pub ms_per_step: f64,
    /// The agent's share of it, by part.
    pub agent_timings: super::AgentTimings,
    /// The agent's steps.
    pub trace: Vec<super::AgentStep>,
}

/// The result of [`rollout_mapping`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MappingReport {
    /// Success, SPL, contacts, per-episode rows (policy `mapping`).
    pub rollout: RolloutReport,
    /// Per episode: map quality and timing.
    pub episodes: Vec<MappingEpisode>,
    /// Mean wall time per env step over all episodes, milliseconds.
    pub ms_per_step: f64,
    /// Mean of the episodes' [`MapQuality`].
    pub quality: MapQuality,
    /// The config the agent ran with.
    pub config: MappingAgentConfig,
}

/// Runs the [`MappingAgent`] for `episodes` episodes in `env` (episode `i` reset with seed
/// `seed + i`, a fresh map each episode); `encoder` embeds the map's targets (the env's
/// encoder, [`crate::env::encoder_for`]).
///
/// # Errors
/// A bad config, an env without the class sensor, reset/step/resolver errors, map errors.
pub fn rollout_mapping(
    env: &mut NavEnv,
    config: &MappingAgentConfig,
    encoder: Arc<dyn Embedder>,
    episodes: usize,
    seed: u64,
    bar: &dyn crate::progress::Progress,
) -> Result<MappingReport, AgentError> {
    rollout_mapping_with_pictures(env, config, encoder, episodes, seed, bar, None)
}

/// Where [`rollout_mapping_with_pictures`] writes the first episode's map as it grows.
#[derive(Clone, Debug, PartialEq)]
pub struct Pictures {
    /// The folder (created if missing): `map-step-<n>.png` ([`super::map_picture`]).
    pub dir: std::path::PathBuf,
    /// The steps after which a picture is taken (and one at the episode's end).
    pub steps: Vec<u32>,
}

/// As [`rollout_mapping`], writing pictures of the first episode's map at `pictures.steps`
/// and at its end.
///
/// # Errors
/// As [`rollout_mapping`], and a picture that cannot be written.
pub fn rollout_mapping_with_pictures(
    env: &mut NavEnv,
    config: &MappingAgentConfig,
    encoder: Arc<dyn Embedder>,
    episodes: usize,
    seed: u64,
    bar: &dyn crate::progress::Progress,
    pictures: Option<&Pictures>,
) -> Result<MappingReport, AgentError> {
    config.validate()?;
    bar.set_total(episodes as u64);
    let mut out = Vec::with_capacity(episodes);
    for i in 0..episodes {
        let ep_seed = seed.wrapping_add(i as u64);
        let pics = if i == 0 { pictures } else { None };
        out.push(run_episode(env, config, encoder.clone(), ep_seed, pics)?);
        bar.advance(1);
    }
    let rows: Vec<EpisodeRow> = out.iter().map(|e| e.row.clone()).collect();
    let n = out.len().max(1) as f64;
    let steps: f64 = out.iter().map(|e| f64::from(e.row.steps)).sum();
    let ms = if steps > 0.0 {
        out.iter()
            .map(|e| e.ms_per_step * f64::from(e.row.steps))
            .sum::<f64>()
            / steps
    } else {
        0.0
    };
    let mean = |f: &dyn Fn(&MapQuality) -> f64| out.iter().map(|e| f(&e.quality)).sum::<f64>() / n;
    let quality = MapQuality {
        sdf_error_m: mean(&|q| q.sdf_error_m),
        sdf_points: out.iter().map(|e| e.quality.sdf_points).sum(),
        navigable_iou: mean(&|q| q.navigable_iou),
        semantic_top1: mean(&|q| q.semantic_top1),
        explored_m2: mean(&|q| q.explored_m2),
    };
    Ok(MappingReport {
        rollout: RolloutReport::from_rows(
            env,
            "mapping",
            "online USA-Net map, A* on the explored grid".into(),
            rows,
        ),
        episodes: out,
        ms_per_step: ms,
        quality,
        config: config.clone(),
    })
}

fn run_episode(
    env: &mut NavEnv,
    config: &MappingAgentConfig,
    encoder: Arc<dyn Embedder>,
    ep_seed: u64,
    pictures: Option<&Pictures>,
) -> Result<MappingEpisode, AgentError> {
    let snapshot = |agent: &MappingAgent, step: u32| -> Result<(), AgentError> {
        let Some(p) = pictures else {
            return Ok(());
        };
        if let Some(img) = super::map_picture(agent)? {
            crate::viz::save_png(&img, &p.dir.join(format!("map-step-{step:03}.png")))?;
        }
        Ok(())
    };
    let t0 = Instant::now();
    let mut obs = env.reset(Some(ep_seed), &ResetOptions::default())?.0;
    let start_pose = env
        .info()
        .ok_or(EnvError::NeedsReset("before reset"))?
        .true_pose;
    let mut agent = MappingAgent::for_episode(env, config, encoder)?;
    let mut total_reward = 0.0f64;
    let info = loop {
        let action = agent.act(&obs)?;
        let s = env.step(&action)?;
        total_reward += f64::from(s.reward);
        obs = s.observation;
        let step = s.info.episode_step;
        if s.terminated || s.truncated {
            snapshot(&agent, step)?;
            break s.info;
        }
        if pictures.is_some_and(|p| p.steps.contains(&step)) {
            snapshot(&agent, step)?;
        }
    };
    let elapsed_ms = t0.elapsed().as_secs_f64() * 1000.0;
    let quality = map_quality(env, &agent)?;
    Ok(MappingEpisode {
        row: EpisodeRow {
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
            expert_gave_up: false,
            expert_error: None,
            start_pose,
            episode_id: None,
        },
        goal_labels: agent.goal_labels().to_vec(),
        goal_located: agent.goal_located(),
        quality,
        ms_per_step: elapsed_ms / f64::from(info.episode_step.max(1)),
        agent_timings: agent.timings(),
        trace: agent.trace().to_vec(),
    })
}

/// The agent's map against the env's exact scene (see [`MapQuality`]).
///
/// # Errors
/// Map query errors.
pub fn map_quality(env: &NavEnv, agent: &MappingAgent) -> Result<MapQuality, AgentError> {
    let ctx = env.context();
    let mapper = agent.mapper();
    let Some(explored) = mapper.explored() else {
        return Ok(MapQuality::default());
    };
    let truth = ctx.field().truth();
    let states = explored.window(2);
    let radius = crate::physics::RobotConfig::default().bounding_radius_m();
    let drivable = explored.traversable(&states, radius);
    let grid = ctx.grid();
    let (mut inter, mut union, mut known) = (0usize, 0usize, 0usize);
    let mut free_points = Vec::new();
    for (i, s) in states.data.iter().enumerate() {
        if *s == CellState::Unknown {
            continue;
        }
        known += 1;
        let q = states.cell_center(states.cell_of_index(i));
        let pred = !drivable.data[i];
        let exact = grid.cell_at(q).is_some_and(|c| grid.is_free(c));
        inter += usize::from(pred && exact);
        union += usize::from(pred || exact);
        if *s == CellState::Free {
            free_points.push(q);
        }
    }
    let floor_z = explored.floor_z();
    let surface = explored.surface_points();
    let stride = |n: usize| n.div_ceil(SDF_POINTS).max(1);
    let mut points: Vec<Vec3> = surface
        .iter()
        .step_by(stride(surface.len()))
        .copied()
        .collect();
    for h in [0.3, 0.9] {
        points.extend(
            free_points
                .iter()
                .step_by(stride(free_points.len()))
                .map(|q: &Vec2| Vec3::new(q.x, q.y, floor_z + h)),
        );
    }
    let exact = truth.distances(&points);
    let pred = mapper.sdf(&points)?;
    let (mut err, mut n) = (0.0f64, 0usize);
    for (e, p) in exact.iter().zip(&pred) {
        if e.distance_m() <= 1.0 {
            err += f64::from((e.signed_distance_m - p).abs());
            n += 1;
        }
    }
    let classes = mapper.classify(&surface)?;
    let exact_surface = truth.distances(&surface);
    let table = ctx.class_table();
    let (mut right, mut judged) = (0usize, 0usize);
    for (c, e) in classes.iter().zip(&exact_surface) {
        if e.distance_m() > 0.1 || e.instance_id == 0 {
            continue;
        }
        judged += 1;
        let predicted = mapper.objects().get(c.object).map(|o| o.instance_id);
        right += usize::from(predicted == Some(table.class_of_instance(e.instance_id)));
    }
    let cell = f64::from(states.cell_m);
    Ok(MapQuality {
        sdf_error_m: if n > 0 { err / n as f64 } else { 0.0 },
        sdf_points: n,
        navigable_iou: if union > 0 {
            inter as f64 / union as f64
        } else {
            0.0
        },
        semantic_top1: if judged > 0 {
            right as f64 / judged as f64
        } else {
            0.0
        },
        explored_m2: known as f64 * cell * cell,
    })
}
