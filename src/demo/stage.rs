//! Stages: [`Stage`] names each step of the demo; [`StageRunner`] runs them with a timer and
//! their progress, records [`StageRecord`]s, and turns a failure (an error or a panic) into a
//! record instead of stopping the run; stages that need a failed one are recorded as skipped.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::progress::Progress;

/// A step of the demo, in the order they run. Serialised (the report's `stages[].name`) as
/// its [`Stage::name`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Stage {
    /// Load (or generate) the scene.
    #[serde(rename = "scene")]
    Scene,
    /// Load (or fetch) the text encoder.
    #[serde(rename = "text encoder")]
    TextEncoder,
    /// Capture the noisy RGB-D scan.
    #[serde(rename = "capture")]
    Capture,
    /// Plot the SDF-bias curve.
    #[serde(rename = "bias curve")]
    BiasCurve,
    /// Train the map.
    #[serde(rename = "train map")]
    TrainMap,
    /// Measure the map against the exact scene.
    #[serde(rename = "map eval")]
    MapEval,
    /// Plan paths to the queries.
    #[serde(rename = "paths")]
    Paths,
    /// Draw the pictures.
    #[serde(rename = "pictures")]
    Pictures,
    /// Run the planner evaluation harness.
    #[serde(rename = "planner eval")]
    PlannerEval,
    /// Run the expert in the env.
    #[serde(rename = "rollout")]
    Rollout,
}

impl Stage {
    /// Every stage, in order.
    pub const ALL: [Stage; 10] = [
        Self::Scene,
        Self::TextEncoder,
        Self::Capture,
        Self::BiasCurve,
        Self::TrainMap,
        Self::MapEval,
        Self::Paths,
        Self::Pictures,
        Self::PlannerEval,
        Self::Rollout,
    ];

    /// Its name in the report ("train map", ...).
    pub fn name(self) -> &'static str {
        match self {
            Self::Scene => "scene",
            Self::TextEncoder => "text encoder",
            Self::Capture => "capture",
            Self::BiasCurve => "bias curve",
            Self::TrainMap => "train map",
            Self::MapEval => "map eval",
            Self::Paths => "paths",
            Self::Pictures => "pictures",
            Self::PlannerEval => "planner eval",
            Self::Rollout => "rollout",
        }
    }
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How a stage ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum StageStatus {
    /// Ran to the end.
    Done,
    /// Its result came from the cache of an earlier run.
    Cached,
    /// Failed; `reason` says why.
    Failed {
        /// The error.
        reason: String,
    },
    /// Not run; `reason` says why (usually: a stage it needs failed).
    Skipped {
        /// Why.
        reason: String,
    },
}

impl StageStatus {
    /// Whether the stage produced its result (ran or came from the cache).
    pub fn is_ok(&self) -> bool {
        matches!(self, Self::Done | Self::Cached)
    }

    /// One word: done, cached, failed, skipped.
    pub fn word(&self) -> &'static str {
        match self {
            Self::Done => "done",
            Self::Cached => "cached",
            Self::Failed { .. } => "failed",
            Self::Skipped { .. } => "skipped",
        }
    }

    /// The reason of a failed or skipped stage.
    pub fn reason(&self) -> Option<&str> {
        match self {
            Self::Failed { reason } | Self::Skipped { reason } => Some(reason),
            Self::Done | Self::Cached => None,
        }
    }
}

/// One stage of the report: name, outcome, wall time and notes (cache hits, fallbacks).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageRecord {
    /// The stage (serialised as its name: "capture", "train map", ...).
    pub name: Stage,
    /// Outcome.
    #[serde(flatten)]
    pub status: StageStatus,
    /// Wall time, seconds.
    pub seconds: f64,
    /// What the stage said along the way.
    pub notes: Vec<String>,
}

/// What a running stage can do: report progress, say things, mark itself cached.
pub struct StageContext<'a> {
    progress: &'a dyn Progress,
    label: String,
    cached: bool,
    notes: Vec<String>,
}

impl std::fmt::Debug for StageContext<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StageContext")
            .field("label", &self.label)
            .field("cached", &self.cached)
            .field("notes", &self.notes)
            .finish()
    }
}

impl<'a> StageContext<'a> {
    /// Where the stage reports its progress (the runner's).
    pub fn progress(&self) -> &'a dyn Progress {
        self.progress
    }

    /// The stage's progress, now counting `len` steps.
    pub fn counting(&self, len: u64) -> &'a dyn Progress {
        self.progress.set_total(len);
        self.progress
    }

    /// Tells the progress `text` and records it in the report.
    pub fn note(&mut self, text: impl Into<String>) {
        let text = text.into();
        self.progress.note(&format!("  {}: {text}", self.label));
        self.notes.push(text);
    }

    /// Marks the result as reused from the cache.
    pub fn mark_cached(&mut self) {
        self.cached = true;
    }
}

/// Runs stages in order and keeps their records.
pub struct StageRunner<'a> {
    progress: &'a dyn Progress,
    total: usize,
    records: Vec<StageRecord>,
}

/// An error's message followed by its causes' (`a: b: c`), skipping a cause whose message
/// the previous one already ends with (transparent wrappers).
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let m = c.to_string();
        if !text.ends_with(&m) {
            text = format!("{text}: {m}");
        }
        cause = c.source();
    }
    text
}

fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".into()
    }
}

impl std::fmt::Debug for StageRunner<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StageRunner")
            .field("total", &self.total)
            .field("records", &self.records)
            .finish()
    }
}

impl<'a> StageRunner<'a> {
    /// A runner for `total` stages reporting to `progress`: each stage begins and ends a piece
    /// of work, and its notes and outcome are notes.
    pub fn new(total: usize, progress: &'a dyn Progress) -> Self {
        Self {
            progress,
            total,
            records: Vec::new(),
        }
    }

    fn label(&self, name: Stage) -> String {
        format!("[{}/{}] {name}", self.records.len() + 1, self.total)
    }

    fn finish(&mut self, label: &str, record: StageRecord) {
        let reason = record
            .status
            .reason()
            .map(|r| format!(": {r}"))
            .unwrap_or_default();
        self.progress.note(&format!(
            "{label}: {} in {:.1} s{reason}",
            record.status.word(),
            record.seconds
        ));
        self.records.push(record);
    }

    /// Runs stage `name`. Returns `f`'s result, or `None` when it failed (error or panic),
    /// which is recorded with the reason (the error's message with its causes).
    pub fn run<T, E: std::error::Error>(
        &mut self,
        name: Stage,
        f: impl FnOnce(&mut StageContext<'a>) -> Result<T, E>,
    ) -> Option<T> {
        let label = self.label(name);
        self.progress.begin(&label, None);
        let mut ctx = StageContext {
            progress: self.progress,
            label: label.clone(),
            cached: false,
            notes: Vec::new(),
        };
        let start = Instant::now();
        let result = catch_unwind(AssertUnwindSafe(|| f(&mut ctx)));
        self.progress.end();
        let seconds = start.elapsed().as_secs_f64();
        let (status, value) = match result {
            Ok(Ok(v)) if ctx.cached => (StageStatus::Cached, Some(v)),
            Ok(Ok(v)) => (StageStatus::Done, Some(v)),
            Ok(Err(e)) => (
                StageStatus::Failed {
                    reason: error_chain(&e),
                },
                None,
            ),
            Err(p) => (
                StageStatus::Failed {
                    reason: format!("panicked: {}", panic_text(p.as_ref())),
                },
                None,
            ),
        };
        self.finish(
            &label,
            StageRecord {
                name,
                status,
                seconds,
                notes: ctx.notes,
            },
        );
        value
    }

    /// Records stage `name` as skipped for `reason`.
    pub fn skip(&mut self, name: Stage, reason: impl Into<String>) {
        let label = self.label(name);
        self.finish(
            &label,
            StageRecord {
                name,
                status: StageStatus::Skipped {
                    reason: reason.into(),
                },
                seconds: 0.0,
                notes: Vec::new(),
            },
        );
    }

    /// The records so far, in order.
    pub fn records(&self) -> &[StageRecord] {
        &self.records
    }

    /// The status of stage `name`, if it ran.
    pub fn status(&self, name: Stage) -> Option<&StageStatus> {
        self.records
            .iter()
            .find(|r| r.name == name)
            .map(|r| &r.status)
    }

    /// Consumes the runner, giving its records.
    pub fn into_records(self) -> Vec<StageRecord> {
        self.records
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::demo::DemoError;

    fn no_data() -> DemoError {
        DemoError::Io {
            path: "frames".into(),
            source: std::io::Error::other("no data"),
        }
    }

    #[test]
    fn outcomes_are_recorded() {
        let mut r = StageRunner::new(4, &crate::progress::Silent);
        assert_eq!(r.run(Stage::Scene, |_| Ok::<_, DemoError>(3)), Some(3));
        assert_eq!(
            r.run(Stage::TextEncoder, |c| {
                c.mark_cached();
                c.note("reused");
                Ok::<_, DemoError>(())
            }),
            Some(())
        );
        assert_eq!(r.run(Stage::Capture, |_| Err::<(), _>(no_data())), None);
        let v: Option<()> = r.run::<(), DemoError>(Stage::BiasCurve, |_| panic!("kaput"));
        assert!(v.is_none());
        r.skip(Stage::TrainMap, "needs bad");
        let recs = r.into_records();
        assert_eq!(recs.len(), 5);
        assert_eq!(recs[0].status, StageStatus::Done);
        assert_eq!(recs[1].status, StageStatus::Cached);
        assert_eq!(recs[1].notes, vec!["reused".to_string()]);
        assert_eq!(recs[2].status.reason(), Some("frames: no data"));
        assert_eq!(recs[3].status.reason(), Some("panicked: kaput"));
        assert_eq!(recs[4].status.word(), "skipped");
        assert_eq!(r_status(&recs, Stage::TrainMap), Some("skipped"));
        let j = serde_json::to_value(&recs[2]).unwrap();
        assert_eq!(j["name"], "capture");
        assert_eq!(j["status"], "failed");
        assert_eq!(j["reason"], "frames: no data");
        let back: StageRecord = serde_json::from_value(j).unwrap();
        assert_eq!(back, recs[2]);
    }

    fn r_status(recs: &[StageRecord], s: Stage) -> Option<&'static str> {
        recs.iter().find(|r| r.name == s).map(|r| r.status.word())
    }

    #[test]
    fn stage_names_are_their_serde_names_and_the_ci_checks_list() {
        for s in Stage::ALL {
            assert_eq!(serde_json::to_value(s).unwrap(), s.name());
        }
        // .ci/check_demo_report.py keeps its own copy of the list: it must be this one.
        let script = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(".ci/check_demo_report.py"),
        )
        .unwrap();
        let names: Vec<String> = Stage::ALL
            .iter()
            .map(|s| format!("\"{}\"", s.name()))
            .collect();
        let from = script.find("STAGES = [").expect("a STAGES list");
        let to = from + script[from..].find(']').expect("the list's end");
        let line = &script[from..=to];
        let listed: Vec<&str> = line
            .split(['[', ']', ','])
            .map(str::trim)
            .filter(|t| t.starts_with('"'))
            .collect();
        assert_eq!(listed, names, "STAGES in .ci/check_demo_report.py");
    }

    #[test]
    fn a_failure_reason_keeps_the_causes() {
        let e = no_data();
        let mut r = StageRunner::new(1, &crate::progress::Silent);
        assert!(r.run(Stage::Scene, |_| Err::<(), _>(e)).is_none());
        assert_eq!(
            r.status(Stage::Scene).unwrap().reason(),
            Some("frames: no data")
        );
    }
}
