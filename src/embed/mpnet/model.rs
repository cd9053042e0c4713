//! [`MpnetModel`]: MPNet's embeddings, BERT layers with a shared relative-position bias, and
//! the loader for Hugging Face safetensors checkpoints.

use std::path::Path;

use burn::module::Module;
use burn::nn::{Embedding, LayerNorm};
use burn::tensor::{Int, Tensor, TensorData};

use crate::embed::EmbedError;
use crate::embed::bert::BertLayer;
use crate::embed::bert::load_checked;

/// Checkpoint tensors that this encoder deliberately does not use.
const UNUSED_OK: [&str; 3] = [
    "embeddings.position_ids",
    "pooler.dense.weight",
    "pooler.dense.bias",
];

/// Largest distance the relative-position buckets tell apart (Hugging Face's default).
const MAX_DISTANCE: i64 = 128;

/// Word and absolute position embeddings, then LayerNorm (`embeddings.*`).
#[derive(Module, Debug)]
pub struct MpnetEmbeddings {
    /// Word-piece table `[vocab_size, hidden]`.
    pub word_embeddings: Embedding,
    /// Absolute position table `[max_position_embeddings, hidden]`; row `padding_idx` is
    /// padding, the first real token is row `padding_idx + 1`.
    pub position_embeddings: Embedding,
    /// Final normalisation (`embeddings.LayerNorm`).
    pub layer_norm: LayerNorm,
}

/// The MPNet encoder without pooler (Hugging Face `MPNetModel` minus `pooler`).
///
/// The checkpoint's `attention.attn.{q,k,v}` load into the BERT layer's
/// `attention.self_attn.{query,key,value}`, `attention.attn.o` and `attention.LayerNorm` into
/// its `attention.output.{dense,layer_norm}`.
#[derive(Module, Debug)]
pub struct MpnetModel {
    /// Input embeddings.
    pub embeddings: MpnetEmbeddings,
    /// Transformer layers (`encoder.layer`).
    pub layer: Vec<BertLayer>,
    /// Bias per relative-position bucket and head, `[num_buckets, heads]`
    /// (`encoder.relative_attention_bias`).
    pub relative_attention_bias: Embedding,
    /// Number of relative-position buckets.
    pub num_buckets: usize,
    /// Index of the padding row of the position table.
    pub padding_idx: usize,
}

/// The bucket of a relative position `memory - context`, as Hugging Face's
/// `MPNetEncoder.relative_position_bucket` computes it (bidirectional: half the buckets for
/// each sign; exact below `num_buckets / 4`, log-spaced up to `max_distance`).
pub fn relative_position_bucket(
    relative_position: i64,
    num_buckets: usize,
    max_distance: i64,
) -> usize {
    let half = (num_buckets / 2) as i64;
    let n = -relative_position;
    let mut bucket = if n < 0 { half } else { 0 };
    let n = n.abs();
    let max_exact = half / 2;
    bucket += if n < max_exact {
        n
    } else {
        // float32 as in the reference; the bucket edges (powers of two) are exact in it
        let scaled = (n as f32 / max_exact as f32).ln()
            / ((max_distance as f32) / (max_exact as f32)).ln()
            * (half - max_exact) as f32;
        (max_exact + scaled as i64).min(half - 1)
    };
    bucket as usize
}

impl MpnetModel {
    /// Token-level hidden states of the last layer.
    ///
    /// # Shapes
    /// - `input_ids`, `attention_mask`: `[batch, seq]` (`attention_mask` is 1 at real tokens,
    ///   0 at padding, which is at the end of each row)
    /// - output: `[batch, seq, hidden]`
    pub fn forward(&self, input_ids: Tensor<2, Int>, attention_mask: Tensor<2, Int>) -> Tensor<3> {
        let [batch, seq] = input_ids.dims();
        let device = input_ids.device();
        // Positions: padding_idx + 1 + index at real tokens, padding_idx at padding.
        let pad = self.padding_idx as i64;
        let index = Tensor::<1, Int>::arange(0..seq as i64, &device)
            .reshape([1, seq])
            .expand([batch, seq]);
        let positions = (index.add_scalar(1) * attention_mask.clone()).add_scalar(pad);
        let x = self.embeddings.word_embeddings.forward(input_ids)
            + self.embeddings.position_embeddings.forward(positions);
        let mut x = self.embeddings.layer_norm.forward(x);

        let buckets: Vec<i64> = (0..seq as i64)
            .flat_map(|context| {
                (0..seq as i64).map(move |memory| {
                    relative_position_bucket(memory - context, self.num_buckets, MAX_DISTANCE)
                        as i64
                })
            })
            .collect();
        let buckets = Tensor::<2, Int>::from_data(TensorData::new(buckets, [seq, seq]), &device);
        // [seq, seq, heads] -> [1, heads, seq, seq]
        let bias = self
            .relative_attention_bias
            .forward(buckets)
            .permute([2, 0, 1])
            .unsqueeze_dim::<4>(0);

        let pad_mask = attention_mask.equal_elem(0);
        for layer in &self.layer {
            x = layer.forward_biased(x, pad_mask.clone(), Some(bias.clone()));
        }
        x
    }

    /// Loads every weight from a Hugging Face `model.safetensors` of an `MPNetModel` (burn-store
    /// with its PyTorch adapter; see the struct docs for the renames).
    ///
    /// Fails when a weight is missing, has the wrong shape or type, or when the file holds a
    /// tensor other than the pooler and `position_ids`, which are ignored on purpose.
    pub fn load_safetensors(self, path: &Path) -> Result<Self, EmbedError> {
        load_checked(
            self,
            path,
            &[
                (r"^encoder\.layer\.", "layer."),
                (
                    r"^encoder\.relative_attention_bias\.",
                    "relative_attention_bias.",
                ),
                (r"\.attention\.attn\.q\.", ".attention.self_attn.query."),
                (r"\.attention\.attn\.k\.", ".attention.self_attn.key."),
                (r"\.attention\.attn\.v\.", ".attention.self_attn.value."),
                (r"\.attention\.attn\.o\.", ".attention.output.dense."),
                (r"\.attention\.LayerNorm\.", ".attention.output.layer_norm."),
                (r"\.LayerNorm\.", ".layer_norm."),
            ],
            &UNUSED_OK,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hugging Face's buckets for num_buckets 32, max_distance 128 (computed with
    /// `MPNetEncoder.relative_position_bucket` on torch).
    #[test]
    fn buckets_match_the_reference() {
        let reference: [(i64, usize); 14] = [
            (0, 0),
            (1, 17),
            (-1, 1),
            (7, 23),
            (-7, 7),
            (8, 24),
            (-8, 8),
            (15, 25),
            (16, 26),
            (-16, 10),
            (32, 28),
            (-64, 14),
            (127, 31),
            (-500, 15),
        ];
        for (rel, bucket) in reference {
            assert_eq!(
                relative_position_bucket(rel, 32, 128),
                bucket,
                "relative {rel}"
            );
        }
    }
}
