//! Sentence pooling: masked mean over tokens, then L2 normalisation.

use burn::tensor::{Int, Tensor};

/// Mean of the token states weighted by the attention mask (padding excluded), then scaled
/// to unit L2 norm — sentence-transformers' `Pooling(mean)` + `Normalize`.
///
/// Denominators are clamped as there (token count >= 1e-9, norm >= 1e-12).
///
/// # Shapes
/// - `hidden`: `[batch, seq, dim]`
/// - `attention_mask`: `[batch, seq]`, 1 at real tokens, 0 at padding
/// - output: `[batch, dim]`
pub fn masked_mean_normalized(hidden: Tensor<3>, attention_mask: Tensor<2, Int>) -> Tensor<2> {
    let [batch, seq, dim] = hidden.dims();
    let mask = attention_mask.float().reshape([batch, seq, 1]);
    let summed = (hidden * mask.clone()).sum_dim(1).reshape([batch, dim]);
    let counts = mask.sum_dim(1).reshape([batch, 1]).clamp_min(1e-9);
    let mean = summed / counts;
    let norm = mean
        .clone()
        .powi_scalar(2)
        .sum_dim(1)
        .sqrt()
        .clamp_min(1e-12);
    mean / norm
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Device, TensorData};

    #[test]
    fn padding_is_excluded_and_output_is_unit() {
        let device = Device::flex();
        // Batch of one: tokens (3,4) and (1,0) are real, the third (100,100) is padding.
        let hidden = Tensor::<3>::from_data(
            TensorData::new(vec![3.0f32, 4.0, 1.0, 0.0, 100.0, 100.0], [1, 3, 2]),
            &device,
        );
        let mask = Tensor::<2, Int>::from_data(TensorData::new(vec![1i64, 1, 0], [1, 3]), &device);
        let out: Vec<f32> = masked_mean_normalized(hidden, mask)
            .into_data()
            .try_into_vec_as::<f32>()
            .unwrap();
        // mean = (2, 2) -> normalised (1/sqrt2, 1/sqrt2)
        let r = std::f32::consts::FRAC_1_SQRT_2;
        assert!(
            (out[0] - r).abs() < 1e-6 && (out[1] - r).abs() < 1e-6,
            "{out:?}"
        );
    }
}
