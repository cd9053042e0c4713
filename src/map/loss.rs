//! [`map_loss`]: SDF mean squared error plus a per-sample contrastive loss weighted by a
//! softmax of the SDF targets, against the batch's targets (same-object negatives masked out)
//! or against every target of the training data.

use burn::tensor::Tensor;
use burn::tensor::activation::log_softmax;

/// Additive mask value of a masked logit.
const MASKED: f32 = -1.0e9;

/// Weights of the contrastive rows: `softmax(-|d_i| / temperature_m)` over the targets `d`
/// (points near a surface, whose semantic target is reliable, count most). Sums to 1.
pub fn sdf_softmax_weights(sdf_targets_m: &[f32], temperature_m: f32) -> Vec<f32> {
    let logits: Vec<f64> = sdf_targets_m
        .iter()
        .map(|d| -f64::from(d.abs()) / f64::from(temperature_m))
        .collect();
    let max = logits.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let exp: Vec<f64> = logits.iter().map(|l| (l - max).exp()).collect();
    let sum: f64 = exp.iter().sum();
    exp.iter().map(|e| (e / sum) as f32).collect()
}

/// The additive logit mask (`n * n`, row-major) over the samples' target classes (the
/// trainer passes the index of each sample's target text): 0 on the diagonal and between
/// different classes, a large negative value between two different samples of the same class
/// (those are not negatives of each other).
pub fn contrastive_mask(objects: &[u32]) -> Vec<f32> {
    let n = objects.len();
    let mut m = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            if i != j && objects[i] == objects[j] {
                m[i * n + j] = MASKED;
            }
        }
    }
    m
}

/// The loss and its parts (each a one-element tensor).
#[derive(Clone, Debug)]
pub struct LossParts {
    /// `sdf_weight * sdf + semantic_weight * semantic`.
    pub total: Tensor<1>,
    /// Mean squared SDF error, m^2.
    pub sdf: Tensor<1>,
    /// Weighted contrastive cross-entropy, nats.
    pub semantic: Tensor<1>,
}

/// The one-hot rows (`m * k`, row-major) that put sample `i`'s positive at column
/// `target[i]`: the `positives` of [`map_loss`] when its targets are the `k` distinct targets
/// of the training data rather than the batch's own.
pub fn one_hot(target: &[u32], k: usize) -> Vec<f32> {
    let mut m = vec![0.0; target.len() * k];
    for (i, &t) in target.iter().enumerate() {
        if let Some(v) = m.get_mut(i * k + t as usize) {
            *v = 1.0;
        }
    }
    m
}

/// The USA-Net loss.
///
/// `semantic = sum_i w_i * CE_i`, `CE_i = -sum_j P_ij log softmax_j(cos(p_i, t_j) / temperature
/// + mask_ij)`, where `p_i` is predicted embedding `i`, `t_j` target embedding `j`
/// (normalised here) and `P` the positives (the identity when the targets are the batch's own,
/// the paper's in-batch contrastive loss; one-hot rows of each sample's target among all
/// targets otherwise); `sdf = mean (pred - target)^2`.
///
/// # Shapes
/// - `pred_sdf`, `target_sdf`: `[n]`
/// - `pred_embedding`: `[m, e]`, `target_embedding`: `[k, e]`, `mask`, `positives`: `[m, k]`,
///   `weights`: `[m]`
#[allow(clippy::too_many_arguments)]
pub fn map_loss(
    pred_sdf: Tensor<1>,
    target_sdf: Tensor<1>,
    pred_embedding: Tensor<2>,
    target_embedding: Tensor<2>,
    mask: Tensor<2>,
    positives: Tensor<2>,
    weights: Tensor<1>,
    temperature: f32,
    sdf_weight: f32,
    semantic_weight: f32,
) -> LossParts {
    let sdf = (pred_sdf - target_sdf).powi_scalar(2).mean();
    let normalize = |x: Tensor<2>| {
        let norm = x.clone().powi_scalar(2).sum_dim(1).sqrt().clamp_min(1e-12);
        x / norm
    };
    let p = normalize(pred_embedding);
    let t = normalize(target_embedding);
    let [m, _] = p.dims();
    let logits = p.matmul(t.transpose()) / temperature + mask;
    let logp = log_softmax(logits, 1);
    let diag = (logp * positives).sum_dim(1).reshape([m]);
    let semantic = (diag * weights).sum().neg();
    let total = sdf.clone() * sdf_weight + semantic.clone() * semantic_weight;
    LossParts {
        total,
        sdf,
        semantic,
    }
}
