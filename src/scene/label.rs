//! Semantic labels from object names (`frl_apartment_chair_05` -> `"chair"`), and which
//! labels are structure rather than objects ([`is_structural`]).

/// Prefixes that name a dataset or a room rather than the object class.
const KNOWN_PREFIXES: &[&str] = &[
    "frl_apartment_",
    "frl_",
    "replicacad_",
    "apartment_",
    "objects/",
    "stages/",
];

/// The semantic label for an object name: known dataset prefixes, file extensions, trailing
/// numeric suffixes (`_05`, `.001`, `-3`) and separators are stripped; underscores become
/// spaces; the result is lower case. An empty result falls back to the trimmed name.
///
/// ```
/// use usanet::scene::label_from_name;
/// assert_eq!(label_from_name("frl_apartment_chair_05"), "chair");
/// assert_eq!(label_from_name("kitchen_counter.001"), "kitchen counter");
/// assert_eq!(label_from_name("Sofa_2"), "sofa");
/// ```
pub fn label_from_name(name: &str) -> String {
    let mut s = name.trim().to_lowercase();
    if let Some(pos) = s.rfind('/') {
        s = s[pos + 1..].to_string();
    }
    for ext in [".glb", ".gltf", ".object_config.json"] {
        if let Some(stripped) = s.strip_suffix(ext) {
            s = stripped.to_string();
        }
    }
    for prefix in KNOWN_PREFIXES {
        if let Some(stripped) = s.strip_prefix(prefix) {
            s = stripped.to_string();
        }
    }
    // Strip trailing groups of digits with their separators: "chair_05", "lamp.001", "box-3_2".
    loop {
        let trimmed = s.trim_end_matches(|c: char| c.is_ascii_digit());
        let trimmed = trimmed.trim_end_matches(['_', '.', '-', ' ']);
        if trimmed.len() == s.len() || trimmed.is_empty() {
            break;
        }
        s = trimmed.to_string();
    }
    let label = s
        .split(['_', '-', ' '])
        .filter(|w| !w.is_empty())
        .collect::<Vec<_>>()
        .join(" ");
    if label.is_empty() {
        name.trim().to_string()
    } else {
        label
    }
}

/// Labels that are never goals or query targets: structure, not objects.
pub const STRUCTURAL_LABELS: &[&str] = &[
    "wall", "walls", "floor", "ceiling", "stage", "door", "window", "room", "unknown", "",
];

/// Whether `label` names structure rather than an object: one of [`STRUCTURAL_LABELS`]
/// (case-insensitive), or a stage part `floor_*`, `wall_*`, `ceiling_*`, `stage_*` such as
/// `floor_kitchen` ("floor lamp" is an object).
///
/// ```
/// use usanet::scene::is_structural;
/// assert!(is_structural("Floor_kitchen"));
/// assert!(!is_structural("floor lamp"));
/// ```
pub fn is_structural(label: &str) -> bool {
    let l = label.to_lowercase();
    STRUCTURAL_LABELS.contains(&l.as_str())
        || ["floor", "wall", "ceiling", "stage"]
            .iter()
            .any(|p| l.starts_with(&format!("{p}_")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_prefixes_and_suffixes() {
        assert_eq!(label_from_name("frl_apartment_chair_05"), "chair");
        assert_eq!(
            label_from_name("frl_apartment_kitchen_counter_02"),
            "kitchen counter"
        );
        assert_eq!(label_from_name("objects/frl_apartment_basket"), "basket");
        assert_eq!(label_from_name("wall_4"), "wall");
        assert_eq!(label_from_name("Lamp.001"), "lamp");
        assert_eq!(label_from_name("tv"), "tv");
        assert_eq!(label_from_name("42"), "42");
    }

    #[test]
    fn structural_labels() {
        assert!(is_structural("wall"));
        assert!(is_structural("Floor_kitchen"));
        assert!(is_structural("ceiling"));
        assert!(is_structural(""));
        assert!(!is_structural("sofa"));
        assert!(!is_structural("floor lamp"));
    }
}
