//! [`BertAttention`]: multi-head self-attention with its output projection, residual and
//! LayerNorm (`encoder.layer.N.attention.*`).

use burn::module::Module;
use burn::nn::{LayerNorm, Linear};
use burn::tensor::activation::softmax;
use burn::tensor::{Bool, Tensor};

/// Query, key and value projections (`attention.self.*`).
#[derive(Module, Debug)]
pub struct BertSelfAttention {
    /// Query projection `hidden -> hidden`.
    pub query: Linear,
    /// Key projection `hidden -> hidden`.
    pub key: Linear,
    /// Value projection `hidden -> hidden`.
    pub value: Linear,
    /// Number of heads; `hidden / n_heads` dimensions each.
    pub n_heads: usize,
}

/// Output projection, residual connection and LayerNorm (`attention.output.*`).
#[derive(Module, Debug)]
pub struct BertSelfOutput {
    /// Projection `hidden -> hidden`.
    pub dense: Linear,
    /// Post-residual normalisation.
    pub layer_norm: LayerNorm,
}

/// The attention half of a BERT layer.
#[derive(Module, Debug)]
pub struct BertAttention {
    /// Self-attention (`attention.self`).
    pub self_attn: BertSelfAttention,
    /// Output block (`attention.output`).
    pub output: BertSelfOutput,
}

impl BertSelfAttention {
    /// Scaled dot-product attention over all heads; padded keys get no weight.
    ///
    /// # Shapes
    /// - `x`: `[batch, seq, hidden]`
    /// - `pad_mask`: `[batch, seq]`, `true` at padding tokens
    /// - output: `[batch, seq, hidden]`
    pub fn forward(&self, x: Tensor<3>, pad_mask: Tensor<2, Bool>) -> Tensor<3> {
        self.forward_biased(x, pad_mask, None)
    }

    /// [`forward`](Self::forward) with `bias` added to the scaled scores before masking
    /// (MPNet's relative-position bias).
    ///
    /// # Shapes
    /// - `bias`: `[1, heads, seq, seq]` (or `[batch, heads, seq, seq]`)
    pub fn forward_biased(
        &self,
        x: Tensor<3>,
        pad_mask: Tensor<2, Bool>,
        bias: Option<Tensor<4>>,
    ) -> Tensor<3> {
        let [batch, seq, hidden] = x.dims();
        let heads = self.n_heads;
        let head_dim = hidden / heads;
        let split = |t: Tensor<3>| t.reshape([batch, seq, heads, head_dim]).swap_dims(1, 2);
        let q = split(self.query.forward(x.clone()));
        let k = split(self.key.forward(x.clone()));
        let v = split(self.value.forward(x));
        let mut scores = q
            .matmul(k.swap_dims(2, 3))
            .div_scalar((head_dim as f64).sqrt());
        if let Some(bias) = bias {
            scores = scores + bias;
        }
        let scores = scores.mask_fill(pad_mask.reshape([batch, 1, 1, seq]), f32::MIN);
        let weights = softmax(scores, 3);
        weights
            .matmul(v)
            .swap_dims(1, 2)
            .reshape([batch, seq, hidden])
    }
}

impl BertAttention {
    /// Self-attention, projection, residual and LayerNorm.
    ///
    /// # Shapes
    /// - `x`: `[batch, seq, hidden]`, `pad_mask`: `[batch, seq]` (`true` at padding)
    /// - output: `[batch, seq, hidden]`
    pub fn forward(&self, x: Tensor<3>, pad_mask: Tensor<2, Bool>) -> Tensor<3> {
        self.forward_biased(x, pad_mask, None)
    }

    /// [`forward`](Self::forward) with an additive attention-score bias (see
    /// [`BertSelfAttention::forward_biased`]).
    pub fn forward_biased(
        &self,
        x: Tensor<3>,
        pad_mask: Tensor<2, Bool>,
        bias: Option<Tensor<4>>,
    ) -> Tensor<3> {
        let context = self.self_attn.forward_biased(x.clone(), pad_mask, bias);
        self.output
            .layer_norm
            .forward(self.output.dense.forward(context) + x)
    }
}
