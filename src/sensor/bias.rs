//! The SDF bias of noisy fused point clouds (USA-Net paper, "Estimating the SDF Bias").
//!
//! Each fused point is modelled as `C ~ N(c, sigma_C^2 I)` in 3-D around its true position `c`,
//! with `sigma_C^2 = sigma_D^2 + sigma_P^2` (depth noise plus pose noise). When `N` points of
//! the same true location lie at true distance `d` from a query point, the nearest-neighbour
//! distance is the minimum of `N` draws of `|C - q|`, which underestimates `d`; the expected
//! underestimate grows with `N`. The distance `|C - q| / sigma_C` follows a non-central chi
//! distribution with 3 degrees of freedom and non-centrality `d / sigma_C`, whose survival
//! function is closed-form, so
//! `E[min] = integral_0^inf S(r)^N dr` is computed by quadrature ([`expected_nearest_distance`]).
//!
//! [`SdfBias::from_noise`] turns a [`NoiseConfig`] and a point density into the constant
//! correction a map should add to its SDF.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use super::error::SensorError;
use super::noise::NoiseConfig;

/// Complementary error function, relative error < 1.2e-7 everywhere (Numerical Recipes'
/// Chebyshev fit `erfcc`).
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let r = t * poly.exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

/// Standard normal upper tail `P(Z > x)`.
fn normal_sf(x: f64) -> f64 {
    0.5 * erfc(x / std::f64::consts::SQRT_2)
}

/// Standard normal density.
fn normal_pdf(x: f64) -> f64 {
    (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// `P(|X| > r)` for `X ~ N(mu, I_3)`, `|mu| = lambda` (both in units of sigma), returned as
/// `ln S(r)` for accuracy when `S` is close to 1.
fn ln_survival(r: f64, lambda: f64) -> f64 {
    if lambda < 1e-6 {
        // Central chi with 3 dof: S(r) = 2 Q(r) + 2 r phi(r).
        return (2.0 * normal_sf(r) + 2.0 * r * normal_pdf(r))
            .max(f64::MIN_POSITIVE)
            .ln();
    }
    let edge = (normal_pdf(r - lambda) - normal_pdf(r + lambda)) / lambda;
    if r < lambda {
        // CDF F = P(Z > lambda - r) - P(Z > r + lambda) - edge, small here: ln(1 - F).
        let f = normal_sf(lambda - r) - normal_sf(r + lambda) - edge;
        (-f.max(0.0)).ln_1p()
    } else {
        (normal_sf(r - lambda) + normal_sf(r + lambda) + edge)
            .max(f64::MIN_POSITIVE)
            .ln()
    }
}

/// Point counts from 1 to `max_points`, `per_decade` to a decade on a log scale, without
/// repeats: the x axis of the SDF-bias curve (`usanet bias`, the demo's `bias.png`).
pub fn log_spaced_counts(max_points: u64, per_decade: f64) -> Vec<u64> {
    let decades = (max_points.max(1) as f64).log10();
    let steps = (decades * per_decade).ceil().max(1.0) as usize;
    let mut ns: Vec<u64> = (0..=steps)
        .map(|i| 10f64.powf(decades * i as f64 / steps as f64).round() as u64)
        .collect();
    ns.dedup();
    ns
}

/// Expected nearest distance (metres) from a query point to `n` points drawn from
/// `N(c, sigma_c^2 I_3)`, where `|c - q| = distance_m`.
///
/// Composite Simpson quadrature of `E[min] = integral S(r)^n dr` over the window where
/// `S^n` falls from 1 to 0 (accurate to ~1e-6 sigma).
pub fn expected_nearest_distance(
    sigma_c_m: f64,
    distance_m: f64,
    n: u64,
) -> Result<f64, SensorError> {
    if !(sigma_c_m.is_finite() && sigma_c_m > 0.0) {
        return Err(SensorError::invalid(
            "sigma_c_m",
            sigma_c_m,
            "a finite value > 0",
        ));
    }
    if !(distance_m.is_finite() && distance_m >= 0.0) {
        return Err(SensorError::invalid(
            "distance_m",
            distance_m,
            "a finite value >= 0",
        ));
    }
    if n == 0 {
        return Err(SensorError::invalid("n", n, "at least one point"));
    }
    let lambda = distance_m / sigma_c_m;
    let n = n as f64;
    // Below `lo`, S^n == 1 to double precision for any n up to 1e12 (F < 1e-28).
    let lo = (lambda - 12.0).max(0.0);
    let hi = lambda + 12.0;
    let steps = 6000usize;
    let h = (hi - lo) / steps as f64;
    let g = |r: f64| (n * ln_survival(r, lambda)).exp();
    let mut sum = g(lo) + g(hi);
    for i in 1..steps {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        sum += w * g(lo + i as f64 * h);
    }
    Ok(sigma_c_m * (lo + sum * h / 3.0))
}

/// Mean of `samples` and its standard error.
fn mean_and_standard_error(samples: &[f64]) -> (f64, f64) {
    let m = samples.len().max(1) as f64;
    let mean = samples.iter().sum::<f64>() / m;
    let var = samples.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / (m - 1.0).max(1.0);
    (mean, (var / m).sqrt())
}

/// Monte Carlo estimate of [`expected_nearest_distance`]: the mean over `trials` of the nearest
/// of `n` sampled points, and its standard error.
pub fn monte_carlo_nearest_distance(
    sigma_c_m: f64,
    distance_m: f64,
    n: u64,
    trials: u32,
    seed: u64,
) -> (f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut samples = Vec::with_capacity(trials as usize);
    for _ in 0..trials {
        let mut best = f64::INFINITY;
        for _ in 0..n {
            let x: f64 = distance_m + sigma_c_m * rng.sample::<f64, _>(StandardNormal);
            let y: f64 = sigma_c_m * rng.sample::<f64, _>(StandardNormal);
            let z: f64 = sigma_c_m * rng.sample::<f64, _>(StandardNormal);
            best = best.min((x * x + y * y + z * z).sqrt());
        }
        samples.push(best);
    }
    mean_and_standard_error(&samples)
}

/// `E[u^2 ; a < u < b]` for `u ~ N(mu, sigma^2)`, `sigma > 0`.
fn truncated_second_moment(mu: f64, sigma: f64, a: f64, b: f64) -> f64 {
    let (alpha, beta) = ((a - mu) / sigma, (b - mu) / sigma);
    let mass = normal_sf(alpha) - normal_sf(beta);
    (mu * mu + sigma * sigma) * mass + sigma * (mu + a) * normal_pdf(alpha)
        - sigma * (mu + b) * normal_pdf(beta)
}

/// `pi E[(r^2 - u^2)_+]`, `u ~ N(distance_m, sigma_m^2)`: the expected area of the surface
/// whose points (scattered along the normal by `u`) lie within `r` of a query `distance_m`
/// above it, square metres.
fn covered_area(sigma_m: f64, distance_m: f64, r: f64) -> f64 {
    let a = if sigma_m == 0.0 {
        r * r - distance_m * distance_m
    } else {
        let inside = normal_sf((-r - distance_m) / sigma_m) - normal_sf((r - distance_m) / sigma_m);
        r * r * inside - truncated_second_moment(distance_m, sigma_m, -r, r)
    };
    std::f64::consts::PI * a.max(0.0)
}

/// The surface density (points per square metre) of a cloud whose points have on average
/// `mean_neighbours` other points within `radius_m`, each point scattered along the normal by
/// `N(0, sigma_m^2)` (so two points differ by `N(0, 2 sigma_m^2)`).
pub fn surface_density_from_neighbours(mean_neighbours: f64, radius_m: f64, sigma_m: f64) -> f64 {
    mean_neighbours / covered_area(sigma_m * std::f64::consts::SQRT_2, 0.0, radius_m).max(1e-12)
}

/// Expected nearest distance (metres) from a query point `distance_m` above a surface to a
/// cloud sampled from it: points scattered over the surface as a Poisson process of
/// `points_per_m2` per square metre, each displaced along the normal by `N(0, sigma_m^2)`.
///
/// Unlike [`expected_nearest_distance`] (a fixed number of points at one location) this counts
/// every point that could be nearest, at any lateral offset: a point at lateral offset `rho`
/// and normal position `u` is within `r` when `rho^2 + u^2 <= r^2`, so
/// `P(min > r) = exp(-points_per_m2 * pi * E[(r^2 - u^2)_+])`, `u ~ N(distance_m, sigma_m^2)`
/// (closed form), and `E[min] = integral_0^inf P(min > r) dr` (Simpson). The result is below
/// `distance_m` when noise dominates and above it when the cloud is sparse.
///
/// # Errors
/// [`SensorError::InvalidParameter`] for a negative or non-finite value or a zero density.
pub fn plane_nearest_distance(
    sigma_m: f64,
    distance_m: f64,
    points_per_m2: f64,
) -> Result<f64, SensorError> {
    for (name, v) in [("sigma_m", sigma_m), ("distance_m", distance_m)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(SensorError::invalid(name, v, "a finite value >= 0"));
        }
    }
    if !(points_per_m2.is_finite() && points_per_m2 > 0.0) {
        return Err(SensorError::invalid(
            "points_per_m2",
            points_per_m2,
            "a finite density > 0",
        ));
    }
    let rate = points_per_m2 * std::f64::consts::PI;
    let survival = |r: f64| (-points_per_m2 * covered_area(sigma_m, distance_m, r)).exp();
    // Beyond `hi` the survival is below e^-40: the covered area there exceeds 40 / rate.
    let hi = (40.0 / rate + distance_m * distance_m + sigma_m * sigma_m).sqrt() + 8.0 * sigma_m;
    let steps = 8000usize;
    let h = hi / steps as f64;
    let mut sum = survival(0.0) + survival(hi);
    for i in 1..steps {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        sum += w * survival(i as f64 * h);
    }
    Ok(sum * h / 3.0)
}

/// Monte Carlo estimate of [`plane_nearest_distance`]: `trials` clouds on a disc around the
/// query's foot (radius large enough to hold every candidate), mean nearest distance and its
/// standard error.
pub fn monte_carlo_plane_nearest_distance(
    sigma_m: f64,
    distance_m: f64,
    points_per_m2: f64,
    trials: u32,
    seed: u64,
) -> (f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let radius = distance_m + 8.0 * sigma_m + 4.0 / (points_per_m2 * std::f64::consts::PI).sqrt();
    let mean_count = points_per_m2 * std::f64::consts::PI * radius * radius;
    let poisson = rand_distr::Poisson::new(mean_count).ok();
    let mut samples = Vec::with_capacity(trials as usize);
    for _ in 0..trials {
        let count = poisson.map_or(0, |p| rng.sample(p) as u64);
        let mut best = f64::INFINITY;
        for _ in 0..count {
            let rho = radius * rng.random::<f64>().sqrt();
            let u: f64 = distance_m + sigma_m * rng.sample::<f64, _>(StandardNormal);
            best = best.min((rho * rho + u * u).sqrt());
        }
        samples.push(best.min(radius));
    }
    mean_and_standard_error(&samples)
}

/// The SDF bias of a noisy surface cloud under [`plane_nearest_distance`]'s model: what the
/// map trainer's `estimated` correction uses, with the noise and density measured on its data.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceCloudBias {
    /// Point scatter along the surface normal, metres.
    pub sigma_m: f64,
    /// Points per square metre of surface.
    pub points_per_m2: f64,
}

impl SurfaceCloudBias {
    /// The expected error of a nearest-point distance whose true value is `distance_m`, as the
    /// correction to add (positive when noise makes distances short, negative when a sparse
    /// cloud makes them long).
    ///
    /// # Errors
    /// As [`plane_nearest_distance`].
    pub fn correction_m(&self, distance_m: f64) -> Result<f64, SensorError> {
        Ok(distance_m - plane_nearest_distance(self.sigma_m, distance_m, self.points_per_m2)?)
    }
}

/// An SDF-bias estimate for one noise level and point density.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SdfBias {
    /// Combined point noise `sigma_C = sqrt(sigma_D^2 + sigma_P^2)`, metres.
    pub sigma_c_m: f64,
    /// Depth part `sigma_D`, metres.
    pub sigma_d_m: f64,
    /// Pose part `sigma_P`, metres.
    pub sigma_p_m: f64,
    /// Effective number of points aggregated at one location.
    pub points: u64,
}

impl SdfBias {
    /// The estimate for a sensor with `noise`, observing surfaces at `typical_depth_m`, whose
    /// fused cloud has `points_per_m2` points per square metre of surface.
    ///
    /// `sigma_D = noise.depth.sigma_m(typical_depth_m)`; `sigma_P^2 = sigma_t^2 + (sigma_r z)^2`
    /// (translation noise plus the displacement that rotation noise causes at depth `z`);
    /// points count as "at the same location" within the Gaussian's effective area
    /// `2 pi sigma_C^2`, so `N = max(1, round(points_per_m2 * 2 pi sigma_C^2))`.
    pub fn from_noise(
        noise: &NoiseConfig,
        typical_depth_m: f64,
        points_per_m2: f64,
    ) -> Result<Self, SensorError> {
        if !(typical_depth_m.is_finite() && typical_depth_m > 0.0) {
            return Err(SensorError::invalid(
                "typical_depth_m",
                typical_depth_m,
                "a finite depth > 0",
            ));
        }
        if !(points_per_m2.is_finite() && points_per_m2 >= 0.0) {
            return Err(SensorError::invalid(
                "points_per_m2",
                points_per_m2,
                "a finite density >= 0",
            ));
        }
        noise.validate()?;
        let sigma_d = f64::from(noise.depth.sigma_m(typical_depth_m as f32));
        let st = f64::from(noise.pose.translation_sigma_m);
        let sr = f64::from(noise.pose.rotation_sigma_deg).to_radians() * typical_depth_m;
        let sigma_p = (st * st + sr * sr).sqrt();
        let sigma_c = (sigma_d * sigma_d + sigma_p * sigma_p).sqrt();
        let points = (points_per_m2 * 2.0 * std::f64::consts::PI * sigma_c * sigma_c)
            .round()
            .max(1.0) as u64;
        Ok(Self {
            sigma_c_m: sigma_c,
            sigma_d_m: sigma_d,
            sigma_p_m: sigma_p,
            points,
        })
    }

    /// The expected underestimate (metres, >= 0 up to quadrature error) of an SDF value whose
    /// true distance is `distance_m`: the correction to add. 0 when there is no noise.
    pub fn correction_m(&self, distance_m: f64) -> Result<f64, SensorError> {
        if self.sigma_c_m == 0.0 {
            return Ok(0.0);
        }
        Ok(distance_m - expected_nearest_distance(self.sigma_c_m, distance_m, self.points)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_spaced_counts_span_one_to_max_without_repeats() {
        let ns = log_spaced_counts(10_000, 20.0);
        assert_eq!((ns[0], *ns.last().unwrap()), (1, 10_000));
        assert!(ns.windows(2).all(|w| w[0] < w[1]), "{ns:?}");
        // 4 decades at 20 a decade, less the repeats among the small counts.
        assert!((60..=81).contains(&ns.len()), "{}", ns.len());
        assert!(ns.contains(&10) && ns.contains(&100) && ns.contains(&1000));
        assert_eq!(log_spaced_counts(1, 20.0), vec![1]);
    }

    #[test]
    fn erfc_known_values() {
        for (x, want) in [
            (0.0, 1.0),
            (0.5, 0.479_500_122),
            (1.0, 0.157_299_207),
            (3.0, 2.209_049_7e-5),
            (-1.0, 1.842_700_79),
        ] {
            let got = erfc(x);
            assert!(
                (got / want - 1.0).abs() < 2e-7,
                "erfc({x}) = {got}, want {want}"
            );
        }
    }

    #[test]
    fn single_point_matches_noncentral_chi_mean_and_monte_carlo() {
        // N = 1 at d = 0: mean of a chi(3) = 2 sqrt(2/pi) sigma.
        let e = expected_nearest_distance(0.01, 0.0, 1).unwrap();
        assert!(
            (e / (0.01 * 2.0 * (2.0 / std::f64::consts::PI).sqrt()) - 1.0).abs() < 1e-5,
            "{e}"
        );
        // Against Monte Carlo for several N (4 standard errors).
        for (n, trials) in [
            (1u64, 20000u32),
            (10, 8000),
            (100, 3000),
            (1000, 600),
            (10000, 150),
        ] {
            let model = expected_nearest_distance(0.01, 1.0, n).unwrap();
            let (mc, se) = monte_carlo_nearest_distance(0.01, 1.0, n, trials, n);
            assert!(
                (model - mc).abs() < 4.0 * se + 1e-6,
                "N {n}: model {model} vs MC {mc} +- {se}"
            );
        }
    }

    #[test]
    fn bias_grows_with_points_and_is_a_few_sigma() {
        let mut last = -1.0;
        for n in [1u64, 10, 100, 1000, 10000] {
            let b = 1.0 - expected_nearest_distance(0.01, 1.0, n).unwrap();
            assert!(b > last, "{n}: {b}");
            last = b;
        }
        // The min of 10^4 Gaussians along the axis sits about 3.7 sigma low.
        assert!((0.033..0.040).contains(&last), "{last}");
        assert!(expected_nearest_distance(0.0, 1.0, 1).is_err());
        assert!(expected_nearest_distance(0.01, 1.0, 0).is_err());
    }

    #[test]
    fn plane_model_matches_monte_carlo() {
        for (sigma, d, density, trials) in [
            (0.04, 0.5, 4000.0, 400u32),
            (0.04, 0.05, 4000.0, 2000),
            (0.02, 1.0, 500.0, 400),
            (0.0, 0.3, 200.0, 3000),
        ] {
            let model = plane_nearest_distance(sigma, d, density).unwrap();
            let (mc, se) = monte_carlo_plane_nearest_distance(sigma, d, density, trials, 7);
            assert!(
                (model - mc).abs() < 4.0 * se + 1e-4,
                "sigma {sigma} d {d} density {density}: model {model} vs MC {mc} +- {se}"
            );
        }
        // A noise-free sparse cloud overestimates; a dense noisy one underestimates, more
        // with more points.
        assert!(plane_nearest_distance(0.0, 0.3, 200.0).unwrap() > 0.3);
        let thin = SurfaceCloudBias {
            sigma_m: 0.04,
            points_per_m2: 1000.0,
        };
        let dense = SurfaceCloudBias {
            sigma_m: 0.04,
            points_per_m2: 8000.0,
        };
        let (a, b) = (
            thin.correction_m(0.5).unwrap(),
            dense.correction_m(0.5).unwrap(),
        );
        assert!(a > 0.0 && b > a, "{a} {b}");
        assert!(plane_nearest_distance(0.01, 1.0, 0.0).is_err());
        // Neighbour counts of a noise-free cloud: count / (pi r^2).
        let d = surface_density_from_neighbours(100.0, 0.1, 0.0);
        assert!((d - 100.0 / (std::f64::consts::PI * 0.01)).abs() < 1e-6);
        // Noise moves neighbours out of the ball: the same count means a denser surface.
        assert!(surface_density_from_neighbours(100.0, 0.1, 0.04) > d);
        assert!(plane_nearest_distance(-0.01, 1.0, 10.0).is_err());
    }

    #[test]
    fn estimator_from_noise_config() {
        let none = SdfBias::from_noise(&NoiseConfig::none(), 2.0, 1e4).unwrap();
        assert_eq!(none.correction_m(1.0).unwrap(), 0.0);
        let rs = SdfBias::from_noise(&NoiseConfig::realsense(), 2.0, 1e4).unwrap();
        // sigma_D = 0.034, sigma_P = sqrt(0.01^2 + (0.5 deg * 2 m)^2).
        let sp = (0.01f64.powi(2) + (0.5f64.to_radians() * 2.0).powi(2)).sqrt();
        assert!((rs.sigma_p_m - sp).abs() < 1e-9);
        assert!((rs.sigma_c_m - (0.034f64.powi(2) + sp * sp).sqrt()).abs() < 1e-6);
        let c = rs.correction_m(1.0).unwrap();
        let bad = SdfBias::from_noise(&NoiseConfig::realsense_bad_pose(), 2.0, 1e4).unwrap();
        assert!(bad.correction_m(1.0).unwrap() > c && c > 0.0);
        assert!(SdfBias::from_noise(&NoiseConfig::realsense(), -1.0, 1e4).is_err());
    }
}
