//! Episode sampling: [`NavEnv::reset`], drawing a goal and a free start, starting an episode.

use std::path::PathBuf;

use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::state::{Episode, NavEnv};
use crate::env::episodes::{
    DEFAULT_DATASET, EpisodeInfo, IN_MEMORY_SCENE, Instruction, NavEpisode, ObjectGoal,
    habitat_from_usanet, habitat_rotation_from_yaw, view_points,
};
use crate::env::error::{EnvError, Result};
use crate::env::goal::{GoalClass, ResetOptions};
use crate::env::house_split::HOUSES_DATASET;
use crate::env::observation::{Observation, StepInfo};
use crate::grid::Cell;
use crate::math::{Vec2, Vec3};
use crate::physics::RobotPose;
use crate::sensor::{NoiseConfig, NoiseModel};

/// Tries to find a free start pose.
const START_TRIES: usize = 1000;

impl NavEnv {
    /// Starts an episode. `seed` re-seeds the env's generator (same seed, same episode);
    /// `None` continues from it.
    ///
    /// With [`ResetOptions::episode`], or when the spec names an episode set
    /// (`task.episodes_file`) and the options name no scene, goal or label, the episode is
    /// replayed from the set: its scene (switched to unless current), start pose, goal class
    /// (`object_category`) and goal text. Successive resets walk the set in order; a reset
    /// with a seed `s` goes to episode `s mod len`. The seed still seeds the sensor noise.
    ///
    /// # Errors
    /// [`EnvError::UnknownGoal`] for a goal naming no object, [`EnvError::NoStart`];
    /// [`EnvError::EpisodesIo`], [`EnvError::EpisodeFormat`], [`EnvError::NoSuchEpisode`]
    /// for episode sets.
    pub fn reset(
        &mut self,
        seed: Option<u64>,
        options: &ResetOptions,
    ) -> Result<(Observation, StepInfo)> {
        if let Some(s) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(s);
        }
        let (goal, goal_text, pose) = match self.episode_to_replay(seed, options)? {
            Some(ep) => self.replay_setup(&ep)?,
            None => {
                match &options.scene {
                    Some(path) => self.switch_scene(path.clone(), options.scene_name.clone())?,
                    None => self.draw_house(seed)?,
                }
                self.draw_episode(options)?
            }
        };
        self.start_episode(goal, goal_text, pose)
    }

    /// Draws a fresh episode as `reset(Some(seed), &ResetOptions::default())` does in an env
    /// without an episode set (same goal, text and start pose), without rendering: a
    /// [`NavEpisode`] of the current scene whose `goals` hold the goal objects with their
    /// view points. The env's episode is unchanged, its generator re-seeded.
    ///
    /// # Errors
    /// As [`NavEnv::reset`].
    pub fn sample_episode(&mut self, seed: u64) -> Result<NavEpisode> {
        self.sample_episode_with(seed, &ResetOptions::default())
    }

    /// [`Self::sample_episode`] with reset `options` (a goal text or label, as
    /// `reset(Some(seed), options)` draws it; no scene or episode). An instance or room goal
    /// ("the lamp next to the bed", "go to the kitchen") is written as such
    /// ([`NavEpisode::goal_object_id`], [`NavEpisode::goal_room`]).
    ///
    /// # Errors
    /// As [`NavEnv::reset`].
    pub fn sample_episode_with(&mut self, seed: u64, options: &ResetOptions) -> Result<NavEpisode> {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        let (goal, goal_text, pose) = self.draw_episode(options)?;
        let ctx = self.ctx.clone();
        // Scene paths canonical where they exist (as a written and read set holds them).
        let canonical = |p: &PathBuf| {
            p.canonicalize()
                .unwrap_or_else(|_| p.clone())
                .to_string_lossy()
                .into_owned()
        };
        let (scene_id, scene_dataset_config) = match (&self.spec.scene.path, &self.spec.scene.name)
        {
            _ if self.house().is_some() => (self.scene_id(), HOUSES_DATASET.to_string()),
            (None, _) => (IN_MEMORY_SCENE.to_string(), DEFAULT_DATASET.to_string()),
            (Some(p), None) => (canonical(p), DEFAULT_DATASET.into()),
            (Some(p), Some(n)) => (n.clone(), canonical(p)),
        };
        let floor_z = ctx.floor_z();
        let (goal_object_id, goal_room) = ctx.goal_reference(&goal);
        Ok(NavEpisode {
            episode_id: seed.to_string(),
            scene_id,
            scene_dataset_config,
            start_position: habitat_from_usanet(Vec3::new(pose.x, pose.y, floor_z)),
            start_rotation: habitat_rotation_from_yaw(pose.yaw),
            info: EpisodeInfo {
                geodesic_distance: ctx.geodesic_m(&goal.field, Vec2::new(pose.x, pose.y)),
                seed: Some(seed),
                ..EpisodeInfo::default()
            },
            object_category: goal.label.clone(),
            instruction: Some(Instruction {
                instruction_text: goal_text,
            }),
            goals: self.goals_of(&goal),
            goal_object_id,
            goal_room,
        })
    }

    /// The goal objects of `class` in Habitat's form: bounds centre and view points (the
    /// centres of the free cells within the success distance of each object, facing it).
    pub fn goals_of(&self, class: &GoalClass) -> Vec<ObjectGoal> {
        let ctx = &self.ctx;
        let grid = ctx.grid();
        class
            .instance_ids
            .iter()
            .filter_map(|&id| {
                let o = ctx.scene().object_by_id(id)?;
                let (lo, hi) = o.bounds()?;
                let centre = 0.5 * (lo + hi);
                let cells = ctx.object_region(id).iter().map(|&c| grid.cell_center(c));
                Some(ObjectGoal {
                    position: habitat_from_usanet(centre),
                    radius: None,
                    object_id: id,
                    object_name: o.name.clone(),
                    object_category: o.label.clone(),
                    view_points: view_points(cells, ctx.floor_z(), centre),
                })
            })
            .collect()
    }

    /// The goal class, goal text and start pose of a fresh episode (options' goal, label or
    /// the spec's goal, else a class drawn uniformly; a start drawn uniformly).
    fn draw_episode(&mut self, options: &ResetOptions) -> Result<(GoalClass, String, RobotPose)> {
        let ctx = self.ctx.clone();
        let (goal, goal_text) = if let Some(text) =
            options.goal.as_ref().or(self.spec.task.goal.as_ref())
        {
            (ctx.class_for_text(text, &self.encoder)?, text.clone())
        } else {
            let class = if let Some(label) = &options.goal_label {
                ctx.classes()
                    .iter()
                    .find(|c| &c.label == label)
                    .cloned()
                    .ok_or_else(|| EnvError::UnknownGoal {
                        goal: label.clone(),
                        labels: ctx.labels().join(", "),
                    })?
            } else {
                let classes = ctx.classes();
                if classes.is_empty() {
                    return Err(EnvError::UnknownGoal {
                        goal: "<sampled>".into(),
                        labels: String::new(),
                    });
                }
                classes[self.rng.random_range(0..classes.len())].clone()
            };
            let text =
                class.sample_phrasing(&self.phrasings, &self.spec.task.templates, &mut self.rng);
            (class, text)
        };
        let pose = self.sample_start(&goal)?;
        Ok((goal, goal_text, pose))
    }

    /// Starts the episode (noise drawn from the generator) and observes.
    fn start_episode(
        &mut self,
        goal: GoalClass,
        goal_text: String,
        pose: RobotPose,
    ) -> Result<(Observation, StepInfo)> {
        let ctx = self.ctx.clone();
        let noise_config = NoiseConfig::preset(&self.spec.sensor.noise)?;
        let noise_active = noise_config != NoiseConfig::none();
        let noise = NoiseModel::new(noise_config.with_seed(self.rng.next_u64()))?;
        let embedding = self.encoder.embed(&goal_text)?;
        let p = Vec2::new(pose.x, pose.y);
        let geodesic = ctx.geodesic_m(&goal.field, p);
        let info = StepInfo {
            goal_text: goal_text.clone(),
            goal_label: goal.label.clone(),
            geodesic_distance_m: geodesic,
            start_geodesic_m: geodesic.unwrap_or(0.0),
            distance_to_goal_m: ctx.distance_to_goal(p, &goal),
            scene_id: self.scene_id(),
            split: self
                .house()
                .map(|h| h.split.name().to_string())
                .unwrap_or_default(),
            ..StepInfo::default()
        };
        self.episode = Some(Episode {
            goal,
            goal_text,
            embedding,
            pose,
            noise,
            noise_active,
            info,
            done: false,
            stop_streak: 0,
        });
        let obs = self.observe()?;
        let info = self
            .episode
            .as_ref()
            .map(|e| e.info.clone())
            .unwrap_or_default();
        Ok((obs, info))
    }

    fn sample_start(&mut self, goal: &GoalClass) -> Result<RobotPose, EnvError> {
        let grid = self.ctx.grid();
        let candidates: Vec<Cell> = (0..grid.data.len())
            .filter(|&i| {
                !grid.data[i] && goal.field.data[i].is_finite() && goal.field.data[i] > 0.0
            })
            .map(|i| grid.cell_of_index(i))
            .collect();
        if candidates.is_empty() {
            return Err(EnvError::Unreachable {
                label: goal.label.clone(),
                from: None,
            });
        }
        let success = self.spec.task.success_distance_m;
        for _ in 0..START_TRIES {
            let c = candidates[self.rng.random_range(0..candidates.len())];
            let centre = grid.cell_center(c);
            let half = 0.5 * grid.cell_m;
            let x = centre.x + self.rng.random_range(-half..half);
            let y = centre.y + self.rng.random_range(-half..half);
            let yaw = self
                .rng
                .random_range(-std::f32::consts::PI..std::f32::consts::PI);
            let pose = RobotPose::new(x, y, yaw);
            let free = self
                .ctx
                .physics()
                .contacts_at(pose)
                .map(|c| c.is_empty())
                .unwrap_or(false);
            if free
                && self.ctx.distance_to_goal(Vec2::new(x, y), goal) > goal.success_radius_m(success)
                && self.ctx.geodesic_m(&goal.field, Vec2::new(x, y)).is_some()
            {
                return Ok(pose);
            }
        }
        Err(EnvError::NoStart { tries: START_TRIES })
    }
}
