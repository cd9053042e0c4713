//! [`BertModel`]: the BERT encoder and its loader for Hugging Face safetensors checkpoints.

use std::path::Path;

use burn::module::Module;
use burn::store::{ModuleSnapshot, PyTorchToBurnAdapter, SafetensorsStore};
use burn::tensor::{Int, Tensor};

use super::{BertEmbeddings, BertEncoder};
use crate::embed::EmbedError;

/// Checkpoint tensors that this encoder deliberately does not use.
const UNUSED_OK: [&str; 3] = [
    "embeddings.position_ids",
    "pooler.dense.weight",
    "pooler.dense.bias",
];

/// A BERT encoder without pooler (Hugging Face `BertModel` minus `pooler`).
///
/// Field names follow the checkpoint's tensor names, except `attention.self` (a Rust keyword)
/// and `LayerNorm`, which the loader renames to `attention.self_attn` and `layer_norm`.
#[derive(Module, Debug)]
pub struct BertModel {
    /// Input embeddings.
    pub embeddings: BertEmbeddings,
    /// Transformer layers.
    pub encoder: BertEncoder,
}

impl BertModel {
    /// Token-level hidden states of the last layer.
    ///
    /// # Shapes
    /// - `input_ids`, `token_type_ids`, `attention_mask`: `[batch, seq]` (`attention_mask` is 1
    ///   at real tokens, 0 at padding)
    /// - output: `[batch, seq, hidden]`
    pub fn forward(
        &self,
        input_ids: Tensor<2, Int>,
        token_type_ids: Tensor<2, Int>,
        attention_mask: Tensor<2, Int>,
    ) -> Tensor<3> {
        let pad_mask = attention_mask.equal_elem(0);
        let x = self.embeddings.forward(input_ids, token_type_ids);
        self.encoder.forward(x, pad_mask)
    }

    /// Loads every weight from a Hugging Face / PyTorch `model.safetensors` (burn-store with
    /// its PyTorch adapter, which transposes linear weights and maps LayerNorm
    /// `weight`/`bias` to `gamma`/`beta`).
    ///
    /// Fails when a weight is missing, has the wrong shape or type, or when the file holds a
    /// tensor other than the pooler and `position_ids`, which are ignored on purpose.
    pub fn load_safetensors(self, path: &Path) -> Result<Self, EmbedError> {
        load_checked(
            self,
            path,
            &[
                (r"\.self\.", ".self_attn."),
                (r"\.LayerNorm\.", ".layer_norm."),
            ],
            &UNUSED_OK,
        )
    }
}

/// Loads `module`'s weights from a Hugging Face / PyTorch `model.safetensors` (burn-store with
/// its PyTorch adapter, which transposes linear weights and maps LayerNorm `weight`/`bias` to
/// `gamma`/`beta`), renaming checkpoint keys by `remaps` (regex, replacement; in order).
///
/// Fails when a weight is missing, has the wrong shape or type, or when the file holds a
/// tensor that is not in `unused_ok`.
pub(crate) fn load_checked<M: Module>(
    mut module: M,
    path: &Path,
    remaps: &[(&str, &str)],
    unused_ok: &[&str],
) -> Result<M, EmbedError> {
    let weights_err = |message: String| EmbedError::Weights {
        path: path.to_path_buf(),
        message,
    };
    if !path.is_file() {
        return Err(EmbedError::ModelFileMissing {
            path: path.to_path_buf(),
        });
    }
    let mut store = SafetensorsStore::from_file(path).with_from_adapter(PyTorchToBurnAdapter);
    for (from, to) in remaps {
        store = store.with_key_remapping(from, *to);
    }
    let mut store = store.allow_partial(true);
    let result = module
        .load_from(&mut store)
        .map_err(|e| weights_err(e.to_string()))?;
    if !result.errors.is_empty() {
        let list: Vec<String> = result.errors.iter().map(ToString::to_string).collect();
        return Err(weights_err(list.join("; ")));
    }
    if !result.missing.is_empty() {
        let list: Vec<&str> = result.missing.iter().map(|(p, _)| p.as_str()).collect();
        return Err(weights_err(format!("missing tensors: {}", list.join(", "))));
    }
    let unexpected: Vec<&str> = result
        .unused
        .iter()
        .map(String::as_str)
        .filter(|name| !unused_ok.contains(name))
        .collect();
    if !unexpected.is_empty() {
        return Err(weights_err(format!(
            "tensors the encoder does not know (another architecture?): {}",
            unexpected.join(", ")
        )));
    }
    Ok(module)
}
