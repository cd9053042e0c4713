//! The USA-Net map: an MLP field trained from posed RGB-D frames to predict a signed distance
//! and a text-aligned embedding at every point.
//!
//! Entry points:
//! - [`MapConfig`]: every training knob (encoding, network, losses, sampling, optimizer, bias
//!   correction), serde with documented defaults.
//! - [`TrainingData`] + [`InMemoryData`]: posed frames to train from ([`InMemoryData::capture`]
//!   renders a scan of a scene with a noise preset).
//! - [`HashGrid`]: the multiresolution hash encoding ([`EncodingConfig::HashGrid`]).
//! - [`KdTree`]: exact nearest neighbours for the SDF and semantic targets.
//! - [`sample_batch`] / [`Batch`]: ray samples and their targets; [`map_loss`]: the loss.
//! - [`Trainer`]: burn autodiff training with checkpoints and resume.
//! - [`MapRecipe`]: the one way from a scene to a stored map (scan, dataset, training, each
//!   kept in an [`ArtefactStore`](crate::store::ArtefactStore) under a content key).
//! - [`TrainedMap`]: batched `sdf` / `embedding` / `similarity` queries; a
//!   [`SceneField`](crate::plan::SceneField).
//! - [`evaluate_on_frames`]: without a
//!   mesh, the depth the map predicts for held-out frames of a real scan.
//! - [`ObservedSpace`]: free space carved along the scan's rays, obstacle points and the floor
//!   height, saved beside the map so planners need no mesh.

mod adam;
mod bias;
mod checkpoint;
mod config;
mod data;
mod dense_training;
mod encoding;
mod error;
mod frame_eval;
mod grid_training;
mod hash_grid;
mod kdtree;
mod loss;
mod model;
mod observed;
mod recipe;
mod sdf_eval;
mod semantic_targets;
mod targets;
mod train_run;
mod trained;
mod trainer;
mod vocabulary;

pub use self::bias::BiasTable;
pub use self::checkpoint::{
    CHECKPOINT_META, CHECKPOINT_MOMENTS, CHECKPOINT_OPTIM, CHECKPOINT_WEIGHTS, CheckpointMeta,
    StoredObject,
};
pub use self::config::{
    BiasCorrection, ContrastiveNegatives, EncodingConfig, MapConfig, SdfTargetSource,
    SemanticTarget,
};
pub use self::data::{
    InMemoryData, ObjectInfo, PreparedFrame, TrainingData, noise_estimated_from_import,
};
pub use self::encoding::{encode_positional, encode_positional_tensor};
pub use self::error::MapError;
pub use self::frame_eval::{FrameEval, FrameEvalConfig, evaluate_on_frames};
pub use self::hash_grid::{HashGrid, HashGridShape};
pub use self::kdtree::KdTree;
pub use self::loss::{LossParts, contrastive_mask, map_loss, one_hot, sdf_softmax_weights};
pub use self::model::FieldNet;
pub use self::observed::{OBSERVED_FILE, ObservedSpace, ObservedSpaceConfig};
pub use self::recipe::{BuiltMap, MapRecipe, Scan, ScanSubject};
pub use self::sdf_eval::SdfEvaluator;
pub use self::semantic_targets::target_embeddings;
pub use self::targets::{Batch, sample_batch};
pub use self::train_run::{HELD_OUT_FILE, TrainRunOptions, TrainRunReport, TrainingSource};
pub use self::trained::{QueryDecoding, TrainedMap};
pub use self::trainer::{MapDevice, StepStats, StepTimings, Trainer};
pub use self::vocabulary::Vocabulary;
pub use crate::language::AffordanceLexicon;
