//! The library's modules point one way: each may use only the modules below it in
//! [`LAYERS`] (ARCHITECTURE.md's order), never one above it or beside it in a cycle.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The crate's top-level modules, lowest first; a module may use those before it. `error`
/// (the crate's error enum wrapping every module's) and `lib.rs` sit above all of them.
const LAYERS: &[&str] = &[
    "store", "progress", "viz", "math", "scene", "physics", "grid", "sensor", "import", "embed",
    "language", "map", "plan", "eval", "env", "agent", "demo",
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

/// `source` without comments (line, doc and block comments), string literals and character
/// literals, so that only code is searched.
fn code_of(source: &str) -> String {
    let c: Vec<char> = source.chars().collect();
    let mut out = String::with_capacity(source.len());
    let mut i = 0;
    while i < c.len() {
        match c[i] {
            '/' if c.get(i + 1) == Some(&'/') => {
                while i < c.len() && c[i] != '\n' {
                    i += 1;
                }
            }
            '/' if c.get(i + 1) == Some(&'*') => {
                i += 2;
                while i + 1 < c.len() && !(c[i] == '*' && c[i + 1] == '/') {
                    i += 1;
                }
                i += 2;
            }
            '"' => {
                i += 1;
                while i < c.len() && c[i] != '"' {
                    i += if c[i] == '\\' { 2 } else { 1 };
                }
                i += 1;
                out.push_str("\"\"");
            }
            // A character literal ('x', '\n', '\''); a lifetime ('a) is kept.
            '\'' if c.get(i + 1) == Some(&'\\') => {
                i += 3;
                while i < c.len() && c[i] != '\'' {
                    i += 1;
                }
                i += 1;
            }
            // A raw string (r"..." or r#"..."#).
            'r' if matches!(c.get(i + 1), Some('"' | '#'))
                && !(i > 0 && (c[i - 1].is_ascii_alphanumeric() || c[i - 1] == '_')) =>
            {
                let mut hashes = 0;
                i += 1;
                while c.get(i) == Some(&'#') {
                    hashes += 1;
                    i += 1;
                }
                if c.get(i) != Some(&'"') {
                    out.push('r');
                    continue;
                }
                i += 1;
                while i < c.len()
                    && !(c[i] == '"' && (1..=hashes).all(|k| c.get(i + k) == Some(&'#')))
                {
                    i += 1;
                }
                i += 1 + hashes;
                out.push_str("\"\"");
            }
            '\'' if c.get(i + 2) == Some(&'\'') => i += 3,
            ch => {
                out.push(ch);
                i += 1;
            }
        }
    }
    out
}

/// The first path segments of the paths that start right after `prefix` in `code`
/// (`crate::` or `super::`): `map` in `crate::map::X`, `a` and `b` in `crate::{a::X, b}`.
fn segments_after(code: &str, prefix: &str) -> BTreeSet<String> {
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    let mut found = BTreeSet::new();
    let mut from = 0;
    while let Some(i) = code[from..].find(prefix).map(|i| from + i) {
        from = i + prefix.len();
        // Only where a path starts: `super::super::x` is not `super::x`.
        let boundary = !code[..i]
            .chars()
            .next_back()
            .is_some_and(|c| c.is_ascii_alphanumeric() || c == '_' || c == ':');
        if !boundary {
            continue;
        }
        let rest = &code[from..];
        if let Some(group) = rest.strip_prefix('{') {
            // The top-level items of the group.
            let mut depth = 0;
            let mut item_start = true;
            for (k, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => item_start = true,
                    c if c.is_whitespace() => {}
                    _ if item_start && depth == 0 => {
                        item_start = false;
                        let name = ident(&group[k..]);
                        if !name.is_empty() {
                            found.insert(name);
                        }
                    }
                    _ => {}
                }
            }
        } else {
            let name = ident(rest);
            if !name.is_empty() {
                found.insert(name);
            }
        }
    }
    found
}

/// The crate items that `source` names as `crate::<name>` in code: modules (`map`), and the
/// crate root's own items (`Result`, `Error`), which live in `error`, above every module.
fn used_modules(source: &str) -> BTreeSet<String> {
    segments_after(&code_of(source), "crate::")
        .into_iter()
        .map(|name| match name.as_str() {
            "Result" | "Error" => "error".to_string(),
            _ => name,
        })
        .collect()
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
                if used != *module && rank(&used).is_none_or(|r| r > layer) && used != "self" {
                    found.push((file.display().to_string(), used));
                }
            }
        }
    }
    found
}

/// The files (and sub-folders) of module folder `dir` as units: `x.rs` is `x`, a folder
/// `sub/` (with `sub.rs` if any) is `sub`; each with its files and how many `super::` reach
/// the module from each file.
fn units_of(dir: &Path) -> Vec<(String, Vec<(PathBuf, usize)>)> {
    let mut units: Vec<(String, Vec<(PathBuf, usize)>)> = Vec::new();
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for path in entries {
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        if path.is_dir() {
            let mut files = Vec::new();
            rust_files(&path, &mut files);
            let with_depth = files
                .into_iter()
                .map(|f| {
                    let folders = f.strip_prefix(dir).unwrap().components().count() - 1;
                    let depth = if f.ends_with("mod.rs") {
                        folders
                    } else {
                        folders + 1
                    };
                    (f, depth)
                })
                .collect();
            units.push((stem, with_depth));
        } else if path.extension().is_some_and(|e| e == "rs") && stem != "mod" {
            match units.iter_mut().find(|(u, _)| *u == stem) {
                Some((_, files)) => files.push((path, 1)),
                None => units.push((stem, vec![(path, 1)])),
            }
        }
    }
    units
}

/// The names `mod.rs` of module folder `dir` re-exports, with the unit each comes from
/// (`pub use self::x::{A, B}` gives `A` and `B` from `x`).
fn reexports(dir: &Path) -> Vec<(String, String)> {
    let Ok(text) = std::fs::read_to_string(dir.join("mod.rs")) else {
        return Vec::new();
    };
    let code = code_of(&text);
    let mut out = Vec::new();
    for statement in code.split(';') {
        let Some(i) = statement.find("use self::") else {
            continue;
        };
        let path = &statement[i + "use self::".len()..];
        let unit: String = path
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        for name in path[unit.len()..]
            .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .filter(|n| !n.is_empty() && *n != "as" && *n != "self")
        {
            out.push((name.to_string(), unit.clone()));
        }
    }
    out
}

/// The cycles between the files of module folder `dir` (named `module` in `crate::` paths):
/// each strongly connected set of two or more units, where a unit uses another by
/// `super::` (from its depth), `crate::<module>::`, or a name `mod.rs` re-exports from it.
fn file_cycles(dir: &Path, module: &str) -> Vec<Vec<String>> {
    let units = units_of(dir);
    let names: Vec<&str> = units.iter().map(|(u, _)| u.as_str()).collect();
    let exported = reexports(dir);
    let unit_of = |name: &str| -> Option<usize> {
        names.iter().position(|u| *u == name).or_else(|| {
            exported
                .iter()
                .find(|(n, _)| n == name)
                .and_then(|(_, u)| names.iter().position(|x| x == u))
        })
    };
    let edges: Vec<BTreeSet<usize>> = units
        .iter()
        .enumerate()
        .map(|(me, (_, files))| {
            let mut to = BTreeSet::new();
            for (file, depth) in files {
                let text = std::fs::read_to_string(file).unwrap();
                // A file's test module (`super::` there is the file itself) is left out.
                let code = code_of(text.split("#[cfg(test)]").next().unwrap_or_default());
                let mut used = segments_after(&code, &"super::".repeat(*depth));
                used.extend(segments_after(&code, &format!("crate::{module}::")));
                to.extend(used.iter().filter_map(|n| unit_of(n)).filter(|u| *u != me));
            }
            to
        })
        .collect();
    // Units that reach each other: i and j with paths i -> j and j -> i.
    let n = units.len();
    let mut reach: Vec<Vec<bool>> = (0..n)
        .map(|i| (0..n).map(|j| edges[i].contains(&j)).collect())
        .collect();
    for k in 0..n {
        let via = reach[k].clone();
        for row in reach.iter_mut().filter(|row| row[k]) {
            for (to, &through) in row.iter_mut().zip(&via) {
                *to |= through;
            }
        }
    }
    let mut seen = vec![false; n];
    let mut cycles = Vec::new();
    for i in 0..n {
        if seen[i] || !reach[i][i] {
            continue;
        }
        let members: Vec<usize> = (0..n)
            .filter(|&j| j == i || (reach[i][j] && reach[j][i]))
            .collect();
        for &m in &members {
            seen[m] = true;
        }
        if members.len() > 1 {
            cycles.push(members.iter().map(|&m| names[m].to_string()).collect());
        }
    }
    cycles
}

#[test]
fn no_module_has_files_that_use_each_other_in_a_circle() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let cycles: Vec<(String, Vec<String>)> = LAYERS
        .iter()
        .filter(|m| src.join(m).is_dir())
        .flat_map(|m| {
            file_cycles(&src.join(m), m)
                .into_iter()
                .map(move |c| (m.to_string(), c))
        })
        .collect();
    assert!(cycles.is_empty(), "files in a circle: {cycles:#?}");
}

#[test]
fn the_checker_sees_a_cycle_between_files_and_not_a_chain() {
    let dir = tempfile::tempdir().unwrap();
    let m = dir.path();
    let write = |name: &str, text: &str| std::fs::write(m.join(name), text).unwrap();
    write(
        "mod.rs",
        "mod a;\nmod b;\nmod c;\npub use self::c::{Cee, Other as O};\n",
    );
    write(
        "a.rs",
        "use super::b::Bee;\n// super::c::Cee in a comment\n",
    );
    write("b.rs", "fn f() -> crate::fake::c::Cee { todo!() }\n");
    write("c.rs", "pub struct Cee;\nconst S: &str = \"super::a\";\n");
    assert!(file_cycles(m, "fake").is_empty(), "a -> b -> c is a chain");
    // c uses a through a re-exported name of a's: a -> b -> c -> a.
    write("mod.rs", "mod a;\nmod b;\nmod c;\npub use self::a::Ay;\n");
    write("c.rs", "use super::{Ay, b::Bee as _};\n");
    let cycles = file_cycles(m, "fake");
    assert_eq!(cycles, vec![vec!["a", "b", "c"]], "{cycles:?}");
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
        "use crate::map::TrainedMap; // crate::demo\n/// [`X`](crate::env::X)\nlet g = crate::grid::Grid2::new();\n/* crate::viz */ let s = \"crate::eval\"; let c = '\\''; let r = r#\"crate::plan\"#;",
    );
    assert_eq!(
        used.into_iter().collect::<Vec<_>>(),
        vec!["grid".to_string(), "map".to_string()]
    );
    // The crate's own `Result` and `Error` sit above every module; grouped imports count.
    let used = used_modules(
        "use crate::Result;\nuse crate::{scene::Scene, Error};\nfn f() -> crate::Result<()> { Ok(()) }",
    );
    assert_eq!(
        used.into_iter().collect::<Vec<_>>(),
        vec!["error".to_string(), "scene".to_string()]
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
