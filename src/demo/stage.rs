//! Stages: [`StageRunner`] runs each step of the demo with a spinner and a timer, records
//! [`StageRecord`]s, and turns a failure (an error or a panic) into a record instead of
//! stopping the run; stages that need a failed one are recorded as skipped.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};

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
    /// Stage name ("capture", "train map", ...).
    pub name: String,
    /// Outcome.
    #[serde(flatten)]
    pub status: StageStatus,
    /// Wall time, seconds.
    pub seconds: f64,
    /// What the stage said along the way.
    pub notes: Vec<String>,
}

/// What a running stage can do: reach its spinner, say things, mark itself cached.
#[derive(Debug)]
pub struct StageContext {
    bar: ProgressBar,
    label: String,
    cached: bool,
    notes: Vec<String>,
}

impl StageContext {
    /// The stage's progress bar (a spinner; set a length to make it a bar).
    pub fn bar(&self) -> &ProgressBar {
        &self.bar
    }

    /// Prints `text` above the spinner and records it in the report.
    pub fn note(&mut self, text: impl Into<String>) {
        let text = text.into();
        if self.bar.is_hidden() {
            eprintln!("  {}: {text}", self.label);
        } else {
            self.bar.println(format!("  {}: {text}", self.label));
        }
        self.notes.push(text);
    }

    /// Marks the result as reused from the cache.
    pub fn mark_cached(&mut self) {
        self.cached = true;
    }

    /// Removes the spinner for a library call that draws its own progress bar.
    pub fn hide_spinner(&self) {
        self.bar.finish_and_clear();
    }

    /// Turns the spinner into a bar of `len` steps.
    pub fn as_bar(&self, len: u64) -> &ProgressBar {
        self.bar.set_length(len);
        self.bar.set_style(
            ProgressStyle::with_template("{prefix} {bar:30} {pos}/{len} {msg} [{elapsed}]")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        &self.bar
    }
}

/// Runs stages in order and keeps their records.
#[derive(Debug)]
pub struct StageRunner {
    show_progress: bool,
    total: usize,
    records: Vec<StageRecord>,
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

impl StageRunner {
    /// A runner for `total` stages; spinners are drawn when `show_progress` (and standard
    /// error is a terminal).
    pub fn new(total: usize, show_progress: bool) -> Self {
        Self {
            show_progress,
            total,
            records: Vec::new(),
        }
    }

    fn label(&self, name: &str) -> String {
        format!("[{}/{}] {name}", self.records.len() + 1, self.total)
    }

    fn finish(&mut self, label: &str, record: StageRecord) {
        let reason = record
            .status
            .reason()
            .map(|r| format!(": {r}"))
            .unwrap_or_default();
        eprintln!(
            "{label}: {} in {:.1} s{reason}",
            record.status.word(),
            record.seconds
        );
        self.records.push(record);
    }

    /// Runs stage `name`. Returns `f`'s result, or `None` when it failed (error or panic),
    /// which is recorded with the reason.
    pub fn run<T>(
        &mut self,
        name: &str,
        f: impl FnOnce(&mut StageContext) -> Result<T, String>,
    ) -> Option<T> {
        let label = self.label(name);
        let bar = if self.show_progress {
            let b = ProgressBar::new_spinner();
            b.set_style(
                ProgressStyle::with_template("{spinner} {prefix} {msg} [{elapsed}]")
                    .unwrap_or_else(|_| ProgressStyle::default_spinner()),
            );
            b.enable_steady_tick(Duration::from_millis(120));
            b
        } else {
            ProgressBar::hidden()
        };
        bar.set_prefix(label.clone());
        let mut ctx = StageContext {
            bar,
            label: label.clone(),
            cached: false,
            notes: Vec::new(),
        };
        let start = Instant::now();
        let result = catch_unwind(AssertUnwindSafe(|| f(&mut ctx)));
        ctx.bar.finish_and_clear();
        let seconds = start.elapsed().as_secs_f64();
        let (status, value) = match result {
            Ok(Ok(v)) if ctx.cached => (StageStatus::Cached, Some(v)),
            Ok(Ok(v)) => (StageStatus::Done, Some(v)),
            Ok(Err(reason)) => (StageStatus::Failed { reason }, None),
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
                name: name.into(),
                status,
                seconds,
                notes: ctx.notes,
            },
        );
        value
    }

    /// Records stage `name` as skipped for `reason`.
    pub fn skip(&mut self, name: &str, reason: impl Into<String>) {
        let label = self.label(name);
        self.finish(
            &label,
            StageRecord {
                name: name.into(),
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

    /// The status of the stage called `name`, if it ran.
    pub fn status(&self, name: &str) -> Option<&StageStatus> {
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

    #[test]
    fn outcomes_are_recorded() {
        let mut r = StageRunner::new(4, false);
        assert_eq!(r.run("ok", |_| Ok::<_, String>(3)), Some(3));
        assert_eq!(
            r.run("cached", |c| {
                c.mark_cached();
                c.note("reused");
                Ok::<_, String>(())
            }),
            Some(())
        );
        assert_eq!(r.run("bad", |_| Err::<(), _>("no data".into())), None);
        let v: Option<()> = r.run("boom", |_| panic!("kaput"));
        assert!(v.is_none());
        r.skip("later", "needs bad");
        let recs = r.into_records();
        assert_eq!(recs.len(), 5);
        assert_eq!(recs[0].status, StageStatus::Done);
        assert_eq!(recs[1].status, StageStatus::Cached);
        assert_eq!(recs[1].notes, vec!["reused".to_string()]);
        assert_eq!(recs[2].status.reason(), Some("no data"));
        assert_eq!(recs[3].status.reason(), Some("panicked: kaput"));
        assert_eq!(recs[4].status.word(), "skipped");
        let j = serde_json::to_value(&recs[2]).unwrap();
        assert_eq!(j["status"], "failed");
        assert_eq!(j["reason"], "no data");
    }
}
