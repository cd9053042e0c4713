//! How well goal texts resolve to the objects they mean, without a map or a planner: the
//! [`GoalResolver`] of a scene's labels against queries whose true labels are known
//! ([`evaluate_resolution`]), and plain queries given their labels by it
//! ([`label_plain_queries`]).

use std::collections::BTreeMap;

use serde::Serialize;

use crate::embed::Embedder;
use crate::language::{GoalResolver, LanguageError, nearest};

use super::error::EvalError;
use super::queries::QuerySpec;

/// One query's outcome.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ResolutionRecord {
    /// The text.
    pub text: String,
    /// Its phrasing kind, when the query names one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
    /// The labels that satisfy it (those the resolver knows).
    pub truth: Vec<String>,
    /// What it resolved to (empty: nothing matched).
    pub resolved: Vec<String>,
    /// The three best labels with their scores.
    pub nearest: String,
    /// Every resolved label satisfies it (and one was resolved).
    pub correct: bool,
}

/// Counts of one group of queries.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ResolutionCounts {
    /// Queries.
    pub queries: usize,
    /// Resolved to labels that all satisfy it.
    pub correct: usize,
    /// Resolved to a label that does not.
    pub wrong: usize,
    /// Resolved to nothing ("none of these").
    pub unmatched: usize,
}

impl ResolutionCounts {
    /// `correct / queries` (0 for none).
    pub fn accuracy(&self) -> f64 {
        if self.queries == 0 {
            0.0
        } else {
            self.correct as f64 / self.queries as f64
        }
    }

    fn add(&mut self, r: &ResolutionRecord) {
        self.queries += 1;
        if r.correct {
            self.correct += 1;
        } else if r.resolved.is_empty() {
            self.unmatched += 1;
        } else {
            self.wrong += 1;
        }
    }
}

/// The outcome of [`evaluate_resolution`].
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ResolutionReport {
    /// Over every query.
    pub all: ResolutionCounts,
    /// Per phrasing kind (`"-"` for queries without one).
    pub by_kind: BTreeMap<String, ResolutionCounts>,
    /// Queries skipped because none of their labels is a candidate of the resolver.
    pub skipped: usize,
    /// Per query.
    pub records: Vec<ResolutionRecord>,
}

/// Resolves every query that gives its labels and has at least one among the resolver's
/// labels (the others are counted in `skipped`), and counts how many resolve to labels that
/// all satisfy it. Label comparison ignores case.
///
/// # Errors
/// [`EvalError::Goal`] for the encoder failing or an empty text.
pub fn evaluate_resolution(
    resolver: &GoalResolver,
    encoder: &dyn Embedder,
    queries: &[QuerySpec],
) -> Result<ResolutionReport, EvalError> {
    let known: Vec<String> = resolver.labels().map(str::to_lowercase).collect();
    let mut report = ResolutionReport::default();
    for q in queries {
        let truth: Vec<String> = q
            .labels
            .iter()
            .flatten()
            .map(|l| l.trim().to_lowercase())
            .filter(|l| known.contains(l))
            .collect();
        if truth.is_empty() {
            report.skipped += 1;
            continue;
        }
        let embedding = encoder.embed(&q.text).map_err(LanguageError::from)?;
        let ranking = resolver.rank_embedded(&q.text, &embedding);
        let resolved = match resolver.resolve_embedded(&q.text, &embedding) {
            Ok(r) => r.labels,
            Err(LanguageError::NoMatch { .. }) => Vec::new(),
            Err(e) => return Err(e.into()),
        };
        let correct =
            !resolved.is_empty() && resolved.iter().all(|l| truth.contains(&l.to_lowercase()));
        let record = ResolutionRecord {
            text: q.text.clone(),
            kind: q.kind.clone(),
            truth,
            resolved,
            nearest: nearest(&ranking, 3),
            correct,
        };
        report.all.add(&record);
        report
            .by_kind
            .entry(q.kind.clone().unwrap_or_else(|| "-".into()))
            .or_default()
            .add(&record);
        report.records.push(record);
    }
    Ok(report)
}

/// `queries` with the labels of every plain one (no `labels` given) filled in by `resolver`:
/// "the fridge" gets the scene's `refrigerator`.
///
/// # Errors
/// [`EvalError::Goal`] naming the query and the nearest candidates when one matches nothing.
pub fn label_plain_queries(
    queries: &[QuerySpec],
    resolver: &GoalResolver,
    encoder: &dyn Embedder,
) -> Result<Vec<QuerySpec>, EvalError> {
    queries
        .iter()
        .map(|q| {
            if q.labels.is_some() {
                return Ok(q.clone());
            }
            let r = resolver.resolve(&q.text, encoder)?;
            let mut labelled = QuerySpec::with_labels(q.text.clone(), r.labels);
            labelled.kind.clone_from(&q.kind);
            Ok(labelled)
        })
        .collect()
}
