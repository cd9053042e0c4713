//! Goals: goal classes of a scene (objects grouped by label), their goal regions and geodesic
//! distance fields, and the paraphrase templates that turn them into text.

use std::path::PathBuf;

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::eval::QuerySpec;
use crate::grid::{Cell, Grid2};
use crate::scene::SceneRoom;

use super::episodes::NavEpisode;

/// Options of one `reset`.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ResetOptions {
    /// Switch to this scene (any format [`crate::scene::load_scene`] reads; a relative path is
    /// relative to the working directory) before the episode; it stays the env's scene for the
    /// next resets. Loaded scenes are kept (the last [`super::SCENE_CACHE_SIZE`]), so switching
    /// back is cheap. `None`: the current scene.
    pub scene: Option<PathBuf>,
    /// Scene name inside a dataset (with `scene`) [none: the only/first one].
    pub scene_name: Option<String>,
    /// Goal text; its goal objects are those whose label occurs in it (case-insensitive).
    pub goal: Option<String>,
    /// Goal class by label (the text is then drawn from the templates).
    pub goal_label: Option<String>,
    /// Replay a fixed episode (its scene, start pose, goal class and text; `scene`, `goal`
    /// and `goal_label` are then ignored): one given in full, or the index of one in the
    /// env's set (spec field `task.episodes_file`).
    pub episode: Option<EpisodeChoice>,
}

/// The episode a reset replays ([`ResetOptions::episode`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum EpisodeChoice {
    /// The episode at this index of the env's set.
    Index(usize),
    /// This episode (paths relative to the working directory).
    Episode(Box<NavEpisode>),
}

/// What an episode's goal is: every object of one label (a goal class), one object (an
/// instance goal, "the lamp next to the bed") or the rooms of one kind (a room goal, "go to the
/// kitchen": `rooms` non-empty, `instance_ids` empty).
#[derive(Clone, Debug, PartialEq)]
pub struct GoalClass {
    /// The label (a room goal: the room kind, "kitchen").
    pub label: String,
    /// Instance ids of its objects.
    pub instance_ids: Vec<u32>,
    /// Descriptions of its objects (those that have one).
    pub descriptions: Vec<String>,
    /// Free navigation cells whose centre lies within the success distance of one of its
    /// objects' surfaces.
    pub region: Vec<Cell>,
    /// Per cell of `region`: the distance from its centre to the nearest of the class's
    /// objects, metres (at most the success distance).
    pub region_distance_m: Vec<f32>,
    /// Geodesic distance (metres) from every cell to the region; infinite where unreachable.
    pub field: Grid2<f32>,
    /// A room goal's rooms (success: stopping inside one); empty for an object goal.
    pub rooms: Vec<SceneRoom>,
}

impl GoalClass {
    /// How far from the goal (its objects' surfaces, or a room goal's rooms) a stop succeeds:
    /// `success_distance_m` for objects, 0 (inside) for rooms.
    pub fn success_radius_m(&self, success_distance_m: f32) -> f32 {
        if self.rooms.is_empty() {
            success_distance_m
        } else {
            0.0
        }
    }

    /// A goal text for this class: one of `phrasings` that lists its label when there is any
    /// (drawn uniformly), else one drawn from `templates` (see [`Self::sample_text`]).
    pub fn sample_phrasing(
        &self,
        phrasings: &[QuerySpec],
        templates: &[String],
        rng: &mut impl Rng,
    ) -> String {
        let label = self.label.to_lowercase();
        let usable: Vec<&QuerySpec> = phrasings
            .iter()
            .filter(|q| {
                q.labels
                    .iter()
                    .flatten()
                    .any(|l| l.trim().to_lowercase() == label)
            })
            .collect();
        if usable.is_empty() {
            return self.sample_text(templates, rng);
        }
        usable[rng.random_range(0..usable.len())].text.clone()
    }

    /// A goal text for this class drawn from `templates`.
    pub fn sample_text(&self, templates: &[String], rng: &mut impl Rng) -> String {
        let usable: Vec<&String> = templates
            .iter()
            .filter(|t| !t.contains("{description}") || !self.descriptions.is_empty())
            .collect();
        if usable.is_empty() {
            return format!("go to the {}", self.label);
        }
        let t = usable[rng.random_range(0..usable.len())];
        let mut text = t.replace("{label}", &self.label.replace('_', " "));
        if text.contains("{description}") {
            let d = &self.descriptions[rng.random_range(0..self.descriptions.len())];
            text = text.replace(
                "{description}",
                d.trim_start_matches("a ").trim_start_matches("an "),
            );
        }
        text
    }
}
