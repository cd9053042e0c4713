//! Camera and world conventions of the scan formats, the conversion into usanet's (camera x
//! forward, y left, z up; world Z-up), and the check that a convention fits the data.

use serde::{Deserialize, Serialize};

use crate::math::{Affine3A, Mat3, Quat, Vec3};
use crate::sensor::{Frame, Intrinsics};

/// The camera frame a format's poses are given in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraConvention {
    /// x right, y down, z forward (OpenCV; TUM RGB-D, iSDF / Replica `traj.txt`).
    OpenCv,
    /// x right, y up, z backward, looking down -z (OpenGL, ARKit; Record3D).
    OpenGl,
}

impl CameraConvention {
    /// The rotation taking usanet camera coordinates (x forward, y left, z up) to this
    /// convention's: `world_from_camera_usanet = world_from_camera_this * this_from_usanet`.
    pub fn from_usanet(self) -> Mat3 {
        match self {
            // forward -> +z, left -> -x, up -> -y.
            Self::OpenCv => Mat3::from_cols(Vec3::Z, Vec3::NEG_X, Vec3::NEG_Y),
            // forward -> -z, left -> -x, up -> +y.
            Self::OpenGl => Mat3::from_cols(Vec3::NEG_Z, Vec3::NEG_X, Vec3::Y),
        }
    }

    /// A camera-to-world pose in this convention, as a usanet camera pose.
    pub fn to_usanet_pose(self, world_from_camera: Affine3A) -> Affine3A {
        world_from_camera * Affine3A::from_mat3(self.from_usanet())
    }

    /// A usanet camera pose in this convention (the inverse of [`Self::to_usanet_pose`]).
    pub fn from_usanet_pose(self, world_from_camera: Affine3A) -> Affine3A {
        world_from_camera * Affine3A::from_mat3(self.from_usanet().transpose())
    }

    /// In words, for the manifest.
    pub fn describe(self) -> &'static str {
        match self {
            Self::OpenCv => "camera x right, y down, z forward (OpenCV)",
            Self::OpenGl => "camera x right, y up, looking down -z (OpenGL / ARKit)",
        }
    }
}

/// Which world axis points up in the input.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WorldUp {
    /// +Z is up already (usanet's own exports).
    Z,
    /// +Y is up (ARKit, glTF, Habitat): converted with [`crate::math::z_up_from_y_up`].
    Y,
    /// Estimated from the cameras: a hand-held or robot camera has no roll, so its image-right
    /// axis is horizontal; up is the direction perpendicular to every camera's right axis
    /// (the least eigenvector of their scatter), on the side of the cameras' image-up.
    Auto,
}

impl WorldUp {
    /// The rotation that takes the input world to usanet's Z-up world, for cameras with the
    /// usanet-convention poses `poses` (only [`WorldUp::Auto`] looks at them).
    pub fn levelling(self, poses: &[Affine3A]) -> Mat3 {
        match self {
            Self::Z => Mat3::IDENTITY,
            Self::Y => Mat3::from_mat4(crate::math::z_up_from_y_up()),
            Self::Auto => {
                let up = estimate_up(poses);
                Mat3::from_quat(Quat::from_rotation_arc(up, Vec3::Z))
            }
        }
    }

    /// In words, for the manifest.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Z => "world Z up",
            Self::Y => "world Y up (rotated +90 degrees about X to Z up)",
            Self::Auto => "world up estimated from the cameras' horizontal image axes",
        }
    }
}

/// The world's up direction estimated from usanet-convention camera poses (see
/// [`WorldUp::Auto`]); +Z when there are no poses.
pub fn estimate_up(poses: &[Affine3A]) -> Vec3 {
    if poses.is_empty() {
        return Vec3::Z;
    }
    let mut scatter = nalgebra::Matrix3::<f64>::zeros();
    let mut image_up = Vec3::ZERO;
    for p in poses {
        // usanet camera: y is image-left, z is image-up.
        let right = -Vec3::from(p.matrix3.y_axis);
        let r = nalgebra::Vector3::new(f64::from(right.x), f64::from(right.y), f64::from(right.z));
        scatter += r * r.transpose();
        image_up += Vec3::from(p.matrix3.z_axis);
    }
    let eig = scatter.symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let vec = |i: usize| {
        let c = eig.eigenvectors.column(i);
        Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32)
    };
    let (l0, l1) = (eig.eigenvalues[order[0]], eig.eigenvalues[order[1]]);
    let up = if l1 > 4.0 * l0.max(1e-12) && l1 > 1e-3 * poses.len() as f64 {
        vec(order[0])
    } else {
        // The right axes all point one way (one heading): up is the cameras' image-up made
        // perpendicular to it.
        let right = vec(order[2]);
        image_up - right * image_up.dot(right)
    };
    let up = up.normalize_or_zero();
    if up == Vec3::ZERO {
        return Vec3::Z;
    }
    if up.dot(image_up) < 0.0 { -up } else { up }
}

/// How well consecutive frames agree when reprojected into each other with their poses: the
/// check of an importer's pose convention. A wrong camera convention, world flip or transposed
/// intrinsics makes the depth of frame `i`, moved into frame `j`, disagree with `j`'s own.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConventionCheck {
    /// Frame pairs compared (that overlap).
    pub pairs: usize,
    /// Points compared (those landing inside the other frame on a valid depth).
    pub points: usize,
    /// Median absolute depth difference, metres.
    pub median_error_m: f32,
    /// Share of points agreeing within 5 cm + 5 % of the depth.
    pub agreement: f32,
    /// The point scatter this implies: the median difference of the agreeing points divided
    /// by 0.954 (the median of `|x - y|` for independent `x, y ~ N(0, sigma^2)` is
    /// `0.954 sigma`), metres; depth noise and relative pose error together, with occlusions
    /// and mismatches left out.
    pub scatter_m: f32,
}

impl ConventionCheck {
    /// Agreement at or above which the convention is taken to fit.
    pub const GOOD_AGREEMENT: f32 = 0.5;

    /// Whether the convention fits ([`Self::GOOD_AGREEMENT`]; vacuously true without pairs).
    pub fn fits(&self) -> bool {
        self.pairs == 0 || self.agreement >= Self::GOOD_AGREEMENT
    }
}

/// Reprojects frame `a` (pose `pose_a`) into frame `b` and collects absolute depth differences
/// of about 64 x 48 pixels of `a` spread over the image (every pixel of a smaller one) that
/// land on a valid depth in `b`, each with the depth measured in `b`.
pub fn reprojection_errors(
    a: &Frame,
    pose_a: &Affine3A,
    b: &Frame,
    pose_b: &Affine3A,
    intrinsics: &Intrinsics,
) -> Vec<(f32, f32)> {
    let b_from_a = pose_b.inverse() * *pose_a;
    let mut out = Vec::new();
    let stride = (a.width / 64).min(a.height / 48).max(1) as usize;
    for v in (0..a.height).step_by(stride) {
        for u in (0..a.width).step_by(stride) {
            let d = a.depth_m[a.index(u, v)];
            if d <= 0.0 {
                continue;
            }
            let p = b_from_a.transform_point3(intrinsics.unproject(u, v, d));
            let Some(uv) = intrinsics.project(p) else {
                continue;
            };
            if !(uv.x >= 0.0 && uv.y >= 0.0) {
                continue;
            }
            let (ub, vb) = (uv.x as u32, uv.y as u32);
            if ub >= b.width || vb >= b.height {
                continue;
            }
            let db = b.depth_m[b.index(ub, vb)];
            if db > 0.0 {
                out.push(((db - p.x).abs(), db));
            }
        }
    }
    out
}

/// Summarises the `(error, depth)` pairs of [`reprojection_errors`] over `pairs` frame pairs.
pub fn summarise(pairs: usize, errors: &[(f32, f32)]) -> ConventionCheck {
    let mut inliers: Vec<f32> = errors
        .iter()
        .filter(|(e, d)| *e <= 0.05 + 0.05 * *d)
        .map(|(e, _)| *e)
        .collect();
    inliers.sort_by(f32::total_cmp);
    let mut all: Vec<f32> = errors.iter().map(|(e, _)| *e).collect();
    all.sort_by(f32::total_cmp);
    ConventionCheck {
        pairs,
        points: all.len(),
        median_error_m: all.get(all.len() / 2).copied().unwrap_or(0.0),
        agreement: if all.is_empty() {
            0.0
        } else {
            inliers.len() as f32 / all.len() as f32
        },
        scatter_m: inliers.get(inliers.len() / 2).copied().unwrap_or(0.0) / 0.954,
    }
}
