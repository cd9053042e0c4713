//! The demo: one command from a scene to a report.
//!
//! [`run_demo`] loads a scene (the shipped apartment by default), captures a noisy RGB-D scan,
//! plots the SDF-bias curve, trains the USA-Net map, measures it against the exact scene, plans
//! paths to text queries on it, draws pictures, runs the planner evaluation and the expert
//! rollout, and writes `report.md`, `report.html` and `report.json` (see [`DemoReport`]).
//! Captures and maps are made by the scene's [`MapRecipe`](crate::map::MapRecipe) and kept in
//! an [`ArtefactStore`](crate::store::ArtefactStore) (the one the env's map expert uses), keyed
//! by the scene's content and the configs. `usanet demo` is the command-line front end.
//!
//! Entry points: [`DemoConfig`] (with [`DemoConfig::quick`]), [`DemoOptions`], [`run_demo`],
//! [`DemoReport`], [`write_report`].
//!
//! ```no_run
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use usanet::demo::{DemoConfig, DemoOptions, run_demo};
//! let options = DemoOptions::new("demo-report")?.with_scene("assets/kitchen/kitchen_2.scene_dataset_config.json", None);
//! let report = run_demo(&DemoConfig::quick(), options, &usanet::progress::Silent)?; // report.md, report.html, report.json, PNGs
//! let eval = report.map_eval.expect("the map was trained");
//! println!("SDF error {:.3} m, navigable IoU {:.2}", eval.sdf_mae_m, eval.nav_iou);
//! # Ok(())
//! # }
//! ```

mod config;
mod error;
mod pictures;
mod pipeline;
mod report;
mod report_writer;
mod stage;

pub use self::config::{BiasCurveConfig, DemoConfig, RolloutSettings, demo_harness_config};
pub use self::error::DemoError;
pub use self::pictures::{
    PATH_COLORS, Raster, TopViewPath, write_heat_map, write_side_by_side, write_top_view,
};
pub use self::pipeline::{DEFAULT_SCENE, DEFAULT_SCENE_NAME, DemoOptions, run_demo};
pub use self::report::{
    BiasSummary, CacheSummary, CaptureSummary, DemoReport, PathSummary, Picture,
    PlannerEvalSummary, RolloutSummary, SceneSummary, TrainingSummary,
};
pub use self::report_writer::{REPORT_FILES, render_html, render_markdown, write_report};
pub use self::stage::{Stage, StageContext, StageRecord, StageRunner, StageStatus};
