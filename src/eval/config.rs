//! [`HarnessConfig`]: what the harness evaluates and how.

use serde::{Deserialize, Serialize};

use crate::plan::{GradientPlannerConfig, GridPlannerConfig};
use crate::scene::Scene;
use crate::sensor::OccupancyConfig;

use super::error::EvalError;
use super::queries::{QuerySpec, ResolvedQuery, is_paraphrase, object_labels, shipped_paraphrases};
use super::structured_queries::{StructuredQueryCounts, instance_and_room_queries};

/// Harness settings. Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HarnessConfig {
    /// Random start/goal pairs of Table I [100].
    pub pairs: usize,
    /// Seed of the pairs and of the query starts [0].
    pub seed: u64,
    /// A goal is at least this fraction of the scene's floor diagonal from its start [0.1].
    pub min_goal_fraction: f32,
    /// Queries of Table II: plain strings, whose targets are the objects whose label they
    /// contain, or `{"text": ..., "labels": [...]}` with the targets' labels (paraphrases name
    /// none). Empty: one query per non-structural label of the scene ("the <label>") [empty].
    pub queries: Vec<QuerySpec>,
    /// Also evaluate every shipped paraphrase (`assets/queries/paraphrases.jsonl`) whose
    /// labels the scene has, on top of `queries` [false].
    pub paraphrases: bool,
    /// Also evaluate instance and room goals drawn from the scene's ground truth ("the lamp
    /// next to the bed", "the plant in the bedroom", "go to the kitchen";
    /// [`super::instance_and_room_queries`], drawn by `seed`) [false].
    pub instance_and_room_goals: bool,
    /// Starts per query (random free positions) [3].
    pub starts_per_query: usize,
    /// ObjectNav success radius: the final waypoint within this distance of the surface of an
    /// object with the queried label, metres [1.0].
    pub success_radius_m: f32,
    /// Starts and goals are drawn where the robot fits with this much room to spare, metres
    /// [0.15: the planners' 5 cm buffer plus the 7 cm from a 10 cm cell's centre to its
    /// corner, so a fair start is free for the 10 cm grid planner].
    pub start_margin_m: f32,
    /// Every planner moves a start or goal that its own map calls occupied to the nearest free
    /// cell within this distance, metres [0.5] (overrides the planner configs' `snap_m`):
    /// a learned map or a noisy point cloud often blocks the cell a robot stands in.
    pub snap_m: f32,
    /// Cell of the ground-truth free-space grid of starts, goals and geodesics, metres [0.05].
    pub geodesic_cell_m: f32,
    /// Cell sizes of the grid planners, metres [0.1, 0.2, 0.3, 0.4].
    pub grid_cells_m: Vec<f32>,
    /// Grid planner settings besides the cell size [defaults].
    pub grid: GridPlannerConfig,
    /// Gradient planner settings [defaults: the paper's].
    pub gradient: GradientPlannerConfig,
    /// Run the gradient planner [true].
    pub with_gradient: bool,
    /// Occupancy settings of the baseline's grid, when the harness builds it [defaults, but
    /// `band_min_m` 0.15: with `realsense` depth noise, floor points 2-3 m away scatter
    /// several cm up and at 0.05 m the baseline's rooms close off (91-98 of 100 pairs
    /// failed on the shipped scenes)].
    pub occupancy: OccupancyConfig,
    /// Pairs drawn in the Table I picture [8].
    pub plotted_pairs: usize,
    /// Queries drawn with their similarity heat map [4].
    pub plotted_queries: usize,
    /// Pixel size of the pictures, metres [0.05].
    pub plot_cell_m: f32,
}

impl Default for HarnessConfig {
    fn default() -> Self {
        Self {
            pairs: 100,
            seed: 0,
            min_goal_fraction: 0.1,
            queries: Vec::new(),
            paraphrases: false,
            instance_and_room_goals: false,
            starts_per_query: 3,
            success_radius_m: 1.0,
            start_margin_m: 0.15,
            snap_m: 0.5,
            geodesic_cell_m: 0.05,
            grid_cells_m: vec![0.1, 0.2, 0.3, 0.4],
            grid: GridPlannerConfig::default(),
            gradient: GradientPlannerConfig::default(),
            with_gradient: true,
            occupancy: OccupancyConfig {
                band_min_m: 0.15,
                ..OccupancyConfig::default()
            },
            plotted_pairs: 8,
            plotted_queries: 4,
            plot_cell_m: 0.05,
        }
    }
}

impl HarnessConfig {
    /// Checks the fields.
    ///
    /// # Errors
    /// [`EvalError::Config`] naming the field.
    pub fn validate(&self) -> Result<(), EvalError> {
        let positive = |field: &'static str, v: f32| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(EvalError::Config {
                    field,
                    message: format!("expected a positive number, found {v}"),
                })
            }
        };
        positive("success_radius_m", self.success_radius_m)?;
        positive("geodesic_cell_m", self.geodesic_cell_m)?;
        positive("plot_cell_m", self.plot_cell_m)?;
        if !(self.snap_m.is_finite() && self.snap_m >= 0.0) {
            return Err(EvalError::Config {
                field: "snap_m",
                message: format!("expected a number >= 0, found {}", self.snap_m),
            });
        }
        if !(self.start_margin_m.is_finite() && self.start_margin_m >= 0.0) {
            return Err(EvalError::Config {
                field: "start_margin_m",
                message: format!("expected a number >= 0, found {}", self.start_margin_m),
            });
        }
        for c in &self.grid_cells_m {
            positive("grid_cells_m", *c)?;
        }
        if !(self.min_goal_fraction.is_finite() && (0.0..1.0).contains(&self.min_goal_fraction)) {
            return Err(EvalError::Config {
                field: "min_goal_fraction",
                message: format!("expected 0 <= f < 1, found {}", self.min_goal_fraction),
            });
        }
        if let Some((i, p)) = self
            .queries
            .iter()
            .enumerate()
            .find_map(|(i, q)| q.problem().map(|p| (i, p)))
        {
            return Err(EvalError::Config {
                field: "queries",
                message: format!("query {i}: {p}"),
            });
        }
        self.gradient.validate()?;
        Ok(())
    }
}

/// The queries `config` evaluates on `scene`, with their target labels: `config.queries`, or
/// "the <label>" for every object label when empty; then, with `config.paraphrases`, every
/// shipped paraphrase whose labels the scene has (see [`shipped_paraphrases`]) whose text is
/// not already among them. Give an oracle ([`crate::plan::GroundTruthField::with_query_labels`])
/// these labels so that it can score paraphrases.
///
/// # Errors
/// [`EvalError::Scene`] when a query's label is not in the scene or a plain query names none
/// (listing the scene's labels), or the scene has no object labels; [`EvalError::Queries`]
/// when the built-in paraphrases are malformed.
pub fn resolve_queries(
    scene: &Scene,
    scene_name: &str,
    config: &HarnessConfig,
) -> Result<Vec<ResolvedQuery>, EvalError> {
    let scene_error = |message: String| EvalError::Scene {
        scene: scene_name.to_string(),
        message,
    };
    let labels = object_labels(scene);
    if labels.is_empty() {
        return Err(scene_error("no object labels to query".into()));
    }
    let mut specs: Vec<QuerySpec> = if config.queries.is_empty() {
        labels
            .iter()
            .map(|l| QuerySpec::with_labels(format!("the {l}"), [l.clone()]))
            .collect()
    } else {
        config.queries.clone()
    };
    if config.paraphrases {
        for p in shipped_paraphrases(&labels)? {
            let known = specs
                .iter()
                .any(|s| s.text.trim().eq_ignore_ascii_case(p.text.trim()));
            if !known {
                specs.push(p);
            }
        }
    }
    if config.instance_and_room_goals {
        let drawn = instance_and_room_queries(scene, config.seed, StructuredQueryCounts::default());
        for q in drawn {
            let known = specs
                .iter()
                .any(|s| s.text.trim().eq_ignore_ascii_case(q.text.trim()));
            if !known {
                specs.push(q);
            }
        }
    }
    let mut room_kinds: Vec<String> = scene.rooms.iter().map(|r| r.kind()).collect();
    room_kinds.sort();
    room_kinds.dedup();
    specs
        .into_iter()
        .map(|s| {
            let targets = s.resolve(&labels).map_err(&scene_error)?;
            let near = match &s.near {
                Some(near) => QuerySpec::with_labels(s.text.clone(), near.clone())
                    .resolve(&labels)
                    .map_err(|m| scene_error(format!("`near`: {m}")))?,
                None => Vec::new(),
            };
            let room = match &s.room {
                Some(r) => {
                    let r = r.trim().to_lowercase();
                    if !room_kinds.contains(&r) {
                        return Err(scene_error(format!(
                            "query `{}`: room kind `{r}` is not in the scene (rooms: {})",
                            s.text,
                            if room_kinds.is_empty() {
                                "none".to_string()
                            } else {
                                room_kinds.join(", ")
                            }
                        )));
                    }
                    Some(r)
                }
                None => None,
            };
            Ok(ResolvedQuery {
                paraphrase: !s.is_room_goal() && is_paraphrase(&s.text, &targets),
                text: s.text,
                labels: targets,
                near,
                room,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn queries_load_as_strings_or_objects() {
        let c: HarnessConfig = serde_json::from_str(
            r#"{"queries": ["the sofa", {"text": "where I sleep", "labels": ["bed"]}],
                "paraphrases": true}"#,
        )
        .unwrap();
        assert_eq!(
            c.queries,
            [
                QuerySpec::new("the sofa"),
                QuerySpec::with_labels("where I sleep", ["bed"])
            ]
        );
        assert!(c.paraphrases);
        c.validate().unwrap();
        let bad = HarnessConfig {
            queries: vec![QuerySpec::with_labels("x", Vec::<String>::new())],
            ..HarnessConfig::default()
        };
        let e = bad.validate().unwrap_err().to_string();
        assert!(
            e.contains("`queries`") && e.contains("at least one label"),
            "{e}"
        );
        let e = serde_json::from_str::<HarnessConfig>(r#"{"queries": [{"labels": ["bed"]}]}"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("expected a query") && e.contains("text"), "{e}");
    }
}
