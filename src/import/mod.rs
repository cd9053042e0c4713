//! Real scans into usanet datasets: Record3D `.r3d`, TUM RGB-D and iSDF / Replica sequences.
//!
//! Each importer reads its format's frames and poses, converts them to usanet's conventions
//! (camera x forward, y left, z up; world Z-up; depth along the optical axis), checks the
//! conventions by reprojecting the depth of consecutive frames into each other
//! ([`ConventionCheck`]) and streams the frames into a dataset folder (atomic, like `usanet
//! capture`) with the reported poses only: no true pose, no noise model. Semantics come from
//! user masks and a label table, or there are none ([`Semantics`]).
//!
//! The writers ([`export_r3d`], [`export_tum`], [`export_isdf`]) turn a dataset into each
//! format, which the round-trip tests use on simulated captures.
//!
//! Entry points: [`import_r3d`], [`import_tum`], [`import_isdf`], [`ImportOptions`].

mod convention;
mod error;
mod isdf;
mod r3d;
mod scan;
mod tum;

pub use self::convention::{
    CameraConvention, ConventionCheck, WorldUp, estimate_up, reprojection_errors, summarise,
};
pub use self::error::ImportError;
pub use self::isdf::{export_isdf, import_isdf};
pub use self::r3d::{export_r3d, import_r3d};
pub use self::scan::{ImportOptions, ImportSummary, Semantics, read_labels};
pub use self::tum::{TUM_DEPTH_UNITS_PER_M, export_tum, import_tum};
