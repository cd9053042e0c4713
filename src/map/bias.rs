//! [`BiasTable`]: the SDF-bias correction added to targets, tabulated over distance.

use crate::sensor::{SdfBias, SurfaceCloudBias};

use super::MapError;

/// A correction `c(m)` (metres) added to a free-space SDF target, as a function of the
/// observed nearest-point distance `m` (the uncorrected target), tabulated every `step_m` from
/// 0 and interpolated linearly; beyond the table the last value holds.
///
/// Bias models give the expected error as a function of the *true* distance `d`:
/// `m(d) = d - bias(d)`. The table inverts that (`m` grows with `d`), so that
/// `m + c(m) = d`: a target observed at 3 cm above a noisy surface is corrected by what a
/// point whose nearest-point distance is *expected* to be 3 cm needs, not by the (smaller)
/// bias of a point truly 3 cm away.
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

    /// Tabulates `bias.correction_m` on `[0, 3 m]` every centimetre (the correction the
    /// trainer's `estimated` setting applies; constant beyond 3 m).
    ///
    /// # Errors
    /// When the bias model fails (invalid parameters).
    pub fn from_surface_cloud(bias: &SurfaceCloudBias) -> Result<Self, MapError> {
        Self::tabulate(3.0, 0.01, |d| bias.correction_m(d))
    }

    /// Tabulates `bias.correction_m` on `[0, max_m]` every `step_m`.
    ///
    /// # Errors
    /// When the bias model fails (invalid parameters) or `step_m`/`max_m` are not positive.
    pub fn from_bias(bias: &SdfBias, max_m: f32, step_m: f32) -> Result<Self, MapError> {
        Self::tabulate(max_m, step_m, |d| bias.correction_m(d))
    }

    fn tabulate(
        max_m: f32,
        step_m: f32,
        correction_m: impl Fn(f64) -> Result<f64, crate::sensor::SensorError>,
    ) -> Result<Self, MapError> {
        if !(step_m > 0.0 && max_m > 0.0 && step_m.is_finite() && max_m.is_finite()) {
            return Err(MapError::config(
                "bias_correction",
                format!("table step {step_m} and range {max_m} must be finite and > 0"),
            ));
        }
        // The expected observation m(d) on a grid four times finer than the table.
        let fine = step_m / 4.0;
        let n_fine = (max_m / fine).ceil() as usize + 1;
        let observed: Vec<(f32, f32)> = (0..n_fine)
            .map(|i| {
                let d = i as f32 * fine;
                correction_m(f64::from(d)).map(|c| (d - c as f32, d))
            })
            .collect::<Result<_, _>>()?;
        let n = (max_m / step_m).ceil() as usize + 1;
        let mut k = 0;
        let values = (0..n)
            .map(|j| {
                let m = j as f32 * step_m;
                // The last grid interval whose start is at or below m (m(d) is increasing).
                while k + 1 < observed.len() && observed[k + 1].0 <= m {
                    k += 1;
                }
                let (m0, d0) = observed[k];
                let d = match observed.get(k + 1) {
                    Some(&(m1, d1)) if m >= m0 && m1 > m0 => d0 + (d1 - d0) * (m - m0) / (m1 - m0),
                    // Below m(0): the point is most likely on the surface.
                    _ if m < m0 => 0.0,
                    _ => d0 + (m - m0),
                };
                d - m
            })
            .collect::<Vec<f32>>();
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

/// Radius of the neighbour counts behind the density estimate, metres.
const DENSITY_RADIUS_M: f64 = 0.15;

/// Measures what the `estimated` correction needs on the training data: the point scatter
/// `sigma_C` of `noise` at the data's median observation depth, and the median surface
/// density of `clouds` (the clouds the targets are taken from: the global cloud, or a few
/// batch clouds), from neighbour counts within 15 cm of up to 1000 points of each.
///
/// # Errors
/// When the noise model is invalid or the clouds hold fewer than two points.
pub(crate) fn measure_surface_bias(
    noise: &crate::sensor::NoiseConfig,
    data: &dyn super::TrainingData,
    clouds: &[&[crate::math::Vec3]],
) -> Result<SurfaceCloudBias, MapError> {
    let mut depths: Vec<f32> = (0..data.frame_count())
        .flat_map(|f| {
            let fr = data.frame(f);
            let stride = (fr.points.len() / 64).max(1);
            fr.points
                .iter()
                .step_by(stride)
                .map(move |p| p.distance(fr.origin))
        })
        .collect();
    depths.sort_by(f32::total_cmp);
    let depth = depths.get(depths.len() / 2).copied().unwrap_or(0.0);
    if depth.is_nan() || depth <= 0.0 {
        return Err(MapError::Data {
            message: format!("{}: no valid depth to estimate the SDF bias", data.source()),
        });
    }
    let sigma_m = SdfBias::from_noise(noise, f64::from(depth), 1.0)?.sigma_c_m;
    let mut counts: Vec<usize> = Vec::new();
    for cloud in clouds {
        if cloud.len() < 2 {
            continue;
        }
        let tree = super::KdTree::new(cloud);
        let stride = (cloud.len() / 1000).max(1);
        counts.extend(cloud.iter().step_by(stride).map(|p| {
            tree.count_within(*p, DENSITY_RADIUS_M as f32)
                .saturating_sub(1)
        }));
    }
    counts.sort_unstable();
    let Some(&median) = counts.get(counts.len() / 2) else {
        return Err(MapError::Data {
            message: format!("{}: too few points to estimate the SDF bias", data.source()),
        });
    };
    let points_per_m2 = crate::sensor::surface_density_from_neighbours(
        median.max(1) as f64,
        DENSITY_RADIUS_M,
        sigma_m,
    );
    Ok(SurfaceCloudBias {
        sigma_m,
        points_per_m2,
    })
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

    #[test]
    fn tabulation_inverts_the_expected_observation() {
        // A model whose observations are 0.8 d + 0.01 (d > 0): the table must map an
        // observed m back to d = (m - 0.01) / 0.8, i.e. c(m) = d - m.
        let t = BiasTable::tabulate(3.0, 0.01, |d| {
            Ok(if d > 0.0 { 0.2 * d - 0.01 } else { 0.0 })
        })
        .unwrap();
        for m in [0.05f32, 0.3, 1.0, 2.0] {
            let d = (m - 0.01) / 0.8;
            assert!(
                (t.correction(m) - (d - m)).abs() < 1e-3,
                "m {m}: {}",
                t.correction(m)
            );
        }
        // No bias: no correction anywhere.
        let zero = BiasTable::tabulate(1.0, 0.01, |_| Ok(0.0)).unwrap();
        assert!((0..100).all(|i| zero.correction(i as f32 * 0.01).abs() < 1e-6));
    }
}
