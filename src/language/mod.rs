//! What a goal text means: which of a scene's objects (by label, instance or room) a text such
//! as "go to the fridge" or "somewhere to nap" asks for. Every interface (the env's `reset`,
//! episode sets, `usanet eval`, `usanet plan --query`, the demo, a map's query decoding)
//! resolves text through this module.
//!
//! Entry points:
//! - [`GoalResolver`]: scores a text against every candidate label by meaning (the text
//!   encoder) and by name (whole words or a typo of a label or alias); [`ResolverConfig`] holds
//!   its weights and the "none of these" threshold.
//! - [`AffordanceLexicon`]: other names and uses of household objects (shipped in
//!   `assets/lexicon/affordances.jsonl`), looked up by label or alias.
//! - [`parse_relation`]: an instance goal's parts ("the lamp" next to "the bed").
//! - [`room_asked_for`]: the room a request names ("go to the kitchen"), from [`ROOM_WORDS`];
//!   [`RoomPrior`]: which objects stand in which room (`assets/lexicon/rooms.jsonl`).
//! - [`words`], [`exact_spans`], [`typo_spans`]: how a text's words are read.

mod error;
mod lexicon;
mod relation;
mod resolver;
mod rooms;
mod words;

pub use self::error::LanguageError;
pub use self::lexicon::{AffordanceLexicon, LexiconEntry, normalise};
pub use self::relation::{RelationalGoal, parse_relation};
pub use self::resolver::{
    GoalCandidate, GoalResolver, LabelFeatures, LabelScore, MatchKind, Resolution, ResolverConfig,
    candidate_texts, nearest, scene_candidates,
};
pub use self::rooms::{ROOM_WORDS, RoomEntry, RoomPrior, room_asked_for, shipped_prior};
pub use self::words::{exact_spans, typo_spans, words};
