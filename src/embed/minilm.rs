//! [`MiniLm`]: the all-MiniLM-L6-v2 sentence encoder (BERT in burn on the flex CPU backend).

use std::path::PathBuf;

use burn::tensor::{Device, Int, Tensor, TensorData};
use serde::{Deserialize, Serialize};
use tokenizers::{Encoding, Tokenizer};

use super::bert::{BertConfig, BertModel};
use super::fetch::{ModelSource, ensure_model_files};
use super::pooling::masked_mean_normalized;
use super::sentence::{PaddedBatch, check_batching, embed_grouped, load_tokenizer, rows};
use super::{EmbedError, Embedder, ModelFiles};

/// Settings of the [`MiniLm`] encoder.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MiniLmConfig {
    /// Folder holding `model.safetensors`, `tokenizer.json` and `config.json`. Default `None`:
    /// `$USANET_MODEL_DIR`, else `~/.cache/usanet/models/all-MiniLM-L6-v2` (see
    /// [`ModelFiles::locate`]).
    pub model_dir: Option<PathBuf>,
    /// Longest token sequence, special tokens included; longer texts are truncated. Default
    /// 256 (as sentence-transformers does for this model).
    pub max_seq_len: usize,
    /// Most texts run through the network at once; longer batches are split. Default 64.
    pub max_batch: usize,
    /// Fetch the files with `pip download` when they are missing. Default `true`.
    pub fetch_if_missing: bool,
}

impl Default for MiniLmConfig {
    fn default() -> Self {
        Self {
            model_dir: None,
            max_seq_len: 256,
            max_batch: 64,
            fetch_if_missing: true,
        }
    }
}

impl MiniLmConfig {
    /// The model folder this config points at.
    pub fn model_files(&self) -> Result<ModelFiles, EmbedError> {
        match &self.model_dir {
            Some(dir) => Ok(ModelFiles::in_dir(dir)),
            None => ModelFiles::locate(),
        }
    }

    /// Finds (or fetches) the model files and loads the encoder.
    pub fn init(&self) -> Result<MiniLm, EmbedError> {
        let files = self.model_files()?;
        if self.fetch_if_missing {
            ensure_model_files(&files, &ModelSource::default())?;
        }
        MiniLm::load(&files, self)
    }
}

/// The all-MiniLM-L6-v2 sentence encoder: word-piece tokens -> 6-layer BERT -> masked mean
/// pooling -> L2 normalisation, 384 dimensions. Reproduces sentence-transformers'
/// `encode(normalize_embeddings=True)` (cosine >= 0.99999, see the golden test).
///
/// Texts of a batch are padded to the longest one (after grouping by length); padding never
/// changes a text's vector beyond float rounding (< 1e-6 per component, see the tests).
/// Results are bit-identical across runs and thread counts for the same batch.
#[derive(Debug)]
pub struct MiniLm {
    tokenizer: Tokenizer,
    model: BertModel,
    device: Device,
    dim: usize,
    max_batch: usize,
}

impl MiniLm {
    /// Loads the encoder from a complete model folder (no fetching).
    pub fn load(files: &ModelFiles, config: &MiniLmConfig) -> Result<Self, EmbedError> {
        files.check()?;
        check_batching(config.max_seq_len, config.max_batch)?;
        let bert = BertConfig::from_file(&files.config())?;
        if config.max_seq_len > bert.max_position_embeddings {
            return Err(EmbedError::InvalidConfig {
                field: "max_seq_len",
                message: format!(
                    "must be at most max_position_embeddings = {} of {}, got {}",
                    bert.max_position_embeddings,
                    files.config().display(),
                    config.max_seq_len
                ),
            });
        }
        let tokenizer = load_tokenizer(&files.tokenizer(), config.max_seq_len)?;
        let device = Device::flex();
        let model = bert.init(&device).load_safetensors(&files.weights())?;
        Ok(Self {
            tokenizer,
            model,
            device,
            dim: bert.hidden_size,
            max_batch: config.max_batch,
        })
    }

    /// Runs one padded batch through the network.
    ///
    /// # Shapes
    /// - `encodings`: unpadded token sequences (special tokens included)
    /// - output: one `dim`-vector per encoding
    fn embed_padded(&self, encodings: &[&Encoding]) -> Result<Vec<Vec<f32>>, EmbedError> {
        let b = PaddedBatch::new(encodings, 0);
        let int = |v: Vec<i64>| {
            Tensor::<2, Int>::from_data(TensorData::new(v, [b.batch, b.seq]), &self.device)
        };
        let mask = int(b.mask);
        let hidden = self.model.forward(int(b.ids), int(b.types), mask.clone());
        rows(masked_mean_normalized(hidden, mask), self.dim)
    }
}

impl Embedder for MiniLm {
    fn dim(&self) -> usize {
        self.dim
    }

    /// Tokenizes every text, groups texts of similar token length (stable sort, so the
    /// grouping depends only on the inputs) into batches of at most `max_batch`, pads each
    /// batch to its longest member and returns the vectors in input order.
    fn embed_batch(&self, texts: &[&str]) -> Result<Vec<Vec<f32>>, EmbedError> {
        embed_grouped(&self.tokenizer, texts, self.max_batch, |group| {
            self.embed_padded(group)
        })
    }
}
