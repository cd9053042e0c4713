//! Room words: the rooms people ask for by name ("go to the kitchen"), for readers that know no
//! room list of their own (a learned map knows objects, not rooms). [`room_asked_for`] finds
//! the room a request ends with; [`RoomPrior`] says which objects stand in a room
//! (`assets/lexicon/rooms.jsonl`).

use serde::Deserialize;

use super::LanguageError;
use super::lexicon::normalise;
use super::words::{exact_spans, words};

/// The room-to-objects prior shipped in `assets/lexicon/rooms.jsonl`.
const SHIPPED_ROOMS: &str = include_str!("../../assets/lexicon/rooms.jsonl");

/// Which objects are typical of which room, from general knowledge of homes and offices: the
/// prior a map reads a room goal through ("go to the kitchen": where a stove, an oven or a
/// refrigerator stands).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RoomPrior {
    rooms: Vec<RoomEntry>,
}

/// One room of a [`RoomPrior`].
#[derive(Clone, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoomEntry {
    /// The room's name ("living room").
    pub room: String,
    /// Other names of it ("lounge").
    #[serde(default)]
    pub aliases: Vec<String>,
    /// Objects typical of it, most telling first.
    pub objects: Vec<String>,
}

impl RoomPrior {
    /// The prior shipped with the crate.
    ///
    /// # Errors
    /// None in a release (a test parses it); [`LanguageError::Lexicon`] if it were malformed.
    pub fn shipped() -> Result<Self, LanguageError> {
        Self::parse(SHIPPED_ROOMS, "assets/lexicon/rooms.jsonl")
    }

    /// Parses JSON lines `{"room": ..., "aliases": [...], "objects": [...]}`; blank lines and
    /// lines starting with `#` are skipped. `source` names the text in errors.
    ///
    /// # Errors
    /// [`LanguageError::Lexicon`] naming `source` and the line: malformed JSON, an unknown
    /// field, an empty room name or object list.
    pub fn parse(text: &str, source: &str) -> Result<Self, LanguageError> {
        let mut rooms = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line = raw.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let error = |message: String| LanguageError::Lexicon {
                source_name: source.to_string(),
                line: i + 1,
                message,
            };
            let entry: RoomEntry = serde_json::from_str(line).map_err(|e| {
                error(format!(
                    "expected {{\"room\": string, \"aliases\": [string], \"objects\": \
                     [string]}}: {e}"
                ))
            })?;
            if entry.room.trim().is_empty() || entry.objects.is_empty() {
                return Err(error(
                    "expected a room name and at least one object".to_string(),
                ));
            }
            rooms.push(entry);
        }
        Ok(Self { rooms })
    }

    /// The typical objects of `room` (found by name or alias, case-insensitive, `_` as a
    /// space); `None` for a room it does not know.
    pub fn objects_of(&self, room: &str) -> Option<&[String]> {
        let key = normalise(room);
        self.rooms
            .iter()
            .find(|r| normalise(&r.room) == key)
            .or_else(|| {
                self.rooms
                    .iter()
                    .find(|r| r.aliases.iter().any(|a| normalise(a) == key))
            })
            .map(|r| r.objects.as_slice())
    }

    /// Every room it knows.
    pub fn rooms(&self) -> impl Iterator<Item = &RoomEntry> {
        self.rooms.iter()
    }
}

/// Names of rooms, longest first within a family so that "dining room" is read before
/// "room"-less "dining". Covers the generator's room kinds, Habitat's HM3D region names and
/// everyday words for them.
pub const ROOM_WORDS: &[&str] = &[
    "living room",
    "family room",
    "sitting room",
    "lounge",
    "dining room",
    "kitchen",
    "kitchenette",
    "bedroom",
    "master bedroom",
    "guest room",
    "nursery",
    "bathroom",
    "restroom",
    "toilet room",
    "washroom",
    "study",
    "home office",
    "office",
    "open office",
    "meeting room",
    "conference room",
    "break room",
    "laundry room",
    "laundry",
    "utility room",
    "hallway",
    "hall",
    "corridor",
    "entryway",
    "garage",
    "pantry",
    "playroom",
    "den",
];

/// Words a request may end with after its room ("go to the kitchen, please").
const COURTESY: &[&str] = &["please", "now", "thanks", "quickly", "for", "me"];

/// The room word `text` ends with (ignoring courtesy words), the longest such, from
/// [`ROOM_WORDS`] and the rooms and aliases of the shipped [`RoomPrior`]; `None` when it ends
/// with none. "Go to the kitchen, please" gives `kitchen`; "the kitchen sink" gives none
/// (the room describes what follows it).
pub fn room_asked_for(text: &str) -> Option<&'static str> {
    let w = words(text);
    let mut end = w.len();
    while end > 0 && COURTESY.contains(&w[end - 1].as_str()) {
        end -= 1;
    }
    let head = &w[..end];
    let prior = shipped_prior();
    ROOM_WORDS
        .iter()
        .copied()
        .chain(prior.iter().flat_map(|p| p.rooms()).flat_map(|r| {
            std::iter::once(r.room.as_str()).chain(r.aliases.iter().map(String::as_str))
        }))
        .filter(|room| {
            let name = words(room);
            exact_spans(head, &name)
                .iter()
                .any(|&i| i + name.len() == head.len())
        })
        .max_by_key(|room| room.len())
}

/// The shipped [`RoomPrior`], parsed once (`None` if it were malformed: a test guards it).
pub fn shipped_prior() -> Option<&'static RoomPrior> {
    static PRIOR: std::sync::OnceLock<Option<RoomPrior>> = std::sync::OnceLock::new();
    PRIOR.get_or_init(|| RoomPrior::shipped().ok()).as_ref()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_room_prior_parses_and_finds_rooms_by_alias() {
        let prior = RoomPrior::shipped().unwrap();
        assert!(prior.rooms().count() >= 10);
        assert_eq!(prior.objects_of("Kitchen").unwrap()[0], "stove");
        assert_eq!(
            prior.objects_of("conference_room").unwrap()[0],
            "conference table"
        );
        assert!(prior.objects_of("ballroom").is_none());
        // Every room the prior knows is a room word a request can end with.
        for r in prior.rooms() {
            assert!(
                room_asked_for(&format!("go to the {}", r.room)).is_some(),
                "{}",
                r.room
            );
        }
        let e = RoomPrior::parse("{\"room\": \"x\", \"objects\": []}", "t.jsonl")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("t.jsonl:1") && e.contains("at least one object"),
            "{e}"
        );
        let e = RoomPrior::parse("\n{\"room\": 3}", "t.jsonl")
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.jsonl:2") && e.contains("expected"), "{e}");
    }

    #[test]
    fn the_room_a_request_ends_with_is_found() {
        assert_eq!(room_asked_for("Go to the kitchen, please"), Some("kitchen"));
        assert_eq!(
            room_asked_for("take me to the living room"),
            Some("living room")
        );
        assert_eq!(room_asked_for("the master bedroom"), Some("master bedroom"));
        assert_eq!(room_asked_for("the kitchen sink"), None);
        assert_eq!(room_asked_for("go to the fridge"), None);
        assert_eq!(room_asked_for(""), None);
        // An alias the prior knows.
        assert_eq!(
            room_asked_for("take me to the staff room"),
            Some("staff room")
        );
    }
}
