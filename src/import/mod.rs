//! Real scans into usanet datasets: Record3D `.r3d`, TUM RGB-D and iSDF / Replica sequences.
//!
//! Each importer reads its format's frames and poses, converts them to usanet's conventions
//! (camera x forward, y left, z up; world Z-up; depth along the optical axis), checks the
//! conventions by reprojecting the depth of consecutive frames into each other
//! ([`ConventionCheck`]) and streams the frames into a dataset folder (atomic, like `usanet
//! capture`) with the reported poses only: no true pose, no noise model. Semantics come from
//! user masks and a label table, from the user's own feature vectors (per instance beside the
//! label table, or per pixel: `.npy` files, read by [`read_npy`]), or there are none
//! ([`Semantics`]).
//!
//! # Your own features as semantic targets
//!
//! Feature vectors computed with the user's own image model (e.g. CLIP in Python) replace the
//! labels' text embeddings as the map's semantic targets. Files are float32 `.npy`
//! (`np.save(path, x.astype(np.float32))`, C order; [`read_npy`]):
//!
//! ```text
//! masks/000000.png ...     instance ids per frame (Semantics::Masks)
//! labels.json              {"1": "fridge", ...}
//! features.npy             [N, D]: row i - 1 = the target embedding of instance id i
//!
//! feats/000000.npy ...     [H', W', D] per frame, any resolution (Semantics::PixelFeatures);
//!                          named like the masks; a zero vector = no object
//! ```
//!
//! Per-pixel vectors are quantised to feature classes (the distinct vectors, or a seeded
//! cosine k-means codebook), each an object `feature class c` with its vector. `D` must be
//! the map's text-embedding dimension ([`ImportOptions::feature_dim`] checks it at import,
//! the trainer always). The vectors are stored in the manifest (`objects[].feature`).
//!
//! The writers ([`export_r3d`], [`export_tum`], [`export_isdf`]) turn a dataset into each
//! format, which the round-trip tests use on simulated captures.
//!
//! Entry points: [`import_r3d`], [`import_tum`], [`import_isdf`], [`ImportOptions`].

mod convention;
mod error;
mod features;
mod isdf;
mod npy;
mod posed;
mod r3d;
mod scan;
mod tum;

pub use self::convention::{
    CameraConvention, ConventionCheck, WorldUp, estimate_up, reprojection_errors, summarise,
};
pub use self::error::ImportError;
pub use self::isdf::{export_isdf, import_isdf};
pub use self::npy::{NpyArray, npy_bytes, parse_npy, read_npy, write_npy};
pub use self::r3d::{export_r3d, import_r3d};
pub use self::scan::{ImportOptions, ImportSummary, Semantics, read_labels};
pub use self::tum::{TUM_DEPTH_UNITS_PER_M, export_tum, import_tum};
