//! [`BiasTable`]: the SDF-bias correction added to targets, tabulated over distance.

use crate::sensor::SdfBias;

use super::MapError;

/// A correction `c(d)` (metres) added to a free-space SDF target `d`, tabulated every
/// `step_m` from 0 and interpolated linearly; beyond the table the last value holds.
#[derive(Clone, Debug, PartialEq)]
pub struct BiasTable {
    step_m: f32,
    values: Vec<f32>,
}

impl BiasTable {
    /// No correction.
    pub fn none() -> Self {
        Self::constant(0.0)
    }

    /// The same correction at every distance.
    pub fn constant(correction_m: f32) -> Self {
        Self {
            step_m: 1.0,
            values: vec![correction_m],
        }
    }

    /// Tabulates `bias.correction_m` on `[0, max_m]` every `step_m`.
    ///
    /// # Errors
    /// When the bias model fails (invalid parameters) or `step_m`/`max_m` are not positive.
    pub fn from_bias(bias: &SdfBias, max_m: f32, step_m: f32) -> Result<Self, MapError> {
        if !(step_m > 0.0 && max_m > 0.0 && step_m.is_finite() && max_m.is_finite()) {
            return Err(MapError::config(
                "bias_correction",
                format!("table step {step_m} and range {max_m} must be finite and > 0"),
            ));
        }
        let n = (max_m / step_m).ceil() as usize + 1;
        let values = (0..n)
            .map(|i| {
                bias.correction_m(f64::from(i as f32 * step_m))
                    .map(|c| c as f32)
            })
            .collect::<Result<Vec<f32>, _>>()?;
        Ok(Self { step_m, values })
    }

    /// The correction at distance `distance_m` (negative distances use 0's value).
    pub fn correction(&self, distance_m: f32) -> f32 {
        let x = (distance_m.max(0.0) / self.step_m).min((self.values.len() - 1) as f32);
        let i = x.floor() as usize;
        if i + 1 >= self.values.len() {
            return self.values[self.values.len() - 1];
        }
        let t = x - i as f32;
        self.values[i] * (1.0 - t) + self.values[i + 1] * t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_holds() {
        let t = BiasTable {
            step_m: 0.5,
            values: vec![0.0, 1.0, 3.0],
        };
        assert_eq!(t.correction(0.25), 0.5);
        assert_eq!(t.correction(0.75), 2.0);
        assert_eq!(t.correction(5.0), 3.0);
        assert_eq!(BiasTable::constant(0.02).correction(1.0), 0.02);
    }
}
