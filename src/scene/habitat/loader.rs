//! Assembles a [`Scene`] from a Habitat scene instance and its dataset.

use std::path::{Path, PathBuf};

use crate::math::{Mat3, Mat4, Quat, Vec3, z_up_from_y_up};

use super::super::error::SceneError;
use super::super::gltf_loader::{GltfObject, merge_meshes, read_gltf};
use super::super::label::label_from_name;
use super::super::mesh::Mesh;
use super::super::model::Scene;
use super::super::object::SceneObject;
use super::dataset::{Dataset, Template, TemplateKind};
use super::json::{Fields, read_json};
use super::urdf::load_urdf_visuals;

/// Loads scene `name` of a `*.scene_dataset_config.json`.
///
/// # Errors
/// [`SceneError::MissingReference`] listing the scenes the dataset has when `name` is unknown;
/// any error of [`load_habitat_instance`].
pub fn load_habitat_dataset(dataset_path: &Path, name: &str) -> Result<Scene, SceneError> {
    let dataset = Dataset::load(dataset_path)?;
    let template = dataset
        .template(TemplateKind::SceneInstance, name, dataset_path)
        .map_err(|e| match e {
            SceneError::MissingReference {
                path,
                what,
                reference,
                ..
            } => SceneError::MissingReference {
                path,
                what,
                reference,
                hint: format!(
                    "; scenes in this dataset: {}",
                    dataset.scene_names().join(", ")
                ),
            },
            other => other,
        })?;
    let file = template.file.clone();
    load_instance(&dataset, &file)
}

/// Loads a `*.scene_instance.json`; its dataset config is found by walking up the folders.
///
/// # Errors
/// When no dataset config is found above the file, or any referenced file or field is missing
/// or malformed (the error names the file and field).
pub fn load_habitat_instance(instance_path: &Path) -> Result<Scene, SceneError> {
    let dataset_path = find_dataset_config(instance_path)?;
    let dataset = Dataset::load(&dataset_path)?;
    load_instance(&dataset, instance_path)
}

/// The nearest `*.scene_dataset_config.json` in the folders above `path`.
pub fn find_dataset_config(path: &Path) -> Result<PathBuf, SceneError> {
    let start = std::fs::canonicalize(path).map_err(|e| SceneError::io(path, e))?;
    let mut dir = start.parent();
    while let Some(d) = dir {
        if let Ok(rd) = std::fs::read_dir(d) {
            let mut found: Vec<PathBuf> = rd
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.to_string_lossy().ends_with(".scene_dataset_config.json"))
                .collect();
            found.sort();
            if let Some(first) = found.into_iter().next() {
                return Ok(first);
            }
        }
        dir = d.parent();
    }
    Err(SceneError::MissingReference {
        path: path.to_path_buf(),
        what: "dataset config".into(),
        reference: "*.scene_dataset_config.json".into(),
        hint: "; none found in this folder or any folder above it".into(),
    })
}

/// How an instance's translation is to be read.
#[derive(Clone, Copy, PartialEq, Eq)]
enum TranslationOrigin {
    /// The translation places the asset's own origin.
    AssetLocal,
    /// The translation places the asset's centre of mass (config `COM`, else bounding-box centre).
    CenterOfMass,
}

fn translation_origin(
    f: &Fields,
    inherited: TranslationOrigin,
) -> Result<TranslationOrigin, SceneError> {
    match f
        .str("translation_origin")?
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        None | Some("unknown") | Some("") => Ok(inherited),
        Some("asset_local") => Ok(TranslationOrigin::AssetLocal),
        Some("com") => Ok(TranslationOrigin::CenterOfMass),
        Some(other) => Err(SceneError::field(
            f.path,
            format!("{}.translation_origin", f.prefix),
            format!("expected \"asset_local\" or \"com\", found \"{other}\""),
        )),
    }
}

/// The required `template_name` of an instance.
fn template_name<'a>(f: &Fields<'a>) -> Result<&'a str, SceneError> {
    f.str("template_name")?
        .ok_or_else(|| SceneError::field(f.path, format!("{}.template_name", f.prefix), "missing"))
}

fn check_motion_type(f: &Fields) -> Result<(), SceneError> {
    match f
        .str("motion_type")?
        .map(str::to_ascii_uppercase)
        .as_deref()
    {
        None | Some("STATIC") | Some("DYNAMIC") | Some("KINEMATIC") | Some("UNDEFINED") => Ok(()),
        Some(other) => Err(SceneError::field(
            f.path,
            format!("{}.motion_type", f.prefix),
            format!("expected STATIC, DYNAMIC or KINEMATIC, found \"{other}\""),
        )),
    }
}

/// The pose of an instance in Habitat's Y-up world: `translation`, `rotation` [w,x,y,z],
/// `uniform_scale` / `non_uniform_scale`.
fn instance_pose(f: &Fields) -> Result<(Vec3, Quat, Vec3), SceneError> {
    let t = f.vec3("translation")?.unwrap_or(Vec3::ZERO);
    let r = f.quat_wxyz("rotation")?.unwrap_or(Quat::IDENTITY);
    let mut s = f.vec3("non_uniform_scale")?.unwrap_or(Vec3::ONE);
    if let Some(u) = f.f32("uniform_scale")? {
        s *= u;
    }
    if s.cmpeq(Vec3::ZERO).any() {
        return Err(SceneError::field(
            f.path,
            format!("{}.scale", f.prefix),
            "scale must not be zero",
        ));
    }
    Ok((t, r, s))
}

/// Rotation taking an asset authored with `up`/`front` into Habitat's frame (up +Y, front -Z).
fn frame_rotation(up: Vec3, front: Vec3, file: &Path) -> Result<Mat3, SceneError> {
    let u = up.normalize_or_zero();
    let f = front.normalize_or_zero();
    if u == Vec3::ZERO || f == Vec3::ZERO || u.dot(f).abs() > 1e-3 {
        return Err(SceneError::field(
            file,
            "up/front",
            format!("expected two perpendicular non-zero vectors, found up {up:?} front {front:?}"),
        ));
    }
    let back = -f;
    let right = u.cross(back);
    // Columns of the asset basis; the rotation maps them to X, Y, Z.
    let asset = Mat3::from_cols(right, u, back);
    Ok(asset.transpose())
}

struct Placed {
    name: String,
    label: Option<String>,
    description: Option<String>,
    /// Meshes in Habitat world (Y-up).
    meshes: Vec<Mesh>,
    world_from_object: Mat4,
    /// The stage's node groups become separate objects.
    groups: Vec<GltfObject>,
}

fn load_template_asset(
    dataset: &Dataset,
    template: &Template,
    handle: &str,
    kind: TemplateKind,
    f: &Fields,
    inherited_origin: TranslationOrigin,
) -> Result<Placed, SceneError> {
    let attrs = Fields::new(&template.file, "", &template.attributes);
    let asset = attrs.str("render_asset")?.ok_or_else(|| {
        SceneError::field(
            &template.file,
            "render_asset",
            format!("template `{handle}` has no render asset"),
        )
    })?;
    let asset_path = PathBuf::from(asset);
    if !asset_path.is_file() {
        return Err(SceneError::MissingReference {
            path: template.file.clone(),
            what: "render asset".into(),
            reference: asset.to_string(),
            hint: String::new(),
        });
    }
    let objects = read_gltf(&asset_path)?;
    let up = attrs.vec3("up")?.unwrap_or(Vec3::Y);
    let front = attrs.vec3("front")?.unwrap_or(Vec3::NEG_Z);
    let frame = frame_rotation(up, front, &template.file)?;
    let units = attrs.f32("units_to_meters")?.unwrap_or(1.0);
    let scale = attrs.vec3("scale")?.unwrap_or(Vec3::ONE) * units;
    if scale.cmpeq(Vec3::ZERO).any() {
        return Err(SceneError::field(
            &template.file,
            "scale",
            "scale must not be zero",
        ));
    }
    let asset_from_file = Mat4::from_mat3(frame) * Mat4::from_scale(scale);
    let (t, r, s) = instance_pose(f)?;
    let origin = translation_origin(f, inherited_origin)?;
    let com = match origin {
        TranslationOrigin::AssetLocal => Vec3::ZERO,
        TranslationOrigin::CenterOfMass => match attrs.vec3("COM")? {
            Some(c) if kind == TemplateKind::Object => c,
            _ => {
                // Bounding-box centre of the asset, in its reoriented, scaled frame.
                let mut lo = Vec3::splat(f32::INFINITY);
                let mut hi = Vec3::splat(f32::NEG_INFINITY);
                for m in objects.iter().flat_map(|o| &o.meshes) {
                    for p in &m.positions {
                        let q = asset_from_file.transform_point3(*p);
                        lo = lo.min(q);
                        hi = hi.max(q);
                    }
                }
                if lo.is_finite() {
                    (lo + hi) * 0.5
                } else {
                    Vec3::ZERO
                }
            }
        },
    };
    let world_from_object = Mat4::from_scale_rotation_translation(s, r, t);
    let world_from_file = world_from_object * Mat4::from_translation(-com) * asset_from_file;

    let mut label = None;
    let mut description = None;
    if let Some(id) = attrs.i64("semantic_id")? {
        label = dataset.lexicon.get(&id).cloned();
    }
    for o in &objects {
        if label.is_none() {
            label = o.label.clone();
        }
        if description.is_none() {
            description = o.description.clone();
        }
    }
    let mut groups = Vec::new();
    if kind == TemplateKind::Stage {
        for o in objects.iter() {
            let mut meshes = o.meshes.clone();
            for m in &mut meshes {
                m.transform(&world_from_file);
            }
            groups.push(GltfObject {
                meshes,
                ..o.clone()
            });
        }
    }
    let mut meshes = merge_meshes(objects);
    for m in &mut meshes {
        m.transform(&world_from_file);
    }
    Ok(Placed {
        name: handle.to_string(),
        label,
        description,
        meshes,
        world_from_object,
        groups,
    })
}

fn load_instance(dataset: &Dataset, instance_path: &Path) -> Result<Scene, SceneError> {
    let root = read_json(instance_path)?;
    if !root.is_object() {
        return Err(SceneError::field(
            instance_path,
            "<root>",
            "expected a JSON object",
        ));
    }
    let f = Fields::new(instance_path, "", &root);
    let default_origin = translation_origin(&f, TranslationOrigin::CenterOfMass)?;
    let to_z_up = z_up_from_y_up();
    let mut objects: Vec<SceneObject> = Vec::new();
    let push = |objects: &mut Vec<SceneObject>,
                name: String,
                label: Option<String>,
                description: Option<String>,
                mut meshes: Vec<Mesh>,
                world_from_object: Mat4| {
        for m in &mut meshes {
            m.transform(&to_z_up);
        }
        let id = objects.len() as u32 + 1;
        objects.push(SceneObject {
            label: label.unwrap_or_else(|| label_from_name(&name)),
            name,
            description,
            instance_id: id,
            meshes,
            world_from_object: to_z_up * world_from_object,
        });
    };

    if let Some(stage) = f.object("stage_instance")? {
        let handle = template_name(&stage)?;
        if !handle.eq_ignore_ascii_case("none") {
            let template = dataset.template(TemplateKind::Stage, handle, instance_path)?;
            // Habitat places stages by their asset origin unless told otherwise.
            let placed = load_template_asset(
                dataset,
                template,
                handle,
                TemplateKind::Stage,
                &stage,
                TranslationOrigin::AssetLocal,
            )?;
            let labelled_groups = placed.groups.iter().filter(|g| g.label.is_some()).count();
            if labelled_groups > 0 || placed.groups.len() > 1 {
                for GltfObject {
                    name,
                    label,
                    description,
                    meshes,
                } in placed.groups
                {
                    if !meshes.is_empty() {
                        push(
                            &mut objects,
                            name,
                            label,
                            description,
                            meshes,
                            placed.world_from_object,
                        );
                    }
                }
            } else {
                push(
                    &mut objects,
                    placed.name,
                    placed.label.or_else(|| Some("stage".into())),
                    placed.description,
                    placed.meshes,
                    placed.world_from_object,
                );
            }
        }
    }
    for inst in f.objects("object_instances")? {
        check_motion_type(&inst)?;
        let handle = template_name(&inst)?;
        let template = dataset.template(TemplateKind::Object, handle, instance_path)?;
        let placed = load_template_asset(
            dataset,
            template,
            handle,
            TemplateKind::Object,
            &inst,
            default_origin,
        )?;
        push(
            &mut objects,
            placed.name,
            placed.label,
            placed.description,
            placed.meshes,
            placed.world_from_object,
        );
    }
    for inst in f.objects("articulated_object_instances")? {
        check_motion_type(&inst)?;
        let handle = template_name(&inst)?;
        let template = dataset.template(TemplateKind::Articulated, handle, instance_path)?;
        let urdf = Fields::new(&template.file, "", &template.attributes)
            .str("render_asset")?
            .map(PathBuf::from)
            .unwrap_or_else(|| template.file.clone());
        let (robot, mut meshes) = load_urdf_visuals(&urdf)?;
        let (t, r, s) = instance_pose(&inst)?;
        let world_from_object = Mat4::from_scale_rotation_translation(s, r, t);
        for m in &mut meshes {
            m.transform(&world_from_object);
        }
        let label = Some(label_from_name(&robot));
        push(
            &mut objects,
            handle.to_string(),
            label,
            None,
            meshes,
            world_from_object,
        );
    }
    if objects.iter().all(|o| o.meshes.is_empty()) {
        return Err(SceneError::InvalidMesh {
            path: instance_path.to_path_buf(),
            mesh: "<all>".into(),
            message: "the scene has no geometry".into(),
        });
    }
    let rooms = instance_rooms(&root, instance_path)?;
    Ok(Scene {
        objects,
        source: Some(instance_path.to_path_buf()),
        rooms,
        semantic_lexicon: dataset
            .lexicon
            .iter()
            .filter_map(|(&id, name)| Some((u32::try_from(id).ok()?, name.clone())))
            .collect(),
    })
}

/// The rooms of a scene instance's `user_defined.rooms` (`[{"name", "bounds_z_up": [x_min,
/// y_min, x_max, y_max]}]`, what `usanet scene generate` writes); none when absent.
///
/// # Errors
/// [`SceneError::Json`] naming the file and the room when an entry is malformed.
fn instance_rooms(
    root: &serde_json::Value,
    instance_path: &Path,
) -> Result<Vec<crate::scene::SceneRoom>, SceneError> {
    let Some(rooms) = root.pointer("/user_defined/rooms") else {
        return Ok(Vec::new());
    };
    let error = |message: String| SceneError::Json {
        path: instance_path.to_path_buf(),
        message,
    };
    let list = rooms
        .as_array()
        .ok_or_else(|| error("user_defined.rooms: expected an array of rooms".into()))?;
    list.iter()
        .enumerate()
        .map(|(i, r)| {
            let name = r.get("name").and_then(serde_json::Value::as_str);
            let b: Option<Vec<f32>> = r.get("bounds_z_up").and_then(|b| {
                b.as_array()?
                    .iter()
                    .map(|v| v.as_f64().map(|x| x as f32))
                    .collect()
            });
            match (name, b.as_deref()) {
                (Some(name), Some(&[x0, y0, x1, y1]))
                    if [x0, y0, x1, y1].iter().all(|v| v.is_finite()) && x0 <= x1 && y0 <= y1 =>
                {
                    Ok(crate::scene::SceneRoom {
                        name: name.to_string(),
                        min: crate::math::Vec2::new(x0, y0),
                        max: crate::math::Vec2::new(x1, y1),
                    })
                }
                _ => Err(error(format!(
                    "user_defined.rooms[{i}]: expected {{\"name\": string, \"bounds_z_up\": \
                     [x_min, y_min, x_max, y_max]}} with finite, ordered bounds"
                ))),
            }
        })
        .collect()
}

/// The names of the scene instances a dataset config lists.
pub fn scene_names(dataset_path: &Path) -> Result<Vec<String>, SceneError> {
    Ok(Dataset::load(dataset_path)?.scene_names())
}

/// Loads a single `*.stage_config.json` or `*.object_config.json` as a scene of one asset
/// (placed at the origin, with its `up`/`front`, `scale` and `units_to_meters` applied).
///
/// # Errors
/// When the config or its render asset is missing or malformed.
pub fn load_habitat_asset_config(config_path: &Path) -> Result<Scene, SceneError> {
    let value = read_json(config_path)?;
    let Some(map) = value.as_object() else {
        return Err(SceneError::field(
            config_path,
            "<root>",
            "expected a JSON object",
        ));
    };
    let mut attrs = map.clone();
    if let Some(serde_json::Value::String(a)) = attrs.get("render_asset") {
        let resolved = config_path
            .parent()
            .unwrap_or_else(|| Path::new("."))
            .join(a);
        attrs.insert(
            "render_asset".into(),
            serde_json::Value::String(resolved.to_string_lossy().into_owned()),
        );
    }
    let is_stage = config_path
        .to_string_lossy()
        .ends_with(".stage_config.json");
    let kind = if is_stage {
        TemplateKind::Stage
    } else {
        TemplateKind::Object
    };
    let template = Template {
        file: config_path.to_path_buf(),
        attributes: serde_json::Value::Object(attrs),
    };
    let handle = config_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let handle = handle.split('.').next().unwrap_or_default().to_string();
    let empty = serde_json::Value::Object(serde_json::Map::new());
    let instance = Fields::new(config_path, "", &empty);
    let dataset = Dataset::empty(config_path);
    let placed = load_template_asset(
        &dataset,
        &template,
        &handle,
        kind,
        &instance,
        TranslationOrigin::AssetLocal,
    )?;
    let to_z_up = z_up_from_y_up();
    let mut meshes = placed.meshes;
    for m in &mut meshes {
        m.transform(&to_z_up);
    }
    Ok(Scene {
        objects: vec![SceneObject {
            label: placed.label.unwrap_or_else(|| label_from_name(&handle)),
            name: handle,
            description: placed.description,
            instance_id: 1,
            meshes,
            world_from_object: to_z_up * placed.world_from_object,
        }],
        source: Some(config_path.to_path_buf()),
        semantic_lexicon: Default::default(),
        rooms: Vec::new(),
    })
}
