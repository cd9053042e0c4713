//! The text goals of Table II: [`QuerySpec`] (a text and, optionally, the labels of the objects
//! that satisfy it), queries files ([`parse_queries`], [`read_queries`]), the shipped
//! open-vocabulary paraphrases ([`shipped_paraphrases`]) and a scene's resolved query set
//! ([`resolve_queries`]).
//!
//! A queries file has one query a line: plain text naming a label ("go to the sofa", whose
//! targets are the scene's labels contained in the text) or a JSON object
//! `{"text": "a place to take a nap", "labels": ["bed"]}`. Blank lines and lines starting with
//! `#` are skipped.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::scene::{Scene, is_structural};

use super::error::EvalError;

/// Where the shipped paraphrases live in the repository (named in their errors).
pub const PARAPHRASES_PATH: &str = "assets/queries/paraphrases.jsonl";

/// The shipped paraphrases, built into the binary.
const PARAPHRASES: &str = include_str!("../../assets/queries/paraphrases.jsonl");

/// Where the shipped held-out paraphrases live in the repository (named in their errors).
pub const HELDOUT_PARAPHRASES_PATH: &str = "assets/queries/paraphrases-heldout.jsonl";

/// The shipped held-out paraphrases, built into the binary.
const HELDOUT_PARAPHRASES: &str = include_str!("../../assets/queries/paraphrases-heldout.jsonl");

/// A shipped set of goal phrasings that name no label ("a place to take a nap").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhrasingSet {
    /// `assets/queries/paraphrases.jsonl`: the phrasings the lexicon and resolver were
    /// written and tuned beside (for training a policy on language).
    Train,
    /// `assets/queries/paraphrases-heldout.jsonl`: written without seeing the lexicon, for
    /// measuring how a policy generalises to phrasings it never trained on.
    Heldout,
}

impl PhrasingSet {
    /// Its file in the repository and its built-in text.
    fn source(self) -> (&'static str, &'static str) {
        match self {
            Self::Train => (PARAPHRASES_PATH, PARAPHRASES),
            Self::Heldout => (HELDOUT_PARAPHRASES_PATH, HELDOUT_PARAPHRASES),
        }
    }

    /// Every phrasing of the set with its labels.
    ///
    /// # Errors
    /// [`EvalError::Queries`] when the built-in file is malformed (a test guards both).
    pub fn queries(self) -> Result<Vec<QuerySpec>, EvalError> {
        let (path, text) = self.source();
        Ok(parse_queries(text, &PathBuf::from(path))?
            .into_iter()
            .map(|q| q.spec)
            .collect())
    }
}

/// One text goal. In a JSON config either a plain string (`"the sofa"`: its targets are the
/// scene's labels contained in the text) or an object `{"text": ..., "labels": [...]}`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct QuerySpec {
    /// The text the planners are given.
    pub text: String,
    /// Labels of the objects that satisfy it [none: the scene's labels the text contains].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub labels: Option<Vec<String>>,
    /// What kind of phrasing it is (`synonym`, `use`, `description`, `misspelling`, `label`,
    /// `instance`, `room`), for reports broken down by kind [none].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
    /// An instance goal's anchor labels: the target is the one object of `labels` whose
    /// bounds centre lies nearest (floor plane) to an object of these ("the lamp next to the
    /// bed": `labels` `["lamp"]`, `near` `["bed"]`) [none].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub near: Option<Vec<String>>,
    /// A room kind (`kitchen`, `living room`, as [`crate::scene::SceneRoom::kind`] gives it):
    /// with `labels`, the targets are those objects inside a room of this kind ("the plant in
    /// the bedroom"); without, the goal is the room itself, reached by stopping inside it
    /// ("go to the kitchen") [none].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub room: Option<String>,
}

/// The object form of a [`QuerySpec`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct QuerySpecObject {
    text: String,
    #[serde(default)]
    labels: Option<Vec<String>>,
    #[serde(default)]
    kind: Option<String>,
    #[serde(default)]
    near: Option<Vec<String>>,
    #[serde(default)]
    room: Option<String>,
}

impl From<QuerySpecObject> for QuerySpec {
    fn from(o: QuerySpecObject) -> Self {
        Self {
            text: o.text.trim().to_string(),
            labels: o.labels,
            kind: o.kind,
            near: o.near,
            room: o.room,
        }
    }
}

/// A string or an object (serde's untagged choice, with a message saying what was expected).
impl<'de> Deserialize<'de> for QuerySpec {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let value = serde_json::Value::deserialize(deserializer)?;
        match value {
            serde_json::Value::String(text) => Ok(Self::new(text)),
            other => serde_json::from_value::<QuerySpecObject>(other)
                .map(Self::from)
                .map_err(|e| {
                    serde::de::Error::custom(format!(
                        "expected a query: a string or {{\"text\": \"...\", \"labels\": \
                         [\"...\"]}}: {e}"
                    ))
                }),
        }
    }
}

impl From<&str> for QuerySpec {
    fn from(text: &str) -> Self {
        Self::new(text)
    }
}

impl From<String> for QuerySpec {
    fn from(text: String) -> Self {
        Self::new(text)
    }
}

impl QuerySpec {
    /// A query whose targets are the scene's labels contained in `text`.
    pub fn new(text: impl Into<String>) -> Self {
        Self {
            text: text.into(),
            labels: None,
            kind: None,
            near: None,
            room: None,
        }
    }

    /// A query whose targets are the objects labelled `labels` (a paraphrase names none).
    pub fn with_labels(
        text: impl Into<String>,
        labels: impl IntoIterator<Item = impl Into<String>>,
    ) -> Self {
        Self {
            text: text.into(),
            labels: Some(labels.into_iter().map(Into::into).collect()),
            kind: None,
            near: None,
            room: None,
        }
    }

    /// An instance goal: the object of `labels` nearest an object of `near` (see
    /// [`Self::near`]), of kind `instance`.
    pub fn instance(
        text: impl Into<String>,
        labels: impl IntoIterator<Item = impl Into<String>>,
        near: impl IntoIterator<Item = impl Into<String>>,
    ) -> Self {
        Self {
            near: Some(near.into_iter().map(Into::into).collect()),
            kind: Some("instance".into()),
            ..Self::with_labels(text, labels)
        }
    }

    /// The objects of `labels` inside a room of kind `room` ("the plant in the bedroom"), of
    /// kind `instance`.
    pub fn in_room(
        text: impl Into<String>,
        labels: impl IntoIterator<Item = impl Into<String>>,
        room: impl Into<String>,
    ) -> Self {
        Self {
            room: Some(room.into()),
            kind: Some("instance".into()),
            ..Self::with_labels(text, labels)
        }
    }

    /// A room goal: stop inside a room of kind `room` ("go to the kitchen"), of kind `room`.
    pub fn room(text: impl Into<String>, room: impl Into<String>) -> Self {
        Self {
            room: Some(room.into()),
            kind: Some("room".into()),
            ..Self::new(text)
        }
    }

    /// Whether it is a room goal (a room and no labels).
    pub fn is_room_goal(&self) -> bool {
        self.room.is_some() && self.labels.is_none()
    }

    /// What is wrong with it, if anything: an empty text, an empty label list or label.
    pub fn problem(&self) -> Option<String> {
        if self.text.trim().is_empty() {
            return Some("expected a non-empty query text".into());
        }
        match &self.labels {
            Some(l) if l.is_empty() => Some(format!(
                "query `{}`: expected at least one label in `labels`",
                self.text
            )),
            Some(l) if l.iter().any(|l| l.trim().is_empty()) => Some(format!(
                "query `{}`: expected non-empty labels, found an empty one",
                self.text
            )),
            _ => match (&self.near, &self.room) {
                (Some(_), _) if self.labels.is_none() => Some(format!(
                    "query `{}`: `near` needs the target's `labels`",
                    self.text
                )),
                (Some(n), _) if n.is_empty() || n.iter().any(|l| l.trim().is_empty()) => Some(
                    format!("query `{}`: expected non-empty labels in `near`", self.text),
                ),
                (Some(_), Some(_)) => Some(format!(
                    "query `{}`: give `near` or `room`, not both",
                    self.text
                )),
                (_, Some(r)) if r.trim().is_empty() => Some(format!(
                    "query `{}`: expected a room kind in `room`, found an empty one",
                    self.text
                )),
                _ => None,
            },
        }
    }

    /// Its target labels among `scene_labels` (spelled as the scene spells them): the given
    /// labels, each of which must be in the scene, or the scene labels the text contains.
    ///
    /// # Errors
    /// A message naming the query and listing `scene_labels` when a given label is not in the
    /// scene or the text names none.
    pub fn resolve(&self, scene_labels: &[String]) -> Result<Vec<String>, String> {
        if let Some(p) = self.problem() {
            return Err(p);
        }
        let listing = || scene_labels.join(", ");
        if self.is_room_goal() {
            return Ok(Vec::new());
        }
        match &self.labels {
            Some(given) => {
                let mut out: Vec<String> = Vec::with_capacity(given.len());
                for g in given {
                    let found = scene_labels
                        .iter()
                        .find(|l| l.eq_ignore_ascii_case(g.trim()))
                        .ok_or_else(|| {
                            format!(
                                "query `{}`: label `{g}` is not in the scene (labels: {})",
                                self.text,
                                listing()
                            )
                        })?;
                    if !out.contains(found) {
                        out.push(found.clone());
                    }
                }
                Ok(out)
            }
            None => {
                let out = labels_in_text(&self.text, scene_labels);
                if out.is_empty() {
                    Err(format!(
                        "query `{}` names no object label of the scene (labels: {}); give its \
                         labels as {{\"text\": ..., \"labels\": [...]}}",
                        self.text,
                        listing()
                    ))
                } else {
                    Ok(out)
                }
            }
        }
    }
}

/// The labels of `labels` that `text` contains (case-insensitive).
fn labels_in_text(text: &str, labels: &[String]) -> Vec<String> {
    let lower = text.to_lowercase();
    labels
        .iter()
        .filter(|l| !l.is_empty() && lower.contains(&l.to_lowercase()))
        .cloned()
        .collect()
}

/// Whether a query with target `labels` is a paraphrase: its text contains none of them
/// (otherwise it is a label query, "the sofa").
pub fn is_paraphrase(text: &str, labels: &[String]) -> bool {
    labels_in_text(text, labels).is_empty()
}

/// The labels queries can target in `scene`: its distinct non-structural labels, sorted.
pub fn object_labels(scene: &Scene) -> Vec<String> {
    scene
        .labels()
        .into_iter()
        .filter(|l| !is_structural(l))
        .collect()
}

/// One query of a queries file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct QueryLine {
    /// Its line number, from 1.
    pub line: usize,
    /// The query.
    pub spec: QuerySpec,
}

/// Parses a queries file's `text` (see the module docs); `path` names the file in errors.
///
/// # Errors
/// [`EvalError::Queries`] naming the file, the line and what was expected: a JSON line that is
/// not `{"text": string, "labels": [string, ...]}`, an empty text or label list.
pub fn parse_queries(text: &str, path: &Path) -> Result<Vec<QueryLine>, EvalError> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let error = |message: String| EvalError::Queries {
            path: path.to_path_buf(),
            line,
            message,
        };
        let trimmed = raw.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        let spec = if trimmed.starts_with('{') {
            let o: QuerySpecObject = serde_json::from_str(trimmed).map_err(|e| {
                error(format!(
                    "expected a JSON object {{\"text\": \"...\", \"labels\": [\"...\"]}} \
                     (labels, kind, near and room optional): {e}"
                ))
            })?;
            QuerySpec::from(o)
        } else {
            QuerySpec::new(trimmed)
        };
        if let Some(p) = spec.problem() {
            return Err(error(p));
        }
        out.push(QueryLine { line, spec });
    }
    Ok(out)
}

/// Reads the queries file `path` and checks every query that gives its labels against
/// `scene_labels` (see [`object_labels`]); plain lines ("go to the fridge") are kept as they
/// are, for a [`crate::language::GoalResolver`] to label ([`super::label_plain_queries`]).
///
/// # Errors
/// [`EvalError::Queries`] naming the file and the line: unreadable, malformed (see
/// [`parse_queries`]), a label not in the scene (listing the scene's labels), or no query at
/// all.
pub fn read_queries(path: &Path, scene_labels: &[String]) -> Result<Vec<QuerySpec>, EvalError> {
    let text = std::fs::read_to_string(path).map_err(|e| EvalError::Queries {
        path: path.to_path_buf(),
        line: 0,
        message: format!("cannot read it: {e}"),
    })?;
    let lines = parse_queries(&text, path)?;
    if lines.is_empty() {
        return Err(EvalError::Queries {
            path: path.to_path_buf(),
            line: 0,
            message: "expected at least one query".into(),
        });
    }
    lines
        .into_iter()
        .map(|q| {
            if q.spec.labels.is_some() {
                q.spec
                    .resolve(scene_labels)
                    .map_err(|message| EvalError::Queries {
                        path: path.to_path_buf(),
                        line: q.line,
                        message,
                    })?;
            }
            Ok(q.spec)
        })
        .collect()
}

/// The shipped paraphrases (`assets/queries/paraphrases.jsonl`, built in) that fit a scene
/// with `scene_labels`: those with at least one label in the scene, keeping only those labels.
///
/// # Errors
/// [`EvalError::Queries`] when the built-in file is malformed (a test guards it).
pub fn shipped_paraphrases(scene_labels: &[String]) -> Result<Vec<QuerySpec>, EvalError> {
    shipped_phrasings(PhrasingSet::Train, scene_labels)
}

/// The phrasings of `set` that fit a scene with `scene_labels` (as [`shipped_paraphrases`]).
///
/// # Errors
/// As [`shipped_paraphrases`].
pub fn shipped_phrasings(
    set: PhrasingSet,
    scene_labels: &[String],
) -> Result<Vec<QuerySpec>, EvalError> {
    Ok(set
        .queries()?
        .into_iter()
        .filter_map(|q| {
            let labels: Vec<String> = q
                .labels
                .unwrap_or_default()
                .iter()
                .filter_map(|l| scene_labels.iter().find(|s| s.eq_ignore_ascii_case(l)))
                .cloned()
                .collect();
            (!labels.is_empty()).then(|| QuerySpec::with_labels(q.text, labels))
        })
        .collect())
}

/// A query with its targets in a scene.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ResolvedQuery {
    /// The text the planners are given.
    pub text: String,
    /// Scene labels of its target objects.
    pub labels: Vec<String>,
    /// Whether the text names none of them (see [`is_paraphrase`]).
    pub paraphrase: bool,
    /// An instance goal's anchor labels (see [`QuerySpec::near`]); empty otherwise.
    pub near: Vec<String>,
    /// The room kind of a room goal or of an instance goal in a room (see
    /// [`QuerySpec::room`]).
    pub room: Option<String>,
}

impl ResolvedQuery {
    /// What its success is judged against.
    pub fn goal(&self) -> QueryGoal {
        match (&self.room, self.near.is_empty(), self.labels.is_empty()) {
            (Some(_), _, true) => QueryGoal::Room,
            (Some(_), _, false) | (None, false, _) => QueryGoal::Instance,
            (None, true, _) => QueryGoal::Category,
        }
    }
}

/// What a query's success is judged against.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QueryGoal {
    /// Any object of its labels (ObjectNav).
    #[default]
    Category,
    /// One object, or those inside one kind of room (GOAT-Bench's instance goals).
    Instance,
    /// A kind of room: stopping inside one.
    Room,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(l: &[&str]) -> Vec<String> {
        l.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn specs_load_from_strings_and_objects_and_round_trip() {
        let v: Vec<QuerySpec> = serde_json::from_str(
            r#"["the sofa", {"text": "a place to take a nap", "labels": ["bed"]},
                {"text": "the bed"}]"#,
        )
        .unwrap();
        assert_eq!(
            v,
            [
                QuerySpec::new("the sofa"),
                QuerySpec::with_labels("a place to take a nap", ["bed"]),
                QuerySpec::new("the bed"),
            ]
        );
        let back: Vec<QuerySpec> =
            serde_json::from_str(&serde_json::to_string(&v).unwrap()).unwrap();
        assert_eq!(back, v);
        assert!(serde_json::from_str::<QuerySpec>(r#"{"text": "x", "label": ["bed"]}"#).is_err());
    }

    #[test]
    fn resolving_uses_given_labels_or_those_in_the_text() {
        let scene = labels(&["bed", "chair", "office chair"]);
        assert_eq!(
            QuerySpec::new("the office chair").resolve(&scene).unwrap(),
            ["chair", "office chair"]
        );
        assert_eq!(
            QuerySpec::with_labels("a nap", ["Bed", "bed"])
                .resolve(&scene)
                .unwrap(),
            ["bed"]
        );
        let e = QuerySpec::with_labels("a nap", ["sofa"])
            .resolve(&scene)
            .unwrap_err();
        assert!(
            e.contains("`sofa`") && e.contains("bed, chair, office chair"),
            "{e}"
        );
        let e = QuerySpec::new("a nap").resolve(&scene).unwrap_err();
        assert!(e.contains("names no object label"), "{e}");
        assert!(is_paraphrase("a nap", &labels(&["bed"])));
        assert!(!is_paraphrase("The Bed", &labels(&["bed"])));
    }
}
