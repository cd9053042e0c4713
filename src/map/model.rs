//! [`FieldNet`]: the USA-Net MLP mapping an encoded point to `[sdf, embedding]`.

use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor};

use super::MapConfig;

/// `layers` linear layers with ReLU between them; output column 0 is the SDF, columns
/// `1..=embedding_dim` the embedding.
#[derive(Module, Debug)]
pub struct FieldNet {
    /// The linear layers, input first.
    pub layers: Vec<Linear>,
}

impl FieldNet {
    /// A freshly initialised network (burn's default Linear init, drawn from `device`'s RNG).
    pub fn new(config: &MapConfig, device: &Device) -> Self {
        let mut layers = Vec::with_capacity(config.layers);
        let mut width = config.encoding.width();
        for i in 0..config.layers {
            let out = if i + 1 == config.layers {
                config.output_width()
            } else {
                config.hidden_width
            };
            layers.push(LinearConfig::new(width, out).init(device));
            width = out;
        }
        Self { layers }
    }

    /// Runs the network.
    ///
    /// # Shapes
    /// - `encoded`: `[n, encoding width]`
    /// - output: `[n, 1 + embedding_dim]`
    pub fn forward(&self, encoded: Tensor<2>) -> Tensor<2> {
        let mut x = encoded;
        let last = self.layers.len().saturating_sub(1);
        for (i, l) in self.layers.iter().enumerate() {
            x = l.forward(x);
            if i < last {
                x = relu(x);
            }
        }
        x
    }

    /// Splits an output into `(sdf [n], embedding [n, e])`.
    pub fn split(output: Tensor<2>) -> (Tensor<1>, Tensor<2>) {
        let [n, w] = output.dims();
        let sdf = output.clone().slice([0..n, 0..1]).reshape([n]);
        let emb = output.slice([0..n, 1..w]);
        (sdf, emb)
    }
}
