//! Sensors: a BVH ray caster over all scene triangles, a pinhole RGB-D + semantic renderer, a
//! RealSense-like noise model and the SDF-bias model of noisy point clouds.
//!
//! Entry points: [`RayCaster`] (first hit of a ray), [`Camera`] + [`Renderer`] (RGB-D +
//! instance-id frames), [`NoiseConfig`] (depth and pose noise), [`SdfBias`] (expected distance
//! underestimate).

mod anchor_poses;
mod bias;
mod camera;
mod capture;
mod caster;
mod dataset;
mod error;
mod frame;
mod noise;
mod occupancy;
mod packet;
mod plot;
mod ray;
mod renderer;
mod surface;
mod trajectory;

pub use self::anchor_poses::AnchorPose;
pub use self::bias::{
    SdfBias, SurfaceCloudBias, erfc, expected_nearest_distance, log_spaced_counts,
    monte_carlo_nearest_distance, monte_carlo_plane_nearest_distance, plane_nearest_distance,
    surface_density_from_neighbours,
};
pub use self::camera::{Camera, D435_HFOV_DEG, D435_VFOV_DEG, Intrinsics, STRETCH_HEAD_HEIGHT_M};
pub use self::capture::{
    CaptureConfig, CaptureError, CloudPoint, capture, frame_points, fuse_point_cloud,
};
pub use self::caster::{BvhLayout, BvhQuality, RayCaster, RayCasterConfig};
pub use self::dataset::{
    CapturedFrame, DATASET_MANIFEST, DATASET_VERSION, DatasetError, DatasetReader, DatasetWriter,
    FrameRecord, ImportRecord, Manifest, ObjectEntry, write_dataset,
};
pub use self::error::SensorError;
pub use self::frame::Frame;
pub use self::noise::{DepthNoiseConfig, NoiseConfig, NoiseModel, PoseNoiseConfig};
pub use self::occupancy::{OccupancyConfig, OccupancyMapBuilder};
pub use self::plot::{LinePlot, Series};
pub use self::ray::{Ray, RayHit};
pub use self::renderer::{RenderConfig, Renderer};
pub use self::trajectory::{
    ScanConfig, ScanTrajectory, TrajectoryError, free_space_grid, scan_trajectory,
};
