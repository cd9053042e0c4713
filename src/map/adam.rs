//! Adam as burn's `AdamConfig` defaults apply it (beta1 0.9, beta2 0.999, epsilon 1e-5, no
//! weight decay), in burn's order of operations, fused into one pass over a tensor: what the
//! CPU training step ([`DenseTraining`](super::dense_training::DenseTraining)) and the
//! hash-grid tables ([`GridTraining`](super::grid_training::GridTraining)) update with.

/// First-moment decay.
const BETA_1: f32 = 0.9;
/// Second-moment decay.
const BETA_2: f32 = 0.999;
/// Epsilon.
const EPSILON: f32 = 1e-5;

/// The scalars of one Adam step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct AdamStep {
    combined_factor: f32,
    eps: f32,
    lr: f32,
}

impl AdamStep {
    /// Step number `time` (1-based) at learning rate `lr`.
    pub fn new(time: u64, lr: f32) -> Self {
        let time = i32::try_from(time).unwrap_or(i32::MAX);
        let bias_correction2_sqrt = (1.0 - BETA_2.powi(time)).sqrt();
        Self {
            combined_factor: bias_correction2_sqrt / (1.0 - BETA_1.powi(time)),
            eps: EPSILON * bias_correction2_sqrt,
            lr,
        }
    }

    /// Updates `value` and its moments with `grad` (equal lengths; extra elements of a
    /// longer slice are left alone).
    pub fn apply(
        &self,
        value: &mut [f32],
        moment_1: &mut [f32],
        moment_2: &mut [f32],
        grad: &[f32],
    ) {
        for (((p, m), v), g) in value.iter_mut().zip(moment_1).zip(moment_2).zip(grad) {
            *m = *m * BETA_1 + *g * (1.0 - BETA_1);
            *v = *v * BETA_2 + (*g * *g) * (1.0 - BETA_2);
            *p -= (*m * self.combined_factor) / (v.sqrt() + self.eps) * self.lr;
        }
    }
}

/// One tensor and its Adam moments.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct AdamTensor {
    /// The values.
    pub value: Vec<f32>,
    /// First moments.
    pub moment_1: Vec<f32>,
    /// Second moments.
    pub moment_2: Vec<f32>,
    /// The gradient of the current step (each step overwrites it).
    pub grad: Vec<f32>,
}

impl AdamTensor {
    /// `value` with zero moments.
    pub fn new(value: Vec<f32>) -> Self {
        let n = value.len();
        Self {
            value,
            moment_1: vec![0.0; n],
            moment_2: vec![0.0; n],
            grad: vec![0.0; n],
        }
    }

    /// Sets the moments; `false` (and nothing changed) when a length differs.
    pub fn set_moments(&mut self, moment_1: Vec<f32>, moment_2: Vec<f32>) -> bool {
        if moment_1.len() != self.value.len() || moment_2.len() != self.value.len() {
            return false;
        }
        self.moment_1 = moment_1;
        self.moment_2 = moment_2;
        true
    }

    /// Adam step number `time` (1-based) at `lr` with `self.grad`, on the calling thread.
    pub fn adam(&mut self, time: u64, lr: f32) {
        AdamStep::new(time, lr).apply(
            &mut self.value,
            &mut self.moment_1,
            &mut self.moment_2,
            &self.grad,
        );
    }
}
