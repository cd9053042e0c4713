//! [`MpnetArchitecture`]: MPNet's hyper-parameters read from a Hugging Face `config.json`.

use std::path::Path;

use burn::nn::{EmbeddingConfig, LayerNormConfig};
use burn::tensor::Device;
use serde::{Deserialize, Serialize};

use super::{MpnetEmbeddings, MpnetModel};
use crate::embed::EmbedError;
use crate::embed::bert::BertConfig;

/// The hyper-parameters of an MPNet encoder, as named in Hugging Face's `config.json`
/// (defaults: all-mpnet-base-v2). Keys it does not use (dropout rates, token ids other than
/// padding) are ignored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MpnetArchitecture {
    /// `"mpnet"`; anything else is another architecture. Default `"mpnet"`.
    pub model_type: String,
    /// Word-piece vocabulary size. Default 30527.
    pub vocab_size: usize,
    /// Width of every hidden state. Default 768.
    pub hidden_size: usize,
    /// Number of transformer layers. Default 12.
    pub num_hidden_layers: usize,
    /// Number of attention heads; must divide `hidden_size`. Default 12.
    pub num_attention_heads: usize,
    /// Width of the feed-forward layer. Default 3072.
    pub intermediate_size: usize,
    /// Rows of the absolute position table (positions start after `pad_token_id`). Default 514.
    pub max_position_embeddings: usize,
    /// Relative-position buckets (even). Default 32.
    pub relative_attention_num_buckets: usize,
    /// Token id of padding, also the padding row of the position table. Default 1.
    pub pad_token_id: usize,
    /// LayerNorm epsilon. Default 1e-5.
    pub layer_norm_eps: f64,
    /// Feed-forward activation; only `"gelu"` (exact, erf-based) is supported. Default `"gelu"`.
    pub hidden_act: String,
}

impl Default for MpnetArchitecture {
    fn default() -> Self {
        Self {
            model_type: "mpnet".into(),
            vocab_size: 30527,
            hidden_size: 768,
            num_hidden_layers: 12,
            num_attention_heads: 12,
            intermediate_size: 3072,
            max_position_embeddings: 514,
            relative_attention_num_buckets: 32,
            pad_token_id: 1,
            layer_norm_eps: 1e-5,
            hidden_act: "gelu".into(),
        }
    }
}

impl MpnetArchitecture {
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

    /// The BERT layer shape these layers share.
    fn layers(&self) -> BertConfig {
        BertConfig {
            vocab_size: self.vocab_size,
            hidden_size: self.hidden_size,
            num_hidden_layers: self.num_hidden_layers,
            num_attention_heads: self.num_attention_heads,
            intermediate_size: self.intermediate_size,
            max_position_embeddings: self.max_position_embeddings,
            type_vocab_size: 1,
            layer_norm_eps: self.layer_norm_eps,
            hidden_act: self.hidden_act.clone(),
            position_embedding_type: "absolute".into(),
        }
    }

    /// Longest token sequence the position table covers (`max_position_embeddings` less the
    /// padding row and the rows before it).
    pub fn max_tokens(&self) -> usize {
        self.max_position_embeddings
            .saturating_sub(self.pad_token_id + 1)
    }

    /// Checks that this is an architecture [`MpnetModel`] implements.
    pub fn validate(&self, path: &Path) -> Result<(), EmbedError> {
        let bad = |field: &str, message: String| EmbedError::ModelConfig {
            path: path.to_path_buf(),
            field: field.into(),
            message,
        };
        if self.model_type != "mpnet" {
            return Err(bad(
                "model_type",
                format!("expected \"mpnet\", got {:?}", self.model_type),
            ));
        }
        if self.relative_attention_num_buckets < 4
            || !self.relative_attention_num_buckets.is_multiple_of(2)
        {
            return Err(bad(
                "relative_attention_num_buckets",
                format!(
                    "must be even and at least 4, got {}",
                    self.relative_attention_num_buckets
                ),
            ));
        }
        if self.pad_token_id >= self.vocab_size.min(self.max_position_embeddings) {
            return Err(bad(
                "pad_token_id",
                format!(
                    "must be below vocab_size and max_position_embeddings, got {}",
                    self.pad_token_id
                ),
            ));
        }
        self.layers().validate(path)
    }

    /// Builds a network with this shape and placeholder weights (load real ones with
    /// [`MpnetModel::load_safetensors`]).
    pub fn init(&self, device: &Device) -> MpnetModel {
        let h = self.hidden_size;
        let layers = self.layers();
        MpnetModel {
            embeddings: MpnetEmbeddings {
                word_embeddings: EmbeddingConfig::new(self.vocab_size, h).init(device),
                position_embeddings: EmbeddingConfig::new(self.max_position_embeddings, h)
                    .init(device),
                layer_norm: LayerNormConfig::new(h)
                    .with_epsilon(self.layer_norm_eps)
                    .init(device),
            },
            layer: (0..self.num_hidden_layers)
                .map(|_| layers.init_layer(device))
                .collect(),
            relative_attention_bias: EmbeddingConfig::new(
                self.relative_attention_num_buckets,
                self.num_attention_heads,
            )
            .init(device),
            num_buckets: self.relative_attention_num_buckets,
            padding_idx: self.pad_token_id,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn other_architectures_are_refused_by_field() {
        let path = Path::new("config.json");
        let bert = MpnetArchitecture {
            model_type: "bert".into(),
            ..Default::default()
        };
        let err = bert.validate(path).unwrap_err().to_string();
        assert!(err.contains("model_type") && err.contains("bert"), "{err}");
        let odd = MpnetArchitecture {
            relative_attention_num_buckets: 31,
            ..Default::default()
        };
        let err = odd.validate(path).unwrap_err().to_string();
        assert!(err.contains("relative_attention_num_buckets"), "{err}");
        assert!(MpnetArchitecture::default().validate(path).is_ok());
        assert_eq!(MpnetArchitecture::default().max_tokens(), 512);
    }
}
