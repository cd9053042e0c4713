//! Instance goals: one object named by its relation to another ("the lamp next to the bed",
//! "the chair at the desk", "the nightstand closest to the sofa") or to a room ("the plant in
//! the bedroom"). [`parse_relation`] splits
//! such a text into what is asked for and what it is near; resolving both parts and picking
//! the instance is the caller's (the env knows where objects are).

use super::words::words;

/// Phrases that put a goal next to another object, longest first so that "closest to" is
/// read before "closest".
const NEAR_PHRASES: &[&str] = &[
    "in front of",
    "closest to",
    "nearest to",
    "next to",
    "close to",
    "right by",
    "beside",
    "besides",
    "nearest",
    "closest",
    "inside",
    "near",
    "by",
    "at",
    "in",
];

/// A goal named by its relation to an anchor object.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RelationalGoal {
    /// The words before the relation: what is asked for ("the lamp").
    pub target: String,
    /// The relation's words ("next to").
    pub relation: String,
    /// The words after it: the object it is near ("the bed").
    pub anchor: String,
}

/// Splits `text` at its first relation phrase (see [`NEAR_PHRASES`]) into target and anchor,
/// each holding at least one word that is not an article; `None` when there is no such split.
pub fn parse_relation(text: &str) -> Option<RelationalGoal> {
    let w = words(text);
    let articles = ["the", "a", "an", "my", "our"];
    let content = |ws: &[String]| ws.iter().any(|x| !articles.contains(&x.as_str()));
    for start in 1..w.len() {
        for phrase in NEAR_PHRASES {
            let p: Vec<&str> = phrase.split(' ').collect();
            let end = start + p.len();
            if end < w.len()
                && w[start..end]
                    .iter()
                    .map(String::as_str)
                    .eq(p.iter().copied())
                && content(&w[..start])
                && content(&w[end..])
            {
                return Some(RelationalGoal {
                    target: w[..start].join(" "),
                    relation: (*phrase).to_string(),
                    anchor: w[end..].join(" "),
                });
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relations_split_target_and_anchor() {
        let r = parse_relation("Go to the lamp next to the bed").unwrap();
        assert_eq!(
            (r.target.as_str(), r.relation.as_str(), r.anchor.as_str()),
            ("go to the lamp", "next to", "the bed")
        );
        let r = parse_relation("the nightstand closest to the sofa").unwrap();
        assert_eq!(
            (r.relation.as_str(), r.anchor.as_str()),
            ("closest to", "the sofa")
        );
        let r = parse_relation("the chair at the desk").unwrap();
        assert_eq!(
            (r.target.as_str(), r.anchor.as_str()),
            ("the chair", "the desk")
        );
        // No relation, or nothing on one side of it.
        assert_eq!(parse_relation("go to the fridge"), None);
        assert_eq!(parse_relation("near the sofa"), None);
        assert_eq!(parse_relation("the sofa near"), None);
    }
}
