//! Room words: the rooms people ask for by name ("go to the kitchen"), for readers that know no
//! room list of their own (a learned map knows objects, not rooms). [`room_asked_for`] finds
//! the room a request ends with.

use super::words::{exact_spans, words};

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

/// The room word `text` ends with (ignoring courtesy words), the longest such; `None` when it
/// ends with none. "Go to the kitchen, please" gives `kitchen`; "the kitchen sink" gives none
/// (the room describes what follows it).
pub fn room_asked_for(text: &str) -> Option<&'static str> {
    let w = words(text);
    let mut end = w.len();
    while end > 0 && COURTESY.contains(&w[end - 1].as_str()) {
        end -= 1;
    }
    let head = &w[..end];
    ROOM_WORDS
        .iter()
        .filter(|room| {
            let name = words(room);
            exact_spans(head, &name)
                .iter()
                .any(|&i| i + name.len() == head.len())
        })
        .max_by_key(|room| room.len())
        .copied()
}

#[cfg(test)]
mod tests {
    use super::*;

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
    }
}
