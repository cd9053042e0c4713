//! [`MappingAgent`]: language-driven exploration on the online USA-Net map.
//!
//! Each step the agent feeds its observation to its [`OnlineMapper`], then
//! - looks around first ([`ExplorerConfig::initial_turns`] turns in place);
//! - once the map classifies at least [`ExplorerConfig::goal_min_cells`] surface cells as the
//!   goal (the goal text resolved by the [`GoalResolver`](crate::language::GoalResolver) of
//!   the env's labels, the map's embedding matching one of its targets), plans to the nearest
//!   of them on the explored grid (A* through cells clear of every occupied and unknown cell)
//!   and stops within [`ExplorerConfig::stop_distance_m`];
//! - before that, goes to the frontier of explored space (a drivable cell next to unknown
//!   space) with the best score: the map's goal similarity of the surfaces near it, worth
//!   [`ExplorerConfig::frontier_similarity_weight_m`] metres of path each, less the path
//!   length (VLFM's value map, on the USA-Net map).
//!
//! Discrete forward steps are checked on the drivable grid ([`expert_action_checked`]); the
//! env checks every step with rapier as always.

use std::collections::HashMap;
use std::sync::Arc;

use crate::embed::Embedder;
use crate::env::{
    Action, ActionMode, DiscreteAction, EnvError, NavEnv, Observation, expert_action_checked,
};
use crate::grid::{Cell, OccupancyGrid, astar, distance_field, segment_is_free, smooth_path};
use crate::map::ObjectInfo;
use crate::math::Vec2;
use crate::physics::{RobotConfig, RobotPose};
use crate::plan::PlannedPath;
use crate::sensor::{Intrinsics, NoiseConfig};

use super::{
    AgentError, CellState, ExploredGrid, ExplorerConfig, MappingAgentConfig, OnlineMapper,
    frame_from_depth,
};

/// Side of the cells the surfaces' goal similarity is pooled in for frontier scores, metres.
const VALUE_CELL_M: f32 = 0.5;
/// A frontier target the robot came this close to and that stayed a frontier is dropped,
/// metres.
const REACHED_M: f32 = 0.3;
/// Frontier targets this close to a dropped one are not chosen again, metres.
const EXHAUSTED_RADIUS_M: f32 = 0.75;

/// What the agent is doing, for reports and tests.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AgentPhase {
    /// Turning in place before the first move.
    LookingAround,
    /// Going to a frontier.
    Exploring,
    /// Going to the goal the map located.
    GoingToGoal,
    /// Stopped at the goal.
    Stopping,
    /// Nothing left to explore and no goal located: turning in place.
    Stuck,
}

/// The mapping agent of one episode (see the module docs).
pub struct MappingAgent {
    config: ExplorerConfig,
    mapper: OnlineMapper,
    intrinsics: Intrinsics,
    pitch_rad: f32,
    floor_z: f32,
    mode: ActionMode,
    motion: crate::env::MotionConfig,
    robot_radius_m: f32,
    /// The objects (indices into the mapper's) the goal text means.
    goal_objects: Vec<usize>,
    goal_labels: Vec<String>,
    steps: u32,
    /// Surface points the map classified as the goal, at the last classification.
    goal_points: Vec<Vec2>,
    /// Pooled goal similarity of the surfaces, by value cell.
    value: HashMap<(i32, i32), f32>,
    target: Option<Vec2>,
    exhausted: Vec<Vec2>,
    phase: AgentPhase,
    /// The reported position of the last observation.
    last_xy: Vec2,
}

impl std::fmt::Debug for MappingAgent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MappingAgent")
            .field("steps", &self.steps)
            .field("goal", &self.goal_labels)
            .field("phase", &self.phase)
            .finish()
    }
}

impl MappingAgent {
    /// The agent for the episode `env` was just reset to: the detector's vocabulary is the
    /// env's category table (the class sensor, spec field `sensor.class`, must be on), the
    /// goal text ([`NavEnv::goal_text`]) is resolved to its labels by the env's goal
    /// resolver, `encoder` embeds the map's targets.
    ///
    /// # Errors
    /// [`AgentError::InvalidConfig`] for a bad config or an env without the class sensor;
    /// the resolver's error when the goal text means nothing in the vocabulary.
    pub fn for_episode(
        env: &NavEnv,
        config: &MappingAgentConfig,
        encoder: Arc<dyn Embedder>,
    ) -> Result<Self, AgentError> {
        config.validate()?;
        let spec = env.spec();
        if !spec.sensor.class {
            return Err(AgentError::config(
                "sensor.class",
                "the mapping agent needs the env's class sensor (spec field `sensor.class = \
                 true`) as its detector",
            ));
        }
        let ctx = env.context();
        let objects: Vec<ObjectInfo> = ctx
            .class_table()
            .labels()
            .iter()
            .map(|(&id, label)| ObjectInfo {
                instance_id: id,
                label: label.clone(),
                description: None,
                feature: None,
            })
            .collect();
        let text = env
            .goal_text()
            .ok_or(EnvError::NeedsReset("before reset"))?
            .to_string();
        let resolution = ctx
            .goal_resolver(&encoder)?
            .resolve(&text, encoder.as_ref())
            .map_err(|source| EnvError::Resolver {
                id: spec.id.clone(),
                source,
            })?;
        let norm = |s: &str| s.trim().to_lowercase().replace('_', " ");
        let goal_objects: Vec<usize> = objects
            .iter()
            .enumerate()
            .filter(|(_, o)| resolution.labels.iter().any(|l| norm(l) == norm(&o.label)))
            .map(|(i, _)| i)
            .collect();
        if goal_objects.is_empty() {
            return Err(AgentError::Observation(format!(
                "goal `{text}` resolves to {:?}, none of which is a category of the class sensor",
                resolution.labels
            )));
        }
        let camera = env.camera().ok_or(EnvError::NeedsReset("before reset"))?;
        let noise = NoiseConfig::preset(&spec.sensor.noise).ok();
        let mapper = OnlineMapper::new(config.map.clone(), objects, noise, encoder)?;
        Ok(Self {
            config: config.explorer.clone(),
            mapper,
            intrinsics: camera.intrinsics,
            pitch_rad: spec.sensor.pitch_deg.to_radians(),
            floor_z: ctx.floor_z(),
            mode: spec.action_mode,
            motion: spec.motion,
            robot_radius_m: RobotConfig::default().bounding_radius_m(),
            goal_objects,
            goal_labels: resolution.labels,
            steps: 0,
            goal_points: Vec::new(),
            value: HashMap::new(),
            target: None,
            exhausted: Vec::new(),
            phase: AgentPhase::LookingAround,
            last_xy: Vec2::ZERO,
        })
    }

    /// The online map.
    pub fn mapper(&self) -> &OnlineMapper {
        &self.mapper
    }

    /// The labels the goal text was resolved to.
    pub fn goal_labels(&self) -> &[String] {
        &self.goal_labels
    }

    /// What the agent did at its last step.
    pub fn phase(&self) -> AgentPhase {
        self.phase
    }

    /// Whether the map has located the goal.
    pub fn goal_located(&self) -> bool {
        self.goal_points.len() >= self.config.goal_min_cells
    }

    /// Takes the observation `obs` (after a reset or a step) and returns the next action.
    ///
    /// # Errors
    /// A malformed observation, or the map failing to train or answer.
    pub fn act(&mut self, obs: &Observation) -> Result<Action, AgentError> {
        let ids = obs.class_id.as_ref().ok_or_else(|| {
            AgentError::Observation("no class ids (spec field `sensor.class` is off)".into())
        })?;
        let [x, y, yaw] = obs.pose;
        let p = Vec2::new(x, y);
        self.last_xy = p;
        self.mapper
            .mark_visited(p, self.robot_radius_m, self.floor_z)?;
        let (frame, _) = frame_from_depth(
            &obs.depth_m,
            ids,
            &self.intrinsics,
            obs.pose,
            self.floor_z,
            self.pitch_rad,
            self.mapper.config().pixel_stride,
        )?;
        self.mapper.observe(frame, yaw, self.floor_z)?;
        self.steps += 1;
        let pose = RobotPose::new(x, y, yaw);
        if self.steps <= self.config.initial_turns && self.mode != ActionMode::Waypoint {
            self.phase = AgentPhase::LookingAround;
            return Ok(self.turn());
        }
        if self.steps % self.config.classify_every_steps == 0 || self.value.is_empty() {
            self.classify()?;
        }
        let Some(explored) = self.mapper.explored() else {
            return Ok(self.turn());
        };
        let pad = (self.config.clearance_m / explored.config().cell_m).ceil() as usize + 2;
        let states = explored.window(pad);
        let drivable = explored.traversable(&states, self.config.clearance_m);
        let Some(start) = nearest_free(&drivable, p, 0.4) else {
            self.phase = AgentPhase::Stuck;
            return Ok(self.turn());
        };
        if self.goal_located() {
            let nearest = self
                .goal_points
                .iter()
                .map(|g| g.distance(p))
                .fold(f32::INFINITY, f32::min);
            if nearest <= self.config.stop_distance_m {
                self.phase = AgentPhase::Stopping;
                return Ok(self.stop(pose));
            }
            let reach = (self.config.stop_distance_m - 0.15).max(0.1);
            if let Some(path) = self.plan_to_goal(&drivable, start, p, reach) {
                self.phase = AgentPhase::GoingToGoal;
                return Ok(self.follow(pose, &path, &drivable));
            }
        }
        match self.plan_to_frontier(&states, &drivable, start, p) {
            Some(path) => {
                self.phase = AgentPhase::Exploring;
                Ok(self.follow(pose, &path, &drivable))
            }
            None => {
                self.phase = AgentPhase::Stuck;
                Ok(self.turn())
            }
        }
    }

    fn turn(&self) -> Action {
        match self.mode {
            ActionMode::Discrete => Action::Discrete(DiscreteAction::TurnLeft),
            ActionMode::Continuous => Action::Velocity {
                linear_mps: 0.0,
                angular_radps: self.motion.max_angular_radps,
                stop: false,
            },
            // A waypoint at the robot: it stays (waypoints cannot turn in place).
            ActionMode::Waypoint => Action::Waypoint {
                x_m: self.last_xy.x,
                y_m: self.last_xy.y,
                stop: false,
            },
        }
    }

    fn stop(&self, pose: RobotPose) -> Action {
        let none = PlannedPath {
            waypoints: Vec::new(),
            goal: Vec2::ZERO,
        };
        expert_action_checked(self.mode, &self.motion, pose, &none, true, &|_, _| true)
    }

    fn follow(&self, pose: RobotPose, path: &PlannedPath, drivable: &OccupancyGrid) -> Action {
        expert_action_checked(self.mode, &self.motion, pose, path, false, &|a, b| {
            segment_is_free(drivable, a, b)
        })
    }

    /// Classifies every surface cell seen: the goal's points, and the pooled goal
    /// similarity of the frontier scores.
    fn classify(&mut self) -> Result<(), AgentError> {
        let Some(explored) = self.mapper.explored() else {
            return Ok(());
        };
        let points = explored.surface_points();
        let classes = self.mapper.classify(&points)?;
        let sims = self.mapper.goal_similarity(&points, &self.goal_objects)?;
        self.goal_points.clear();
        self.value.clear();
        for ((q, c), s) in points.iter().zip(&classes).zip(&sims) {
            if self.goal_objects.contains(&c.object) && c.similarity >= self.config.goal_min_similarity
            {
                self.goal_points.push(q.truncate());
            }
            let key = (
                (q.x / VALUE_CELL_M).floor() as i32,
                (q.y / VALUE_CELL_M).floor() as i32,
            );
            let v = self.value.entry(key).or_insert(f32::NEG_INFINITY);
            *v = v.max(*s);
        }
        Ok(())
    }

    /// The best pooled goal similarity within the frontier radius of `p` (0 without any).
    fn value_at(&self, p: Vec2) -> f32 {
        let r = (self.config.frontier_similarity_radius_m / VALUE_CELL_M).ceil() as i32;
        let (cx, cy) = (
            (p.x / VALUE_CELL_M).floor() as i32,
            (p.y / VALUE_CELL_M).floor() as i32,
        );
        let mut best = 0.0f32;
        for dy in -r..=r {
            for dx in -r..=r {
                if let Some(v) = self.value.get(&(cx + dx, cy + dy)) {
                    best = best.max(*v);
                }
            }
        }
        best
    }

    fn plan_to_goal(
        &self,
        drivable: &OccupancyGrid,
        start: Cell,
        p: Vec2,
        reach_m: f32,
    ) -> Option<PlannedPath> {
        let dist = distance_field(drivable, &[start]);
        let mut best: Option<(f32, Cell)> = None;
        for (i, d) in dist.data.iter().enumerate() {
            if !d.is_finite() || best.is_some_and(|(b, _)| *d >= b) {
                continue;
            }
            let c = dist.cell_of_index(i);
            let q = dist.cell_center(c);
            if self.goal_points.iter().any(|g| g.distance(q) <= reach_m) {
                best = Some((*d, c));
            }
        }
        let (_, goal) = best?;
        path_between(drivable, start, goal, p)
    }

    fn plan_to_frontier(
        &mut self,
        states: &crate::grid::Grid2<CellState>,
        drivable: &OccupancyGrid,
        start: Cell,
        p: Vec2,
    ) -> Option<PlannedPath> {
        let near_unknown = ExploredGrid::near_unknown(
            states,
            self.config.clearance_m + 1.5 * states.cell_m,
        );
        if let Some(t) = self.target
            && t.distance(p) <= REACHED_M
        {
            self.exhausted.push(t);
            self.target = None;
        }
        let dist = distance_field(drivable, &[start]);
        let w = self.config.frontier_similarity_weight_m;
        let mut best: Option<(f32, Cell)> = None;
        let mut keep_target = None;
        for (i, d) in dist.data.iter().enumerate() {
            if !d.is_finite() || !near_unknown.data[i] {
                continue;
            }
            let c = dist.cell_of_index(i);
            let q = dist.cell_center(c);
            if self
                .exhausted
                .iter()
                .any(|e| e.distance(q) <= EXHAUSTED_RADIUS_M)
            {
                continue;
            }
            if self.target.is_some_and(|t| t.distance(q) <= 0.1) {
                keep_target = Some(c);
            }
            let score = w * self.value_at(q) - d;
            if best.is_none_or(|(b, _)| score > b) {
                best = Some((score, c));
            }
        }
        // The current target stays while it is still a frontier (no swinging between two).
        let goal = match (keep_target, best) {
            (Some(c), _) => c,
            (None, Some((_, c))) => c,
            (None, None) => return None,
        };
        self.target = Some(dist.cell_center(goal));
        path_between(drivable, start, goal, p)
    }
}

/// The drivable cell nearest to `p` within `radius_m`.
fn nearest_free(grid: &OccupancyGrid, p: Vec2, radius_m: f32) -> Option<Cell> {
    let c = grid.cell_at(p)?;
    if grid.is_free(c) {
        return Some(c);
    }
    let r = (radius_m / grid.cell_m).ceil() as i64;
    let mut best: Option<(f32, Cell)> = None;
    for dy in -r..=r {
        for dx in -r..=r {
            let (x, y) = (c.0 as i64 + dx, c.1 as i64 + dy);
            if x < 0 || y < 0 {
                continue;
            }
            let n = (x as usize, y as usize);
            if !grid.is_free(n) {
                continue;
            }
            let d = grid.cell_center(n).distance(p);
            if d <= radius_m && best.is_none_or(|(b, _)| d < b) {
                best = Some((d, n));
            }
        }
    }
    best.map(|(_, n)| n)
}

/// The A* path from `start` to `goal`, shortcut in line of sight, from the robot at `p`.
fn path_between(grid: &OccupancyGrid, start: Cell, goal: Cell, p: Vec2) -> Option<PlannedPath> {
    let cells = astar(grid, start, goal)?;
    let cells = smooth_path(grid, &cells);
    let mut waypoints: Vec<Vec2> = cells.iter().map(|&c| grid.cell_center(c)).collect();
    if waypoints.first().is_some_and(|w| w.distance(p) > 1e-3) {
        waypoints.insert(0, p);
    }
    let end = *waypoints.last()?;
    Some(PlannedPath {
        waypoints,
        goal: end,
    })
}
