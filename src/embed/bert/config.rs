//! [`BertConfig`]: the architecture read from a Hugging Face `config.json`.

use std::path::Path;

use burn::nn::{EmbeddingConfig, LayerNormConfig, LinearConfig};
use burn::tensor::Device;
use serde::{Deserialize, Serialize};

use super::{
    BertAttention, BertEmbeddings, BertEncoder, BertIntermediate, BertLayer, BertModel, BertOutput,
    BertSelfAttention, BertSelfOutput,
};
use crate::embed::EmbedError;

/// The hyper-parameters of a BERT encoder, as named in Hugging Face's `config.json`
/// (defaults: all-MiniLM-L6-v2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct BertConfig {
    /// Word-piece vocabulary size. Default 30522.
    pub vocab_size: usize,
    /// Width of every hidden state. Default 384.
    pub hidden_size: usize,
    /// Number of transformer layers. Default 6.
    pub num_hidden_layers: usize,
    /// Number of attention heads; must divide `hidden_size`. Default 12.
    pub num_attention_heads: usize,
    /// Width of the feed-forward layer. Default 1536.
    pub intermediate_size: usize,
    /// Longest sequence the position table covers. Default 512.
    pub max_position_embeddings: usize,
    /// Number of token types (segments). Default 2.
    pub type_vocab_size: usize,
    /// LayerNorm epsilon. Default 1e-12.
    pub layer_norm_eps: f64,
    /// Feed-forward activation; only `"gelu"` (exact, erf-based) is supported. Default `"gelu"`.
    pub hidden_act: String,
    /// Position embedding kind; only `"absolute"` is supported. Default `"absolute"`.
    pub position_embedding_type: String,
}

impl Default for BertConfig {
    fn default() -> Self {
        Self {
            vocab_size: 30522,
            hidden_size: 384,
            num_hidden_layers: 6,
            num_attention_heads: 12,
            intermediate_size: 1536,
            max_position_embeddings: 512,
            type_vocab_size: 2,
            layer_norm_eps: 1e-12,
            hidden_act: "gelu".into(),
            position_embedding_type: "absolute".into(),
        }
    }
}

impl BertConfig {
    /// Reads and checks a Hugging Face `config.json`.
    pub fn from_file(path: &Path) -> Result<Self, EmbedError> {
        let text = std::fs::read_to_string(path).map_err(EmbedError::io(path))?;
        let config: Self = serde_json::from_str(&text).map_err(|e| EmbedError::ModelConfig {
            path: path.to_path_buf(),
            field: "(json)".into(),
            message: e.to_string(),
        })?;
        config.validate(path)?;
        Ok(config)
    }

    /// Checks that this is an architecture [`BertModel`] implements.
    pub fn validate(&self, path: &Path) -> Result<(), EmbedError> {
        let bad = |field: &str, message: String| EmbedError::ModelConfig {
            path: path.to_path_buf(),
            field: field.into(),
            message,
        };
        if self.hidden_act != "gelu" {
            return Err(bad(
                "hidden_act",
                format!("expected \"gelu\", got {:?}", self.hidden_act),
            ));
        }
        if self.position_embedding_type != "absolute" {
            return Err(bad(
                "position_embedding_type",
                format!(
                    "expected \"absolute\", got {:?}",
                    self.position_embedding_type
                ),
            ));
        }
        if self.num_attention_heads == 0
            || !self.hidden_size.is_multiple_of(self.num_attention_heads)
        {
            return Err(bad(
                "num_attention_heads",
                format!(
                    "must be >= 1 and divide hidden_size = {}, got {}",
                    self.hidden_size, self.num_attention_heads
                ),
            ));
        }
        for (field, value) in [
            ("vocab_size", self.vocab_size),
            ("hidden_size", self.hidden_size),
            ("intermediate_size", self.intermediate_size),
            ("max_position_embeddings", self.max_position_embeddings),
            ("type_vocab_size", self.type_vocab_size),
        ] {
            if value == 0 {
                return Err(bad(field, "must be at least 1".into()));
            }
        }
        if self.layer_norm_eps.is_nan() || self.layer_norm_eps <= 0.0 {
            return Err(bad(
                "layer_norm_eps",
                format!("must be > 0, got {}", self.layer_norm_eps),
            ));
        }
        Ok(())
    }

    /// One transformer layer of this shape with placeholder weights.
    pub fn init_layer(&self, device: &Device) -> BertLayer {
        let h = self.hidden_size;
        let norm = || {
            LayerNormConfig::new(h)
                .with_epsilon(self.layer_norm_eps)
                .init(device)
        };
        BertLayer {
            attention: BertAttention {
                self_attn: BertSelfAttention {
                    query: LinearConfig::new(h, h).init(device),
                    key: LinearConfig::new(h, h).init(device),
                    value: LinearConfig::new(h, h).init(device),
                    n_heads: self.num_attention_heads,
                },
                output: BertSelfOutput {
                    dense: LinearConfig::new(h, h).init(device),
                    layer_norm: norm(),
                },
            },
            intermediate: BertIntermediate {
                dense: LinearConfig::new(h, self.intermediate_size).init(device),
            },
            output: BertOutput {
                dense: LinearConfig::new(self.intermediate_size, h).init(device),
                layer_norm: norm(),
            },
        }
    }

    /// Builds a network with this shape and placeholder weights (load real ones with
    /// [`BertModel::load_safetensors`]).
    pub fn init(&self, device: &Device) -> BertModel {
        let h = self.hidden_size;
        let norm = || {
            LayerNormConfig::new(h)
                .with_epsilon(self.layer_norm_eps)
                .init(device)
        };
        let embeddings = BertEmbeddings {
            word_embeddings: EmbeddingConfig::new(self.vocab_size, h).init(device),
            position_embeddings: EmbeddingConfig::new(self.max_position_embeddings, h).init(device),
            token_type_embeddings: EmbeddingConfig::new(self.type_vocab_size, h).init(device),
            layer_norm: norm(),
        };
        let layer = (0..self.num_hidden_layers)
            .map(|_| self.init_layer(device))
            .collect();
        BertModel {
            embeddings,
            encoder: BertEncoder { layer },
        }
    }
}
