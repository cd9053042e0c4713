//! iSDF / Replica sequences (iSDF's ReplicaCAD and ScanNet sequences, NICE-SLAM's Replica):
//! reader and writer.
//!
//! ```text
//! traj.txt                 one camera-to-world 4x4 per line, 16 numbers, row-major
//! results/frame000000.jpg  colour (or .png), sorted by name; `results/` may be left out
//! results/depth000000.png  16-bit grey depth along the optical axis, `depth_scale` units per m
//! *.json                   the camera: {"camera": {"w", "h", "fx", "fy", "cx", "cy"},
//!                          "depth_scale": 1000.0} (iSDF), or NICE-SLAM's {"cam": {"W", "H",
//!                          "fx", "fy", "cx", "cy", "png_depth_scale"}}; a depth_scale below 1
//!                          is read as metres per unit
//! ```
//!
//! Conventions: an OpenCV camera ([`CameraConvention::OpenCv`], iSDF's and NICE-SLAM's), the
//! world's up axis estimated from the cameras ([`WorldUp::Auto`]: ReplicaCAD is Y-up, Replica
//! Z-up). The JSON is the one given to [`import_isdf`], else the only `*.json` in the folder
//! with a camera.

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::math::{Affine3A, Mat4};
use crate::sensor::{DatasetReader, Frame, Intrinsics};

use super::convention::{CameraConvention, WorldUp};
use super::error::ImportError;
use super::posed::{PosedScan, file_stem_name};
use super::scan::{
    ImportOptions, ImportSummary, ScanSource, frame_from, import_scan, publish_dir, read_depth_png,
    read_rgb, save_depth_png, save_rgb, stage_dir, write_text,
};

struct IsdfSource {
    scan: PosedScan,
    units_per_m: f32,
    frames: Vec<(PathBuf, PathBuf)>,
}

fn camera_json(input: &Path, config: Option<&Path>) -> Result<(PathBuf, Value), ImportError> {
    let read = |p: &Path| -> Result<Value, ImportError> {
        let text = std::fs::read_to_string(p).map_err(|e| ImportError::io(p, e))?;
        serde_json::from_str(&text).map_err(|e| ImportError::field(p, "json", e.to_string()))
    };
    if let Some(p) = config {
        return Ok((p.to_path_buf(), read(p)?));
    }
    let mut found = Vec::new();
    for entry in std::fs::read_dir(input).map_err(|e| ImportError::io(input, e))? {
        let p = entry.map_err(|e| ImportError::io(input, e))?.path();
        if p.extension().is_some_and(|e| e == "json")
            && let Ok(v) = read(&p)
            && (v.get("camera").is_some() || v.get("cam").is_some())
        {
            found.push((p, v));
        }
    }
    match found.len() {
        1 => Ok(found.remove(0)),
        0 => Err(ImportError::field(
            input,
            "camera",
            "no *.json with a \"camera\" or \"cam\" block (pass the sequence's JSON)",
        )),
        _ => Err(ImportError::field(
            input,
            "camera",
            "several *.json files with a camera block: pass the one to use",
        )),
    }
}

fn get_number(v: &Value, keys: &[&str], path: &Path, block: &str) -> Result<f64, ImportError> {
    keys.iter()
        .find_map(|k| v.get(*k).and_then(Value::as_f64))
        .filter(|x| x.is_finite())
        .ok_or_else(|| {
            ImportError::field(path, format!("{block}.{}", keys[0]), "expected a number")
        })
}

fn images(dir: &Path, prefix: &str) -> Result<Vec<PathBuf>, ImportError> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| ImportError::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with(prefix))
                && p.extension()
                    .is_some_and(|e| e == "png" || e == "jpg" || e == "jpeg")
        })
        .collect();
    out.sort();
    Ok(out)
}

impl IsdfSource {
    fn open(input: &Path, config: Option<&Path>) -> Result<Self, ImportError> {
        let (jpath, json) = camera_json(input, config)?;
        let (block, cam) = match (json.get("camera"), json.get("cam")) {
            (Some(c), _) => ("camera", c),
            (None, Some(c)) => ("cam", c),
            (None, None) => {
                return Err(ImportError::field(&jpath, "camera", "missing camera block"));
            }
        };
        let size = |keys: &[&str]| -> Result<u32, ImportError> {
            let v = get_number(cam, keys, &jpath, block)?;
            if !((1.0..=16384.0).contains(&v) && v.fract() == 0.0) {
                return Err(ImportError::field(
                    &jpath,
                    format!("{block}.{}", keys[0]),
                    format!("{v}: expected an image size in 1..=16384"),
                ));
            }
            Ok(v as u32)
        };
        let (w, h) = (size(&["w", "W", "width"])?, size(&["h", "H", "height"])?);
        let num = |keys: &[&str]| get_number(cam, keys, &jpath, block).map(|v| v as f32);
        let intrinsics = Intrinsics::new(
            num(&["fx"])?,
            num(&["fy"])?,
            num(&["cx"])? + 0.5,
            num(&["cy"])? + 0.5,
            w,
            h,
        )
        .map_err(|e| ImportError::field(&jpath, block, e.to_string()))?;
        let scale = ["depth_scale", "png_depth_scale", "scale"]
            .iter()
            .find_map(|k| json.get(*k).or_else(|| cam.get(*k)).and_then(Value::as_f64))
            .ok_or_else(|| ImportError::field(&jpath, "depth_scale", "expected a number"))?;
        if !(scale.is_finite() && scale > 0.0) {
            return Err(ImportError::field(
                &jpath,
                "depth_scale",
                format!("{scale}: expected > 0"),
            ));
        }
        let units_per_m = if scale < 1.0 { 1.0 / scale } else { scale } as f32;
        let tpath = input.join("traj.txt");
        let text = std::fs::read_to_string(&tpath).map_err(|e| ImportError::io(&tpath, e))?;
        let mut poses = Vec::new();
        for (n, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let v: Vec<f32> = line
                .split_whitespace()
                .map(str::parse)
                .collect::<Result<_, _>>()
                .unwrap_or_default();
            let m = (v.len() == 16).then(|| {
                let mut a = [0.0f32; 16];
                a.copy_from_slice(&v);
                Mat4::from_cols_array(&a).transpose()
            });
            let ok = |m: &Mat4| {
                let r = crate::math::Mat3::from_mat4(*m);
                m.is_finite()
                    && m.row(3) == crate::math::Vec4::new(0.0, 0.0, 0.0, 1.0)
                    && (r.determinant() - 1.0).abs() < 1e-2
            };
            let Some(m) = m.filter(ok) else {
                return Err(ImportError::field(
                    &tpath,
                    format!("line {}", n + 1),
                    "expected 16 numbers: a rigid 4x4 camera-to-world, row-major, last row 0 0 0 1",
                ));
            };
            poses.push(Affine3A::from_mat4(m));
        }
        let dir = if input.join("results").is_dir() {
            input.join("results")
        } else {
            input.to_path_buf()
        };
        let (rgb, depth) = (images(&dir, "frame")?, images(&dir, "depth")?);
        if rgb.len() != poses.len() || depth.len() != poses.len() {
            return Err(ImportError::field(
                &tpath,
                "frames",
                format!(
                    "{} poses, but {} frame* and {} depth* images in {}",
                    poses.len(),
                    rgb.len(),
                    depth.len(),
                    dir.display()
                ),
            ));
        }
        Ok(Self {
            scan: PosedScan {
                format: "isdf",
                input: input.to_path_buf(),
                intrinsics,
                poses,
            },
            units_per_m,
            frames: rgb.into_iter().zip(depth).collect(),
        })
    }
}

impl ScanSource for IsdfSource {
    fn scan(&self) -> &PosedScan {
        &self.scan
    }
    fn frame_name(&self, i: usize) -> String {
        file_stem_name(&self.frames[i].0)
    }
    fn load(&self, i: usize) -> Result<Frame, ImportError> {
        let (w, h) = (self.scan.intrinsics.width, self.scan.intrinsics.height);
        let (rgb, depth) = &self.frames[i];
        let (_, _, depth_m) = read_depth_png(depth, self.units_per_m, Some((w, h)))?;
        Ok(frame_from(read_rgb(rgb, w, h)?, depth_m, w, h))
    }
}

/// Imports an iSDF / Replica sequence folder into a dataset at `out`; `config` is the
/// sequence's JSON (found in the folder when `None`; see the module docs).
///
/// # Errors
/// [`ImportError`] naming the file and field (or `traj.txt` line) that is missing or malformed.
pub fn import_isdf(
    input: &Path,
    config: Option<&Path>,
    out: &Path,
    options: &ImportOptions,
) -> Result<ImportSummary, ImportError> {
    let src = IsdfSource::open(input, config)?;
    import_scan(&src, CameraConvention::OpenCv, WorldUp::Auto, options, out)
}

/// Writes a dataset as an iSDF sequence folder at `out` (atomically): `traj.txt` with the
/// reported poses (OpenCV camera, the dataset's Z-up world), `results/frame*.png` and
/// `results/depth*.png` (millimetres) and `camera.json` (`depth_scale` 1000).
///
/// # Errors
/// An existing `out`, a frame that cannot be read, or I/O errors naming the file.
pub fn export_isdf(dataset: &DatasetReader, out: &Path) -> Result<(), ImportError> {
    let tmp = stage_dir(out)?;
    let root = tmp.path();
    let results = root.join("results");
    std::fs::create_dir(&results).map_err(|e| ImportError::io(&results, e))?;
    let mut traj = String::new();
    for i in 0..dataset.len() {
        let f = dataset.frame(i)?;
        save_rgb(&results.join(format!("frame{i:06}.png")), &f.frame)?;
        save_depth_png(&results.join(format!("depth{i:06}.png")), &f.frame, 1000.0)?;
        let m = Mat4::from(CameraConvention::OpenCv.from_usanet_pose(f.world_from_camera));
        let rows: Vec<String> = m
            .transpose()
            .to_cols_array()
            .iter()
            .map(f32::to_string)
            .collect();
        traj.push_str(&rows.join(" "));
        traj.push('\n');
    }
    let i0 = dataset.manifest.intrinsics;
    write_text(&root.join("traj.txt"), &traj)?;
    write_text(
        &root.join("camera.json"),
        &serde_json::json!({
            "camera": {"w": i0.width, "h": i0.height, "fx": i0.fx, "fy": i0.fy,
                       "cx": i0.cx - 0.5, "cy": i0.cy - 0.5},
            "depth_scale": 1000.0,
        })
        .to_string(),
    )?;
    publish_dir(tmp)
}
