//! What every importer shares: the options, the semantics sources, and [`import_scan`], which
//! converts a format's frames and poses into a usanet dataset (streamed through
//! [`DatasetWriter`], so it is atomic and holds two frames in memory at a time).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::math::{Affine3A, Vec3};
use crate::sensor::{
    CapturedFrame, DATASET_VERSION, DatasetWriter, Frame, ImportRecord, Manifest, ObjectEntry,
};
use crate::store::{OnExisting, StagedDir};

use super::convention::{
    CameraConvention, ConventionCheck, WorldUp, reprojection_errors, summarise,
};
use super::error::ImportError;
use super::features::{PixelCodebook, instance_features, pixel_feature_file};
use super::posed::PosedScan;

/// Where the semantic images of an imported scan come from.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Semantics {
    /// Geometry only: every pixel is "no object" and the object table is empty, so the map's
    /// semantic head trains on nothing (`usanet train` says so).
    #[default]
    None,
    /// Per-frame instance masks from any segmenter plus a label table.
    ///
    /// `dir` holds one 8- or 16-bit grey PNG per frame (pixel = instance id, 0 = none), named
    /// after the input frame (`0.png` for Record3D's `rgbd/0.jpg`, `1305031102.175304.png` for
    /// TUM's `rgb/1305031102.175304.png`, `frame000000.png` for iSDF) or after the frame's
    /// position in the input (`000000.png`); a mask of another size is resampled (nearest).
    /// `labels` is JSON: `{"1": "sofa", "2": {"label": "chair", "description": "a red
    /// chair"}}` or `[{"instance_id": 1, "label": "sofa"}]`. Ids missing from the table count
    /// as "no object".
    ///
    /// `features`, when given, is a float32 `.npy` of shape `[N, D]` (e.g. CLIP image
    /// embeddings of each instance's crops, computed in Python): row `i - 1` is the target
    /// embedding of instance id `i`, used by training instead of the text embedding of the
    /// label; `D` must be the map's text-embedding dimension.
    Masks {
        /// The mask folder.
        dir: PathBuf,
        /// The label table.
        labels: PathBuf,
        /// Per-instance feature vectors [none: the labels' text embeddings].
        features: Option<PathBuf>,
    },
    /// Per-pixel feature vectors from the user's own image model: `dir` holds one float32
    /// `.npy` of shape `[H', W', D]` per frame, named like the masks of [`Semantics::Masks`]
    /// (`0.npy`, `frame000000.npy`, `000000.npy`, ...), at any resolution (sampled nearest
    /// at the depth image's pixels). A zero vector means "no feature" (no object).
    ///
    /// The map's semantic targets are per object, so the vectors are quantised to at most
    /// `max_classes` feature classes (the distinct vectors when there are no more, else a
    /// seeded cosine k-means codebook); each class becomes an object `feature class c`
    /// (instance id `c + 1`) whose target embedding is the class vector.
    PixelFeatures {
        /// The feature folder.
        dir: PathBuf,
        /// The most feature classes [256 on the command line; at most 65535].
        max_classes: usize,
    },
}

/// Options shared by the importers. `Default`: every frame, the format's own conventions,
/// geometry only, Record3D's high-confidence depth.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportOptions {
    /// Semantic images [geometry only].
    pub semantics: Semantics,
    /// The world's up axis; `None` = the format's default (Record3D: Y, TUM and iSDF: `auto`).
    pub world_up: Option<WorldUp>,
    /// The camera convention of the poses; `None` = the format's (Record3D: OpenGL, TUM and
    /// iSDF: OpenCV).
    pub camera: Option<CameraConvention>,
    /// Keep every `stride`-th frame [1].
    pub stride: usize,
    /// Keep at most this many frames [all].
    pub max_frames: Option<usize>,
    /// Record3D: keep depth whose confidence (0 low, 1 medium, 2 high) is at least this [2].
    pub min_confidence: u8,
    /// TUM: pinhole `[fx, fy, cx, cy]` in OpenCV pixels (centre of the first pixel at 0);
    /// `None` = the Freiburg camera named in the folder (`freiburg1/2/3`), else `camera.json`
    /// beside the lists, else TUM's ROS default (525, 525, 319.5, 239.5).
    pub pinhole: Option<[f32; 4]>,
    /// Replace an existing dataset at the output.
    pub force: bool,
    /// The dimension user feature vectors must have (the map's text-embedding dimension);
    /// `None` = any, as long as the files agree (training checks it against the encoder).
    pub feature_dim: Option<usize>,
}

impl Default for ImportOptions {
    fn default() -> Self {
        Self {
            semantics: Semantics::None,
            world_up: None,
            camera: None,
            stride: 1,
            max_frames: None,
            min_confidence: 2,
            pinhole: None,
            force: false,
            feature_dim: None,
        }
    }
}

/// What an import did.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportSummary {
    /// Frames written.
    pub frames: usize,
    /// The reprojection check of the pose convention.
    pub check: ConventionCheck,
    /// The conventions assumed, in words (also in the manifest's `import.pose_convention`).
    pub pose_convention: String,
    /// The input's up direction (in the input world) that was turned to +Z.
    pub input_up: Vec3,
    /// Labelled objects (0 for geometry only).
    pub objects: usize,
}

/// A scan as a format reader sees it: intrinsics, poses and frames read on demand.
pub(crate) trait ScanSource {
    /// The format, input, intrinsics and poses.
    fn scan(&self) -> &PosedScan;
    /// The name of frame `i` in the input (masks may be named after it).
    fn frame_name(&self, i: usize) -> String;
    /// Frame `i`: RGB and depth at the intrinsics' size, instance ids 0.
    fn load(&self, i: usize) -> Result<Frame, ImportError>;
}

/// Minimum motion between two frames compared by the convention check.
const CHECK_MIN_MOVE_M: f32 = 0.05;
const CHECK_MIN_TURN_RAD: f32 = 0.087;
/// Each frame is compared with up to this many earlier ones.
const CHECK_RECENT: usize = 4;
/// At most this many depth differences are kept for the check.
const CHECK_MAX_POINTS: usize = 2_000_000;

fn moved(a: &Affine3A, b: &Affine3A) -> bool {
    let dt = Vec3::from(a.translation).distance(Vec3::from(b.translation));
    let r = a.matrix3.transpose() * b.matrix3;
    let cos = ((r.x_axis.x + r.y_axis.y + r.z_axis.z - 1.0) * 0.5).clamp(-1.0, 1.0);
    dt >= CHECK_MIN_MOVE_M || cos.acos() >= CHECK_MIN_TURN_RAD
}

/// Converts `src` into a dataset at `out` with the camera convention `camera` and world up
/// `world_up` (each overridden by `options`).
pub(crate) fn import_scan(
    src: &dyn ScanSource,
    camera: CameraConvention,
    world_up: WorldUp,
    options: &ImportOptions,
    out: &Path,
) -> Result<ImportSummary, ImportError> {
    let camera = options.camera.unwrap_or(camera);
    let world_up = options.world_up.unwrap_or(world_up);
    let scan = src.scan();
    let intrinsics = scan.intrinsics;
    intrinsics.validate()?;
    let picks: Vec<usize> = (0..scan.poses.len())
        .step_by(options.stride.max(1))
        .take(options.max_frames.unwrap_or(usize::MAX))
        .collect();
    if picks.is_empty() {
        return Err(ImportError::Empty {
            path: scan.input.clone(),
            message: "the input lists no posed frame".into(),
        });
    }
    let in_camera: Vec<Affine3A> = picks
        .iter()
        .map(|&i| camera.to_usanet_pose(scan.poses[i]))
        .collect();
    let levelling = world_up.levelling(&in_camera);
    let input_up = levelling.transpose() * Vec3::Z;
    let poses: Vec<Affine3A> = in_camera
        .iter()
        .map(|p| Affine3A::from_mat3(levelling) * *p)
        .collect();
    let (mut objects, masks, pixel) = match &options.semantics {
        Semantics::None => (Vec::new(), None, None),
        Semantics::Masks { dir, labels, .. } => (read_labels(labels)?, Some(dir.as_path()), None),
        Semantics::PixelFeatures { dir, max_classes } => {
            let files = picks
                .iter()
                .enumerate()
                .map(|(k, &i)| pixel_feature_file(dir, &src.frame_name(i), k))
                .collect::<Result<Vec<_>, _>>()?;
            let book = PixelCodebook::fit(&files, *max_classes, options.feature_dim)?;
            (book.objects(), None, Some((book, files)))
        }
    };
    let features_from = match &options.semantics {
        Semantics::Masks {
            features: Some(f), ..
        } => {
            instance_features(f, &mut objects, options.feature_dim)?;
            Some(f.display().to_string())
        }
        Semantics::PixelFeatures { dir, .. } => Some(dir.display().to_string()),
        _ => None,
    };
    let known: HashMap<u32, ()> = objects.iter().map(|o| (o.instance_id, ())).collect();
    let mut writer = DatasetWriter::new(out, options.force)?;
    let depth_scale_m = 0.001;
    // The last few frames that moved apart from each other: each new frame is compared with
    // those it moved away from.
    let mut recent: std::collections::VecDeque<(Frame, Affine3A)> = Default::default();
    let (mut pairs, mut errors) = (0usize, Vec::new());
    for (k, (&i, pose)) in picks.iter().zip(&poses).enumerate() {
        let mut frame = src.load(i)?;
        if let Some(dir) = masks {
            frame.instance_id = read_mask(dir, &src.frame_name(i), k, &frame, &known)?;
        }
        if let Some((book, files)) = &pixel {
            frame.instance_id = book.instance_ids(&files[k], frame.width, frame.height)?;
        }
        if recent.back().is_none_or(|(_, rp)| moved(rp, pose)) {
            for (rf, rp) in recent.iter().filter(|(_, rp)| moved(rp, pose)) {
                if errors.len() < CHECK_MAX_POINTS {
                    let e = reprojection_errors(rf, rp, &frame, pose, &intrinsics);
                    pairs += usize::from(!e.is_empty());
                    errors.extend(e);
                }
            }
            if recent.len() == CHECK_RECENT {
                recent.pop_front();
            }
            recent.push_back((frame.clone(), *pose));
        }
        writer.push(
            &CapturedFrame {
                frame,
                world_from_camera: *pose,
                world_from_camera_true: None,
            },
            &intrinsics,
            depth_scale_m,
        )?;
    }
    let check = summarise(pairs, &errors);
    let pose_convention = format!(
        "{}; {}; poses camera-to-world",
        camera.describe(),
        world_up.describe()
    );
    let manifest = Manifest {
        version: DATASET_VERSION,
        scene: scan.input.display().to_string(),
        scene_name: None,
        noise: None,
        intrinsics,
        frames: writer.len(),
        depth_scale_m,
        objects: objects.clone(),
        seed: 0,
        import: Some(ImportRecord {
            format: scan.format.to_string(),
            input: scan.input.display().to_string(),
            pose_convention: pose_convention.clone(),
            semantics: match (&options.semantics, &features_from) {
                (Semantics::None, _) => "none",
                (Semantics::Masks { .. }, None) => "masks",
                (Semantics::Masks { .. }, Some(_)) => "masks+features",
                (Semantics::PixelFeatures { .. }, _) => "pixel-features",
            }
            .to_string(),
            reprojection_median_error_m: (pairs > 0).then_some(check.median_error_m),
            reprojection_agreement: (pairs > 0).then_some(check.agreement),
            point_scatter_m: (check.points > 0 && check.scatter_m > 0.0).then_some(check.scatter_m),
            features: features_from,
        }),
    };
    let frames = writer.len();
    writer.finish(&manifest)?;
    Ok(ImportSummary {
        frames,
        check,
        pose_convention,
        input_up,
        objects: objects.len(),
    })
}

/// Reads a label table (see [`Semantics::Masks`]).
///
/// # Errors
/// A missing file, malformed JSON, an id that is not a positive integer or a label that is
/// not a string.
pub fn read_labels(path: &Path) -> Result<Vec<ObjectEntry>, ImportError> {
    let text = std::fs::read_to_string(path).map_err(|e| ImportError::io(path, e))?;
    let json: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| ImportError::field(path, "label table", e.to_string()))?;
    let entry = |id: u32, v: &serde_json::Value, field: String| match v {
        serde_json::Value::String(s) => Ok(ObjectEntry {
            instance_id: id,
            label: s.clone(),
            description: None,
            feature: None,
        }),
        serde_json::Value::Object(o) => Ok(ObjectEntry {
            instance_id: id,
            label: o
                .get("label")
                .and_then(|l| l.as_str())
                .ok_or_else(|| {
                    ImportError::field(path, format!("{field}.label"), "expected a string")
                })?
                .to_string(),
            description: o
                .get("description")
                .and_then(|d| d.as_str())
                .map(str::to_string),
            feature: None,
        }),
        _ => Err(ImportError::field(
            path,
            field,
            "expected a label string or {\"label\": ..., \"description\": ...}",
        )),
    };
    let parse_id = |s: &str, field: &str| -> Result<u32, ImportError> {
        s.parse::<u32>()
            .ok()
            .filter(|&id| id > 0 && id <= u32::from(u16::MAX))
            .ok_or_else(|| {
                ImportError::field(
                    path,
                    field,
                    format!("instance id {s:?}: expected 1..=65535"),
                )
            })
    };
    let mut out = Vec::new();
    match &json {
        serde_json::Value::Object(map) => {
            for (k, v) in map {
                out.push(entry(parse_id(k, k)?, v, k.clone())?);
            }
        }
        serde_json::Value::Array(items) => {
            for (n, v) in items.iter().enumerate() {
                let field = format!("[{n}]");
                let id = v
                    .get("instance_id")
                    .map(|id| id.to_string())
                    .ok_or_else(|| {
                        ImportError::field(path, format!("{field}.instance_id"), "missing")
                    })?;
                out.push(entry(
                    parse_id(&id, &format!("{field}.instance_id"))?,
                    v,
                    field,
                )?);
            }
        }
        _ => {
            return Err(ImportError::field(
                path,
                "label table",
                "expected an object {\"id\": label} or a list of {instance_id, label}",
            ));
        }
    }
    out.sort_by_key(|o| o.instance_id);
    if let Some(w) = out
        .windows(2)
        .find(|w| w[0].instance_id == w[1].instance_id)
    {
        return Err(ImportError::field(
            path,
            w[0].instance_id.to_string(),
            "instance id listed twice",
        ));
    }
    Ok(out)
}

fn read_mask(
    dir: &Path,
    name: &str,
    index: usize,
    frame: &Frame,
    known: &HashMap<u32, ()>,
) -> Result<Vec<u32>, ImportError> {
    let candidates = [
        dir.join(format!("{name}.png")),
        dir.join(format!("{index:06}.png")),
        dir.join(format!("{index}.png")),
    ];
    let Some(path) = candidates.iter().find(|p| p.is_file()) else {
        return Err(ImportError::field(
            dir,
            format!("mask of frame {index}"),
            format!("none of {name}.png, {index:06}.png, {index}.png exists"),
        ));
    };
    let img = image::open(path).map_err(|e| ImportError::field(path, "mask", e.to_string()))?;
    let (w, h) = (img.width(), img.height());
    let ids: Vec<u32> = match img {
        image::DynamicImage::ImageLuma8(m) => m.into_raw().into_iter().map(u32::from).collect(),
        image::DynamicImage::ImageLuma16(m) => m.into_raw().into_iter().map(u32::from).collect(),
        _ => {
            return Err(ImportError::field(
                path,
                "mask",
                "expected an 8- or 16-bit grey PNG of instance ids",
            ));
        }
    };
    let mut out = Vec::with_capacity(frame.pixel_count());
    for v in 0..frame.height {
        for u in 0..frame.width {
            let su = (u as u64 * u64::from(w) / u64::from(frame.width)) as usize;
            let sv = (v as u64 * u64::from(h) / u64::from(frame.height)) as usize;
            let id = ids[sv * w as usize + su];
            out.push(if known.contains_key(&id) { id } else { 0 });
        }
    }
    Ok(out)
}

/// Resamples an RGB image to `width x height` (bilinear), row-major pixels.
pub(crate) fn rgb_at(img: image::RgbImage, width: u32, height: u32) -> Vec<[u8; 3]> {
    let img = if img.width() == width && img.height() == height {
        img
    } else {
        image::imageops::resize(&img, width, height, image::imageops::FilterType::Triangle)
    };
    img.pixels().map(|p| p.0).collect()
}

/// A frame from decoded RGB and depth (metres, 0 = invalid), no instance ids.
pub(crate) fn frame_from(rgb: Vec<[u8; 3]>, depth_m: Vec<f32>, width: u32, height: u32) -> Frame {
    let n = depth_m.len();
    Frame {
        width,
        height,
        depth_m,
        rgb,
        instance_id: vec![0; n],
        normals: None,
    }
}

/// A folder staged beside `out` for an export; [`publish_dir`] renames it into place.
pub(crate) fn stage_dir(out: &Path) -> Result<StagedDir, ImportError> {
    if out.exists() {
        return Err(ImportError::Dataset(crate::sensor::DatasetError::Exists(
            out.to_path_buf(),
        )));
    }
    Ok(StagedDir::new(out)?)
}

/// Renames a folder staged by [`stage_dir`] into place (its target must still be absent).
pub(crate) fn publish_dir(tmp: StagedDir) -> Result<(), ImportError> {
    tmp.publish(OnExisting::Fail)?;
    Ok(())
}

/// Writes `text` to `path`.
pub(crate) fn write_text(path: &Path, text: &str) -> Result<(), ImportError> {
    std::fs::write(path, text).map_err(|e| ImportError::io(path, e))
}

/// Saves the depth of `frame` as a 16-bit grey PNG of `units_per_m` units per metre (rounded,
/// clamped to 0..=65535; 0 = invalid), the inverse of [`read_depth_png`].
pub(crate) fn save_depth_png(
    path: &Path,
    frame: &Frame,
    units_per_m: f32,
) -> Result<(), ImportError> {
    let units: Vec<u16> = frame
        .depth_m
        .iter()
        .map(|&d| (d * units_per_m).round().clamp(0.0, 65535.0) as u16)
        .collect();
    save_png16(path, frame.width, frame.height, units)
}

/// Saves a 16-bit grey PNG.
fn save_png16(path: &Path, w: u32, h: u32, data: Vec<u16>) -> Result<(), ImportError> {
    let img: image::ImageBuffer<image::Luma<u16>, Vec<u16>> =
        image::ImageBuffer::from_raw(w, h, data).ok_or_else(|| {
            ImportError::field(path, "depth", "buffer size does not match the image")
        })?;
    img.save(path)
        .map_err(|e| ImportError::field(path, "depth", e.to_string()))
}

/// Saves an RGB image (PNG or JPEG by the extension).
pub(crate) fn save_rgb(path: &Path, frame: &Frame) -> Result<(), ImportError> {
    let rgb: Vec<u8> = frame.rgb.iter().flatten().copied().collect();
    let img = image::RgbImage::from_raw(frame.width, frame.height, rgb)
        .ok_or_else(|| ImportError::field(path, "rgb", "buffer size does not match the image"))?;
    img.save(path)
        .map_err(|e| ImportError::field(path, "rgb", e.to_string()))
}

/// Reads a 16-bit grey depth PNG as metres (`units_per_m` units per metre; 0 = invalid),
/// checking its size when `size` is given.
pub(crate) fn read_depth_png(
    path: &Path,
    units_per_m: f32,
    size: Option<(u32, u32)>,
) -> Result<(u32, u32, Vec<f32>), ImportError> {
    let img = image::open(path).map_err(|e| ImportError::field(path, "depth", e.to_string()))?;
    let (w, h) = (img.width(), img.height());
    if let Some((ew, eh)) = size
        && (w, h) != (ew, eh)
    {
        return Err(ImportError::field(
            path,
            "depth",
            format!("{w}x{h} image, expected {ew}x{eh}"),
        ));
    }
    let image::DynamicImage::ImageLuma16(d) = img else {
        return Err(ImportError::field(
            path,
            "depth",
            "expected a 16-bit grey PNG",
        ));
    };
    let depth = d
        .into_raw()
        .into_iter()
        .map(|v| f32::from(v) / units_per_m)
        .collect();
    Ok((w, h, depth))
}

/// Reads an RGB image and resamples it to `width x height`.
pub(crate) fn read_rgb(path: &Path, width: u32, height: u32) -> Result<Vec<[u8; 3]>, ImportError> {
    let img = image::open(path).map_err(|e| ImportError::field(path, "rgb", e.to_string()))?;
    Ok(rgb_at(img.to_rgb8(), width, height))
}
