//! [`FieldNet`]: the USA-Net MLP mapping an encoded point to `[sdf, embedding]`.

use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::hash_grid::HashGrid;
use super::{EncodingConfig, MapConfig, encode_positional, encode_positional_tensor};
use crate::math::Vec3;
use burn::tensor::TensorData;

/// `layers` linear layers with ReLU between them; output column 0 is the SDF, columns
/// `1..=embedding_dim` the embedding.
#[derive(Module, Debug)]
pub struct FieldNet {
    /// The linear layers, input first.
    pub layers: Vec<Linear>,
    /// The hash-grid tables, for a hash-grid encoding.
    pub grid: Option<HashGrid>,
}

impl FieldNet {
    /// A freshly initialised network: burn's default Linear init (weights and biases uniform
    /// in `±1 / sqrt(fan_in)`) and the hash tables uniform in `±1e-4`, drawn from a ChaCha8
    /// stream of `config.seed` (not from the device's shared RNG, so that concurrent trainers
    /// in one process cannot disturb each other's draws).
    pub fn new(config: &MapConfig, device: &Device) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let mut uniform = |len: usize, bound: f32| -> Vec<f32> {
            (0..len).map(|_| rng.random_range(-bound..=bound)).collect()
        };
        let mut layers = Vec::with_capacity(config.layers);
        let mut width = config.encoding.width();
        for i in 0..config.layers {
            let out = if i + 1 == config.layers {
                config.output_width()
            } else {
                config.hidden_width
            };
            let bound = 1.0 / (width as f32).sqrt();
            let weight = Tensor::<2>::from_data(
                TensorData::new(uniform(width * out, bound), [width, out]),
                device,
            );
            let bias = Tensor::<1>::from_data(TensorData::new(uniform(out, bound), [out]), device);
            layers.push(Linear {
                weight: Param::from_tensor(weight),
                bias: Some(Param::from_tensor(bias)),
            });
            width = out;
        }
        let grid = config.encoding.hash_grid_shape().map(|s| {
            let rows = s.levels * s.table_size();
            let table = Tensor::<2>::from_data(
                TensorData::new(
                    uniform(rows * s.features_per_level, 1e-4),
                    [rows, s.features_per_level],
                ),
                device,
            );
            HashGrid {
                table: Param::from_tensor(table),
            }
        });
        Self { layers, grid }
    }

    /// Encodes `points` with `encoding` (the config the network was built with). With
    /// `points_t` (the same points as a `[n, 3]` tensor), gradients flow back to it; without,
    /// the points enter as constants.
    ///
    /// # Shapes
    /// - output: `[points.len(), encoding.width()]`
    pub fn encode(
        &self,
        encoding: &EncodingConfig,
        points: &[Vec3],
        points_t: Option<Tensor<2>>,
        device: &Device,
    ) -> Tensor<2> {
        let n = points.len();
        match (encoding, &self.grid) {
            (EncodingConfig::HashGrid { .. }, Some(grid)) => {
                let Some(shape) = encoding.hash_grid_shape() else {
                    return Tensor::zeros([n, encoding.width()], device);
                };
                grid.encode(&shape, points, points_t, device)
            }
            (EncodingConfig::Positional { frequencies }, _) => match points_t {
                Some(p) => encode_positional_tensor(p, *frequencies),
                None => Tensor::<2>::from_data(
                    TensorData::new(
                        encode_positional(points, *frequencies),
                        [n, encoding.width()],
                    ),
                    device,
                ),
            },
            (EncodingConfig::HashGrid { .. }, None) => Tensor::zeros([n, encoding.width()], device),
        }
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

    /// The training forward pass: the SDF of all `n` rows, the embedding of the first `m` only
    /// (the contrastive loss reads no more). Equal to `split(forward(encoded))` restricted to
    /// those rows, without computing the `(n - m) x embedding_dim` outputs nobody reads.
    ///
    /// # Shapes
    /// - `encoded`: `[n, encoding width]`, `m <= n`
    /// - output: `([n], [m, embedding_dim])`
    pub fn forward_sdf_and_head(&self, encoded: Tensor<2>, m: usize) -> (Tensor<1>, Tensor<2>) {
        let mut x = encoded;
        let n = x.dims()[0];
        let Some((last, hidden)) = self.layers.split_last() else {
            return (
                x.clone().slice([0..n, 0..1]).reshape([n]),
                x.narrow(0, 0, m),
            );
        };
        for l in hidden {
            x = relu(l.forward(x));
        }
        let w = last.weight.val();
        let [d, out] = w.dims();
        let b = last.bias.as_ref().map(|b| b.val());
        let mut sdf = x.clone().matmul(w.clone().slice([0..d, 0..1]));
        let mut emb = x.slice([0..m, 0..d]).matmul(w.slice([0..d, 1..out]));
        if let Some(b) = b {
            sdf = sdf + b.clone().narrow(0, 0, 1).reshape([1, 1]);
            emb = emb + b.narrow(0, 1, out - 1).reshape([1, out - 1]);
        }
        (sdf.reshape([n]), emb)
    }

    /// Splits an output into `(sdf [n], embedding [n, e])`.
    pub fn split(output: Tensor<2>) -> (Tensor<1>, Tensor<2>) {
        let [n, w] = output.dims();
        let sdf = output.clone().slice([0..n, 0..1]).reshape([n]);
        let emb = output.slice([0..n, 1..w]);
        (sdf, emb)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn head_forward_equals_full_forward_rows() {
        let config = MapConfig {
            hidden_width: 16,
            layers: 3,
            embedding_dim: 8,
            ..MapConfig::usa_net()
        };
        let dev = Device::flex();
        dev.seed(1);
        let net = FieldNet::new(&config, &dev);
        let x: Vec<f32> = (0..10 * 39)
            .map(|i| ((i * 37) % 101) as f32 / 50.0 - 1.0)
            .collect();
        let x = Tensor::<2>::from_data(TensorData::new(x, [10, 39]), &dev);
        let (sdf, emb) = FieldNet::split(net.forward(x.clone()));
        let (s2, e2) = net.forward_sdf_and_head(x, 4);
        let v = |t: Tensor<1>| t.into_data().try_to_vec::<f32>().unwrap();
        let w = |t: Tensor<2>| t.into_data().try_to_vec::<f32>().unwrap();
        for (a, b) in v(sdf).iter().zip(v(s2)) {
            assert!((a - b).abs() < 1e-5, "{a} {b}");
        }
        let full = w(emb);
        let head = w(e2);
        assert_eq!(head.len(), 4 * 8);
        for (a, b) in full[..32].iter().zip(&head) {
            assert!((a - b).abs() < 1e-5, "{a} {b}");
        }
    }
}
