//! The library's modules point one way: each may use only the modules below it in
//! [`LAYERS`] (ARCHITECTURE.md's order), never one above it or beside it in a cycle.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The crate's top-level modules, lowest first; a module may use those before it. `error`
/// (the crate's error enum wrapping every module's) and `lib.rs` sit above all of them.
const LAYERS: &[&str] = &[
    "store", "progress", "viz", "math", "scene", "physics", "grid", "sensor", "import", "embed",
    "language", "map", "plan", "eval", "env", "demo",
];

/// Every `.rs` file under `dir`.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The crate modules that `source` names as `crate::<module>` outside comments.
fn used_modules(source: &str) -> BTreeSet<String> {
    let mut used = BTreeSet::new();
    for line in source.lines() {
        let code = match line.find("//") {
            Some(i) => &line[..i],
            None => line,
        };
        let mut rest = code;
        while let Some(i) = rest.find("crate::") {
            rest = &rest[i + "crate::".len()..];
            let name: String = rest
                .chars()
                .take_while(|c| c.is_ascii_lowercase() || *c == '_')
                .collect();
            if !name.is_empty() {
                used.insert(name);
            }
        }
    }
    used
}

/// `(file, module it uses)` for every use of a module at or above the file's own layer.
fn upward_uses(src: &Path) -> Vec<(String, String)> {
    let rank = |m: &str| LAYERS.iter().position(|l| *l == m);
    let mut found = Vec::new();
    for (layer, module) in LAYERS.iter().enumerate() {
        let mut files = Vec::new();
        let dir = src.join(module);
        if dir.is_dir() {
            rust_files(&dir, &mut files);
        }
        let single = src.join(format!("{module}.rs"));
        if single.is_file() {
            files.push(single);
        }
        assert!(!files.is_empty(), "no source for module `{module}`");
        for file in files {
            let text = std::fs::read_to_string(&file).unwrap();
            for used in used_modules(&text) {
                if used != *module && rank(&used).is_none_or(|r| r > layer) {
                    found.push((file.display().to_string(), used));
                }
            }
        }
    }
    found
}

#[test]
fn no_module_uses_one_above_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let lib = std::fs::read_to_string(src.join("lib.rs")).unwrap();
    // Every module of the crate has its layer (a new one must be placed).
    for line in lib.lines() {
        if let Some(name) = line.trim().strip_prefix("pub mod ") {
            let name = name.trim_end_matches(';');
            assert!(
                name == "error" || LAYERS.contains(&name),
                "module `{name}` is not in LAYERS"
            );
        }
    }
    let upward = upward_uses(&src);
    assert!(
        upward.is_empty(),
        "modules that use one above them: {upward:#?}"
    );
}

#[test]
fn the_checker_sees_an_upward_use_and_ignores_comments() {
    let used = used_modules(
        "use crate::map::TrainedMap; // crate::demo\n/// [`X`](crate::env::X)\nlet g = crate::grid::Grid2::new();",
    );
    assert_eq!(
        used.into_iter().collect::<Vec<_>>(),
        vec!["grid".to_string(), "map".to_string()]
    );
}

#[test]
fn architecture_lists_the_layers_in_their_order() {
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("ARCHITECTURE.md"))
            .unwrap();
    let listed: Vec<&str> = doc
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split_once("` |").map(|(m, _)| m))
        .collect();
    assert_eq!(listed, LAYERS, "ARCHITECTURE.md's layer table");
}
