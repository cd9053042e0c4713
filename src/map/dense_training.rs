//! [`DenseTraining`]: the field network's training step on the CPU, outside burn's graph.
//!
//! The network ([`FieldNet`]'s linear layers with ReLU between them), the loss of
//! [`map_loss`](super::map_loss) and their gradients written out by hand: one `gemm` call per
//! matrix product of the forward and backward passes (the kernels burn's flex backend calls,
//! cut into blocks on the rayon pool), the bias additions, ReLU masks and the loss's softmax
//! in single passes over plain buffers, and one fused pass of burn's Adam
//! ([`AdamTensor`]) per tensor. Through burn's autodiff graph the paper network's step took
//! 105 ms of network pass on the apartment; this takes 64 ms (BENCHMARKS.md "Faster maps").
//!
//! What the loss reads decides what is computed: the SDF column for every sample, the
//! embedding only for the first `m` (contrastive) rows, as
//! [`FieldNet::forward_sdf_and_head`] does.
//!
//! Results do not depend on the thread count: `gemm` splits its output, not its sums, and
//! every other reduction runs in a fixed order.

use burn::module::Param;
use burn::tensor::{Device, Tensor, TensorData};
use gemm::Parallelism;
use rayon::prelude::*;

use super::adam::AdamTensor;
use super::{FieldNet, MapError};

/// Products of at least this many multiply-adds run on the rayon pool (burn flex's rule).
const PARALLEL_MACS: usize = 192 * 192 * 192;
/// Smallest norm an embedding is divided by (as [`map_loss`](super::map_loss)).
const MIN_NORM: f32 = 1e-12;

/// One linear layer: `weight` row-major `[inputs, outputs]` (burn's `Linear` layout), `bias`.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct DenseLayer {
    /// Inputs.
    pub inputs: usize,
    /// Outputs.
    pub outputs: usize,
    /// `[inputs, outputs]`.
    pub weight: AdamTensor,
    /// `[outputs]`.
    pub bias: AdamTensor,
}

/// What the loss of one batch compares the network's outputs with (see
/// [`map_loss`](super::map_loss)).
#[derive(Clone, Debug, PartialEq)]
pub(super) struct LossTargets<'a> {
    /// SDF target of every sample, metres.
    pub sdf_m: &'a [f32],
    /// Contrastive rows `m` (the first `m` samples).
    pub contrastive: usize,
    /// Target embeddings (not yet normalised): `[k, e]`, or with `in_batch` the distinct
    /// targets `[d, e]`.
    pub targets: &'a [f32],
    /// In-batch negatives: for each of the `m` samples, its row of `targets` (its text).
    /// Column `j` of the logits is then sample `j`, each row's positive is its own column and
    /// the other samples of its text are masked; `mask` and `positives` are not read (may be
    /// empty) and the loss is computed per text ([`in_batch_semantic`]). `None`: the logits
    /// are against the `k` rows of `targets`, with `mask` and `positives`.
    pub in_batch: Option<&'a [u32]>,
    /// `[m, k]`, added to the logits.
    pub mask: &'a [f32],
    /// `[m, k]`, the positive targets of each row.
    pub positives: &'a [f32],
    /// `[m]`, each row's weight.
    pub weights: &'a [f32],
    /// Softmax temperature.
    pub temperature: f32,
    /// Weight of the SDF term.
    pub sdf_weight: f32,
    /// Weight of the semantic term.
    pub semantic_weight: f32,
}

/// The losses of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct DenseLosses {
    /// `sdf_weight * sdf + semantic_weight * semantic`.
    pub total: f32,
    /// Mean squared SDF error.
    pub sdf: f32,
    /// Weighted contrastive cross-entropy.
    pub semantic: f32,
}

/// The network's layers and their Adam state while training on the CPU.
#[derive(Clone, Debug, PartialEq)]
pub struct DenseTraining {
    pub(super) layers: Vec<DenseLayer>,
    /// Adam steps taken.
    steps: u64,
    /// Per layer, its input rows of the last forward pass (`activations[0]` = the input).
    activations: Vec<Vec<f32>>,
}

impl DenseTraining {
    /// The layers of `net`, with fresh moments, after `steps` Adam steps.
    ///
    /// # Errors
    /// [`MapError::Readback`] when a weight cannot be read.
    pub fn from_net(net: &FieldNet, steps: u64) -> Result<Self, MapError> {
        let read = |t: Tensor<1>| {
            t.into_data()
                .try_into_vec_as::<f32>()
                .map_err(|e| MapError::Readback {
                    message: format!("network weights: {e:?}"),
                })
        };
        let mut layers = Vec::with_capacity(net.layers.len());
        for l in &net.layers {
            let [inputs, outputs] = l.weight.val().dims();
            let weight = read(l.weight.val().reshape([inputs * outputs]))?;
            let bias = match &l.bias {
                Some(b) => read(b.val())?,
                None => vec![0.0; outputs],
            };
            layers.push(DenseLayer {
                inputs,
                outputs,
                weight: AdamTensor::new(weight),
                bias: AdamTensor::new(bias),
            });
        }
        Ok(Self {
            layers,
            steps,
            activations: Vec::new(),
        })
    }

    /// Writes the layers' values into `net` (whose layers have the same shapes), on `device`.
    pub fn write_into(&self, net: &mut FieldNet, device: &Device) {
        for (l, d) in net.layers.iter_mut().zip(&self.layers) {
            l.weight = Param::from_tensor(Tensor::<2>::from_data(
                TensorData::new(d.weight.value.clone(), [d.inputs, d.outputs]),
                device,
            ));
            l.bias = Some(Param::from_tensor(Tensor::<1>::from_data(
                TensorData::new(d.bias.value.clone(), [d.outputs]),
                device,
            )));
        }
    }

    /// Every tensor with moments, in a fixed order (per layer: weight, bias).
    pub(super) fn tensors_mut(&mut self) -> impl Iterator<Item = &mut AdamTensor> {
        self.layers
            .iter_mut()
            .flat_map(|l| [&mut l.weight, &mut l.bias])
    }

    /// Every tensor with moments, in the order of [`DenseTraining::tensors_mut`].
    pub(super) fn tensors(&self) -> impl Iterator<Item = &AdamTensor> {
        self.layers.iter().flat_map(|l| [&l.weight, &l.bias])
    }

    /// One step on the encoded batch `x` (`[n, inputs]`, row-major) at learning rate `lr`:
    /// [`DenseTraining::gradients`], then [`DenseTraining::apply`].
    ///
    /// # Errors
    /// As [`DenseTraining::gradients`].
    #[cfg(test)]
    pub(super) fn step(
        &mut self,
        x: Vec<f32>,
        targets: &LossTargets<'_>,
        input_gradient: bool,
        lr: f32,
    ) -> Result<(DenseLosses, Option<Vec<f32>>), MapError> {
        let out = self.gradients(x, targets, input_gradient)?;
        self.apply(lr);
        Ok(out)
    }

    /// Forward, loss and backward on the encoded batch `x` (`[n, inputs]`, row-major): the
    /// losses and, with `input_gradient`, the loss's gradient with respect to `x`. The
    /// layers' gradients wait for [`DenseTraining::apply`].
    ///
    /// # Errors
    /// [`MapError::InvalidConfig`] when a length does not fit the network or the batch.
    pub(super) fn gradients(
        &mut self,
        x: Vec<f32>,
        targets: &LossTargets<'_>,
        input_gradient: bool,
    ) -> Result<(DenseLosses, Option<Vec<f32>>), MapError> {
        let n = targets.sdf_m.len();
        self.check(&x, targets)?;
        let (sdf, emb) = self.forward(x, targets.contrastive);
        let (losses, d_sdf, d_emb) = loss_and_gradient(&sdf, &emb, targets);
        let dx = self.backward(n, targets.contrastive, &d_sdf, &d_emb, input_gradient);
        Ok((losses, dx))
    }

    /// One Adam step at `lr` with the gradients of the last [`DenseTraining::gradients`].
    pub(super) fn apply(&mut self, lr: f32) {
        self.steps += 1;
        let steps = self.steps;
        let tensors: Vec<&mut AdamTensor> = self.tensors_mut().collect();
        tensors.into_par_iter().for_each(|t| t.adam(steps, lr));
    }

    fn check(&self, x: &[f32], t: &LossTargets<'_>) -> Result<(), MapError> {
        let (Some(first), Some(last)) = (self.layers.first(), self.layers.last()) else {
            return Err(MapError::config("layers", "the network has no layer"));
        };
        let n = t.sdf_m.len();
        let m = t.contrastive;
        let e = last.outputs.saturating_sub(1);
        let rows = t.targets.len().checked_div(e).unwrap_or(0);
        let contrast_ok = match t.in_batch {
            Some(texts) => texts.len() == m && texts.iter().all(|&r| (r as usize) < rows),
            None => t.mask.len() == m * rows && t.positives.len() == m * rows,
        };
        let ok = x.len() == n * first.inputs
            && m <= n
            && e > 0
            && t.targets.len() == rows * e
            && contrast_ok
            && t.weights.len() == m
            && self.layers.windows(2).all(|w| w[0].outputs == w[1].inputs);
        if ok {
            Ok(())
        } else {
            Err(MapError::config(
                "samples_per_batch",
                format!(
                    "a batch of {n} samples ({m} contrastive, {} inputs each) does not fit the \
                     network's shapes",
                    x.len() / n.max(1)
                ),
            ))
        }
    }

    /// Runs the network on `x`, keeping each layer's input; returns the SDF of every row and
    /// the embedding `[m, e]` of the first `m`.
    fn forward(&mut self, x: Vec<f32>, m: usize) -> (Vec<f32>, Vec<f32>) {
        let n = x.len() / self.layers[0].inputs.max(1);
        self.activations.clear();
        self.activations.push(x);
        let (last, hidden) = self
            .layers
            .split_last()
            .map_or((None, &[][..]), |(l, h)| (Some(l), h));
        for l in hidden {
            let input = &self.activations[self.activations.len() - 1];
            let mut out = vec![0.0f32; n * l.outputs];
            matmul(
                n,
                l.outputs,
                l.inputs,
                input,
                false,
                &l.weight.value,
                false,
                &mut out,
                false,
            );
            out.par_chunks_mut(l.outputs).for_each(|row| {
                for (o, b) in row.iter_mut().zip(&l.bias.value) {
                    *o = (*o + b).max(0.0);
                }
            });
            self.activations.push(out);
        }
        let Some(last) = last else {
            return (Vec::new(), Vec::new());
        };
        let h = &self.activations[self.activations.len() - 1];
        let (d, out) = (last.inputs, last.outputs);
        // The first m rows: every output.
        let mut head = vec![0.0f32; m * out];
        matmul(
            m,
            out,
            d,
            &h[..m * d],
            false,
            &last.weight.value,
            false,
            &mut head,
            false,
        );
        // The other rows: the SDF column only.
        let w_sdf: Vec<f32> = (0..d).map(|r| last.weight.value[r * out]).collect();
        let mut sdf = vec![0.0f32; n];
        matmul(
            n - m,
            1,
            d,
            &h[m * d..n * d],
            false,
            &w_sdf,
            false,
            &mut sdf[m..],
            false,
        );
        for (i, s) in sdf.iter_mut().enumerate() {
            *s += if i < m { head[i * out] } else { 0.0 } + last.bias.value[0];
        }
        let e = out - 1;
        let mut emb = vec![0.0f32; m * e];
        for (dst, src) in emb.chunks_exact_mut(e).zip(head.chunks_exact(out)) {
            for ((o, v), b) in dst.iter_mut().zip(&src[1..]).zip(&last.bias.value[1..]) {
                *o = v + b;
            }
        }
        (sdf, emb)
    }

    /// Gradients of every layer from `d_sdf` (`[n]`) and `d_emb` (`[m, e]`) into the tensors'
    /// `grad`; the input gradient when asked.
    fn backward(
        &mut self,
        n: usize,
        m: usize,
        d_sdf: &[f32],
        d_emb: &[f32],
        input_gradient: bool,
    ) -> Option<Vec<f32>> {
        let layers = self.layers.len();
        let last = layers.checked_sub(1)?;
        let (d, out) = (self.layers[last].inputs, self.layers[last].outputs);
        let h = &self.activations[last];
        // The last layer's output gradient for the first m rows: [d_sdf, d_emb].
        let mut d_head = vec![0.0f32; m * out];
        for (i, row) in d_head.chunks_exact_mut(out).enumerate() {
            row[0] = d_sdf[i];
            row[1..].copy_from_slice(&d_emb[i * (out - 1)..(i + 1) * (out - 1)]);
        }
        {
            let l = &mut self.layers[last];
            // grad W = h[:m]^T d_head, then the SDF column of the other rows.
            matmul(
                d,
                out,
                m,
                &h[..m * d],
                true,
                &d_head,
                false,
                &mut l.weight.grad,
                false,
            );
            let mut column = vec![0.0f32; d];
            matmul(
                d,
                1,
                n - m,
                &h[m * d..n * d],
                true,
                &d_sdf[m..],
                false,
                &mut column,
                false,
            );
            for (r, c) in column.iter().enumerate() {
                l.weight.grad[r * out] += c;
            }
            column_sums(&d_head, out, &mut l.bias.grad);
            l.bias.grad[0] += d_sdf[m..].iter().sum::<f32>();
        }
        // The gradient of the last layer's input.
        let mut d_h = vec![0.0f32; n * d];
        {
            let l = &self.layers[last];
            matmul(
                m,
                d,
                out,
                &d_head,
                false,
                &l.weight.value,
                true,
                &mut d_h[..m * d],
                false,
            );
            let w = &l.weight.value;
            d_h[m * d..]
                .par_chunks_mut(d)
                .enumerate()
                .for_each(|(i, row)| {
                    let g = d_sdf[m + i];
                    for (r, v) in row.iter_mut().enumerate() {
                        *v = g * w[r * out];
                    }
                });
        }
        for li in (0..last).rev() {
            // d_h is the gradient of layer li's output (after its ReLU).
            let out_act = &self.activations[li + 1];
            d_h.par_iter_mut()
                .zip(out_act.par_iter())
                .for_each(|(g, a)| {
                    if *a <= 0.0 {
                        *g = 0.0;
                    }
                });
            let input = &self.activations[li];
            let (inputs, outputs) = (self.layers[li].inputs, self.layers[li].outputs);
            let l = &mut self.layers[li];
            matmul(
                inputs,
                outputs,
                n,
                input,
                true,
                &d_h,
                false,
                &mut l.weight.grad,
                false,
            );
            column_sums(&d_h, outputs, &mut l.bias.grad);
            if li > 0 || input_gradient {
                let mut d_in = vec![0.0f32; n * inputs];
                matmul(
                    n,
                    inputs,
                    outputs,
                    &d_h,
                    false,
                    &l.weight.value,
                    true,
                    &mut d_in,
                    false,
                );
                d_h = d_in;
            }
        }
        input_gradient.then_some(d_h)
    }
}

/// The loss of [`map_loss`](super::map_loss) and its gradient with respect to the SDF and the
/// (unnormalised) embedding.
fn loss_and_gradient(
    sdf: &[f32],
    emb: &[f32],
    t: &LossTargets<'_>,
) -> (DenseLosses, Vec<f32>, Vec<f32>) {
    let n = sdf.len();
    let m = t.contrastive;
    let e = emb.len().checked_div(m).unwrap_or(0);
    let rows = t.targets.len().checked_div(e).unwrap_or(0);
    let mut sdf_loss = 0.0f32;
    let mut d_sdf = vec![0.0f32; n];
    for ((d, p), y) in d_sdf.iter_mut().zip(sdf).zip(t.sdf_m) {
        let r = p - y;
        sdf_loss += r * r;
        *d = t.sdf_weight * 2.0 * r / n as f32;
    }
    sdf_loss /= n.max(1) as f32;
    let normalise = |rows: &[f32]| -> (Vec<f32>, Vec<f32>) {
        let mut unit = rows.to_vec();
        let mut norms = Vec::with_capacity(rows.len() / e.max(1));
        for row in unit.chunks_exact_mut(e.max(1)) {
            let norm = row.iter().map(|v| v * v).sum::<f32>().sqrt().max(MIN_NORM);
            row.iter_mut().for_each(|v| *v /= norm);
            norms.push(norm);
        }
        (unit, norms)
    };
    let (p, norms) = normalise(emb);
    let (tn, _) = normalise(t.targets);
    // [m, rows]: every contrastive sample against every target row.
    let mut by_row = vec![0.0f32; m * rows];
    matmul(m, rows, e, &p, false, &tn, true, &mut by_row, false);
    let (semantic, d_rows) = match t.in_batch {
        Some(texts) => in_batch_semantic(&by_row, rows, texts, t),
        None => dense_semantic(by_row, rows, t),
    };
    let mut d_p = vec![0.0f32; m * e];
    matmul(m, e, rows, &d_rows, false, &tn, false, &mut d_p, false);
    for ((g, u), norm) in d_p
        .chunks_exact_mut(e.max(1))
        .zip(p.chunks_exact(e.max(1)))
        .zip(&norms)
    {
        if *norm > MIN_NORM {
            let dot: f32 = g.iter().zip(u).map(|(a, b)| a * b).sum();
            for (a, b) in g.iter_mut().zip(u) {
                *a = (*a - b * dot) / norm;
            }
        } else {
            g.iter_mut().for_each(|a| *a /= MIN_NORM);
        }
    }
    let losses = DenseLosses {
        total: sdf_loss * t.sdf_weight + semantic * t.semantic_weight,
        sdf: sdf_loss,
        semantic,
    };
    (losses, d_sdf, d_p)
}

/// The contrastive term and its gradient with respect to the logits `[m, k]` (the normalised
/// embeddings against the `k` target rows, before temperature and mask), logit by logit: the
/// general form, any mask and positives.
fn dense_semantic(mut logits: Vec<f32>, k: usize, t: &LossTargets<'_>) -> (f32, Vec<f32>) {
    let m = t.contrastive;
    let mut semantic = 0.0f32;
    let mut d_logits = vec![0.0f32; m * k];
    for i in 0..m {
        let row = &mut logits[i * k..(i + 1) * k];
        for (l, mask) in row.iter_mut().zip(&t.mask[i * k..(i + 1) * k]) {
            *l = *l / t.temperature + mask;
        }
        let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let g = &mut d_logits[i * k..(i + 1) * k];
        for (e, l) in g.iter_mut().zip(row.iter()) {
            *e = (l - max).exp();
        }
        let sum: f32 = g.iter().sum();
        let lse = max + sum.ln();
        let pos = &t.positives[i * k..(i + 1) * k];
        let diag: f32 = row.iter().zip(pos).map(|(l, q)| (l - lse) * q).sum();
        semantic -= diag * t.weights[i];
        // d logp = -semantic_weight * w_i * pos; d logit = d logp - softmax * sum(d logp).
        let scale = -t.semantic_weight * t.weights[i];
        let total: f32 = pos.iter().sum::<f32>() * scale;
        for (g, q) in g.iter_mut().zip(pos) {
            *g = (scale * q - *g / sum * total) / t.temperature;
        }
    }
    (semantic, d_logits)
}

/// [`dense_semantic`] for in-batch negatives ([`LossTargets::in_batch`]), per distinct
/// target (`by_row`, `[m, rows]`) instead of per logit: row `i`'s softmax runs over its own column and every column of
/// another text, so it is a sum over the texts weighted by how many columns each has (the
/// masked columns contribute `exp(-1e9) = 0` either way). `O(m x texts)` instead of `O(m^2)`.
fn in_batch_semantic(
    by_row: &[f32],
    rows: usize,
    texts: &[u32],
    t: &LossTargets<'_>,
) -> (f32, Vec<f32>) {
    let m = t.contrastive;
    let mut counts = vec![0.0f32; rows];
    for &c in texts {
        counts[c as usize] += 1.0;
    }
    let mut semantic = 0.0f32;
    let mut d_rows = vec![0.0f32; m * rows];
    for (i, (z, d)) in by_row
        .chunks_exact(rows.max(1))
        .zip(d_rows.chunks_exact_mut(rows.max(1)))
        .enumerate()
        .take(m)
    {
        let own = texts[i] as usize;
        let own_logit = z[own] / t.temperature;
        let others = |c: usize| c != own && counts[c] > 0.0;
        let max = (0..rows)
            .filter(|&c| others(c))
            .map(|c| z[c] / t.temperature)
            .fold(own_logit, f32::max);
        let mut sum = (own_logit - max).exp();
        for c in (0..rows).filter(|&c| others(c)) {
            d[c] = (z[c] / t.temperature - max).exp();
            sum += counts[c] * d[c];
        }
        let lse = max + sum.ln();
        semantic -= (own_logit - lse) * t.weights[i];
        let scale = -t.semantic_weight * t.weights[i];
        for c in (0..rows).filter(|&c| others(c)) {
            d[c] = -(counts[c] * d[c] / sum) * scale / t.temperature;
        }
        d[own] = (scale - (own_logit - max).exp() / sum * scale) / t.temperature;
    }
    (semantic, d_rows)
}

/// `out[j] = sum_i x[i, j]` over the rows of the row-major `x` with `width` columns, summed
/// in row order.
fn column_sums(x: &[f32], width: usize, out: &mut [f32]) {
    out.iter_mut().for_each(|v| *v = 0.0);
    for row in x.chunks_exact(width) {
        for (o, v) in out.iter_mut().zip(row) {
            *o += v;
        }
    }
}

/// `c [m, n] = op(a) op(b)` (row-major; `op(a)` is `a [m, k]`, or with `a_t` the transpose of
/// a stored `[k, m]`; `op(b)` is `b [k, n]`, or with `b_t` the transpose of a stored `[n, k]`),
/// plus `c` with `accumulate`. Slices shorter than the shapes say leave `c` unchanged.
///
/// Large products are cut into [`PRODUCT_PARTS`] blocks of rows (or of columns, when `n` is the
/// longer side) that run on the rayon pool as single-threaded `gemm` calls: gemm's own
/// threading left one of the two cores idle on these tall, narrow products (measured: the
/// same time on 1 and 2 threads). The cut does not depend on the thread count.
#[allow(clippy::too_many_arguments)]
fn matmul(
    m: usize,
    n: usize,
    k: usize,
    a: &[f32],
    a_t: bool,
    b: &[f32],
    b_t: bool,
    c: &mut [f32],
    accumulate: bool,
) {
    if m == 0 || n == 0 {
        return;
    }
    if a.len() < m * k || b.len() < k * n || c.len() < m * n {
        return;
    }
    if k == 0 {
        if !accumulate {
            c[..m * n].iter_mut().for_each(|v| *v = 0.0);
        }
        return;
    }
    // (column stride, row stride) of each operand.
    let (a_cs, a_rs) = if a_t { (m, 1) } else { (1, k) };
    let (b_cs, b_rs) = if b_t { (k, 1) } else { (1, n) };
    let product = Product {
        k,
        a: a.as_ptr() as usize,
        a_cs,
        a_rs,
        b: b.as_ptr() as usize,
        b_cs,
        b_rs,
        c: c.as_mut_ptr() as usize,
        n,
        accumulate,
    };
    if m.saturating_mul(n).saturating_mul(k) < PARALLEL_MACS {
        product.block(0..m, 0..n);
    } else if m >= n {
        let rows = m.div_ceil(PRODUCT_PARTS);
        (0..PRODUCT_PARTS).into_par_iter().for_each(|p| {
            product.block(p * rows..((p + 1) * rows).min(m), 0..n);
        });
    } else {
        let cols = n.div_ceil(PRODUCT_PARTS);
        (0..PRODUCT_PARTS).into_par_iter().for_each(|p| {
            product.block(0..m, p * cols..((p + 1) * cols).min(n));
        });
    }
}

/// Blocks a large product is cut into (see [`matmul`]).
const PRODUCT_PARTS: usize = 4;

/// A checked product of [`matmul`], its operands as addresses so that blocks can be sent to
/// the pool.
struct Product {
    k: usize,
    a: usize,
    a_cs: usize,
    a_rs: usize,
    b: usize,
    b_cs: usize,
    b_rs: usize,
    /// `c`, row-major with `n` columns.
    c: usize,
    n: usize,
    accumulate: bool,
}

impl Product {
    /// Computes `c[rows, cols]`.
    fn block(&self, rows: std::ops::Range<usize>, cols: std::ops::Range<usize>) {
        if rows.is_empty() || cols.is_empty() {
            return;
        }
        let (r0, c0) = (rows.start, cols.start);
        // SAFETY: `matmul` checked that `a`, `b` and `c` hold the whole product, so every
        // element of this block's rows of op(a), columns of op(b) and block of `c` lies inside
        // its slice; blocks of one product are disjoint in `c`, which aliases neither input
        // (it was borrowed mutably), and `matmul` does not return before every block is done.
        unsafe {
            gemm::gemm(
                rows.len(),
                cols.len(),
                self.k,
                (self.c as *mut f32).add(r0 * self.n + c0),
                1,
                self.n as isize,
                self.accumulate,
                (self.a as *const f32).add(r0 * self.a_rs),
                self.a_cs as isize,
                self.a_rs as isize,
                (self.b as *const f32).add(c0 * self.b_cs),
                self.b_cs as isize,
                self.b_rs as isize,
                if self.accumulate { 1.0 } else { 0.0 },
                1.0,
                false,
                false,
                false,
                Parallelism::None,
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use burn::module::Module;
    use burn::optim::{AdamConfig, GradientsParams};

    use super::*;
    use crate::map::{MapConfig, contrastive_mask, map_loss};

    #[test]
    fn matmul_layouts() {
        // a [2, 3], b [3, 2].
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let b = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let mut c = [0.0; 4];
        matmul(2, 2, 3, &a, false, &b, false, &mut c, false);
        assert_eq!(c, [4.0, 5.0, 10.0, 11.0]);
        // a^T stored [3, 2]: the same a.
        let at = [1.0, 4.0, 2.0, 5.0, 3.0, 6.0];
        let bt = [1.0, 0.0, 1.0, 0.0, 1.0, 1.0];
        let mut c2 = [1.0; 4];
        matmul(2, 2, 3, &at, true, &bt, true, &mut c2, true);
        assert_eq!(c2, [5.0, 6.0, 11.0, 12.0]);
    }

    /// One configuration of the check against burn: three steps of the dense path and of
    /// burn's autodiff + Adam on the same network, batch and loss give the same weights.
    fn equal_to_burn(batch_negatives: bool) {
        let config = MapConfig {
            hidden_width: 32,
            layers: 3,
            embedding_dim: 8,
            ..MapConfig::usa_net()
        };
        let dev = Device::flex().autodiff();
        let mut net = FieldNet::new(&config, &dev);
        let mut ours = DenseTraining::from_net(&net, 0).unwrap();
        let mut optim = AdamConfig::new().init();
        let (n, m, e, width) = (300usize, 40usize, 8usize, 39usize);
        let x: Vec<f32> = (0..n * width)
            .map(|i| ((i * 37) % 101) as f32 / 50.0 - 1.0)
            .collect();
        let sdf: Vec<f32> = (0..n).map(|i| (i % 17) as f32 * 0.05 - 0.2).collect();
        let classes: Vec<u32> = (0..m as u32).map(|i| i % 5).collect();
        // Batch negatives: ours reads 5 distinct rows through `in_batch`, burn the m rows.
        let distinct: Vec<f32> = (0..5 * e)
            .map(|i| ((i / e) * 3 + i % e) as f32 % 7.0 - 3.0)
            .collect();
        let (targets, mask, positives, k) = if batch_negatives {
            let t: Vec<f32> = classes
                .iter()
                .flat_map(|&c| distinct[c as usize * e..(c as usize + 1) * e].to_vec())
                .collect();
            let mut eye = vec![0.0; m * m];
            (0..m).for_each(|i| eye[i * m + i] = 1.0);
            (t, contrastive_mask(&classes), eye, m)
        } else {
            let t: Vec<f32> = (0..6 * e).map(|i| ((i * 13) % 11) as f32 - 5.0).collect();
            (t, vec![0.0; m * 6], crate::map::one_hot(&classes, 6), 6)
        };
        let weights: Vec<f32> = (0..m)
            .map(|i| 1.0 / m as f32 + (i % 3) as f32 * 0.001)
            .collect();
        let lt = LossTargets {
            sdf_m: &sdf,
            contrastive: m,
            targets: if batch_negatives { &distinct } else { &targets },
            in_batch: batch_negatives.then_some(&classes[..]),
            mask: &mask,
            positives: &positives,
            weights: &weights,
            temperature: 0.1,
            sdf_weight: 1.0,
            semantic_weight: 0.7,
        };
        let t2 =
            |v: &[f32], s: [usize; 2]| Tensor::<2>::from_data(TensorData::new(v.to_vec(), s), &dev);
        let t1 = |v: &[f32]| Tensor::<1>::from_data(TensorData::new(v.to_vec(), [v.len()]), &dev);
        for step in 0..3 {
            let lr = 1e-3 * (step + 1) as f64;
            let (ps, pe) = net.forward_sdf_and_head(t2(&x, [n, width]), m);
            let loss = map_loss(
                ps,
                t1(&sdf),
                pe,
                t2(&targets, [k, e]),
                t2(&mask, [m, k]),
                t2(&positives, [m, k]),
                t1(&weights),
                0.1,
                1.0,
                0.7,
            );
            let want = loss.total.clone().into_data().try_to_vec::<f32>().unwrap()[0];
            let grads = GradientsParams::from_grads(loss.total.backward(), &net);
            net = optim.step(lr, net, grads);
            let (got, _) = ours.step(x.clone(), &lt, false, lr as f32).unwrap();
            assert!(
                (got.total - want).abs() <= 1e-4 * (1.0 + want.abs()),
                "loss {got:?} vs {want}"
            );
        }
        let theirs = DenseTraining::from_net(&net, 0).unwrap();
        let mut moved = 0;
        for (a, b) in ours.layers.iter().zip(&theirs.layers) {
            for (x, y) in a
                .weight
                .value
                .iter()
                .zip(&b.weight.value)
                .chain(a.bias.value.iter().zip(&b.bias.value))
            {
                assert!((x - y).abs() <= 2e-5, "{x} vs {y}");
                moved += 1;
            }
        }
        assert!(moved > 1000);
    }

    #[test]
    fn steps_equal_burns_autodiff_and_adam_with_vocabulary_negatives() {
        equal_to_burn(false);
    }

    #[test]
    fn steps_equal_burns_autodiff_and_adam_with_batch_negatives() {
        equal_to_burn(true);
    }

    #[test]
    fn input_gradient_matches_a_finite_difference() {
        let config = MapConfig {
            hidden_width: 16,
            layers: 3,
            embedding_dim: 4,
            ..MapConfig::usa_net()
        };
        let dev = Device::flex();
        let net = FieldNet::new(&config, &dev);
        let (n, m, width) = (20usize, 6usize, 39usize);
        let x: Vec<f32> = (0..n * width)
            .map(|i| ((i * 7) % 23) as f32 / 11.0 - 1.0)
            .collect();
        let sdf: Vec<f32> = (0..n).map(|i| i as f32 * 0.01).collect();
        let targets: Vec<f32> = (0..3 * 4).map(|i| (i % 5) as f32 - 2.0).collect();
        let classes: Vec<u32> = (0..m as u32).map(|i| i % 3).collect();
        let positives = crate::map::one_hot(&classes, 3);
        let mask = vec![0.0; m * 3];
        let weights = vec![1.0 / m as f32; m];
        let lt = LossTargets {
            sdf_m: &sdf,
            contrastive: m,
            targets: &targets,
            in_batch: None,
            mask: &mask,
            positives: &positives,
            weights: &weights,
            temperature: 0.5,
            sdf_weight: 1.0,
            semantic_weight: 1.0,
        };
        let loss_at = |x: &[f32]| {
            let mut d = DenseTraining::from_net(&net, 0).unwrap();
            let (s, emb) = d.forward(x.to_vec(), m);
            f64::from(loss_and_gradient(&s, &emb, &lt).0.total)
        };
        let mut d = DenseTraining::from_net(&net, 0).unwrap();
        let (_, dx) = d.step(x.clone(), &lt, true, 0.0).unwrap();
        let dx = dx.unwrap();
        for i in [0usize, 5, 77, 200, 600, 779] {
            let h = 1e-2f32;
            let (mut up, mut down) = (x.clone(), x.clone());
            up[i] += h;
            down[i] -= h;
            let fd = (loss_at(&up) - loss_at(&down)) / (2.0 * f64::from(h));
            assert!(
                (fd - f64::from(dx[i])).abs() <= 2e-3 * (1.0 + fd.abs()),
                "input {i}: {fd} vs {}",
                dx[i]
            );
        }
    }

    #[test]
    fn bit_identical_for_1_and_2_threads() {
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    let config = MapConfig {
                        embedding_dim: 8,
                        ..MapConfig::usa_net()
                    };
                    let net = FieldNet::new(&config, &Device::flex());
                    let mut d = DenseTraining::from_net(&net, 0).unwrap();
                    let (n, m) = (2048usize, 256usize);
                    let x: Vec<f32> = (0..n * 39)
                        .map(|i| ((i * 37) % 101) as f32 / 50.0 - 1.0)
                        .collect();
                    let sdf: Vec<f32> = (0..n).map(|i| (i % 17) as f32 * 0.05).collect();
                    let targets: Vec<f32> = (0..4 * 8).map(|i| (i % 5) as f32 - 2.0).collect();
                    let classes: Vec<u32> = (0..m as u32).map(|i| i % 4).collect();
                    let positives = crate::map::one_hot(&classes, 4);
                    let mask = vec![0.0; m * 4];
                    let weights = vec![1.0 / m as f32; m];
                    let lt = LossTargets {
                        sdf_m: &sdf,
                        contrastive: m,
                        targets: &targets,
                        in_batch: None,
                        mask: &mask,
                        positives: &positives,
                        weights: &weights,
                        temperature: 0.1,
                        sdf_weight: 1.0,
                        semantic_weight: 1.0,
                    };
                    for _ in 0..2 {
                        d.step(x.clone(), &lt, true, 1e-3).unwrap();
                    }
                    d.tensors()
                        .flat_map(|t| t.value.iter().map(|v| v.to_bits()))
                        .collect::<Vec<_>>()
                })
        };
        assert_eq!(run(1), run(2));
    }

    #[test]
    fn a_batch_that_does_not_fit_is_an_error() {
        let config = MapConfig {
            hidden_width: 8,
            layers: 2,
            embedding_dim: 4,
            ..MapConfig::usa_net()
        };
        let net = FieldNet::new(&config, &Device::flex());
        let mut d = DenseTraining::from_net(&net, 0).unwrap();
        let sdf = vec![0.0; 4];
        let lt = LossTargets {
            sdf_m: &sdf,
            contrastive: 2,
            targets: &[0.0; 4],
            in_batch: None,
            mask: &[0.0; 2],
            positives: &[1.0, 1.0],
            weights: &[0.5, 0.5],
            temperature: 0.1,
            sdf_weight: 1.0,
            semantic_weight: 1.0,
        };
        assert!(d.step(vec![0.0; 5], &lt, false, 1e-3).is_err());
        let _ = Module::num_params(&net);
    }
}
