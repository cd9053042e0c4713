//! Writes a [`GeneratedScene`] as a Habitat scene dataset (the format ReplicaCAD uses).
//!
//! Entry points: [`write_dataset`], [`DatasetPaths`].
//!
//! Layout of the output folder `DIR` for a scene named `NAME`:
//! ```text
//! DIR/NAME.scene_dataset_config.json      paths of stages, objects, scenes; the lexicon
//! DIR/stages/NAME_stage.glb               floors, walls, ceiling (one node each)
//! DIR/stages/NAME_stage.stage_config.json
//! DIR/objects/<object>.glb                one node, extras {label, description}
//! DIR/objects/<object>.object_config.json render/collision asset, semantic_id
//! DIR/semantics/NAME_semantic_lexicon.json {"classes": [{"name", "id"}]}
//! DIR/scenes/NAME.scene_instance.json     stage + object instances
//! ```
//! Habitat's world is Y-up: GLBs hold Y-up coordinates (`up = [0,1,0]`, `front = [0,0,-1]` in
//! the configs), instance translations are Y-up, rotations are `[w, x, y, z]` quaternions
//! about +Y (= usanet's +Z), `translation_origin` is `asset_local`, `motion_type` `STATIC`.

use std::fs;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::progress::Progress;
use crate::scene::SceneError;
use crate::scene::glb_writer::{GlbNode, write_glb, y_up_from_z_up};

use super::error::GenerateError;
use super::generator::{GeneratedScene, semantic_classes};

/// Where [`write_dataset`] put the main files.
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetPaths {
    /// `DIR/NAME.scene_dataset_config.json`.
    pub dataset_config: PathBuf,
    /// `DIR/scenes/NAME.scene_instance.json`.
    pub scene_instance: PathBuf,
    /// Number of files written.
    pub files: usize,
}

#[derive(Serialize)]
struct PathsJson {
    paths: PathsInner,
}

#[derive(Serialize)]
struct PathsInner {
    #[serde(rename = ".json")]
    json: Vec<String>,
}

#[derive(Serialize)]
struct DatasetJson {
    stages: PathsJson,
    objects: PathsJson,
    scene_instances: PathsJson,
    semantic_scene_descriptor_instances: std::collections::BTreeMap<String, String>,
}

#[derive(Serialize)]
struct AssetConfigJson {
    render_asset: String,
    collision_asset: String,
    up: [f32; 3],
    front: [f32; 3],
    scale: [f32; 3],
    units_to_meters: f32,
    #[serde(skip_serializing_if = "Option::is_none")]
    semantic_id: Option<u32>,
}

#[derive(Serialize)]
struct LexiconJson {
    classes: Vec<ClassJson>,
}

#[derive(Serialize)]
struct ClassJson {
    name: String,
    id: u32,
}

#[derive(Serialize)]
struct InstanceJson {
    template_name: String,
    translation: [f32; 3],
    rotation: [f32; 4],
    #[serde(skip_serializing_if = "Option::is_none")]
    motion_type: Option<&'static str>,
    translation_origin: &'static str,
}

#[derive(Serialize)]
struct SceneInstanceJson {
    stage_instance: InstanceJson,
    object_instances: Vec<InstanceJson>,
    articulated_object_instances: Vec<InstanceJson>,
    default_lighting: &'static str,
    semantic_scene_instance: String,
    user_defined: UserDefined,
}

#[derive(Serialize)]
struct UserDefined {
    generator: &'static str,
    preset: &'static str,
    seed: u64,
    rooms: Vec<RoomJson>,
}

#[derive(Serialize)]
struct RoomJson {
    name: String,
    /// `[x_min, y_min, x_max, y_max]` in usanet's Z-up world (metres).
    bounds_z_up: [f32; 4],
}

fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), SceneError> {
    let mut text = serde_json::to_string_pretty(value).map_err(|e| SceneError::Json {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    text.push('\n');
    crate::store::write_file(path, text.as_bytes()).map_err(|e| SceneError::io(&e.path, e.source))
}

fn create_dir(path: &Path) -> Result<(), SceneError> {
    fs::create_dir_all(path).map_err(|e| SceneError::io(path, e))
}

/// Y-up `[w, x, y, z]` quaternion of a rotation by `yaw` about usanet's +Z.
fn habitat_rotation(yaw: f32) -> [f32; 4] {
    let (s, c) = (0.5 * yaw).sin_cos();
    // Quarter turns give exact zeros instead of 1e-8 noise.
    let clean = |v: f32| if v.abs() < 1e-6 { 0.0 } else { v };
    [clean(c), 0.0, clean(s), 0.0]
}

/// Writes `scene` as a Habitat dataset into `dir` (created if missing).
///
/// `dir` must be empty or absent unless `overwrite`, in which case the dataset files of a
/// previous run (`stages/`, `objects/`, `scenes/`, `semantics/` and
/// `*.scene_dataset_config.json`) are removed first; other files are left alone.
/// `progress` hears of every file written.
///
/// # Errors
/// [`GenerateError::Write`] with [`SceneError::Io`] naming the file that failed,
/// [`SceneError::InvalidField`] when `dir` is not empty and `overwrite` is false.
pub fn write_dataset(
    scene: &GeneratedScene,
    dir: &Path,
    overwrite: bool,
    progress: &dyn Progress,
) -> Result<DatasetPaths, GenerateError> {
    prepare_dir(dir, overwrite)?;
    let total = 2 * scene.objects.len() as u64 + 5;
    progress.begin(&format!("writing {}", scene.name), Some(total));
    let out = DatasetFiles { dir, progress };
    out.stage(scene)?;
    let instances = out.objects(scene)?;
    let lexicon_name = format!("{}_semantic_lexicon", scene.name);
    let lexicon_rel = format!("semantics/{lexicon_name}.json");
    out.json(&dir.join(&lexicon_rel), &lexicon_json())?;
    let scene_instance = dir
        .join("scenes")
        .join(format!("{}.scene_instance.json", scene.name));
    out.json(
        &scene_instance,
        &scene_instance_json(scene, instances, lexicon_name.clone()),
    )?;
    let dataset_config = dir.join(format!("{}.scene_dataset_config.json", scene.name));
    out.json(&dataset_config, &dataset_json(lexicon_name, lexicon_rel))?;
    progress.end();
    Ok(DatasetPaths {
        dataset_config,
        scene_instance,
        files: total as usize,
    })
}

/// The dataset's sub-folders.
const SUBFOLDERS: [&str; 4] = ["stages", "objects", "scenes", "semantics"];

/// Makes `dir` ready for a dataset: refuses a non-empty `dir` unless `overwrite` (then clears
/// the previous dataset from it), and creates it and its sub-folders.
fn prepare_dir(dir: &Path, overwrite: bool) -> Result<(), SceneError> {
    if dir.exists() {
        let mut entries = fs::read_dir(dir).map_err(|e| SceneError::io(dir, e))?;
        if entries.next().is_some() {
            if !overwrite {
                return Err(SceneError::field(
                    dir,
                    "out",
                    "the output folder is not empty (pass --force to replace a previous dataset)",
                ));
            }
            remove_previous_dataset(dir)?;
        }
    }
    for sub in std::iter::once("").chain(SUBFOLDERS) {
        create_dir(&dir.join(sub))?;
    }
    Ok(())
}

/// Removes what a previous [`write_dataset`] into `dir` wrote: the sub-folders and the
/// `*.scene_dataset_config.json` files; leaves everything else.
fn remove_previous_dataset(dir: &Path) -> Result<(), SceneError> {
    for sub in SUBFOLDERS {
        let p = dir.join(sub);
        if p.exists() {
            fs::remove_dir_all(&p).map_err(|e| SceneError::io(&p, e))?;
        }
    }
    for entry in fs::read_dir(dir).map_err(|e| SceneError::io(dir, e))? {
        let p = entry.map_err(|e| SceneError::io(dir, e))?.path();
        if p.to_string_lossy().ends_with(".scene_dataset_config.json") {
            fs::remove_file(&p).map_err(|e| SceneError::io(&p, e))?;
        }
    }
    Ok(())
}

/// Writes the files of one dataset folder, one progress step each.
struct DatasetFiles<'a> {
    /// The dataset folder.
    dir: &'a Path,
    progress: &'a dyn Progress,
}

impl DatasetFiles<'_> {
    /// Writes `value` as pretty JSON at `path`.
    fn json<T: Serialize>(&self, path: &Path, value: &T) -> Result<(), SceneError> {
        write_json(path, value)?;
        self.progress.advance(1);
        Ok(())
    }

    /// Writes `DIR/folder/stem.glb` holding `nodes` and its Habitat config
    /// `DIR/folder/stem.config_suffix`.
    fn asset(
        &self,
        folder: &str,
        stem: &str,
        config_suffix: &str,
        nodes: &[GlbNode<'_>],
        semantic_id: Option<u32>,
    ) -> Result<(), SceneError> {
        let glb = format!("{stem}.glb");
        write_glb(&self.dir.join(folder).join(&glb), nodes)?;
        self.progress.advance(1);
        let config = AssetConfigJson {
            render_asset: glb.clone(),
            collision_asset: glb,
            up: [0.0, 1.0, 0.0],
            front: [0.0, 0.0, -1.0],
            scale: [1.0; 3],
            units_to_meters: 1.0,
            semantic_id,
        };
        self.json(
            &self
                .dir
                .join(folder)
                .join(format!("{stem}.{config_suffix}")),
            &config,
        )
    }

    /// The stage: one GLB node per part, and its stage config.
    fn stage(&self, scene: &GeneratedScene) -> Result<(), SceneError> {
        let nodes: Vec<GlbNode<'_>> = scene
            .stage
            .iter()
            .map(|p| GlbNode {
                name: &p.name,
                label: Some(&p.label),
                description: Some(&p.description),
                meshes: &p.meshes,
            })
            .collect();
        let stage = scene.stage_name();
        self.asset("stages", &stage, "stage_config.json", &nodes, None)
    }

    /// Every object's GLB and object config; returns the objects' scene instances.
    fn objects(&self, scene: &GeneratedScene) -> Result<Vec<InstanceJson>, SceneError> {
        let mut instances = Vec::with_capacity(scene.objects.len());
        for o in &scene.objects {
            self.progress.status(&o.name);
            let node = GlbNode {
                name: &o.name,
                label: Some(&o.label),
                description: Some(&o.description),
                meshes: &o.meshes,
            };
            self.asset(
                "objects",
                &o.name,
                "object_config.json",
                &[node],
                Some(o.semantic_id),
            )?;
            instances.push(InstanceJson {
                template_name: o.name.clone(),
                translation: y_up_from_z_up(o.translation).to_array(),
                rotation: habitat_rotation(o.yaw),
                motion_type: Some("STATIC"),
                translation_origin: "asset_local",
            });
        }
        Ok(instances)
    }
}

/// The semantic lexicon: every class of [`semantic_classes`].
fn lexicon_json() -> LexiconJson {
    LexiconJson {
        classes: semantic_classes()
            .into_iter()
            .map(|(name, id)| ClassJson { name, id })
            .collect(),
    }
}

/// The scene instance: the stage at the origin, the object `instances`, the lexicon named
/// `lexicon_name`, and the generator's config and rooms under `user_defined`.
fn scene_instance_json(
    scene: &GeneratedScene,
    instances: Vec<InstanceJson>,
    lexicon_name: String,
) -> SceneInstanceJson {
    SceneInstanceJson {
        stage_instance: InstanceJson {
            template_name: format!("stages/{}", scene.stage_name()),
            translation: [0.0; 3],
            rotation: [1.0, 0.0, 0.0, 0.0],
            motion_type: None,
            translation_origin: "asset_local",
        },
        object_instances: instances,
        articulated_object_instances: Vec::new(),
        default_lighting: "",
        semantic_scene_instance: lexicon_name,
        user_defined: UserDefined {
            generator: "usanet scene generate",
            preset: scene.config.preset.name(),
            seed: scene.config.seed,
            rooms: scene
                .layout
                .rooms
                .iter()
                .map(|r| RoomJson {
                    name: r.name.clone(),
                    bounds_z_up: [r.rect.min.x, r.rect.min.y, r.rect.max.x, r.rect.max.y],
                })
                .collect(),
        },
    }
}

/// The dataset config: the stage, object and scene folders, and the lexicon `lexicon_name`
/// at `lexicon_rel`.
fn dataset_json(lexicon_name: String, lexicon_rel: String) -> DatasetJson {
    let paths = |folder: &str| PathsJson {
        paths: PathsInner {
            json: vec![folder.into()],
        },
    };
    DatasetJson {
        stages: paths("stages"),
        objects: paths("objects"),
        scene_instances: paths("scenes"),
        semantic_scene_descriptor_instances: [(lexicon_name, lexicon_rel)].into_iter().collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{Quat, Vec3, z_up_from_y_up};
    use std::f32::consts::{FRAC_1_SQRT_2, FRAC_PI_2, PI};

    #[test]
    fn quarter_turns_are_exact_wxyz_quaternions_about_y_up() {
        assert_eq!(habitat_rotation(0.0), [1.0, 0.0, 0.0, 0.0]);
        assert_eq!(habitat_rotation(PI), [0.0, 0.0, 1.0, 0.0]);
        let q = habitat_rotation(FRAC_PI_2);
        assert!((q[0] - FRAC_1_SQRT_2).abs() < 1e-7 && (q[2] - FRAC_1_SQRT_2).abs() < 1e-7);
        // Rotating by the Y-up quaternion and converting equals rotating about Z-up's Z.
        for yaw in [0.3f32, FRAC_PI_2, -FRAC_PI_2, PI] {
            let [w, x, y, z] = habitat_rotation(yaw);
            let q_y = Quat::from_xyzw(x, y, z, w);
            let p = Vec3::new(0.4, -1.2, 0.7);
            let via_y = z_up_from_y_up().transform_point3(q_y * y_up_from_z_up(p));
            let direct = Quat::from_rotation_z(yaw) * p;
            assert!(
                (via_y - direct).length() < 1e-6,
                "{yaw}: {via_y} vs {direct}"
            );
        }
        assert_eq!(
            y_up_from_z_up(Vec3::new(1.0, 2.0, 3.0)),
            Vec3::new(1.0, 3.0, -2.0)
        );
    }

    #[test]
    fn overwriting_clears_the_previous_dataset_and_keeps_other_files() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("out");
        fs::create_dir_all(dir.join("stages")).unwrap();
        fs::create_dir_all(dir.join("notes")).unwrap();
        fs::write(dir.join("stages/old_stage.glb"), b"x").unwrap();
        fs::write(dir.join("old.scene_dataset_config.json"), b"{}").unwrap();
        fs::write(dir.join("README.txt"), b"mine").unwrap();
        fs::write(dir.join("notes/a.scene_dataset_config.json"), b"{}").unwrap();
        // Not empty: refused without `overwrite`, and nothing is touched.
        let err = prepare_dir(&dir, false).unwrap_err();
        assert!(err.to_string().contains("not empty"), "{err}");
        assert!(dir.join("stages/old_stage.glb").exists());
        prepare_dir(&dir, true).unwrap();
        assert!(!dir.join("stages/old_stage.glb").exists());
        assert!(!dir.join("old.scene_dataset_config.json").exists());
        // Other files stay, also dataset-like names below other folders.
        assert_eq!(fs::read(dir.join("README.txt")).unwrap(), b"mine");
        assert!(dir.join("notes/a.scene_dataset_config.json").exists());
        for sub in SUBFOLDERS {
            assert!(dir.join(sub).is_dir(), "{sub}");
        }
        // An absent folder is created with its sub-folders.
        let fresh = tmp.path().join("fresh/nested");
        prepare_dir(&fresh, false).unwrap();
        assert!(SUBFOLDERS.iter().all(|s| fresh.join(s).is_dir()));
    }
}
