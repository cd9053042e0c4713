//! all-mpnet-base-v2: the MPNet encoder in burn ([`MpnetModel`], built from
//! [`MpnetArchitecture`]) and the sentence encoder around it ([`Mpnet`], [`MpnetConfig`]).
//!
//! MPNet's layers are BERT's (post-LayerNorm attention and GELU feed-forward, reused from
//! [`crate::embed::bert`]); what differs is the input (no token types; positions counted from
//! `padding_idx + 1`) and a relative-position bias added to every layer's attention scores
//! (T5-style log buckets, one table shared by all layers).

mod architecture;
mod encoder;
mod model;

pub use self::architecture::MpnetArchitecture;
pub use self::encoder::{MPNET_MODEL_NAME, Mpnet, MpnetConfig};
pub use self::model::{MpnetEmbeddings, MpnetModel, relative_position_bucket};
