//! A BERT encoder written with burn modules (the architecture of all-MiniLM-L6-v2).
//!
//! Entry points: [`BertConfig::from_file`] reads `config.json`, [`BertConfig::init`] builds
//! the network, [`BertModel::load_safetensors`] loads the weights, [`BertModel::forward`]
//! gives token-level hidden states.

mod attention;
mod config;
mod embeddings;
mod layer;
mod model;

pub use self::attention::{BertAttention, BertSelfAttention, BertSelfOutput};
pub use self::config::BertConfig;
pub use self::embeddings::BertEmbeddings;
pub use self::layer::{BertEncoder, BertIntermediate, BertLayer, BertOutput};
pub use self::model::BertModel;
pub(crate) use self::model::load_checked;
