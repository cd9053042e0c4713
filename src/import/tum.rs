//! TUM RGB-D sequences: reader and writer.
//!
//! ```text
//! rgb.txt           "timestamp filename" per line (`#` comments), e.g. `rgb/1305031102.175304.png`
//! depth.txt         the same for the depth images
//! groundtruth.txt   "timestamp tx ty tz qx qy qz qw" per line: the colour camera's optical
//!                   centre and orientation, camera-to-world
//! rgb/*.png         8-bit colour
//! depth/*.png       16-bit grey depth along the optical axis, 5000 units per metre, 0 = none
//! camera.json       optional (usanet's exports write it): {"fx", "fy", "cx", "cy"} in
//!                   OpenCV pixels
//! ```
//!
//! Every depth image becomes a frame with the colour image nearest in time (within 20 ms,
//! TUM's `associate.py` default) and the ground-truth pose interpolated at its timestamp
//! (linear position, spherical rotation, between samples at most 0.1 s apart); depth images
//! without both are left out. Conventions: an OpenCV camera ([`CameraConvention::OpenCv`]);
//! the motion-capture world's up axis is not fixed, so it is estimated from the cameras
//! ([`WorldUp::Auto`]). Intrinsics: [`ImportOptions::pinhole`], else the Freiburg camera the
//! folder's name mentions, else `camera.json`, else TUM's ROS default.

use std::path::Path;

use crate::math::{Affine3A, Quat, Vec3};
use crate::sensor::{DatasetReader, Frame, Intrinsics};

use super::convention::{CameraConvention, WorldUp};
use super::error::ImportError;
use super::posed::{PoseRow, PosedScan, file_stem_name, quaternion_pose};
use super::scan::{
    ImportOptions, ImportSummary, ScanSource, frame_from, import_scan, publish_dir, read_depth_png,
    read_rgb, save_depth_png, save_rgb, stage_dir, write_text,
};

/// TUM's depth units per metre.
pub const TUM_DEPTH_UNITS_PER_M: f32 = 5000.0;
/// Largest time difference between a depth and a colour image taken as one frame, seconds.
const MAX_RGB_DT_S: f64 = 0.02;
/// Largest gap between ground-truth samples interpolated across, seconds.
const MAX_POSE_GAP_S: f64 = 0.1;

/// The Freiburg cameras' calibrated pinholes `[fx, fy, cx, cy]` (TUM's "Intrinsic Camera
/// Calibration" page) and the ROS default.
const FREIBURG: [(&str, [f32; 4]); 3] = [
    ("freiburg1", [517.3, 516.5, 318.6, 255.3]),
    ("freiburg2", [520.9, 521.0, 325.1, 249.7]),
    ("freiburg3", [535.4, 539.2, 320.1, 247.6]),
];
const ROS_DEFAULT: [f32; 4] = [525.0, 525.0, 319.5, 239.5];

fn read_lines(path: &Path) -> Result<Vec<(usize, Vec<String>)>, ImportError> {
    let text = std::fs::read_to_string(path).map_err(|e| ImportError::io(path, e))?;
    Ok(text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
        .map(|(n, l)| (n + 1, l.split_whitespace().map(str::to_string).collect()))
        .collect())
}

fn stamp(path: &Path, line: usize, s: &str) -> Result<f64, ImportError> {
    s.parse::<f64>()
        .ok()
        .filter(|t| t.is_finite())
        .ok_or_else(|| {
            ImportError::field(
                path,
                format!("line {line}"),
                format!("timestamp {s:?}: expected a number"),
            )
        })
}

fn file_list(path: &Path) -> Result<Vec<(f64, String)>, ImportError> {
    let mut out = Vec::new();
    for (line, cols) in read_lines(path)? {
        if cols.len() < 2 {
            return Err(ImportError::field(
                path,
                format!("line {line}"),
                "expected \"timestamp filename\"",
            ));
        }
        out.push((stamp(path, line, &cols[0])?, cols[1].clone()));
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(out)
}

fn ground_truth(path: &Path) -> Result<Vec<(f64, Vec3, Quat)>, ImportError> {
    let mut out = Vec::new();
    for (line, cols) in read_lines(path)? {
        let v: Vec<f32> = cols.iter().skip(1).filter_map(|c| c.parse().ok()).collect();
        let row = PoseRow {
            path,
            field: format!("line {line}"),
            layout: "\"timestamp tx ty tz qx qy qz qw\"",
        };
        let values = (cols.len() == 8 && v.len() == 7)
            .then(|| ([v[3], v[4], v[5], v[6]], [v[0], v[1], v[2]]));
        let (q, t) = quaternion_pose(&row, values)?;
        out.push((stamp(path, line, &cols[0])?, t, q));
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(out)
}

fn pose_at(gt: &[(f64, Vec3, Quat)], t: f64) -> Option<Affine3A> {
    let k = gt.partition_point(|s| s.0 < t);
    let exact = |s: &(f64, Vec3, Quat)| (s.0 - t).abs() < 1e-6;
    if let Some(s) = gt.get(k).filter(|s| exact(s)) {
        return Some(Affine3A::from_rotation_translation(s.2, s.1));
    }
    let (a, b) = (gt.get(k.checked_sub(1)?)?, gt.get(k)?);
    if b.0 - a.0 > MAX_POSE_GAP_S {
        return None;
    }
    let s = ((t - a.0) / (b.0 - a.0)) as f32;
    Some(Affine3A::from_rotation_translation(
        a.2.slerp(b.2, s).normalize(),
        a.1.lerp(b.1, s),
    ))
}

fn nearest(list: &[(f64, String)], t: f64) -> Option<&(f64, String)> {
    let k = list.partition_point(|s| s.0 < t);
    [k.checked_sub(1), Some(k)]
        .into_iter()
        .flatten()
        .filter_map(|i| list.get(i))
        .filter(|s| (s.0 - t).abs() <= MAX_RGB_DT_S)
        .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
}

struct TumSource {
    scan: PosedScan,
    /// `(rgb, depth)` file names relative to the input folder.
    frames: Vec<(String, String)>,
}

fn pinhole(input: &Path, options: &ImportOptions) -> Result<[f32; 4], ImportError> {
    if let Some(p) = options.pinhole {
        return Ok(p);
    }
    let name = std::fs::canonicalize(input)
        .unwrap_or_else(|_| input.to_path_buf())
        .display()
        .to_string();
    if let Some((_, p)) = FREIBURG.iter().find(|(n, _)| name.contains(n)) {
        return Ok(*p);
    }
    let cam = input.join("camera.json");
    if cam.is_file() {
        let text = std::fs::read_to_string(&cam).map_err(|e| ImportError::io(&cam, e))?;
        let v: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| ImportError::field(&cam, "camera", e.to_string()))?;
        let mut out = [0.0f32; 4];
        for (o, key) in out.iter_mut().zip(["fx", "fy", "cx", "cy"]) {
            *o = v
                .get(key)
                .and_then(serde_json::Value::as_f64)
                .ok_or_else(|| ImportError::field(&cam, key, "expected a number"))?
                as f32;
        }
        return Ok(out);
    }
    Ok(ROS_DEFAULT)
}

impl TumSource {
    fn open(input: &Path, options: &ImportOptions) -> Result<Self, ImportError> {
        let depth = file_list(&input.join("depth.txt"))?;
        let rgb = file_list(&input.join("rgb.txt"))?;
        let gt = ground_truth(&input.join("groundtruth.txt"))?;
        let mut frames = Vec::new();
        let mut poses = Vec::new();
        for (t, dfile) in &depth {
            let (Some((_, rfile)), Some(pose)) = (nearest(&rgb, *t), pose_at(&gt, *t)) else {
                continue;
            };
            frames.push((rfile.clone(), dfile.clone()));
            poses.push(pose);
        }
        let Some((_, first)) = frames.first() else {
            return Err(ImportError::Empty {
                path: input.to_path_buf(),
                message: format!(
                    "none of {} depth images has a colour image within {MAX_RGB_DT_S} s and a \
                     ground-truth pose",
                    depth.len()
                ),
            });
        };
        let (w, h, _) = read_depth_png(&input.join(first), TUM_DEPTH_UNITS_PER_M, None)?;
        let [fx, fy, cx, cy] = pinhole(input, options)?;
        let intrinsics = Intrinsics::new(fx, fy, cx + 0.5, cy + 0.5, w, h)?;
        Ok(Self {
            scan: PosedScan {
                format: "tum",
                input: input.to_path_buf(),
                intrinsics,
                poses,
            },
            frames,
        })
    }
}

impl ScanSource for TumSource {
    fn scan(&self) -> &PosedScan {
        &self.scan
    }
    fn frame_name(&self, i: usize) -> String {
        file_stem_name(Path::new(&self.frames[i].0))
    }
    fn load(&self, i: usize) -> Result<Frame, ImportError> {
        let (w, h) = (self.scan.intrinsics.width, self.scan.intrinsics.height);
        let (rgb, depth) = &self.frames[i];
        let input = &self.scan.input;
        let (_, _, depth_m) =
            read_depth_png(&input.join(depth), TUM_DEPTH_UNITS_PER_M, Some((w, h)))?;
        let rgb = read_rgb(&input.join(rgb), w, h)?;
        Ok(frame_from(rgb, depth_m, w, h))
    }
}

/// Imports a TUM RGB-D sequence folder into a dataset at `out` (see the module docs).
///
/// # Errors
/// [`ImportError`] naming the list file and line, or the image, that is missing or malformed.
pub fn import_tum(
    input: &Path,
    out: &Path,
    options: &ImportOptions,
) -> Result<ImportSummary, ImportError> {
    let src = TumSource::open(input, options)?;
    import_scan(&src, CameraConvention::OpenCv, WorldUp::Auto, options, out)
}

/// Writes a dataset as a TUM RGB-D folder at `out` (atomically): the reported poses (OpenCV
/// camera, the dataset's Z-up world), 30 frames per second from timestamp 1000, depth at 5000
/// units per metre, and `camera.json` with the intrinsics.
///
/// # Errors
/// An existing `out`, a frame that cannot be read, or I/O errors naming the file.
pub fn export_tum(dataset: &DatasetReader, out: &Path) -> Result<(), ImportError> {
    let tmp = stage_dir(out)?;
    let root = tmp.path();
    for sub in ["rgb", "depth"] {
        std::fs::create_dir(root.join(sub)).map_err(|e| ImportError::io(root.join(sub), e))?;
    }
    let (mut rgb_txt, mut depth_txt, mut gt_txt) = (
        String::from("# color images\n# timestamp filename\n"),
        String::from("# depth maps\n# timestamp filename\n"),
        String::from("# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n"),
    );
    for i in 0..dataset.len() {
        let f = dataset.frame(i)?;
        let t = format!("{:.6}", 1000.0 + i as f64 / 30.0);
        let (rgb, depth) = (format!("rgb/{t}.png"), format!("depth/{t}.png"));
        save_rgb(&root.join(&rgb), &f.frame)?;
        save_depth_png(&root.join(&depth), &f.frame, TUM_DEPTH_UNITS_PER_M)?;
        let pose = CameraConvention::OpenCv.from_usanet_pose(f.world_from_camera);
        let q = Quat::from_mat3a(&pose.matrix3).normalize();
        let p = pose.translation;
        rgb_txt.push_str(&format!("{t} {rgb}\n"));
        depth_txt.push_str(&format!("{t} {depth}\n"));
        gt_txt.push_str(&format!(
            "{t} {} {} {} {} {} {} {}\n",
            p.x, p.y, p.z, q.x, q.y, q.z, q.w
        ));
    }
    let i0 = dataset.manifest.intrinsics;
    write_text(&root.join("rgb.txt"), &rgb_txt)?;
    write_text(&root.join("depth.txt"), &depth_txt)?;
    write_text(&root.join("groundtruth.txt"), &gt_txt)?;
    write_text(
        &root.join("camera.json"),
        &serde_json::json!({"fx": i0.fx, "fy": i0.fy, "cx": i0.cx - 0.5, "cy": i0.cy - 0.5})
            .to_string(),
    )?;
    publish_dir(tmp)
}
