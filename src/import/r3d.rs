//! Record3D `.r3d` scans (iPhone / iPad LiDAR): reader and writer.
//!
//! An `.r3d` file is a ZIP archive:
//!
//! ```text
//! metadata          JSON: w, h (RGB size), dw, dh (depth size), K (3x3 intrinsics of the RGB
//!                   image, stored column-major: [fx, 0, 0, 0, fy, 0, cx, cy, 1]), poses
//!                   ([qx, qy, qz, qw, px, py, pz] per frame, camera-to-world), initPose, fps
//! rgbd/N.jpg        RGB of frame N, w x h
//! rgbd/N.depth      LZFSE-compressed little-endian float32 depth, dw x dh, metres; NaN = none
//! rgbd/N.conf       LZFSE-compressed uint8 confidence, dw x dh (0 low, 1 medium, 2 high)
//! ```
//!
//! Conventions: ARKit's, a Y-up gravity-aligned world and a camera with x right, y up, looking
//! down -z ([`CameraConvention::OpenGl`], [`WorldUp::Y`]). Depth is along the optical axis. The
//! frames are imported at the depth resolution: RGB is resampled to `dw x dh`, `K` scaled by
//! `dw / w`, `dh / h`. A row-major `K` (cx, cy in the last column) is recognised as well.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use serde_json::Value;

use crate::math::{Affine3A, Mat3, Quat};
use crate::sensor::{DatasetReader, Frame, Intrinsics};

use super::convention::{CameraConvention, WorldUp};
use super::error::ImportError;
use super::posed::{PoseRow, PosedScan, quaternion_pose};
use super::scan::{ImportOptions, ImportSummary, ScanSource, frame_from, import_scan, rgb_at};

struct R3dSource {
    scan: PosedScan,
    archive: Mutex<zip::ZipArchive<std::fs::File>>,
    rgb_size: (u32, u32),
    min_confidence: u8,
}

fn entry_path(input: &Path, name: &str) -> PathBuf {
    input.join(name)
}

fn read_entry(
    archive: &mut zip::ZipArchive<std::fs::File>,
    input: &Path,
    name: &str,
) -> Result<Option<Vec<u8>>, ImportError> {
    let mut file = match archive.by_name(name) {
        Ok(f) => f,
        Err(zip::result::ZipError::FileNotFound) => return Ok(None),
        Err(e) => {
            return Err(ImportError::field(
                entry_path(input, name),
                "zip entry",
                e.to_string(),
            ));
        }
    };
    let mut bytes = Vec::new();
    file.read_to_end(&mut bytes)
        .map_err(|e| ImportError::io(entry_path(input, name), e))?;
    Ok(Some(bytes))
}

fn number(meta: &Value, path: &Path, field: &str) -> Result<f64, ImportError> {
    meta.get(field)
        .and_then(Value::as_f64)
        .filter(|v| v.is_finite())
        .ok_or_else(|| ImportError::field(path, format!("metadata.{field}"), "expected a number"))
}

fn size(meta: &Value, path: &Path, field: &str) -> Result<u32, ImportError> {
    let v = number(meta, path, field)?;
    if !((1.0..=16384.0).contains(&v) && v.fract() == 0.0) {
        return Err(ImportError::field(
            path,
            format!("metadata.{field}"),
            format!("{v}: expected an image size in 1..=16384 pixels"),
        ));
    }
    Ok(v as u32)
}

/// Decompresses an LZFSE entry that must hold exactly `expected` bytes. The output is cut off
/// one byte past `expected`, so a small stream that expands to gigabytes (a corrupt or hostile
/// file) is an error, not an out-of-memory abort.
fn lzfse(bytes: &[u8], path: &Path, field: &str, expected: usize) -> Result<Vec<u8>, ImportError> {
    use std::io::Read;
    let mut out = Vec::with_capacity(expected.min(1 << 26));
    let mut decoder = lzfse_rust::LzfseRingDecoder::default();
    decoder
        .reader_bytes(bytes)
        .take(expected as u64 + 1)
        .read_to_end(&mut out)
        .map_err(|e| ImportError::field(path, field, format!("LZFSE stream: {e}")))?;
    if out.len() != expected {
        let found = if out.len() > expected {
            "more".to_string()
        } else {
            out.len().to_string()
        };
        return Err(ImportError::field(
            path,
            field,
            format!("{found} bytes decompressed, expected {expected}"),
        ));
    }
    Ok(out)
}

impl R3dSource {
    fn open(input: &Path, options: &ImportOptions) -> Result<Self, ImportError> {
        let file = std::fs::File::open(input).map_err(|e| ImportError::io(input, e))?;
        let mut archive = zip::ZipArchive::new(file)
            .map_err(|e| ImportError::field(input, "zip archive", e.to_string()))?;
        let bytes = match read_entry(&mut archive, input, "metadata")? {
            Some(b) => b,
            None => read_entry(&mut archive, input, "metadata.json")?.ok_or_else(|| {
                ImportError::field(input, "metadata", "the archive has no `metadata` entry")
            })?,
        };
        let mpath = entry_path(input, "metadata");
        let meta: Value = serde_json::from_slice(&bytes)
            .map_err(|e| ImportError::field(&mpath, "metadata", e.to_string()))?;
        let (w, h) = (size(&meta, &mpath, "w")?, size(&meta, &mpath, "h")?);
        let dw = if meta.get("dw").is_some() {
            size(&meta, &mpath, "dw")?
        } else {
            w
        };
        let dh = if meta.get("dh").is_some() {
            size(&meta, &mpath, "dh")?
        } else {
            h
        };
        let k: Vec<f64> = meta
            .get("K")
            .and_then(Value::as_array)
            .map(|a| a.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default();
        if k.len() != 9 || k.iter().any(|v| !v.is_finite()) {
            return Err(ImportError::field(
                &mpath,
                "metadata.K",
                "expected 9 finite numbers (a 3x3 matrix)",
            ));
        }
        // Column-major (Record3D): cx, cy at 6, 7; row-major: at 2, 5.
        let (fx, fy, cx, cy) = if k[2] == 0.0 && k[5] == 0.0 {
            (k[0], k[4], k[6], k[7])
        } else if k[6] == 0.0 && k[7] == 0.0 {
            (k[0], k[4], k[2], k[5])
        } else {
            return Err(ImportError::field(
                &mpath,
                "metadata.K",
                "neither a column-major nor a row-major pinhole matrix",
            ));
        };
        let (sx, sy) = (f64::from(dw) / f64::from(w), f64::from(dh) / f64::from(h));
        let intrinsics = Intrinsics::new(
            (fx * sx) as f32,
            (fy * sy) as f32,
            ((cx + 0.5) * sx) as f32,
            ((cy + 0.5) * sy) as f32,
            dw,
            dh,
        )
        .map_err(|e| ImportError::field(&mpath, "metadata.K", e.to_string()))?;
        let list = meta
            .get("poses")
            .and_then(Value::as_array)
            .ok_or_else(|| ImportError::field(&mpath, "metadata.poses", "expected a list"))?;
        let mut poses = Vec::with_capacity(list.len());
        for (n, p) in list.iter().enumerate() {
            let v: Vec<f32> = p
                .as_array()
                .map(|a| {
                    a.iter()
                        .filter_map(Value::as_f64)
                        .map(|x| x as f32)
                        .collect()
                })
                .unwrap_or_default();
            let row = PoseRow {
                path: &mpath,
                field: format!("metadata.poses[{n}]"),
                layout: "[qx, qy, qz, qw, px, py, pz]",
            };
            let values = (v.len() == 7).then(|| ([v[0], v[1], v[2], v[3]], [v[4], v[5], v[6]]));
            let (q, t) = quaternion_pose(&row, values)?;
            poses.push(Affine3A::from_rotation_translation(q, t));
        }
        Ok(Self {
            scan: PosedScan {
                format: "r3d",
                input: input.to_path_buf(),
                intrinsics,
                poses,
            },
            archive: Mutex::new(archive),
            rgb_size: (w, h),
            min_confidence: options.min_confidence,
        })
    }
}

impl ScanSource for R3dSource {
    fn scan(&self) -> &PosedScan {
        &self.scan
    }
    fn frame_name(&self, i: usize) -> String {
        i.to_string()
    }
    fn load(&self, i: usize) -> Result<Frame, ImportError> {
        let (dw, dh) = (self.scan.intrinsics.width, self.scan.intrinsics.height);
        let n = dw as usize * dh as usize;
        let input = &self.scan.input;
        let mut archive = self
            .archive
            .lock()
            .map_err(|_| ImportError::field(input, "zip archive", "reader poisoned"))?;
        let name = |ext: &str| format!("rgbd/{i}.{ext}");
        let missing = |ext: &str| {
            ImportError::field(
                entry_path(input, &name(ext)),
                "zip entry",
                format!("frame {i} has a pose but no {ext} file"),
            )
        };
        let jpg = read_entry(&mut archive, input, &name("jpg"))?.ok_or_else(|| missing("jpg"))?;
        let depth =
            read_entry(&mut archive, input, &name("depth"))?.ok_or_else(|| missing("depth"))?;
        let conf = read_entry(&mut archive, input, &name("conf"))?;
        drop(archive);
        let jpath = entry_path(input, &name("jpg"));
        let rgb = image::load_from_memory(&jpg)
            .map_err(|e| ImportError::field(&jpath, "rgb", e.to_string()))?
            .to_rgb8();
        if (rgb.width(), rgb.height()) != self.rgb_size {
            return Err(ImportError::field(
                &jpath,
                "rgb",
                format!(
                    "{}x{} image, metadata says {}x{}",
                    rgb.width(),
                    rgb.height(),
                    self.rgb_size.0,
                    self.rgb_size.1
                ),
            ));
        }
        let dpath = entry_path(input, &name("depth"));
        let raw = lzfse(&depth, &dpath, "depth", n * 4)?;
        let mut depth_m: Vec<f32> = raw
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .map(|d| if d.is_finite() && d > 0.0 { d } else { 0.0 })
            .collect();
        if let Some(conf) = conf {
            let cpath = entry_path(input, &name("conf"));
            let c = lzfse(&conf, &cpath, "conf", n)?;
            for (d, &c) in depth_m.iter_mut().zip(&c) {
                if c < self.min_confidence {
                    *d = 0.0;
                }
            }
        }
        Ok(frame_from(rgb_at(rgb, dw, dh), depth_m, dw, dh))
    }
}

/// Imports a Record3D `.r3d` file into a dataset at `out` (see the module docs for the
/// format and conventions).
///
/// # Errors
/// [`ImportError`] naming the archive entry and field that is missing or malformed, or the
/// output that could not be written.
pub fn import_r3d(
    input: &Path,
    out: &Path,
    options: &ImportOptions,
) -> Result<ImportSummary, ImportError> {
    let src = R3dSource::open(input, options)?;
    import_scan(&src, CameraConvention::OpenGl, WorldUp::Y, options, out)
}

/// Writes a dataset as a Record3D `.r3d` file at `out` (atomically): the reported poses in
/// ARKit's conventions, depth as LZFSE float32 (invalid = NaN, confidence 2 where valid and 0
/// elsewhere), RGB as JPEG, all at the dataset's resolution.
///
/// # Errors
/// A frame that cannot be read, or I/O errors naming the file.
pub fn export_r3d(dataset: &DatasetReader, out: &Path) -> Result<(), ImportError> {
    let i0 = dataset.manifest.intrinsics;
    let y_up_from_z_up = Mat3::from_mat4(crate::math::z_up_from_y_up()).transpose();
    let mut poses = Vec::with_capacity(dataset.len());
    crate::store::write_file_with(out, |file| {
        let mut zip = zip::ZipWriter::new(file);
        let stored = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Stored);
        let zerr = |e: zip::result::ZipError| ImportError::field(out, "zip archive", e.to_string());
        let werr = |e: std::io::Error| ImportError::io(out, e);
        for i in 0..dataset.len() {
            let f = dataset.frame(i)?;
            let pose = CameraConvention::OpenGl
                .from_usanet_pose(Affine3A::from_mat3(y_up_from_z_up) * f.world_from_camera);
            let q = Quat::from_mat3a(&pose.matrix3).normalize();
            let t = pose.translation;
            poses.push(vec![q.x, q.y, q.z, q.w, t.x, t.y, t.z]);
            let (w, h) = (f.frame.width, f.frame.height);
            let rgb: Vec<u8> = f.frame.rgb.iter().flatten().copied().collect();
            let img = image::RgbImage::from_raw(w, h, rgb)
                .ok_or_else(|| ImportError::field(out, format!("frame {i}"), "RGB buffer size"))?;
            let mut jpg = Vec::new();
            image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpg, 95)
                .encode_image(&img)
                .map_err(|e| ImportError::field(out, format!("rgbd/{i}.jpg"), e.to_string()))?;
            zip.start_file(format!("rgbd/{i}.jpg"), stored)
                .map_err(zerr)?;
            zip.write_all(&jpg).map_err(werr)?;
            let depth: Vec<u8> = f
                .frame
                .depth_m
                .iter()
                .flat_map(|&d| if d > 0.0 { d } else { f32::NAN }.to_le_bytes())
                .collect();
            let conf: Vec<u8> = f
                .frame
                .depth_m
                .iter()
                .map(|&d| if d > 0.0 { 2 } else { 0 })
                .collect();
            for (ext, raw) in [("depth", depth), ("conf", conf)] {
                let mut packed = Vec::new();
                lzfse_rust::encode_bytes(&raw, &mut packed).map_err(werr)?;
                zip.start_file(format!("rgbd/{i}.{ext}"), stored)
                    .map_err(zerr)?;
                zip.write_all(&packed).map_err(werr)?;
            }
        }
        // Pixel centres at +0.5 in usanet, at 0 in ARKit's K.
        let meta = serde_json::json!({
            "w": i0.width, "h": i0.height, "dw": i0.width, "dh": i0.height,
            "K": [i0.fx, 0.0, 0.0, 0.0, i0.fy, 0.0, i0.cx - 0.5, i0.cy - 0.5, 1.0],
            "poses": poses,
            "initPose": poses.first().cloned().unwrap_or_default(),
            "fps": 30,
            "cameraType": 1,
        });
        zip.start_file("metadata", zip::write::SimpleFileOptions::default())
            .map_err(zerr)?;
        zip.write_all(meta.to_string().as_bytes()).map_err(werr)?;
        zip.finish().map_err(zerr)?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn packed(raw: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        lzfse_rust::encode_bytes(raw, &mut out).unwrap();
        out
    }

    #[test]
    fn lzfse_entries_must_hold_exactly_the_expected_bytes() {
        let p = Path::new("scan.r3d/rgbd/0.depth");
        let raw: Vec<u8> = (0..4000u32).flat_map(|i| (i % 7).to_le_bytes()).collect();
        assert_eq!(lzfse(&packed(&raw), p, "depth", raw.len()).unwrap(), raw);
        // A bomb: 64 MB of zeros in a few kB, where 16 bytes are expected.
        let bomb = packed(&vec![0u8; 64 << 20]);
        assert!(bomb.len() < 1 << 20, "{}", bomb.len());
        let e = lzfse(&bomb, p, "depth", 16).unwrap_err().to_string();
        assert!(
            e.contains("more bytes decompressed, expected 16") && e.contains("0.depth"),
            "{e}"
        );
        let e = lzfse(&packed(&raw), p, "depth", raw.len() + 4)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&format!("{} bytes decompressed", raw.len())),
            "{e}"
        );
        let e = lzfse(&packed(&raw)[..20], p, "depth", raw.len())
            .unwrap_err()
            .to_string();
        assert!(e.contains("depth"), "{e}");
    }
}
