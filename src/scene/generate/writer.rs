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
    fs::write(path, text).map_err(|e| SceneError::io(path, e))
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
    progress: &dyn crate::progress::Progress,
) -> Result<DatasetPaths, GenerateError> {
    if dir.exists() {
        let mut entries = fs::read_dir(dir).map_err(|e| SceneError::io(dir, e))?;
        if entries.next().is_some() {
            if !overwrite {
                return Err(SceneError::field(
                    dir,
                    "out",
                    "the output folder is not empty (pass --force to replace a previous dataset)",
                )
                .into());
            }
            for sub in ["stages", "objects", "scenes", "semantics"] {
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
        }
    }
    for sub in ["", "stages", "objects", "scenes", "semantics"] {
        create_dir(&dir.join(sub))?;
    }
    let total = 2 * scene.objects.len() as u64 + 5;
    let bar = progress;
    bar.begin(&format!("writing {}", scene.name), Some(total));

    let up = [0.0, 1.0, 0.0];
    let front = [0.0, 0.0, -1.0];
    let lexicon_name = format!("{}_semantic_lexicon", scene.name);

    // Stage.
    let stage = scene.stage_name();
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
    let glb = format!("{stage}.glb");
    write_glb(&dir.join("stages").join(&glb), &nodes)?;
    bar.advance(1);
    let stage_config = AssetConfigJson {
        render_asset: glb.clone(),
        collision_asset: glb,
        up,
        front,
        scale: [1.0; 3],
        units_to_meters: 1.0,
        semantic_id: None,
    };
    write_json(
        &dir.join("stages")
            .join(format!("{stage}.stage_config.json")),
        &stage_config,
    )?;
    bar.advance(1);

    // Objects.
    let mut instances = Vec::new();
    for o in &scene.objects {
        bar.status(&o.name);
        let glb = format!("{}.glb", o.name);
        let node = GlbNode {
            name: &o.name,
            label: Some(&o.label),
            description: Some(&o.description),
            meshes: &o.meshes,
        };
        write_glb(&dir.join("objects").join(&glb), &[node])?;
        bar.advance(1);
        let config = AssetConfigJson {
            render_asset: glb.clone(),
            collision_asset: glb,
            up,
            front,
            scale: [1.0; 3],
            units_to_meters: 1.0,
            semantic_id: Some(o.semantic_id),
        };
        write_json(
            &dir.join("objects")
                .join(format!("{}.object_config.json", o.name)),
            &config,
        )?;
        bar.advance(1);
        instances.push(InstanceJson {
            template_name: o.name.clone(),
            translation: y_up_from_z_up(o.translation).to_array(),
            rotation: habitat_rotation(o.yaw),
            motion_type: Some("STATIC"),
            translation_origin: "asset_local",
        });
    }

    // Lexicon, scene instance, dataset config.
    let lexicon = LexiconJson {
        classes: semantic_classes()
            .into_iter()
            .map(|(name, id)| ClassJson { name, id })
            .collect(),
    };
    let lexicon_rel = format!("semantics/{lexicon_name}.json");
    write_json(&dir.join(&lexicon_rel), &lexicon)?;
    bar.advance(1);
    let instance = SceneInstanceJson {
        stage_instance: InstanceJson {
            template_name: format!("stages/{stage}"),
            translation: [0.0; 3],
            rotation: [1.0, 0.0, 0.0, 0.0],
            motion_type: None,
            translation_origin: "asset_local",
        },
        object_instances: instances,
        articulated_object_instances: Vec::new(),
        default_lighting: "",
        semantic_scene_instance: lexicon_name.clone(),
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
    };
    let scene_instance = dir
        .join("scenes")
        .join(format!("{}.scene_instance.json", scene.name));
    write_json(&scene_instance, &instance)?;
    bar.advance(1);
    let dataset = DatasetJson {
        stages: PathsJson {
            paths: PathsInner {
                json: vec!["stages".into()],
            },
        },
        objects: PathsJson {
            paths: PathsInner {
                json: vec!["objects".into()],
            },
        },
        scene_instances: PathsJson {
            paths: PathsInner {
                json: vec!["scenes".into()],
            },
        },
        semantic_scene_descriptor_instances: [(lexicon_name, lexicon_rel)].into_iter().collect(),
    };
    let dataset_config = dir.join(format!("{}.scene_dataset_config.json", scene.name));
    write_json(&dataset_config, &dataset)?;
    bar.advance(1);
    bar.end();
    Ok(DatasetPaths {
        dataset_config,
        scene_instance,
        files: total as usize,
    })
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
}
