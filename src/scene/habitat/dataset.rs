//! `*.scene_dataset_config.json`: template registries for stages, objects, articulated objects,
//! scene instances and the semantic lexicon.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::{Map, Value};

use super::super::error::SceneError;
use super::json::{Fields, read_json};

/// The kind of template a registry holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum TemplateKind {
    Stage,
    Object,
    Articulated,
    SceneInstance,
}

impl TemplateKind {
    fn section(self) -> &'static str {
        match self {
            Self::Stage => "stages",
            Self::Object => "objects",
            Self::Articulated => "articulated_objects",
            Self::SceneInstance => "scene_instances",
        }
    }

    /// The file-name suffix of this kind's config files.
    pub(crate) fn suffix(self) -> &'static str {
        match self {
            Self::Stage => ".stage_config.json",
            Self::Object => ".object_config.json",
            Self::Articulated => ".urdf",
            Self::SceneInstance => ".scene_instance.json",
        }
    }

    fn what(self) -> &'static str {
        match self {
            Self::Stage => "stage template",
            Self::Object => "object template",
            Self::Articulated => "articulated object template",
            Self::SceneInstance => "scene",
        }
    }
}

/// One template: merged attributes and where its relative paths resolve from.
#[derive(Clone, Debug)]
pub(crate) struct Template {
    /// The file that defined it (the config file, the asset, or the dataset config).
    pub(crate) file: PathBuf,
    /// Merged attributes (dataset defaults < config file < dataset `configs` overrides), with
    /// `render_asset` / `collision_asset` already resolved to absolute paths.
    pub(crate) attributes: Value,
}

/// A parsed scene dataset config with all its templates found.
#[derive(Clone, Debug)]
pub(crate) struct Dataset {
    /// The dataset config file.
    pub(crate) path: PathBuf,
    templates: BTreeMap<(u8, String), Template>,
    /// Semantic lexicon: class id -> name.
    pub(crate) lexicon: BTreeMap<i64, String>,
}

fn kind_key(kind: TemplateKind) -> u8 {
    kind as u8
}

/// The short handle of a config file or asset: its file name without the kind's suffix.
fn handle_of(path: &Path, kind: TemplateKind) -> String {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    for suffix in [kind.suffix(), ".glb", ".gltf", ".json"] {
        if let Some(stem) = name.strip_suffix(suffix) {
            return stem.to_string();
        }
    }
    name
}

/// Resolves the asset fields of `attrs` against `base`.
fn resolve_assets(attrs: &mut Map<String, Value>, base: &Path) {
    for key in ["render_asset", "collision_asset", "semantic_asset"] {
        if let Some(Value::String(s)) = attrs.get(key)
            && !s.is_empty()
        {
            let p = base.join(s);
            attrs.insert(
                key.to_string(),
                Value::String(p.to_string_lossy().into_owned()),
            );
        }
    }
}

fn merge(into: &mut Map<String, Value>, from: &Value) {
    if let Value::Object(m) = from {
        for (k, v) in m {
            into.insert(k.clone(), v.clone());
        }
    }
}

impl Dataset {
    /// A dataset with no templates (for loading a single asset config).
    pub(crate) fn empty(path: &Path) -> Self {
        Self {
            path: path.to_path_buf(),
            templates: BTreeMap::new(),
            lexicon: BTreeMap::new(),
        }
    }

    /// Loads a dataset config and discovers every template its `paths` and `configs` name.
    pub(crate) fn load(path: &Path) -> Result<Self, SceneError> {
        let root = read_json(path)?;
        if !root.is_object() {
            return Err(SceneError::field(path, "<root>", "expected a JSON object"));
        }
        let dir = path
            .parent()
            .unwrap_or_else(|| Path::new("."))
            .to_path_buf();
        let fields = Fields::new(path, "", &root);
        let mut ds = Self {
            path: path.to_path_buf(),
            templates: BTreeMap::new(),
            lexicon: BTreeMap::new(),
        };
        for kind in [
            TemplateKind::Stage,
            TemplateKind::Object,
            TemplateKind::Articulated,
            TemplateKind::SceneInstance,
        ] {
            let Some(section) = fields.object(kind.section())? else {
                continue;
            };
            ds.load_section(kind, &section, &dir)?;
        }
        ds.load_lexicon(&fields, &dir)?;
        Ok(ds)
    }

    fn load_section(
        &mut self,
        kind: TemplateKind,
        section: &Fields,
        dir: &Path,
    ) -> Result<(), SceneError> {
        let defaults = section
            .value
            .get("default_attributes")
            .cloned()
            .unwrap_or(Value::Null);
        if let Some(paths) = section.object("paths")? {
            let exts: Vec<&String> = paths
                .value
                .as_object()
                .map(|m| m.keys().collect())
                .unwrap_or_default();
            for ext in exts {
                for entry in paths.strings(ext)? {
                    for file in expand_path_entry(section.path, dir, entry, ext, kind)? {
                        let attributes = if file.to_string_lossy().ends_with(".json") {
                            let mut attrs = Map::new();
                            merge(&mut attrs, &defaults);
                            let value = read_json(&file)?;
                            if !value.is_object() {
                                return Err(SceneError::field(
                                    &file,
                                    "<root>",
                                    "expected a JSON object",
                                ));
                            }
                            merge(&mut attrs, &value);
                            resolve_assets(&mut attrs, file.parent().unwrap_or(dir));
                            Value::Object(attrs)
                        } else {
                            // An asset file (GLB, URDF) that is a template by itself.
                            let mut attrs = Map::new();
                            merge(&mut attrs, &defaults);
                            attrs.insert(
                                "render_asset".into(),
                                Value::String(file.to_string_lossy().into_owned()),
                            );
                            Value::Object(attrs)
                        };
                        let handle = handle_of(&file, kind);
                        self.templates
                            .insert((kind_key(kind), handle), Template { file, attributes });
                    }
                }
            }
        }
        for cfg in section.objects("configs")? {
            let handle = cfg
                .str("template_handle")?
                .ok_or_else(|| {
                    SceneError::field(
                        cfg.path,
                        format!("{}.template_handle", cfg.prefix),
                        "missing",
                    )
                })?
                .to_string();
            let mut attrs = Map::new();
            merge(&mut attrs, &defaults);
            let mut file = self.path.clone();
            if let Some(original) = cfg.str("original_file")? {
                let original_path = dir.join(original);
                if !original_path.is_file() {
                    return Err(SceneError::MissingReference {
                        path: self.path.clone(),
                        what: format!("{}.original_file", cfg.prefix),
                        reference: original.to_string(),
                        hint: String::new(),
                    });
                }
                let value = read_json(&original_path)?;
                merge(&mut attrs, &value);
                resolve_assets(&mut attrs, original_path.parent().unwrap_or(dir));
                file = original_path;
            }
            if let Some(overrides) = cfg.value.get("attributes") {
                let mut o = Map::new();
                merge(&mut o, overrides);
                resolve_assets(&mut o, dir);
                merge(&mut attrs, &Value::Object(o));
            }
            self.templates.insert(
                (kind_key(kind), handle),
                Template {
                    file,
                    attributes: Value::Object(attrs),
                },
            );
        }
        Ok(())
    }

    fn load_lexicon(&mut self, fields: &Fields, dir: &Path) -> Result<(), SceneError> {
        let mut candidates: Vec<PathBuf> = Vec::new();
        if let Some(ssd) = fields.object("semantic_scene_descriptor_instances")?
            && let Value::Object(m) = ssd.value
        {
            for v in m.values() {
                if let Value::String(s) = v {
                    candidates.push(dir.join(s));
                }
            }
        }
        for sub in ["", "configs", "configs/ssd", "semantics"] {
            if let Ok(rd) = std::fs::read_dir(dir.join(sub)) {
                let mut files: Vec<PathBuf> = rd
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.to_string_lossy().ends_with("lexicon.json"))
                    .collect();
                files.sort();
                candidates.extend(files);
            }
        }
        for file in candidates {
            if !file.is_file() {
                continue;
            }
            let value = read_json(&file)?;
            let f = Fields::new(&file, "", &value);
            if value.get("classes").is_none() {
                continue;
            }
            for class in f.objects("classes")? {
                let name = class.str("name")?.ok_or_else(|| {
                    SceneError::field(&file, format!("{}.name", class.prefix), "missing")
                })?;
                let id = class.i64("id")?.ok_or_else(|| {
                    SceneError::field(&file, format!("{}.id", class.prefix), "missing")
                })?;
                self.lexicon.insert(id, name.to_string());
            }
        }
        Ok(())
    }

    /// Looks a template up by handle: exact handle, then the last path component of the
    /// handle, then a path relative to the dataset folder.
    pub(crate) fn template(
        &self,
        kind: TemplateKind,
        handle: &str,
        referrer: &Path,
    ) -> Result<&Template, SceneError> {
        let k = kind_key(kind);
        if let Some(t) = self.templates.get(&(k, handle.to_string())) {
            return Ok(t);
        }
        let short = handle_of(Path::new(handle), kind);
        if let Some(t) = self.templates.get(&(k, short)) {
            return Ok(t);
        }
        let names: Vec<&str> = self
            .templates
            .keys()
            .filter(|(kk, _)| *kk == k)
            .map(|(_, n)| n.as_str())
            .collect();
        Err(SceneError::MissingReference {
            path: referrer.to_path_buf(),
            what: kind.what().to_string(),
            reference: handle.to_string(),
            hint: if names.is_empty() {
                format!("; {} defines none", self.path.display())
            } else {
                format!("; {} defines: {}", self.path.display(), names.join(", "))
            },
        })
    }

    /// The scene instance files this dataset lists, by handle.
    pub(crate) fn scene_names(&self) -> Vec<String> {
        self.templates
            .iter()
            .filter(|((k, _), _)| *k == kind_key(TemplateKind::SceneInstance))
            .map(|((_, n), _)| n.clone())
            .collect()
    }
}

/// Expands one `paths` entry (a file, a folder, or a glob matching either) into files with the
/// kind's suffix (for `.json`) or the given extension.
fn expand_path_entry(
    dataset: &Path,
    dir: &Path,
    entry: &str,
    ext: &str,
    kind: TemplateKind,
) -> Result<Vec<PathBuf>, SceneError> {
    let want_suffix = if ext == ".json" { kind.suffix() } else { ext };
    let pattern = dir.join(entry);
    let pattern_str = pattern.to_string_lossy().into_owned();
    let matches: Vec<PathBuf> = if entry.contains(['*', '?', '[']) {
        glob::glob(&pattern_str)
            .map_err(|e| {
                SceneError::field(
                    dataset,
                    format!("paths.\"{ext}\""),
                    format!("bad glob `{entry}`: {e}"),
                )
            })?
            .filter_map(Result::ok)
            .collect()
    } else {
        vec![pattern]
    };
    let mut files = Vec::new();
    for m in matches {
        if m.is_dir() {
            let mut inner: Vec<PathBuf> = std::fs::read_dir(&m)
                .map_err(|e| SceneError::io(&m, e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_file() && p.to_string_lossy().ends_with(want_suffix))
                .collect();
            inner.sort();
            files.extend(inner);
        } else if m.is_file() && m.to_string_lossy().ends_with(want_suffix) {
            files.push(m);
        }
    }
    files.sort();
    Ok(files)
}
