//! The evaluation harness: the paper's Tables I (path length) and II (semantic score) plus what
//! ground truth allows on top: collision rates swept with rapier in the true scene, ObjectNav
//! success and SPL against geodesic shortest paths, and planning times.
//!
//! Entry points: [`run_harness`] with [`HarnessInputs`] and a [`HarnessConfig`], giving a
//! [`HarnessReport`] ([`HarnessReport::markdown`], [`HarnessReport::write_to`]);
//! [`baseline_grid`] builds the baseline's occupancy grid from captured frames. Queries:
//! [`QuerySpec`] (label queries and paraphrases with their target labels), queries files
//! ([`read_queries`]), the shipped paraphrases ([`shipped_paraphrases`]) and a scene's query
//! set ([`resolve_queries`]); instance and room goals from a scene's ground truth
//! ([`instance_and_room_queries`]). Goal resolution alone: [`evaluate_resolution`] (queries with
//! known labels through a [`crate::language::GoalResolver`]), [`label_plain_queries`].

mod baseline_grid;
mod config;
mod error;
mod harness;
mod map_quality;
mod metrics;
mod plot;
mod queries;
mod report;
mod resolution;
mod structured_queries;

pub use self::baseline_grid::baseline_grid;
pub use self::config::{HarnessConfig, resolve_queries};
pub use self::error::EvalError;
pub use self::harness::{HarnessInputs, run_harness};
pub use self::map_quality::{
    MapEvalConfig, MapEvalReport, evaluate_map, evaluate_map_ground_truth,
    evaluate_map_with_uncorrected, write_heat_png,
};
pub use self::metrics::{PathCollisions, path_collisions, spl};
pub use self::plot::write_paths_png;
pub use self::queries::{
    HELDOUT_PARAPHRASES_PATH, PARAPHRASES_PATH, PhrasingSet, QueryGoal, QueryLine, QuerySpec,
    ResolvedQuery, is_paraphrase, object_labels, parse_queries, read_queries, shipped_paraphrases,
    shipped_phrasings,
};
pub use self::report::{
    FirstContact, HarnessReport, PairRecord, PlanRecord, PlannerRow, QueryRecord,
};
pub use self::resolution::{
    ResolutionCounts, ResolutionRecord, ResolutionReport, evaluate_resolution, label_plain_queries,
};
pub use self::structured_queries::{
    NEAR_MARGIN_M, NEAR_MAX_M, StructuredQueryCounts, instance_and_room_queries, instances_in_room,
    nearest_instance, oracle_field, target_instances,
};
