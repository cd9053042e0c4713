//! [`AffordanceLexicon`]: the other names of household objects and what they are for, which
//! goal resolution and the map's semantic targets carry beside an object's label and
//! description (the "affordance" half of USA-Net) so that goals phrased by use ("somewhere to
//! nap") find the object. A scene label is looked up by the entry's label or by one of its
//! aliases, so a scene that calls its fridge `fridge` gets the `refrigerator` entry.

use serde::Deserialize;
use std::collections::BTreeMap;

use super::LanguageError;

/// The lexicon shipped in `assets/lexicon/affordances.jsonl`.
const SHIPPED: &str = include_str!("../../assets/lexicon/affordances.jsonl");

/// Texts per label: aliases ("fridge") and uses ("keeps food and drinks cold").
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AffordanceLexicon {
    /// Normalised label (lower case, `_` as a space, trimmed) -> its entry.
    entries: BTreeMap<String, LexiconEntry>,
    /// Normalised alias -> the normalised labels that list it.
    by_alias: BTreeMap<String, Vec<String>>,
}

/// One label's line of the lexicon.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LexiconEntry {
    /// The entry's label, as written.
    pub label: String,
    /// Other names of the object ("fridge", "icebox").
    pub aliases: Vec<String>,
    /// What one does with it or where it is.
    pub uses: Vec<String>,
}

/// One line of the lexicon's JSON-lines file.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Line {
    label: String,
    #[serde(default)]
    aliases: Vec<String>,
    #[serde(default)]
    uses: Vec<String>,
}

impl AffordanceLexicon {
    /// The lexicon shipped with the crate (45 household categories, ReplicaCAD-like).
    ///
    /// # Errors
    /// None in a release (a test parses it); [`LanguageError::Lexicon`] if the file were
    /// malformed.
    pub fn shipped() -> Result<Self, LanguageError> {
        Self::parse(SHIPPED, "assets/lexicon/affordances.jsonl")
    }

    /// Parses JSON lines `{"label": ..., "aliases": [...], "uses": [...]}`; blank lines and
    /// lines starting with `#` are skipped. `source` names the text in errors.
    ///
    /// # Errors
    /// [`LanguageError::Lexicon`] naming `source` and the line: malformed JSON, an unknown
    /// field, an empty label or text, or a label given twice.
    pub fn parse(text: &str, source: &str) -> Result<Self, LanguageError> {
        let mut entries = BTreeMap::new();
        let mut by_alias: BTreeMap<String, Vec<String>> = BTreeMap::new();
        let error = |n: usize, message: String| LanguageError::Lexicon {
            source_name: source.to_string(),
            line: n + 1,
            message,
        };
        for (n, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let parsed: Line = serde_json::from_str(line).map_err(|e| error(n, e.to_string()))?;
            let label = normalise(&parsed.label);
            let texts = parsed.aliases.iter().chain(&parsed.uses);
            if label.is_empty() || texts.clone().any(|t| t.trim().is_empty()) {
                return Err(error(
                    n,
                    "expected a non-empty label and non-empty texts".into(),
                ));
            }
            for alias in &parsed.aliases {
                let labels = by_alias.entry(normalise(alias)).or_default();
                if !labels.contains(&label) {
                    labels.push(label.clone());
                }
            }
            let entry = LexiconEntry {
                label: parsed.label.trim().to_string(),
                aliases: parsed.aliases,
                uses: parsed.uses,
            };
            if entries.insert(label.clone(), entry).is_some() {
                return Err(error(n, format!("label `{label}` is given twice")));
            }
        }
        Ok(Self { entries, by_alias })
    }

    /// The entry of `label` (case-insensitive, `_` read as a space): the one whose label it
    /// is, else the one entry that lists it as an alias (a scene's `fridge` gets
    /// `refrigerator`'s entry; an alias two entries share picks neither).
    pub fn entry(&self, label: &str) -> Option<&LexiconEntry> {
        let key = normalise(label);
        self.entries
            .get(&key)
            .or_else(|| match self.by_alias.get(&key) {
                Some(labels) if labels.len() == 1 => self.entries.get(&labels[0]),
                _ => None,
            })
    }

    /// The texts of `label`'s [`Self::entry`], aliases then uses; an entry found through an
    /// alias also gives its own label ("refrigerator" for a scene's `fridge`), and never
    /// `label` itself. Empty when the lexicon does not know it.
    pub fn texts(&self, label: &str) -> Vec<String> {
        let key = normalise(label);
        let Some(entry) = self.entry(label) else {
            return Vec::new();
        };
        std::iter::once(&entry.label)
            .chain(&entry.aliases)
            .chain(&entry.uses)
            .filter(|t| normalise(t) != key)
            .cloned()
            .collect()
    }

    /// Every entry, in label order.
    pub fn entries(&self) -> impl Iterator<Item = &LexiconEntry> {
        self.entries.values()
    }

    /// How many labels the lexicon knows.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the lexicon knows no label.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

/// A label as the lexicon compares it: trimmed, lower case, `_` read as a space.
pub fn normalise(label: &str) -> String {
    label.trim().replace('_', " ").to_lowercase()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_lexicon_parses_and_finds_labels_in_any_spelling() {
        let lexicon = AffordanceLexicon::shipped().unwrap();
        assert!(lexicon.len() >= 40);
        assert!(lexicon.texts("Refrigerator").iter().any(|t| t == "fridge"));
        assert_eq!(
            lexicon.texts("kitchen_counter"),
            lexicon.texts("kitchen counter")
        );
        assert!(lexicon.texts("espresso machine").is_empty());
        // A scene label that is one of an entry's aliases gets that entry, with its label.
        let fridge = lexicon.texts("Fridge");
        assert!(fridge.iter().any(|t| t == "refrigerator"), "{fridge:?}");
        assert!(!fridge.iter().any(|t| t == "fridge"), "{fridge:?}");
        assert_eq!(lexicon.entry("telly").unwrap().label, "television");
        assert!(
            lexicon
                .texts("refrigerator")
                .iter()
                .all(|t| t != "refrigerator")
        );
    }

    #[test]
    fn malformed_lines_name_the_line() {
        let bad = "# c\n{\"label\": \"bed\", \"uses\": [\"sleep\"]}\n{\"label\": \"bed\"}\n";
        let e = AffordanceLexicon::parse(bad, "lex.jsonl")
            .unwrap_err()
            .to_string();
        assert!(e.contains("lex.jsonl:3") && e.contains("twice"), "{e}");
        let e = AffordanceLexicon::parse("{\"label\": \"x\", \"use\": []}", "l")
            .unwrap_err()
            .to_string();
        assert!(e.contains("l:1") && e.contains("unknown field"), "{e}");
        let e = AffordanceLexicon::parse("{\"label\": \" \", \"uses\": [\"a\"]}", "l")
            .unwrap_err()
            .to_string();
        assert!(e.contains("non-empty"), "{e}");
    }
}
