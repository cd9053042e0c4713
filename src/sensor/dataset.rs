//! Captured RGB-D datasets on disk: writer (atomic) and validating reader.
//!
//! Layout of a dataset folder:
//!
//! ```text
//! manifest.json          format version, scene reference, noise config (absent for a real scan),
//!                        intrinsics, frame count, object table [{instance_id, label,
//!                        description}], depth scale, and for an imported scan `import`: the
//!                        format, the pose convention assumed and how well it checked out
//! frames.jsonl           one JSON object per frame: index, file names, intrinsics,
//!                        world_from_camera (reported, noisy) and world_from_camera_true (only
//!                        when known: a simulated capture), as row-major 4x4 matrices
//! rgb/NNNNNN.png         8-bit RGB
//! depth/NNNNNN.png       16-bit grey, millimetres along the optical axis; 0 = invalid
//! semantic/NNNNNN.png    16-bit grey, instance id of the object seen; 0 = none
//! ```
//!
//! The writer builds the whole folder under a temporary name beside the target and renames it
//! into place, so a dataset is either complete or absent.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::math::{Affine3A, Mat4};
use crate::store::{OnExisting, StagedDir, StoreError};

use super::camera::Intrinsics;
use super::frame::Frame;
use super::noise::NoiseConfig;

/// The dataset format version this code writes and reads.
pub const DATASET_VERSION: u32 = 1;

/// The file that marks a folder as a dataset: `manifest.json`.
pub const DATASET_MANIFEST: &str = "manifest.json";

/// Why a dataset could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A file does not have the documented form.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The target folder exists and overwriting was not asked for.
    #[error("{0}: already exists (pass --force to replace it)")]
    Exists(PathBuf),
}

impl From<StoreError> for DatasetError {
    fn from(e: StoreError) -> Self {
        Self::Io {
            path: e.path,
            source: e.source,
        }
    }
}

fn io(path: &Path, source: std::io::Error) -> DatasetError {
    DatasetError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn format_err(path: &Path, message: impl Into<String>) -> DatasetError {
    DatasetError::Format {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// One object of the scene the dataset was captured in.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectEntry {
    /// Instance id, as in the semantic images.
    pub instance_id: u32,
    /// Semantic label.
    pub label: String,
    /// Optional free-text description.
    pub description: Option<String>,
    /// The object's semantic target embedding, when the user computed one with their own
    /// image model (`usanet import --instance-features` / `--pixel-features`); training uses
    /// it instead of the text embedding of the label. Its length must be the map's
    /// `embedding_dim`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub feature: Option<Vec<f32>>,
}

impl From<&crate::scene::SceneObject> for ObjectEntry {
    fn from(o: &crate::scene::SceneObject) -> Self {
        Self {
            instance_id: o.instance_id,
            label: o.label.clone(),
            description: o.description.clone(),
            feature: None,
        }
    }
}

/// `manifest.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Format version ([`DATASET_VERSION`]).
    pub version: u32,
    /// The scene file the frames were rendered from, as given to the capture.
    pub scene: String,
    /// Scene name inside a dataset config, if any.
    pub scene_name: Option<String>,
    /// The noise model applied; `None` for a real scan (imported), whose noise is unknown.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<NoiseConfig>,
    /// Camera intrinsics (all frames share them).
    pub intrinsics: Intrinsics,
    /// Number of frames.
    pub frames: usize,
    /// Depth PNG units in metres (0.001: millimetres).
    pub depth_scale_m: f32,
    /// The scene's objects.
    pub objects: Vec<ObjectEntry>,
    /// Capture seed.
    pub seed: u64,
    /// Where an imported scan came from and which conventions were assumed; `None` for a
    /// simulated capture.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub import: Option<ImportRecord>,
}

/// How an imported dataset was made: `manifest.json`'s `import`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImportRecord {
    /// The input format (`r3d`, `tum`, `isdf`).
    pub format: String,
    /// The input file or folder, as given.
    pub input: String,
    /// The camera and world conventions the importer assumed, in words.
    pub pose_convention: String,
    /// Where the semantic images came from (`none`: geometry only; `masks`: user masks and a
    /// label table; `masks+features`: masks, a label table and per-instance feature vectors;
    /// `pixel-features`: per-pixel feature vectors, quantised to feature classes).
    pub semantics: String,
    /// Median absolute difference between the depth of consecutive frames reprojected into each
    /// other and the depth measured there, metres (the check of the pose convention).
    pub reprojection_median_error_m: Option<f32>,
    /// Share of reprojected points whose depth agrees within 5 cm + 5 %.
    pub reprojection_agreement: Option<f32>,
    /// The point scatter (depth noise and relative pose error) those agreeing points imply,
    /// metres: what the `estimated` bias correction uses for a scan without a noise model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point_scatter_m: Option<f32>,
    /// The user feature file (per-instance) or folder (per-pixel) the objects' target
    /// embeddings came from, as given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub features: Option<String>,
}
/// One line of `frames.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameRecord {
    /// Frame index, from 0.
    pub index: usize,
    /// RGB file, relative to the dataset folder.
    pub rgb: String,
    /// Depth file.
    pub depth: String,
    /// Semantic file.
    pub semantic: String,
    /// Intrinsics of this frame.
    pub intrinsics: Intrinsics,
    /// The reported (noisy) camera pose, row-major 4x4.
    pub world_from_camera: [[f32; 4]; 4],
    /// The true camera pose the frame was rendered from, row-major 4x4; absent for a real scan.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub world_from_camera_true: Option<[[f32; 4]; 4]>,
}

/// A frame with its poses, as captured or read back.
#[derive(Clone, Debug, PartialEq)]
pub struct CapturedFrame {
    /// The image (depth quantised to the dataset's depth scale when read back).
    pub frame: Frame,
    /// The reported (noisy) pose.
    pub world_from_camera: Affine3A,
    /// The true pose, when known (a simulated capture; `None` for a real scan).
    pub world_from_camera_true: Option<Affine3A>,
}

fn to_rows(a: &Affine3A) -> [[f32; 4]; 4] {
    Mat4::from(*a).transpose().to_cols_array_2d()
}

fn from_rows(rows: &[[f32; 4]; 4], path: &Path, what: &str) -> Result<Affine3A, DatasetError> {
    let m = Mat4::from_cols_array_2d(rows).transpose();
    if !m.is_finite() || m.row(3) != crate::math::Vec4::new(0.0, 0.0, 0.0, 1.0) {
        return Err(format_err(
            path,
            format!("{what}: expected a finite rigid 4x4 matrix with last row [0,0,0,1]"),
        ));
    }
    Ok(Affine3A::from_mat4(m))
}

/// Writes `frames` as a dataset at `dir`, atomically. With `force`, an existing dataset at
/// `dir` is replaced (only after the new one is complete).
///
/// # Errors
/// [`DatasetError::Exists`] without `force`; I/O errors naming the file.
pub fn write_dataset(
    dir: &Path,
    manifest: &Manifest,
    frames: &[CapturedFrame],
    force: bool,
    progress: &dyn crate::progress::Progress,
) -> Result<(), DatasetError> {
    if dir.exists() && !force {
        return Err(DatasetError::Exists(dir.to_path_buf()));
    }
    if manifest.frames != frames.len() {
        return Err(format_err(
            dir,
            format!(
                "manifest says {} frames, {} given",
                manifest.frames,
                frames.len()
            ),
        ));
    }
    let mut writer = DatasetWriter::new(dir, force)?;
    for f in frames {
        writer.push(f, &manifest.intrinsics, manifest.depth_scale_m)?;
        progress.advance(1);
    }
    writer.finish(manifest)
}

/// A dataset written one frame at a time (what [`write_dataset`] does for frames in memory;
/// importers stream long scans through it): the folder is staged under a temporary name
/// beside `dir` and renamed into place by [`DatasetWriter::finish`], so a dataset is either
/// complete or absent (dropping the writer removes the staged folder).
#[derive(Debug)]
pub struct DatasetWriter {
    tmp: StagedDir,
    lines: Vec<String>,
}

impl DatasetWriter {
    /// Starts a dataset at `dir`; with `force` an existing one is replaced when finished.
    ///
    /// # Errors
    /// [`DatasetError::Exists`] without `force`; I/O errors naming the folder.
    pub fn new(dir: &Path, force: bool) -> Result<Self, DatasetError> {
        if dir.exists() && !force {
            return Err(DatasetError::Exists(dir.to_path_buf()));
        }
        let tmp = StagedDir::new(dir)?;
        for sub in ["rgb", "depth", "semantic"] {
            let p = tmp.path().join(sub);
            std::fs::create_dir(&p).map_err(|e| io(&p, e))?;
        }
        Ok(Self {
            tmp,
            lines: Vec::new(),
        })
    }

    /// Frames written so far.
    pub fn len(&self) -> usize {
        self.lines.len()
    }

    /// Whether no frame was written yet.
    pub fn is_empty(&self) -> bool {
        self.lines.is_empty()
    }

    /// Writes the next frame, seen with `intrinsics`, depth stored in units of
    /// `depth_scale_m` metres.
    ///
    /// # Errors
    /// A frame whose buffers do not match its size, or I/O errors naming the file.
    pub fn push(
        &mut self,
        f: &CapturedFrame,
        intrinsics: &Intrinsics,
        depth_scale_m: f32,
    ) -> Result<(), DatasetError> {
        let root = self.tmp.path();
        let i = self.lines.len();
        let (w, h) = (f.frame.width, f.frame.height);
        let record = FrameRecord {
            index: i,
            rgb: format!("rgb/{i:06}.png"),
            depth: format!("depth/{i:06}.png"),
            semantic: format!("semantic/{i:06}.png"),
            intrinsics: *intrinsics,
            world_from_camera: to_rows(&f.world_from_camera),
            world_from_camera_true: f.world_from_camera_true.as_ref().map(to_rows),
        };
        let rgb: Vec<u8> = f.frame.rgb.iter().flatten().copied().collect();
        save(
            &root.join(&record.rgb),
            image::RgbImage::from_raw(w, h, rgb),
        )?;
        let depth: Vec<u16> = f
            .frame
            .depth_m
            .iter()
            .map(|&d| (d / depth_scale_m).round().clamp(0.0, f32::from(u16::MAX)) as u16)
            .collect();
        save16(&root.join(&record.depth), w, h, depth)?;
        let ids: Vec<u16> = f
            .frame
            .instance_id
            .iter()
            .map(|&id| id.min(u32::from(u16::MAX)) as u16)
            .collect();
        save16(&root.join(&record.semantic), w, h, ids)?;
        self.lines
            .push(serde_json::to_string(&record).map_err(|e| format_err(root, e.to_string()))?);
        Ok(())
    }

    /// Writes `frames.jsonl` and `manifest` and renames the folder into place.
    ///
    /// # Errors
    /// A manifest whose frame count disagrees with the frames written, or I/O errors.
    pub fn finish(self, manifest: &Manifest) -> Result<(), DatasetError> {
        let root = self.tmp.path();
        if manifest.frames != self.lines.len() {
            return Err(format_err(
                self.tmp.target(),
                format!(
                    "manifest says {} frames, {} written",
                    manifest.frames,
                    self.lines.len()
                ),
            ));
        }
        let write_text = |name: &str, text: String| -> Result<(), DatasetError> {
            let p = root.join(name);
            let mut file = std::fs::File::create(&p).map_err(|e| io(&p, e))?;
            file.write_all(text.as_bytes()).map_err(|e| io(&p, e))?;
            file.sync_all().map_err(|e| io(&p, e))
        };
        write_text("frames.jsonl", self.lines.join("\n") + "\n")?;
        write_text(
            DATASET_MANIFEST,
            serde_json::to_string_pretty(manifest).map_err(|e| format_err(root, e.to_string()))?,
        )?;
        self.tmp.publish(OnExisting::Replace)?;
        Ok(())
    }
}

fn save(path: &Path, img: Option<image::RgbImage>) -> Result<(), DatasetError> {
    let img =
        img.ok_or_else(|| format_err(path, "frame buffer size does not match width x height"))?;
    img.save(path).map_err(|e| format_err(path, e.to_string()))
}

fn save16(path: &Path, w: u32, h: u32, data: Vec<u16>) -> Result<(), DatasetError> {
    let img: image::ImageBuffer<image::Luma<u16>, Vec<u16>> =
        image::ImageBuffer::from_raw(w, h, data)
            .ok_or_else(|| format_err(path, "frame buffer size does not match width x height"))?;
    img.save(path).map_err(|e| format_err(path, e.to_string()))
}

/// A dataset opened for reading: the manifest and frame records are parsed and every file is
/// checked to exist when opened; frames are decoded on demand.
#[derive(Clone, Debug)]
pub struct DatasetReader {
    dir: PathBuf,
    /// The manifest.
    pub manifest: Manifest,
    /// The frame records, in order.
    pub records: Vec<FrameRecord>,
}

impl DatasetReader {
    /// Opens and validates a dataset folder.
    ///
    /// # Errors
    /// Missing or malformed `manifest.json` / `frames.jsonl`, a version this code does not read,
    /// a frame count that disagrees, or a missing image file (each naming the file).
    pub fn open(dir: &Path) -> Result<Self, DatasetError> {
        let mpath = dir.join(DATASET_MANIFEST);
        let text = std::fs::read_to_string(&mpath).map_err(|e| io(&mpath, e))?;
        let manifest: Manifest =
            serde_json::from_str(&text).map_err(|e| format_err(&mpath, e.to_string()))?;
        if manifest.version != DATASET_VERSION {
            return Err(format_err(
                &mpath,
                format!(
                    "version {} (this usanet reads version {DATASET_VERSION})",
                    manifest.version
                ),
            ));
        }
        if !(manifest.depth_scale_m.is_finite() && manifest.depth_scale_m > 0.0) {
            return Err(format_err(&mpath, "depth_scale_m must be positive"));
        }
        let fpath = dir.join("frames.jsonl");
        let text = std::fs::read_to_string(&fpath).map_err(|e| io(&fpath, e))?;
        let mut records = Vec::new();
        for (n, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let r: FrameRecord = serde_json::from_str(line)
                .map_err(|e| format_err(&fpath, format!("line {}: {e}", n + 1)))?;
            if r.index != records.len() {
                return Err(format_err(
                    &fpath,
                    format!("line {}: index {} out of order", n + 1, r.index),
                ));
            }
            for file in [&r.rgb, &r.depth, &r.semantic] {
                if !dir.join(file).is_file() {
                    return Err(format_err(
                        &fpath,
                        format!("line {}: `{file}` does not exist", n + 1),
                    ));
                }
            }
            records.push(r);
        }
        if records.len() != manifest.frames {
            return Err(format_err(
                &fpath,
                format!(
                    "{} frames listed, manifest says {}",
                    records.len(),
                    manifest.frames
                ),
            ));
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            manifest,
            records,
        })
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// Whether the dataset has no frames.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// Decodes frame `i`.
    ///
    /// # Errors
    /// An out-of-range index, an undecodable image, or an image of the wrong size or format.
    pub fn frame(&self, i: usize) -> Result<CapturedFrame, DatasetError> {
        let r = self.records.get(i).ok_or_else(|| {
            format_err(
                &self.dir,
                format!("frame {i} out of range ({} frames)", self.len()),
            )
        })?;
        let (w, h) = (r.intrinsics.width, r.intrinsics.height);
        let open = |rel: &str| -> Result<image::DynamicImage, DatasetError> {
            let p = self.dir.join(rel);
            let img = image::open(&p).map_err(|e| format_err(&p, e.to_string()))?;
            if img.width() != w || img.height() != h {
                return Err(format_err(
                    &p,
                    format!("{}x{} image, expected {w}x{h}", img.width(), img.height()),
                ));
            }
            Ok(img)
        };
        let rgb_img = open(&r.rgb)?;
        let depth_img = open(&r.depth)?;
        let sem_img = open(&r.semantic)?;
        let depth16 = depth_img
            .as_luma16()
            .ok_or_else(|| format_err(&self.dir.join(&r.depth), "expected a 16-bit grey PNG"))?;
        let sem16 = sem_img
            .as_luma16()
            .ok_or_else(|| format_err(&self.dir.join(&r.semantic), "expected a 16-bit grey PNG"))?;
        let scale = self.manifest.depth_scale_m;
        let frame = Frame {
            width: w,
            height: h,
            depth_m: depth16
                .pixels()
                .map(|p| f32::from(p.0[0]) * scale)
                .collect(),
            rgb: rgb_img.to_rgb8().pixels().map(|p| p.0).collect(),
            instance_id: sem16.pixels().map(|p| u32::from(p.0[0])).collect(),
            normals: None,
        };
        let fpath = self.dir.join("frames.jsonl");
        Ok(CapturedFrame {
            frame,
            world_from_camera: from_rows(&r.world_from_camera, &fpath, "world_from_camera")?,
            world_from_camera_true: r
                .world_from_camera_true
                .as_ref()
                .map(|rows| from_rows(rows, &fpath, "world_from_camera_true"))
                .transpose()?,
        })
    }
}
