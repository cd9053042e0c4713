//! [`AffordanceLexicon`]: the other names of household objects and what they are for, which
//! the map's semantic targets carry beside an object's label and description (the
//! "affordance" half of USA-Net) so that goals phrased by use ("somewhere to nap") find the
//! object.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::Deserialize;

use super::MapError;

/// The lexicon shipped in `assets/lexicon/affordances.jsonl`.
const SHIPPED: &str = include_str!("../../assets/lexicon/affordances.jsonl");

/// Texts per label: aliases ("fridge") and uses ("keeps food and drinks cold").
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AffordanceLexicon {
    /// Normalised label (lower case, `_` as a space, trimmed) -> its texts, aliases first.
    entries: BTreeMap<String, Vec<String>>,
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
    /// None in a release (a test parses it); [`MapError::Json`] if the file were malformed.
    pub fn shipped() -> Result<Self, MapError> {
        Self::parse(SHIPPED, "assets/lexicon/affordances.jsonl")
    }

    /// Parses JSON lines `{"label": ..., "aliases": [...], "uses": [...]}`; blank lines and
    /// lines starting with `#` are skipped. `source` names the text in errors.
    ///
    /// # Errors
    /// [`MapError::Json`] naming `source` and the line: malformed JSON, an unknown field, an
    /// empty label or text, or a label given twice.
    pub fn parse(text: &str, source: &str) -> Result<Self, MapError> {
        let mut entries = BTreeMap::new();
        let error = |n: usize, message: String| MapError::Json {
            path: PathBuf::from(format!("{source}:{}", n + 1)),
            message,
        };
        for (n, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let parsed: Line = serde_json::from_str(line).map_err(|e| error(n, e.to_string()))?;
            let label = normalise(&parsed.label);
            let texts: Vec<String> = parsed.aliases.into_iter().chain(parsed.uses).collect();
            if label.is_empty() || texts.iter().any(|t| t.trim().is_empty()) {
                return Err(error(
                    n,
                    "expected a non-empty label and non-empty texts".into(),
                ));
            }
            if entries.insert(label.clone(), texts).is_some() {
                return Err(error(n, format!("label `{label}` is given twice")));
            }
        }
        Ok(Self { entries })
    }

    /// The texts of `label` (case-insensitive, `_` read as a space); empty when the lexicon
    /// does not know it.
    pub fn texts(&self, label: &str) -> &[String] {
        self.entries
            .get(&normalise(label))
            .map_or(&[], |t| t.as_slice())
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

fn normalise(label: &str) -> String {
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
