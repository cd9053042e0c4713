//! [`GoalResolver`]: which of a scene's labels a goal text means, by meaning and by name.
//!
//! Every label is described by texts: its *names* (the label, and with the lexicon on the
//! [`AffordanceLexicon`]'s aliases of it) and its *other texts* (the scene's descriptions of
//! its objects, and the lexicon's uses). A goal text is scored against every label by
//! - meaning: the cosine between the text's embedding and the label's nearest name, its nearest
//!   other text, and its key (the normalised sum of all its texts' unit embeddings, what the
//!   map's vocabulary is matched with), weighted by [`ResolverConfig`];
//! - name: a bonus when one of the label's names is what the text asks for, as whole words
//!   after nothing but command words ("go to the couch"; a name inside a longer name that also
//!   occurs, `chair` in "the office chair", does not count), the same with a typo ("the
//!   refridgerator"), and none (by default) when a name occurs later, where it describes the
//!   goal ("the low unit the tv sits on").
//!
//! The best label wins; labels within [`ResolverConfig::tie_margin`] of it are kept beside it
//! (a goal that a sink and a washbasin both satisfy); below [`GoalResolver::threshold`]
//! nothing matches and [`LanguageError::NoMatch`] names the nearest candidates.

use serde::{Deserialize, Serialize};

use crate::embed::Embedder;
use crate::scene::{Scene, is_structural};

use super::error::LanguageError;
use super::lexicon::{AffordanceLexicon, normalise};
use super::words::{exact_spans, typo_spans, words};

/// A label a goal can resolve to, with the scene's texts about its objects.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct GoalCandidate {
    /// The label, as the scene spells it.
    pub label: String,
    /// Descriptions of its objects (glTF `extras.description`, the generator's, Habitat's).
    pub descriptions: Vec<String>,
}

impl GoalCandidate {
    /// A candidate with no description.
    pub fn new(label: impl Into<String>) -> Self {
        Self {
            label: label.into(),
            descriptions: Vec::new(),
        }
    }

    /// The same candidate with these descriptions.
    pub fn with_descriptions(mut self, descriptions: impl IntoIterator<Item = String>) -> Self {
        self.descriptions = descriptions.into_iter().collect();
        self
    }
}

/// The goal candidates of `scene`: one per distinct non-structural label of an object with
/// triangles, with its objects' descriptions, in label order.
pub fn scene_candidates(scene: &Scene) -> Vec<GoalCandidate> {
    let mut by_label: std::collections::BTreeMap<&str, GoalCandidate> = Default::default();
    for o in scene
        .objects
        .iter()
        .filter(|o| o.triangle_count() > 0 && !is_structural(&o.label))
    {
        let c = by_label
            .entry(o.label.as_str())
            .or_insert_with(|| GoalCandidate::new(&o.label));
        if let Some(d) = &o.description
            && !c.descriptions.contains(d)
        {
            c.descriptions.push(d.clone());
        }
    }
    by_label.into_values().collect()
}

/// How goal texts are scored (see the module docs). The defaults were tuned on the shipped
/// paraphrases (`assets/queries/paraphrases.jsonl`, `paraphrases-heldout.jsonl`) and measured on
/// sets written blind (`assets/queries/heldout-*.jsonl`); `BENCHMARKS.md` has the figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ResolverConfig {
    /// Use the shipped [`AffordanceLexicon`]'s aliases and uses [default: true].
    pub lexicon: bool,
    /// Weight of the cosine to the label's nearest name [default: 0.2].
    pub name_weight: f32,
    /// Weight of the cosine to the label's nearest other text (descriptions, uses)
    /// [default: 0.3].
    pub other_weight: f32,
    /// Weight of the cosine to the label's key [default: 0.4].
    pub key_weight: f32,
    /// Added when one of the label's names is what the text asks for ([`MatchKind::Name`])
    /// [default: 0.2].
    pub exact_bonus: f32,
    /// Added when one of the label's names occurs in the text with a typo [default: 0.2].
    pub typo_bonus: f32,
    /// Added when one of the label's names occurs later in the text, after words that
    /// describe the goal ([`MatchKind::Mention`]) [default: 0].
    pub mention_bonus: f32,
    /// The least score a label needs to be a match at all [default: 0.2].
    pub min_score: f32,
    /// The calibrated "none of these": a match must also score at least this quantile of the
    /// best scores that off-topic requests (`assets/queries/off-topic.txt`: "take me to the
    /// moon") get among the same candidates, so the threshold follows the scene's labels, the
    /// lexicon and the encoder; 0 turns it off [default: 0.9].
    pub none_quantile: f32,
    /// Labels within this much of the best one are resolved beside it [default: 0].
    pub tie_margin: f32,
}

impl Default for ResolverConfig {
    fn default() -> Self {
        Self {
            lexicon: true,
            name_weight: 0.2,
            other_weight: 0.3,
            key_weight: 0.4,
            exact_bonus: 0.2,
            typo_bonus: 0.2,
            mention_bonus: 0.0,
            min_score: 0.2,
            none_quantile: 0.9,
            tie_margin: 0.0,
        }
    }
}

impl ResolverConfig {
    /// The same config with the lexicon on or off.
    pub fn with_lexicon(mut self, lexicon: bool) -> Self {
        self.lexicon = lexicon;
        self
    }

    /// What is wrong with it, if anything: a weight or bonus that is negative or not finite.
    pub fn problem(&self) -> Option<String> {
        let fields = [
            ("name_weight", self.name_weight),
            ("other_weight", self.other_weight),
            ("key_weight", self.key_weight),
            ("exact_bonus", self.exact_bonus),
            ("typo_bonus", self.typo_bonus),
            ("mention_bonus", self.mention_bonus),
            ("tie_margin", self.tie_margin),
        ];
        if !(0.0..=1.0).contains(&self.none_quantile) {
            return Some(format!(
                "resolver field `none_quantile`: expected a quantile in [0, 1], got {}",
                self.none_quantile
            ));
        }
        fields
            .iter()
            .find(|(_, v)| !v.is_finite() || *v < 0.0)
            .map(|(f, v)| format!("resolver field `{f}`: expected a finite value >= 0, got {v}"))
            .or_else(|| {
                (!self.min_score.is_finite()).then(|| {
                    format!(
                        "resolver field `min_score`: expected a finite value, got {}",
                        self.min_score
                    )
                })
            })
    }
}

/// How a label came to score what it did.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MatchKind {
    /// One of its names is what the text asks for: it occurs after nothing but command words
    /// ("go to the couch", "please find my tv").
    Name,
    /// As [`MatchKind::Name`], with a typo ("the refridgerator").
    Typo,
    /// One of its names occurs later in the text, where it usually describes the goal rather
    /// than being it ("the low unit the tv sits on", "a small table beside the couch").
    Mention,
    /// By meaning alone.
    Meaning,
}

/// One label's score for a goal text.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LabelScore {
    /// The label.
    pub label: String,
    /// Its score (higher is better; see [`ResolverConfig`]).
    pub score: f32,
    /// How it was matched.
    pub kind: MatchKind,
}

/// What one label's score for a goal text is made of (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LabelFeatures {
    /// The label.
    pub label: String,
    /// Cosine between the text and the label's nearest name.
    pub name: f32,
    /// Cosine between the text and the label's nearest other text (its nearest name when it
    /// has none).
    pub other: f32,
    /// Cosine between the text and the label's key.
    pub key: f32,
    /// Whether a name occurs in the text, with a typo, or not at all.
    pub kind: MatchKind,
}

impl LabelFeatures {
    /// The score `config` gives it.
    pub fn score(&self, config: &ResolverConfig) -> f32 {
        let bonus = match self.kind {
            MatchKind::Name => config.exact_bonus,
            MatchKind::Typo => config.typo_bonus,
            MatchKind::Mention => config.mention_bonus,
            MatchKind::Meaning => 0.0,
        };
        config.name_weight * self.name
            + config.other_weight * self.other
            + config.key_weight * self.key
            + bonus
    }
}

/// What a goal text resolved to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Resolution {
    /// The goal text.
    pub text: String,
    /// The labels it means (the best one first; more when several are within the tie margin).
    pub labels: Vec<String>,
    /// Every label's score, best first.
    pub ranking: Vec<LabelScore>,
}

impl Resolution {
    /// The best label's score.
    pub fn best_score(&self) -> f32 {
        self.ranking.first().map_or(f32::NEG_INFINITY, |s| s.score)
    }
}

/// One label with the embeddings of its texts.
#[derive(Clone, Debug)]
struct LabelTexts {
    label: String,
    /// Its names split into words, for the name bonus.
    name_words: Vec<Vec<String>>,
    /// Unit embeddings of its names.
    names: Vec<Vec<f32>>,
    /// Unit embeddings of its other texts.
    others: Vec<Vec<f32>>,
    /// Normalised sum of every text's unit embedding.
    key: Vec<f32>,
}

/// Resolves goal texts to the labels of one set of candidates (a scene's, a map's).
#[derive(Clone, Debug)]
pub struct GoalResolver {
    labels: Vec<LabelTexts>,
    config: ResolverConfig,
    dim: usize,
    /// The score a match needs (see [`ResolverConfig::none_quantile`]).
    threshold: f32,
}

/// The off-topic requests behind [`ResolverConfig::none_quantile`].
const OFF_TOPIC: &str = include_str!("../../assets/queries/off-topic.txt");

/// The lines of [`OFF_TOPIC`] that are requests (not blank, not comments).
fn off_topic() -> Vec<&'static str> {
    OFF_TOPIC
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect()
}

/// The `q` quantile of `values` (nearest rank; `NEG_INFINITY` for none).
fn quantile(values: &mut [f32], q: f32) -> f32 {
    if values.is_empty() {
        return f32::NEG_INFINITY;
    }
    values.sort_by(f32::total_cmp);
    let rank = ((values.len() - 1) as f32 * q).round() as usize;
    values[rank.min(values.len() - 1)]
}

fn unit(v: &[f32]) -> Vec<f32> {
    let n = v.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-12);
    v.iter().map(|x| x / n).collect()
}

fn dot(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The names and other texts of `candidate` (see the module docs), each list without repeats.
pub fn candidate_texts(
    candidate: &GoalCandidate,
    lexicon: Option<&AffordanceLexicon>,
) -> (Vec<String>, Vec<String>) {
    let label = candidate.label.trim().replace('_', " ");
    let mut names = vec![label];
    let mut others: Vec<String> = Vec::new();
    if let Some(entry) = lexicon.and_then(|l| l.entry(&candidate.label)) {
        names.push(entry.label.clone());
        names.extend(entry.aliases.iter().cloned());
        others.extend(entry.uses.iter().cloned());
    }
    others.extend(candidate.descriptions.iter().cloned());
    let mut seen = std::collections::BTreeSet::new();
    names.retain(|t| seen.insert(normalise(t)));
    others.retain(|t| !t.trim().is_empty() && seen.insert(normalise(t)));
    (names, others)
}

impl GoalResolver {
    /// Embeds every candidate's texts once (one [`Embedder::embed_batch`] call). Candidates
    /// with the same label (case-insensitive) are merged.
    ///
    /// # Errors
    /// [`LanguageError::Config`] for a config with a [`ResolverConfig::problem`];
    /// [`LanguageError::NoCandidates`] for none; the encoder's errors; the lexicon's (a test
    /// guards the shipped one).
    pub fn new(
        candidates: &[GoalCandidate],
        encoder: &dyn Embedder,
        config: ResolverConfig,
    ) -> Result<Self, LanguageError> {
        if let Some(message) = config.problem() {
            return Err(LanguageError::Config(message));
        }
        let mut merged: Vec<GoalCandidate> = Vec::new();
        for c in candidates.iter().filter(|c| !c.label.trim().is_empty()) {
            match merged
                .iter_mut()
                .find(|m| normalise(&m.label) == normalise(&c.label))
            {
                Some(m) => m.descriptions.extend(c.descriptions.iter().cloned()),
                None => merged.push(c.clone()),
            }
        }
        if merged.is_empty() {
            return Err(LanguageError::NoCandidates);
        }
        let lexicon = if config.lexicon {
            Some(AffordanceLexicon::shipped()?)
        } else {
            None
        };
        let texts: Vec<(Vec<String>, Vec<String>)> = merged
            .iter()
            .map(|c| candidate_texts(c, lexicon.as_ref()))
            .collect();
        let mut all: Vec<&str> = texts
            .iter()
            .flat_map(|(n, o)| n.iter().chain(o))
            .map(String::as_str)
            .collect();
        all.sort_unstable();
        all.dedup();
        let vectors = encoder.embed_batch(&all)?;
        let vector_of = |t: &str| -> Vec<f32> {
            all.binary_search(&t)
                .map_or_else(|_| Vec::new(), |i| unit(&vectors[i]))
        };
        let labels = merged
            .iter()
            .zip(&texts)
            .map(|(c, (names, others))| {
                let names_v: Vec<Vec<f32>> = names.iter().map(|t| vector_of(t)).collect();
                let others_v: Vec<Vec<f32>> = others.iter().map(|t| vector_of(t)).collect();
                let mut sum = vec![0.0f32; encoder.dim()];
                for v in names_v.iter().chain(&others_v) {
                    sum.iter_mut().zip(v).for_each(|(s, x)| *s += x);
                }
                LabelTexts {
                    label: c.label.clone(),
                    name_words: names.iter().map(|n| words(n)).collect(),
                    names: names_v,
                    others: others_v,
                    key: unit(&sum),
                }
            })
            .collect();
        let mut resolver = Self {
            labels,
            config,
            dim: encoder.dim(),
            threshold: f32::NEG_INFINITY,
        };
        resolver.threshold = resolver.config.min_score;
        if resolver.config.none_quantile > 0.0 {
            let requests = off_topic();
            let embedded = encoder.embed_batch(&requests)?;
            let mut best: Vec<f32> = requests
                .iter()
                .zip(&embedded)
                .map(|(t, e)| {
                    resolver
                        .rank_embedded(t, e)
                        .first()
                        .map_or(f32::NEG_INFINITY, |s| s.score)
                })
                .collect();
            let q = quantile(&mut best, resolver.config.none_quantile);
            resolver.threshold = resolver.threshold.max(q);
        }
        Ok(resolver)
    }

    /// The score a label needs to be resolved: [`ResolverConfig::min_score`], raised to the
    /// [`ResolverConfig::none_quantile`] of the off-topic requests' best scores.
    pub fn threshold(&self) -> f32 {
        self.threshold
    }

    /// The candidate labels, in the order given.
    pub fn labels(&self) -> impl Iterator<Item = &str> {
        self.labels.iter().map(|l| l.label.as_str())
    }

    /// The config it scores with.
    pub fn config(&self) -> &ResolverConfig {
        &self.config
    }

    /// Per label, the normalised sum of its texts' unit embeddings (the key a map's vocabulary
    /// target of that label is matched with), in [`Self::labels`] order.
    pub fn keys(&self) -> impl Iterator<Item = (&str, &[f32])> {
        self.labels
            .iter()
            .map(|l| (l.label.as_str(), l.key.as_slice()))
    }

    /// Per label (in [`Self::labels`] order), what its score for `text` (whose embedding by
    /// the resolver's encoder is `embedding`) is made of.
    pub fn features(&self, text: &str, embedding: &[f32]) -> Vec<LabelFeatures> {
        let q = unit(embedding);
        let text_words = words(text);
        // Name occurrences: (label, first word, words spanned, exact).
        let mut found: Vec<(usize, usize, usize, bool)> = Vec::new();
        for (k, l) in self.labels.iter().enumerate() {
            for name in &l.name_words {
                for i in exact_spans(&text_words, name) {
                    found.push((k, i, name.len(), true));
                }
            }
        }
        let exact_count = found.len();
        for (k, l) in self.labels.iter().enumerate() {
            for name in &l.name_words {
                for (i, n) in typo_spans(&text_words, name) {
                    let overlaps = found[..exact_count]
                        .iter()
                        .any(|&(_, j, m, _)| i < j + m && j < i + n);
                    if !overlaps {
                        found.push((k, i, n, false));
                    }
                }
            }
        }
        // A name inside a longer name's occurrence does not count ("chair" in "office chair").
        let maximal = |&(_, i, n, _): &(usize, usize, usize, bool)| {
            !found
                .iter()
                .any(|&(_, j, m, _)| m > n && j <= i && i + n <= j + m)
        };
        let leads = |i: usize| text_words[..i].iter().all(|w| is_command_word(w));
        let rank = |k: MatchKind| match k {
            MatchKind::Name => 3,
            MatchKind::Typo => 2,
            MatchKind::Mention => 1,
            MatchKind::Meaning => 0,
        };
        let mut kinds = vec![MatchKind::Meaning; self.labels.len()];
        for &(k, i, _, exact) in found.iter().filter(|f| maximal(f)) {
            let kind = match (leads(i), exact) {
                (true, true) => MatchKind::Name,
                (true, false) => MatchKind::Typo,
                (false, _) => MatchKind::Mention,
            };
            if rank(kind) > rank(kinds[k]) {
                kinds[k] = kind;
            }
        }
        let best = |vs: &[Vec<f32>]| {
            vs.iter()
                .map(|v| dot(v, &q))
                .fold(f32::NEG_INFINITY, f32::max)
        };
        self.labels
            .iter()
            .zip(kinds)
            .map(|(l, kind)| {
                let name = best(&l.names);
                LabelFeatures {
                    label: l.label.clone(),
                    name,
                    other: if l.others.is_empty() {
                        name
                    } else {
                        best(&l.others)
                    },
                    key: dot(&l.key, &q),
                    kind,
                }
            })
            .collect()
    }

    /// Every label's score for `text` whose embedding (by the encoder the resolver was built
    /// with) is `embedding`, best first (ties in label order).
    pub fn rank_embedded(&self, text: &str, embedding: &[f32]) -> Vec<LabelScore> {
        let mut ranking: Vec<LabelScore> = self
            .features(text, embedding)
            .into_iter()
            .map(|f| LabelScore {
                score: f.score(&self.config),
                label: f.label,
                kind: f.kind,
            })
            .collect();
        ranking.sort_by(|a, b| b.score.total_cmp(&a.score));
        ranking
    }

    /// Every label's score for `text`, best first.
    ///
    /// # Errors
    /// [`LanguageError::EmptyGoal`]; the encoder's.
    pub fn rank(
        &self,
        text: &str,
        encoder: &dyn Embedder,
    ) -> Result<Vec<LabelScore>, LanguageError> {
        if words(text).is_empty() {
            return Err(LanguageError::EmptyGoal);
        }
        Ok(self.rank_embedded(text, &encoder.embed(text)?))
    }

    /// The labels `text` means (see the module docs).
    ///
    /// # Errors
    /// [`LanguageError::EmptyGoal`]; [`LanguageError::NoMatch`] when the best score is below
    /// [`GoalResolver::threshold`], naming the nearest candidates; the encoder's.
    pub fn resolve(&self, text: &str, encoder: &dyn Embedder) -> Result<Resolution, LanguageError> {
        if words(text).is_empty() {
            return Err(LanguageError::EmptyGoal);
        }
        self.resolve_embedded(text, &encoder.embed(text)?)
    }

    /// [`Self::resolve`] with the text's embedding given.
    ///
    /// # Errors
    /// As [`Self::resolve`] (without the encoder's).
    pub fn resolve_embedded(
        &self,
        text: &str,
        embedding: &[f32],
    ) -> Result<Resolution, LanguageError> {
        if words(text).is_empty() {
            return Err(LanguageError::EmptyGoal);
        }
        if embedding.len() != self.dim {
            return Err(LanguageError::Config(format!(
                "goal `{text}`: its embedding has {} values, the resolver's encoder {}",
                embedding.len(),
                self.dim
            )));
        }
        let ranking = self.rank_embedded(text, embedding);
        let best = ranking.first().map_or(f32::NEG_INFINITY, |s| s.score);
        if best < self.threshold {
            return Err(LanguageError::NoMatch {
                goal: text.to_string(),
                best,
                threshold: self.threshold,
                nearest: nearest(&ranking, 3),
            });
        }
        let labels = ranking
            .iter()
            .take_while(|s| s.score >= best - self.config.tie_margin)
            .map(|s| s.label.clone())
            .collect();
        Ok(Resolution {
            text: text.to_string(),
            labels,
            ranking,
        })
    }
}

/// Words that ask for a goal without describing it: a name after nothing but these is what
/// the text asks for ([`MatchKind::Name`]).
const COMMAND_WORDS: &[&str] = &[
    "a", "an", "the", "my", "our", "your", "his", "her", "their", "this", "that", "some", "go",
    "goto", "to", "take", "me", "us", "find", "locate", "navigate", "head", "walk", "drive",
    "move", "bring", "get", "show", "lead", "guide", "please", "can", "could", "would", "will",
    "you", "i", "we", "want", "need", "like", "let", "lets", "s", "over", "towards", "toward",
    "where", "is", "are", "hey", "ok", "okay", "now", "robot", "and", "then", "just", "there",
    "back", "straight", "quickly", "turn", "switch", "on", "off", "open", "use", "visit", "reach",
    "approach", "stop", "at", "by", "near", "next", "up", "come", "return",
];

/// Whether `word` (lower case) is one of [`COMMAND_WORDS`].
fn is_command_word(word: &str) -> bool {
    COMMAND_WORDS.contains(&word)
}

/// The first `n` of `ranking` as `label 0.41, label 0.38`.
pub fn nearest(ranking: &[LabelScore], n: usize) -> String {
    ranking
        .iter()
        .take(n)
        .map(|s| format!("{} {:.2}", s.label, s.score))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::embed::HashedConfig;

    fn hashed() -> crate::embed::Hashed {
        HashedConfig::default().init().unwrap()
    }

    fn resolver(labels: &[&str], config: ResolverConfig) -> GoalResolver {
        let candidates: Vec<GoalCandidate> =
            labels.iter().map(|l| GoalCandidate::new(*l)).collect();
        GoalResolver::new(&candidates, &hashed(), config).unwrap()
    }

    #[test]
    fn names_and_aliases_that_the_text_asks_for_win() {
        let e = hashed();
        let r = resolver(
            &[
                "sofa",
                "bed",
                "side table",
                "nightstand",
                "rug",
                "television",
                "tv stand",
            ],
            ResolverConfig::default(),
        );
        let labels = |t: &str| r.resolve(t, &e).unwrap().labels;
        assert_eq!(labels("go to the couch"), ["sofa"]);
        assert_eq!(labels("Take me to the BED, please"), ["bed"]);
        // The longer name wins over the names inside it.
        assert_eq!(labels("the bedside table"), ["nightstand"]);
        assert_eq!(labels("go to the side table"), ["side table"]);
        // Whole words only: "drug store" holds no rug.
        let ranking = r.rank("go to the drug store", &e).unwrap();
        let rug = ranking.iter().find(|s| s.label == "rug").unwrap();
        assert_eq!(rug.kind, MatchKind::Meaning);
        // A typo of a name counts; a name after describing words is a mention.
        let ranking = r.rank("the televsion", &e).unwrap();
        assert_eq!(
            (ranking[0].label.as_str(), ranking[0].kind),
            ("television", MatchKind::Typo)
        );
        let ranking = r.rank("the low unit the tv sits on", &e).unwrap();
        let tv = ranking.iter().find(|s| s.label == "television").unwrap();
        assert_eq!(tv.kind, MatchKind::Mention);
    }

    #[test]
    fn a_scene_label_that_is_an_alias_gets_the_lexicon_entry() {
        let e = hashed();
        let r = resolver(&["fridge", "tv", "bed"], ResolverConfig::default());
        // "refrigerator" and "telly" are the lexicon's names of what this scene calls fridge, tv.
        assert_eq!(
            r.resolve("go to the refrigerator", &e).unwrap().labels,
            ["fridge"]
        );
        assert_eq!(r.resolve("the telly", &e).unwrap().labels, ["tv"]);
        let off = resolver(
            &["fridge", "tv", "bed"],
            ResolverConfig::default().with_lexicon(false),
        );
        let ranking = off.rank("the telly", &e).unwrap();
        assert!(
            ranking.iter().all(|s| s.kind == MatchKind::Meaning),
            "{ranking:?}"
        );
    }

    #[test]
    fn nothing_matching_is_an_error_naming_the_nearest_candidates() {
        let e = hashed();
        let r = resolver(&["sofa", "bed"], ResolverConfig::default());
        assert!(r.threshold() >= r.config().min_score);
        match r.resolve("xyzzy plugh", &e) {
            Err(LanguageError::NoMatch {
                goal,
                best,
                threshold,
                nearest,
            }) => {
                assert_eq!(goal, "xyzzy plugh");
                assert!(best < threshold);
                assert!(
                    nearest.contains("sofa") && nearest.contains("bed"),
                    "{nearest}"
                );
            }
            other => panic!("expected NoMatch, got {other:?}"),
        }
        assert!(matches!(
            r.resolve(" ?! ", &e),
            Err(LanguageError::EmptyGoal)
        ));
        assert!(matches!(
            GoalResolver::new(&[], &e, ResolverConfig::default()),
            Err(LanguageError::NoCandidates)
        ));
    }

    #[test]
    fn ties_resolve_to_every_label_within_the_margin() {
        let e = hashed();
        let config = ResolverConfig {
            tie_margin: 10.0,
            ..ResolverConfig::default()
        };
        let r = resolver(&["sink", "washbasin"], config);
        let got = r.resolve("the sink", &e).unwrap();
        assert_eq!(got.labels, ["sink", "washbasin"]);
        assert_eq!(got.ranking.len(), 2);
        assert!(got.best_score() >= got.ranking[1].score);
    }

    #[test]
    fn bad_configs_are_refused_naming_the_field() {
        let e = hashed();
        for (config, field) in [
            (
                ResolverConfig {
                    exact_bonus: -1.0,
                    ..ResolverConfig::default()
                },
                "exact_bonus",
            ),
            (
                ResolverConfig {
                    name_weight: f32::NAN,
                    ..ResolverConfig::default()
                },
                "name_weight",
            ),
            (
                ResolverConfig {
                    none_quantile: 1.5,
                    ..ResolverConfig::default()
                },
                "none_quantile",
            ),
        ] {
            let err = GoalResolver::new(&[GoalCandidate::new("bed")], &e, config).unwrap_err();
            assert!(err.to_string().contains(field), "{err}");
        }
        let parsed: Result<ResolverConfig, _> =
            serde_json::from_str(r#"{"lexicon": false, "bonus": 1}"#);
        assert!(parsed.is_err());
    }

    #[test]
    fn quantiles_are_nearest_rank() {
        let r = quantile(&mut [3.0, 1.0, 2.0], 0.5);
        assert_eq!(r, 2.0);
        assert_eq!(quantile(&mut [], 0.5), f32::NEG_INFINITY);
    }
}
