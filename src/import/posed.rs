//! What the format readers share once a scan is open: [`PosedScan`] (the format, input,
//! intrinsics and poses every [`ScanSource`](super::scan::ScanSource) reports), the check of
//! one quaternion pose ([`quaternion_pose`]) and frame names from file names
//! ([`file_stem_name`]).

use std::path::{Path, PathBuf};

use crate::math::{Affine3A, Quat, Vec3};
use crate::sensor::Intrinsics;

use super::error::ImportError;

/// An opened scan: what it is and where its frames were taken.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PosedScan {
    /// The format name (`r3d`, `tum`, `isdf`).
    pub format: &'static str,
    /// The input file or folder.
    pub input: PathBuf,
    /// Intrinsics of the depth images (usanet convention: pixel centres at `+0.5`).
    pub intrinsics: Intrinsics,
    /// Camera-to-world poses in the format's camera convention and input world, one per
    /// frame.
    pub poses: Vec<Affine3A>,
}

/// Where a pose row stands, for its errors: the file, the field (`line 3`,
/// `metadata.poses[2]`) and the row's layout in words (`[qx, qy, qz, qw, px, py, pz]`).
pub(crate) struct PoseRow<'a> {
    /// The file the row is in.
    pub path: &'a Path,
    /// The row within it.
    pub field: String,
    /// What the row should hold.
    pub layout: &'static str,
}

/// The rotation and position of a camera pose given as a quaternion `[qx, qy, qz, qw]` and a
/// position `[x, y, z]` (`None`: the row did not have the numbers): the quaternion must be
/// finite and of unit length within 1e-2 (it is returned normalised), the position finite.
///
/// # Errors
/// [`ImportError::Field`] at `row`: "expected LAYOUT with a unit quaternion", or
/// "position is not finite".
pub(crate) fn quaternion_pose(
    row: &PoseRow<'_>,
    values: Option<([f32; 4], [f32; 3])>,
) -> Result<(Quat, Vec3), ImportError> {
    let unit = |q: &Quat| q.is_finite() && (q.length() - 1.0).abs() < 1e-2;
    let Some((q, t)) = values
        .map(|(q, t)| (Quat::from_array(q), Vec3::from_array(t)))
        .filter(|(q, _)| unit(q))
    else {
        return Err(ImportError::field(
            row.path,
            row.field.clone(),
            format!("expected {} with a unit quaternion", row.layout),
        ));
    };
    if !t.is_finite() {
        return Err(ImportError::field(
            row.path,
            row.field.clone(),
            "position is not finite",
        ));
    }
    Ok((q.normalize(), t))
}

/// The name of the frame read from `path`: its file name without the extension (`""` when it
/// has none).
pub(crate) fn file_stem_name(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row() -> PoseRow<'static> {
        PoseRow {
            path: Path::new("poses.txt"),
            field: "line 7".into(),
            layout: "\"tx ty tz qx qy qz qw\"",
        }
    }

    #[test]
    fn a_near_unit_quaternion_is_normalised_and_the_position_kept() {
        let (q, t) =
            quaternion_pose(&row(), Some(([0.0, 0.0, 0.0, 1.005], [1.0, 2.0, 3.0]))).unwrap();
        assert_eq!(q, Quat::IDENTITY);
        assert_eq!(t, Vec3::new(1.0, 2.0, 3.0));
        let s = std::f32::consts::FRAC_1_SQRT_2;
        let (q, _) = quaternion_pose(&row(), Some(([0.0, 0.0, s, s], [0.0; 3]))).unwrap();
        assert!((q.length() - 1.0).abs() < 1e-6 && (q.z - s).abs() < 1e-6);
    }

    #[test]
    fn bad_rows_name_the_file_the_row_and_what_is_wrong() {
        let message = |values| quaternion_pose(&row(), values).unwrap_err().to_string();
        for bad in [
            None,
            Some(([0.0, 0.0, 0.0, 0.9], [0.0; 3])),
            Some(([0.0, 0.0, 0.0, f32::NAN], [0.0; 3])),
            Some(([0.0; 4], [0.0; 3])),
        ] {
            let m = message(bad);
            assert!(m.contains("poses.txt") && m.contains("line 7"), "{m}");
            assert!(
                m.contains("expected \"tx ty tz qx qy qz qw\" with a unit quaternion"),
                "{m}"
            );
        }
        let m = message(Some(([0.0, 0.0, 0.0, 1.0], [0.0, f32::INFINITY, 0.0])));
        assert!(
            m.contains("line 7") && m.contains("position is not finite"),
            "{m}"
        );
    }

    #[test]
    fn frame_names_are_file_stems() {
        assert_eq!(
            file_stem_name(Path::new("rgb/1305031102.175304.png")),
            "1305031102.175304"
        );
        assert_eq!(
            file_stem_name(Path::new("results/frame000012.jpg")),
            "frame000012"
        );
        assert_eq!(file_stem_name(Path::new("")), "");
    }
}
