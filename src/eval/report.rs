//! [`HarnessReport`]: per-planner rows (Tables I and II plus ground-truth metrics), the raw
//! records, markdown, and the files of a report folder.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::store::write_file;

use crate::math::Vec2;

use super::config::HarnessConfig;
use super::error::EvalError;
use super::plot::{PlotData, write_pictures};
use super::queries::QueryGoal;

/// One planner's plan in one episode.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanRecord {
    /// Waypoints (empty when the plan failed; drawn in the pictures, not in the JSON).
    #[serde(skip)]
    pub waypoints: Vec<Vec2>,
    /// Path length, metres; `None` when the plan failed.
    pub length_m: Option<f32>,
    /// Separate collisions of the path in the true scene (rapier sweep).
    pub collisions: usize,
    /// Where the path first touches the true scene, and what.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_contact: Option<FirstContact>,
    /// Why the plan failed.
    pub error: Option<String>,
    /// Planning time, seconds.
    pub seconds: f64,
}

/// The first contact of a path with the true scene.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FirstContact {
    /// The robot's position `(x, y)` at the contact, metres.
    pub at: [f32; 2],
    /// Label of the object touched (`floor` for the floor plane).
    pub label: String,
}

/// One start/goal pair of Table I.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairRecord {
    /// Start `(x, y)`, metres.
    pub start: [f32; 2],
    /// Goal `(x, y)`, metres.
    pub goal: [f32; 2],
    /// Geodesic distance on the true free space, metres.
    pub geodesic_m: Option<f32>,
    /// One plan per planner, in the order of [`HarnessReport::planners`].
    pub plans: Vec<PlanRecord>,
}

/// One query episode of Table II.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct QueryRecord {
    /// The query text.
    pub query: String,
    /// Scene labels of its targets (given with the query, or those its text contains).
    pub labels: Vec<String>,
    /// Whether its text names none of `labels` (a paraphrase, "a place to take a nap") rather
    /// than one of them (a label query, "the bed").
    pub paraphrase: bool,
    /// What its success is judged against: any object of `labels`, one instance, or a room.
    #[serde(default)]
    pub goal: QueryGoal,
    /// An instance goal's target objects (instance ids); empty for other goals.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub instance_ids: Vec<u32>,
    /// The room kind of a room goal, or of an instance goal in a room ("the plant in the
    /// bedroom").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub room: Option<String>,
    /// Start `(x, y)`, metres.
    pub start: [f32; 2],
    /// Geodesic distance to the nearest success position, metres.
    pub geodesic_m: Option<f32>,
    /// One plan per planner.
    pub plans: Vec<PlanRecord>,
    /// The map's similarity to the query at each plan's final waypoint (best over heights).
    pub scores: Vec<Option<f32>>,
    /// ObjectNav success of each plan (`None` without a plan).
    pub successes: Vec<Option<bool>>,
}

/// One planner's results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlannerRow {
    /// Planner name.
    pub name: String,
    /// Table I: mean of length / best length of the pair, over the pairs it solved.
    pub length_ratio: Option<f64>,
    /// Table II: mean of score / best score of the episode, scores (cosine similarities)
    /// mapped to [0, 1] by `(1 + c) / 2` first.
    pub semantic_ratio: Option<f64>,
    /// Table I pairs it failed to plan.
    pub failed_plans: usize,
    /// Queries it failed to plan.
    pub failed_queries: usize,
    /// Plans asked of it.
    pub plans: usize,
    /// Fraction of its paths that collide in the true scene.
    pub collision_rate: f64,
    /// Collisions per metre driven over its paths.
    pub collisions_per_m: f64,
    /// ObjectNav success rate on the queries.
    pub success: Option<f64>,
    /// SPL on the queries.
    pub spl: Option<f64>,
    /// Success rate on the label queries (their text names a target label).
    pub label_success: Option<f64>,
    /// SPL on the label queries.
    pub label_spl: Option<f64>,
    /// Success rate on the paraphrases (their text names no target label).
    pub paraphrase_success: Option<f64>,
    /// SPL on the paraphrases.
    pub paraphrase_spl: Option<f64>,
    /// Success rate on the instance goals ("the lamp next to the bed": that lamp only).
    #[serde(default)]
    pub instance_success: Option<f64>,
    /// SPL on the instance goals.
    #[serde(default)]
    pub instance_spl: Option<f64>,
    /// Success rate on the room goals ("go to the kitchen": stopping inside one).
    #[serde(default)]
    pub room_success: Option<f64>,
    /// SPL on the room goals.
    #[serde(default)]
    pub room_spl: Option<f64>,
    /// Mean planning time, seconds.
    pub plan_time_s: f64,
    /// Longest planning time, seconds.
    pub max_plan_time_s: f64,
    /// Time to build its grid (once per map), seconds.
    pub build_time_s: f64,
}

/// The harness's result.
#[derive(Clone, Debug, Serialize)]
pub struct HarnessReport {
    /// Scene name.
    pub scene: String,
    /// The config it ran with.
    pub config: HarnessConfig,
    /// Free cells of the true floor starts and goals were drawn from.
    pub free_cells: usize,
    /// One row per planner.
    pub planners: Vec<PlannerRow>,
    /// Table I records.
    pub pairs: Vec<PairRecord>,
    /// Table II records.
    pub queries: Vec<QueryRecord>,
    /// The fraction of the true free area (robot centres, `plot_cell_m` cells) the first grid
    /// planner's grid blocks: passages and room space the map closes. `None` without a grid
    /// planner.
    pub free_space_closed: Option<f64>,
    /// The fraction of the truly blocked area the first grid planner's grid calls free.
    pub free_space_opened: Option<f64>,
    /// What the pictures are drawn from.
    #[serde(skip)]
    pub(crate) plot: PlotData,
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{v:.digits$}"))
}

impl HarnessReport {
    /// The row of planner `name`.
    pub fn row(&self, name: &str) -> Option<&PlannerRow> {
        self.planners.iter().find(|r| r.name == name)
    }

    /// The report as markdown: Table I, Table II and the ground-truth metrics.
    pub fn markdown(&self) -> String {
        let mut s = format!("# Planner evaluation: {}\n\n", self.scene);
        s += &format!(
            "{} start/goal pairs (seed {}), {} query episodes; starts and goals on {} free cells \
             of the true floor ({} m grid).\n\n",
            self.pairs.len(),
            self.config.seed,
            self.queries.len(),
            self.free_cells,
            self.config.geodesic_cell_m
        );
        s += "## Table I: path length over the best planner of each pair (lower is better)\n\n";
        s += "| planner | length ratio | failed plans |\n|---|---|---|\n";
        for r in &self.planners {
            s += &format!(
                "| {} | {} | {} / {} |\n",
                r.name,
                fmt_opt(r.length_ratio, 3),
                r.failed_plans,
                self.pairs.len()
            );
        }
        s += "\n## Table II: map similarity at the final waypoint over the best planner (higher is better)\n\n";
        s += "Similarity: the map's cosine similarity to the query, best over the sample heights, mapped to [0, 1] by (1 + c) / 2.\n\n";
        s += "| planner | semantic ratio | failed queries |\n|---|---|---|\n";
        for r in self
            .planners
            .iter()
            .filter(|r| r.semantic_ratio.is_some() || r.success.is_some())
        {
            s += &format!(
                "| {} | {} | {} / {} |\n",
                r.name,
                fmt_opt(r.semantic_ratio, 3),
                r.failed_queries,
                self.queries.len()
            );
        }
        s += "\n## Against ground truth\n\n";
        s += "Collisions: every path swept with the robot's collider (rapier) through the true \
              scene, in pieces of 0.1 m; ObjectNav success: final waypoint within ";
        s += &format!(
            "{} m of an object with the queried label, where the robot fits and reachable; SPL \
             against the geodesic on the true free space.\n\n",
            self.config.success_radius_m
        );
        s += "| planner | collision rate | collisions / m | success | SPL | plan time (mean / max) | grid build |\n|---|---|---|---|---|---|---|\n";
        for r in &self.planners {
            s += &format!(
                "| {} | {:.3} | {:.4} | {} | {} | {:.3} s / {:.3} s | {:.2} s |\n",
                r.name,
                r.collision_rate,
                r.collisions_per_m,
                fmt_opt(r.success, 3),
                fmt_opt(r.spl, 3),
                r.plan_time_s,
                r.max_plan_time_s,
                r.build_time_s
            );
        }
        let of_goal = |goal: QueryGoal| self.queries.iter().filter(move |q| q.goal == goal);
        let paraphrases = of_goal(QueryGoal::Category)
            .filter(|q| q.paraphrase)
            .count();
        s += "\n## Open vocabulary: label queries and paraphrases\n\n";
        s += &format!(
            "Success and SPL as above, split into {} label-query episodes (the text names a \
             target label, \"the bed\") and {} paraphrase episodes (it names none, \"a place \
             to take a nap\").\n\n",
            of_goal(QueryGoal::Category).count() - paraphrases,
            paraphrases
        );
        s += "| planner | label success | label SPL | paraphrase success | paraphrase SPL |\n|---|---|---|---|---|\n";
        for r in self.planners.iter().filter(|r| r.success.is_some()) {
            s += &format!(
                "| {} | {} | {} | {} | {} |\n",
                r.name,
                fmt_opt(r.label_success, 3),
                fmt_opt(r.label_spl, 3),
                fmt_opt(r.paraphrase_success, 3),
                fmt_opt(r.paraphrase_spl, 3)
            );
        }
        let (instances, rooms) = (
            of_goal(QueryGoal::Instance).count(),
            of_goal(QueryGoal::Room).count(),
        );
        if instances + rooms > 0 {
            s += "\n## Instance and room goals\n\n";
            s += &format!(
                "{instances} instance-goal episodes (one object by its relation to another or \
                 to a room, \"the lamp next to the bed\", \"the plant in the bedroom\": \
                 success is stopping within the success radius of that object) and {rooms} \
                 room-goal episodes (\"go to the kitchen\": success is stopping inside a room \
                 of that kind).\n\n"
            );
            s += "| planner | instance success | instance SPL | room success | room SPL |\n|---|---|---|---|---|\n";
            for r in self.planners.iter().filter(|r| r.success.is_some()) {
                s += &format!(
                    "| {} | {} | {} | {} | {} |\n",
                    r.name,
                    fmt_opt(r.instance_success, 3),
                    fmt_opt(r.instance_spl, 3),
                    fmt_opt(r.room_success, 3),
                    fmt_opt(r.room_spl, 3)
                );
            }
        }
        s += "\n## Pictures\n\n- `pairs.png`: the first pairs, every planner's path on the true free space.\n";
        for (i, q) in self.plot.query_plots.iter().enumerate() {
            s += &format!(
                "- `query_{i}.png`: \"{}\", the map's similarity heat map (blue low, red high) with every planner's paths.\n",
                q.query
            );
        }
        if let Some((closed, opened)) = self.plot.free_space_agreement() {
            s += &format!(
                "- `free_space.png`: the {} planner's free space (robot centres) against the truth's: white free in both, dark grey blocked in both, red free in truth but closed on the map ({:.1} % of the true free area), blue blocked in truth but open on the map ({:.1} %); the first pairs' paths of that planner on top.\n",
                self.planners
                    .get(1)
                    .map_or("first grid", |r| r.name.as_str()),
                100.0 * closed,
                100.0 * opened
            );
        }
        s += "\nColours: ";
        let names: Vec<String> = self
            .planners
            .iter()
            .enumerate()
            .map(|(i, r)| format!("{} {}", super::plot::colour_name(i), r.name))
            .collect();
        s += &names.join(", ");
        s += ".\n";
        s
    }

    /// Writes `report.md`, `report.json` and the PNGs into `dir` (created if missing) and
    /// returns the files written.
    ///
    /// # Errors
    /// [`EvalError::Write`] naming the file.
    pub fn write_to(&self, dir: &Path) -> Result<Vec<PathBuf>, EvalError> {
        std::fs::create_dir_all(dir).map_err(|e| EvalError::write(dir, e))?;
        let mut files = Vec::new();
        let md = dir.join("report.md");
        write_file(&md, self.markdown().as_bytes())
            .map_err(|e| EvalError::write(&e.path, e.source))?;
        files.push(md);
        let json = dir.join("report.json");
        let text = serde_json::to_string_pretty(self).map_err(|e| EvalError::write(&json, e))?;
        write_file(&json, text.as_bytes()).map_err(|e| EvalError::write(&e.path, e.source))?;
        files.push(json);
        files.extend(write_pictures(&self.plot, dir)?);
        Ok(files)
    }
}
