//! [`SdfEvaluator`]: the SDF head of a hash-grid [`FieldNet`] and its gradient with respect to
//! the point, in plain Rust.
//!
//! A planner asks for the SDF and its gradient at a few hundred points per step (the gradient
//! planner: every waypoint at every height). Through burn autodiff that is some hundred small
//! tensor ops forward and backward, each with its dispatch, allocation and thread-pool cost,
//! and the last layer's full `1 + embedding_dim` outputs for the one column read. Here the
//! forward pass reads the SDF column only and the backward pass is written out: the
//! trilinear weights' derivatives, the ReLU masks and the transposed weights.

use burn::nn::Linear;
use burn::tensor::Tensor;

use super::error::MapError;
use super::hash_grid::{CORNER_BITS, HashGridShape};
use super::model::FieldNet;
use crate::math::Vec3;

/// One dense layer: `y = x W + b` with `W` row-major `[inputs, outputs]` (and transposed,
/// for the backward pass as vectorisable `axpy`s).
#[derive(Clone, Debug)]
struct Dense {
    weight: Vec<f32>,
    weight_t: Vec<f32>,
    bias: Vec<f32>,
    inputs: usize,
    outputs: usize,
}

/// The SDF of a hash-grid [`FieldNet`] and its gradient, evaluated on the CPU without burn.
/// Agrees with the burn forward pass and autodiff to float rounding (tested).
#[derive(Clone, Debug)]
pub struct SdfEvaluator {
    shape: HashGridShape,
    scales: Vec<f32>,
    /// The level-major feature table, `[levels * table_size, features_per_level]`.
    table: Vec<f32>,
    /// Hidden layers (ReLU after each).
    hidden: Vec<Dense>,
    /// The last layer's SDF column (`W[:, 0]`) and bias.
    sdf_weight: Vec<f32>,
    sdf_bias: f32,
}

fn read<const D: usize>(t: Tensor<D>) -> Result<Vec<f32>, MapError> {
    t.into_data()
        .try_into_vec_as::<f32>()
        .map_err(|e| MapError::Readback {
            message: format!("{e:?}"),
        })
}

fn dense(l: &Linear) -> Result<Dense, MapError> {
    let [inputs, outputs] = l.weight.val().dims();
    let weight = read(l.weight.val())?;
    let mut weight_t = vec![0.0; weight.len()];
    for i in 0..inputs {
        for o in 0..outputs {
            weight_t[o * inputs + i] = weight[i * outputs + o];
        }
    }
    Ok(Dense {
        weight,
        weight_t,
        bias: match &l.bias {
            Some(b) => read(b.val())?,
            None => vec![0.0; outputs],
        },
        inputs,
        outputs,
    })
}

impl SdfEvaluator {
    /// Reads `net`'s weights; `None` when its encoding is not a hash grid (`shape` is
    /// `None`) or it has no layers.
    ///
    /// # Errors
    /// [`MapError::Readback`] when a weight cannot be read.
    pub fn new(net: &FieldNet, shape: Option<HashGridShape>) -> Result<Option<Self>, MapError> {
        let (Some(shape), Some(grid)) = (shape, net.grid.as_ref()) else {
            return Ok(None);
        };
        let Some((last, hidden)) = net.layers.split_last() else {
            return Ok(None);
        };
        let last = dense(last)?;
        let sdf_weight = (0..last.inputs)
            .map(|i| last.weight[i * last.outputs])
            .collect();
        Ok(Some(Self {
            shape,
            scales: shape.scales(),
            table: read(grid.table.val())?,
            hidden: hidden.iter().map(dense).collect::<Result<_, _>>()?,
            sdf_weight,
            sdf_bias: last.bias.first().copied().unwrap_or(0.0),
        }))
    }

    /// The SDF at each point and its gradient with respect to the point.
    pub fn sdf_and_gradient(&self, points: &[Vec3]) -> (Vec<f32>, Vec<Vec3>) {
        let (rows, lower) = self.shape.corners(points);
        let (levels, f) = (self.shape.levels, self.shape.features_per_level);
        let width = levels * f;
        let mut values = Vec::with_capacity(points.len());
        let mut grads = Vec::with_capacity(points.len());
        let mut enc = vec![0.0f32; width];
        // d enc / d point, `[width, 3]`.
        let mut d_enc = vec![[0.0f32; 3]; width];
        let mut acts: Vec<Vec<f32>> = self.hidden.iter().map(|d| vec![0.0; d.outputs]).collect();
        // Backward buffers, reused across points.
        let (mut g, mut gi) = (Vec::new(), Vec::new());
        for (k, p) in points.iter().enumerate() {
            enc.fill(0.0);
            d_enc.iter_mut().for_each(|d| *d = [0.0; 3]);
            for (l, s) in self.scales.iter().enumerate() {
                let low = &lower[(k * levels + l) * 3..][..3];
                let t = [p.x * s - low[0], p.y * s - low[1], p.z * s - low[2]];
                for c in 0..8usize {
                    let bits = [CORNER_BITS[0][c], CORNER_BITS[1][c], CORNER_BITS[2][c]];
                    let factor = |a: usize| if bits[a] == 1 { t[a] } else { 1.0 - t[a] };
                    let sign = |a: usize| if bits[a] == 1 { *s } else { -*s };
                    let (fx, fy, fz) = (factor(0), factor(1), factor(2));
                    let w = fx * fy * fz;
                    let dw = [sign(0) * fy * fz, fx * sign(1) * fz, fx * fy * sign(2)];
                    let row = rows[(k * levels + l) * 8 + c] as usize;
                    for j in 0..f {
                        let v = self.table[row * f + j];
                        let i = l * f + j;
                        enc[i] += w * v;
                        for a in 0..3 {
                            d_enc[i][a] += dw[a] * v;
                        }
                    }
                }
            }
            // Forward through the hidden layers (pre-activations kept as activations > 0).
            let mut input: &[f32] = &enc;
            for (d, out) in self.hidden.iter().zip(acts.iter_mut()) {
                out.copy_from_slice(&d.bias);
                for (i, &x) in input.iter().enumerate().take(d.inputs) {
                    if x != 0.0 {
                        let w = &d.weight[i * d.outputs..(i + 1) * d.outputs];
                        for (o, wv) in out.iter_mut().zip(w) {
                            *o += x * wv;
                        }
                    }
                }
                out.iter_mut().for_each(|v| *v = v.max(0.0));
                input = out;
            }
            let sdf = self.sdf_bias
                + input
                    .iter()
                    .zip(&self.sdf_weight)
                    .map(|(x, w)| x * w)
                    .sum::<f32>();
            values.push(sdf);
            // Backward: d sdf / d (each layer's output), through the ReLU masks.
            g.clone_from(&self.sdf_weight);
            for (li, d) in self.hidden.iter().enumerate().rev() {
                let out = &acts[li];
                for (gv, &a) in g.iter_mut().zip(out) {
                    if a <= 0.0 {
                        *gv = 0.0;
                    }
                }
                gi.clear();
                gi.resize(d.inputs, 0.0f32);
                for (o, &go) in g.iter().enumerate() {
                    if go != 0.0 {
                        let w = &d.weight_t[o * d.inputs..(o + 1) * d.inputs];
                        for (gin, wv) in gi.iter_mut().zip(w) {
                            *gin += go * wv;
                        }
                    }
                }
                std::mem::swap(&mut g, &mut gi);
            }
            let mut dp = [0.0f32; 3];
            for (gv, de) in g.iter().zip(&d_enc) {
                for a in 0..3 {
                    dp[a] += gv * de[a];
                }
            }
            grads.push(Vec3::new(dp[0], dp[1], dp[2]));
        }
        (values, grads)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::{EncodingConfig, MapConfig};
    use burn::module::Param;
    use burn::tensor::{Device, TensorData};

    #[test]
    fn agrees_with_burn_autodiff() {
        let config = MapConfig {
            encoding: EncodingConfig::hash_grid(),
            hidden_width: 32,
            layers: 3,
            embedding_dim: 8,
            ..MapConfig::default()
        };
        let device = Device::flex();
        let mut net = FieldNet::new(&config, &device);
        // Tables of a trained size (the initial +-1e-4 would leave only the biases).
        let shape = config.encoding.hash_grid_shape().unwrap();
        let rows = shape.levels * shape.table_size();
        let n = rows * shape.features_per_level;
        let values: Vec<f32> = (0..n)
            .map(|i| ((i * 7919) % 2001) as f32 / 1000.0 - 1.0)
            .collect();
        if let Some(grid) = net.grid.as_mut() {
            grid.table = Param::from_tensor(Tensor::<2>::from_data(
                TensorData::new(values, [rows, shape.features_per_level]),
                &device,
            ));
        }
        let points: Vec<Vec3> = (0..50)
            .map(|i| {
                let s = i as f32;
                Vec3::new(0.31 + 0.0613 * s, 0.41 + 0.0371 * s, 0.11 + 0.0291 * s)
            })
            .collect();
        let eval = SdfEvaluator::new(&net, Some(shape)).unwrap().unwrap();
        let (v, g) = eval.sdf_and_gradient(&points);
        // burn: the same as `TrainedMap`'s autodiff path.
        let flat: Vec<f32> = points.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
        let p = Tensor::<2>::from_data(TensorData::new(flat, [points.len(), 3]), &device)
            .autodiff()
            .require_grad();
        let x = net.encode(&config.encoding, &points, Some(p.clone()), &device);
        let y = net.forward(x);
        let sdf = y.slice([0..points.len(), 0..1]).reshape([points.len()]);
        let grads = sdf.clone().sum().backward();
        let bv = sdf.inner().into_data().try_into_vec_as::<f32>().unwrap();
        let bg = p
            .grad(&grads)
            .unwrap()
            .reshape([3 * points.len()])
            .into_data()
            .try_into_vec_as::<f32>()
            .unwrap();
        let scale = bg.iter().fold(0.0f32, |m, x| m.max(x.abs()));
        assert!(scale > 1e-2, "gradients too small to compare: {scale}");
        for k in 0..points.len() {
            assert!(
                (v[k] - bv[k]).abs() < 1e-4,
                "value {k}: {} vs {}",
                v[k],
                bv[k]
            );
            for a in 0..3 {
                let (ours, theirs) = (g[k][a], bg[3 * k + a]);
                assert!(
                    (ours - theirs).abs() < 1e-4 * scale.max(1.0),
                    "gradient {k}.{a}: {ours} vs {theirs}"
                );
            }
        }
        // No hash grid: no evaluator.
        let positional = MapConfig {
            encoding: EncodingConfig::Positional { frequencies: 4 },
            ..config
        };
        let net = FieldNet::new(&positional, &device);
        assert!(SdfEvaluator::new(&net, None).unwrap().is_none());
    }
}
