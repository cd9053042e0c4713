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
use std::time::Instant;

use crate::embed::Embedder;
use crate::env::{
    Action, ActionMode, DiscreteAction, EnvError, NavEnv, Observation, expert_action_checked,
};
use crate::grid::{Cell, OccupancyGrid, astar, distance_field, segment_is_free, smooth_path};
use crate::map::ObjectInfo;
use crate::math::Vec2;
use crate::physics::{RobotConfig, RobotPose, wrap_angle};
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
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
    /// The pose the last forward action started from, when the last action was one.
    last_forward_from: Option<RobotPose>,
    timings: AgentTimings,
    trace: Vec<AgentStep>,
    best_similarity: f32,
}

/// One step of the agent, as recorded in its trace.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AgentStep {
    /// What it did.
    pub phase: AgentPhase,
    /// The reported pose it acted from, `[x_m, y_m, yaw_rad]`.
    pub pose: [f32; 3],
    /// Surface cells the map classified as the goal (at the last classification).
    pub goal_cells: usize,
    /// The best goal similarity of any surface cell (at the last classification).
    pub best_similarity: f32,
    /// The frontier it was heading for, if exploring.
    pub target: Option<[f32; 2]>,
}

/// Where the agent's steps spent their wall time, milliseconds summed over the steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AgentTimings {
    /// Steps timed.
    pub steps: u64,
    /// Back-projection, carving, the replay and the trainer's data update.
    pub frame_ms: f64,
    /// Optimizer steps.
    pub train_ms: f64,
    /// Classifying the surfaces seen (network queries).
    pub classify_ms: f64,
    /// Drivable grid, frontiers, distance field and A*.
    pub plan_ms: f64,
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
            last_forward_from: None,
            timings: AgentTimings::default(),
            trace: Vec::new(),
            best_similarity: f32::NEG_INFINITY,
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

    /// Every step so far.
    pub fn trace(&self) -> &[AgentStep] {
        &self.trace
    }

    /// Where the steps so far spent their time.
    pub fn timings(&self) -> AgentTimings {
        self.timings
    }

    /// The objects (indices into the mapper's) the goal text means.
    pub fn goal_objects(&self) -> &[usize] {
        &self.goal_objects
    }

    /// The surface points the map classified as the goal at its last classification.
    pub fn goal_points(&self) -> &[Vec2] {
        &self.goal_points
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
        let action = self.decide(obs)?;
        self.trace.push(AgentStep {
            phase: self.phase,
            pose: obs.pose,
            goal_cells: self.goal_points.len(),
            best_similarity: self.best_similarity,
            target: (self.phase == AgentPhase::Exploring)
                .then(|| self.target.map(|t| t.to_array()))
                .flatten(),
        });
        self.last_forward_from = matches!(action, Action::Discrete(DiscreteAction::MoveForward))
            .then(|| RobotPose::new(obs.pose[0], obs.pose[1], obs.pose[2]));
        Ok(action)
    }

    fn decide(&mut self, obs: &Observation) -> Result<Action, AgentError> {
        let t0 = Instant::now();
        let ids = obs.class_id.as_ref().ok_or_else(|| {
            AgentError::Observation("no class ids (spec field `sensor.class` is off)".into())
        })?;
        let [x, y, yaw] = obs.pose;
        let p = Vec2::new(x, y);
        self.last_xy = p;
        // A forward step that did not move the robot hit something: a bump where it would
        // have gone.
        if let Some(from) = self.last_forward_from
            && Vec2::new(from.x, from.y).distance(p) < 0.25 * self.motion.forward_m
        {
            let ahead = Vec2::new(from.yaw.cos(), from.yaw.sin());
            let side = ahead.perp();
            let at = p + ahead * (self.robot_radius_m + 0.05);
            for k in -4..=4 {
                self.mapper
                    .mark_obstacle(at + side * (0.05 * k as f32), self.floor_z)?;
            }
        }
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
        let train_ms = self.mapper.observe(frame, yaw, self.floor_z)?;
        self.steps += 1;
        self.timings.steps += 1;
        self.timings.train_ms += train_ms;
        self.timings.frame_ms += t0.elapsed().as_secs_f64() * 1000.0 - train_ms;
        let pose = RobotPose::new(x, y, yaw);
        if self.steps <= self.config.initial_turns && self.mode != ActionMode::Waypoint {
            self.phase = AgentPhase::LookingAround;
            return Ok(self.turn());
        }
        if self.steps.is_multiple_of(self.config.classify_every_steps) || self.value.is_empty() {
            let t = Instant::now();
            self.classify()?;
            self.timings.classify_ms += t.elapsed().as_secs_f64() * 1000.0;
        }
        let t = Instant::now();
        let action = self.plan(p, pose);
        self.timings.plan_ms += t.elapsed().as_secs_f64() * 1000.0;
        Ok(action)
    }

    fn plan(&mut self, p: Vec2, pose: RobotPose) -> Action {
        let Some(explored) = self.mapper.explored() else {
            return self.turn();
        };
        let pad = (self.config.clearance_m / explored.config().cell_m).ceil() as usize + 2;
        let states = explored.window(pad);
        let drivable = explored.traversable(&states, self.config.clearance_m);
        // Where the robot's body physically fits (its radius and 2 cm): no forward step ever
        // ends outside it.
        let fits = explored.traversable(&states, self.robot_radius_m + 0.02);
        let Some(start) = nearest_free(&drivable, p, 0.4) else {
            self.phase = AgentPhase::Stuck;
            return self.turn();
        };
        if self.goal_located() {
            let nearest = self
                .goal_points
                .iter()
                .map(|g| g.distance(p))
                .fold(f32::INFINITY, f32::min);
            if nearest <= self.config.stop_distance_m {
                self.phase = AgentPhase::Stopping;
                return self.stop(pose);
            }
            let reach = (self.config.stop_distance_m - 0.15).max(0.1);
            if let Some(path) = self.plan_to_goal(&drivable, start, p, reach) {
                self.phase = AgentPhase::GoingToGoal;
                return self.follow(pose, &path, &drivable, &fits);
            }
        }
        match self.plan_to_frontier(&states, &drivable, start, p) {
            Some(path) => {
                self.phase = AgentPhase::Exploring;
                self.follow(pose, &path, &drivable, &fits)
            }
            None => {
                self.phase = AgentPhase::Stuck;
                self.turn()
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

    /// The action along `path`: discrete steps by [`discrete_follow`] (a forward step only
    /// when it ends where the robot fits), other modes by [`expert_action_checked`].
    fn follow(
        &self,
        pose: RobotPose,
        path: &PlannedPath,
        drivable: &OccupancyGrid,
        fits: &OccupancyGrid,
    ) -> Action {
        match self.mode {
            ActionMode::Discrete => Action::Discrete(discrete_follow(
                pose,
                path,
                &self.motion,
                &|a, b| segment_is_free(drivable, a, b),
                &|a, b| {
                    let mid = 0.5 * (a + b);
                    [mid, b]
                        .iter()
                        .all(|q| fits.cell_at(*q).is_some_and(|c| fits.is_free(c)))
                },
            )),
            _ => expert_action_checked(self.mode, &self.motion, pose, path, false, &|a, b| {
                segment_is_free(drivable, a, b)
            }),
        }
    }

    /// Classifies every surface cell seen: the goal's points, and the pooled goal
    /// similarity of the frontier scores.
    fn classify(&mut self) -> Result<(), AgentError> {
        let Some(explored) = self.mapper.explored() else {
            return Ok(());
        };
        // Each group (surfaces in the robot's band, floor-level, above the robot) within its
        // share of the budget: two thirds for the band, a sixth each for the others.
        let [band, floor, high] = explored.semantic_points();
        let max = self.config.classify_max_points;
        let mut points = Vec::new();
        for (group, budget) in [
            (band, max - 2 * (max / 6)),
            (floor, max / 6),
            (high, max / 6),
        ] {
            let stride = group.len().div_ceil(budget.max(1)).max(1);
            points.extend(group.into_iter().step_by(stride));
        }
        let classes = self.mapper.classify(&points)?;
        let sims = self.mapper.goal_similarity(&points, &self.goal_objects)?;
        self.goal_points.clear();
        self.value.clear();
        self.best_similarity = sims.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        for ((q, c), s) in points.iter().zip(&classes).zip(&sims) {
            if self.goal_objects.contains(&c.object)
                && c.similarity >= self.config.goal_min_similarity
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
        let near_unknown =
            ExploredGrid::near_unknown(states, self.config.clearance_m + 1.5 * states.cell_m);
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

/// The discrete action along `path` from `pose`: head for the first waypoint more than 10 cm
/// away. Of the headings the robot can reach by whole turns, those whose forward step is
/// `preferred` (on the drivable grid), else those where it is at least `allowed` (the robot
/// fits where it ends), are candidates; the one closest to the waypoint's direction (within
/// a quarter turn) wins: forward when it is the current heading, else a turn towards it.
/// Never a forward step into what the map shows; a left turn when no heading qualifies. The
/// choice depends only on the headings, so the robot never swings between two turns.
pub fn discrete_follow(
    pose: RobotPose,
    path: &PlannedPath,
    motion: &crate::env::MotionConfig,
    preferred: &dyn Fn(Vec2, Vec2) -> bool,
    allowed: &dyn Fn(Vec2, Vec2) -> bool,
) -> DiscreteAction {
    let p = Vec2::new(pose.x, pose.y);
    let Some(target) = path.waypoints.iter().copied().find(|w| w.distance(p) > 0.1) else {
        return DiscreteAction::TurnLeft;
    };
    let d = target - p;
    let desired = d.y.atan2(d.x);
    let turn = motion.turn_deg.to_radians().max(1e-3);
    let n = ((std::f32::consts::PI / turn).floor() as i32).max(1);
    let step = |k: i32| {
        let h = pose.yaw + k as f32 * turn;
        (h, p + Vec2::new(h.cos(), h.sin()) * motion.forward_m)
    };
    for check in [preferred, allowed] {
        let mut best: Option<(f32, i32)> = None;
        for k in -n..=n {
            let (h, ahead) = step(k);
            let off = wrap_angle(desired - h).abs();
            // Ties (a waypoint exactly between two headings) go to the smaller turn.
            let cost = off + 1e-4 * k.abs() as f32;
            if off <= std::f32::consts::FRAC_PI_2
                && check(p, ahead)
                && best.is_none_or(|(c, _)| cost < c)
            {
                best = Some((cost, k));
            }
        }
        if let Some((_, k)) = best {
            return match k.cmp(&0) {
                std::cmp::Ordering::Equal => DiscreteAction::MoveForward,
                std::cmp::Ordering::Less => DiscreteAction::TurnRight,
                std::cmp::Ordering::Greater => DiscreteAction::TurnLeft,
            };
        }
    }
    DiscreteAction::TurnLeft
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
