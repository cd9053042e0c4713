//! [`BertLayer`]: one transformer layer (attention, then the GELU feed-forward block), and
//! [`BertEncoder`], the stack of them.

use burn::module::Module;
use burn::nn::{LayerNorm, Linear};
use burn::tensor::activation::gelu;
use burn::tensor::{Bool, Tensor};

use super::BertAttention;

/// Feed-forward expansion with exact (erf) GELU (`intermediate.*`).
#[derive(Module, Debug)]
pub struct BertIntermediate {
    /// Projection `hidden -> intermediate`.
    pub dense: Linear,
}

/// Feed-forward contraction, residual and LayerNorm (`output.*`).
#[derive(Module, Debug)]
pub struct BertOutput {
    /// Projection `intermediate -> hidden`.
    pub dense: Linear,
    /// Post-residual normalisation.
    pub layer_norm: LayerNorm,
}

/// One BERT layer (`encoder.layer.N`).
#[derive(Module, Debug)]
pub struct BertLayer {
    /// Attention block.
    pub attention: BertAttention,
    /// Feed-forward expansion.
    pub intermediate: BertIntermediate,
    /// Feed-forward contraction.
    pub output: BertOutput,
}

/// The layer stack (`encoder.layer`).
#[derive(Module, Debug)]
pub struct BertEncoder {
    /// The layers, applied in order.
    pub layer: Vec<BertLayer>,
}

impl BertLayer {
    /// # Shapes
    /// - `x`: `[batch, seq, hidden]`, `pad_mask`: `[batch, seq]` (`true` at padding)
    /// - output: `[batch, seq, hidden]`
    pub fn forward(&self, x: Tensor<3>, pad_mask: Tensor<2, Bool>) -> Tensor<3> {
        self.forward_biased(x, pad_mask, None)
    }

    /// [`forward`](Self::forward) with an additive attention-score bias `[1, heads, seq, seq]`
    /// (MPNet's relative-position bias).
    pub fn forward_biased(
        &self,
        x: Tensor<3>,
        pad_mask: Tensor<2, Bool>,
        bias: Option<Tensor<4>>,
    ) -> Tensor<3> {
        let attended = self.attention.forward_biased(x, pad_mask, bias);
        let expanded = gelu(self.intermediate.dense.forward(attended.clone()));
        self.output
            .layer_norm
            .forward(self.output.dense.forward(expanded) + attended)
    }
}

impl BertEncoder {
    /// Applies every layer.
    ///
    /// # Shapes
    /// - `x`: `[batch, seq, hidden]`, `pad_mask`: `[batch, seq]` (`true` at padding)
    /// - output: `[batch, seq, hidden]`
    pub fn forward(&self, mut x: Tensor<3>, pad_mask: Tensor<2, Bool>) -> Tensor<3> {
        for layer in &self.layer {
            x = layer.forward(x, pad_mask.clone());
        }
        x
    }
}
