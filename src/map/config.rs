//! [`MapConfig`]: how a USA-Net map is built and trained.

use serde::{Deserialize, Serialize};

use super::MapError;
use super::hash_grid::HashGridShape;

/// The input encoding of points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum EncodingConfig {
    /// NeRF encoding `[x, sin(2^k x), cos(2^k x)]`, `k = 0..frequencies` (USA-Net's choice;
    /// 6 frequencies give 39 inputs).
    Positional {
        /// Number of frequencies [6].
        frequencies: usize,
    },
    /// Multiresolution hash grid (Instant-NGP / CLIP-Fields) in world coordinates: `levels`
    /// levels of `features_per_level` learned features, cell sizes geometric from
    /// `coarsest_cell_m` to `finest_cell_m`, each level a table of `2^log2_table_size` rows,
    /// trilinear interpolation; `levels * features_per_level` inputs. Defaults (what
    /// [`EncodingConfig::hash_grid`] gives, chosen by measurement, see BENCHMARKS.md): 12
    /// levels, 2 features, 2^17 rows, 1 m to 2 cm.
    HashGrid {
        /// Levels [12].
        levels: usize,
        /// Features per level [2].
        features_per_level: usize,
        /// log2 of the rows of each level's table [17: in the apartment's 220 m^3 the levels
        /// finer than ~12 cm then share rows less; 2^14 gave 4.4 cm SDF error where 2^17 gave
        /// 3.8 cm at equal steps].
        log2_table_size: u32,
        /// Cell edge of the coarsest level, metres [1.0].
        coarsest_cell_m: f32,
        /// Cell edge of the finest level, metres [0.02].
        finest_cell_m: f32,
    },
}

impl Default for EncodingConfig {
    fn default() -> Self {
        Self::Positional { frequencies: 6 }
    }
}

impl EncodingConfig {
    /// The hash grid with its default values (see [`EncodingConfig::HashGrid`]).
    pub fn hash_grid() -> Self {
        Self::HashGrid {
            levels: 12,
            features_per_level: 2,
            log2_table_size: 17,
            coarsest_cell_m: 1.0,
            finest_cell_m: 0.02,
        }
    }

    /// Width of the encoded input.
    pub fn width(&self) -> usize {
        match self {
            Self::Positional { frequencies } => 3 + 6 * frequencies,
            Self::HashGrid {
                levels,
                features_per_level,
                ..
            } => levels * features_per_level,
        }
    }

    /// The hash grid's shape, for a hash-grid encoding.
    pub fn hash_grid_shape(&self) -> Option<HashGridShape> {
        match *self {
            Self::Positional { .. } => None,
            Self::HashGrid {
                levels,
                features_per_level,
                log2_table_size,
                coarsest_cell_m,
                finest_cell_m,
            } => Some(HashGridShape {
                levels,
                features_per_level,
                log2_table_size,
                coarsest_cell_m,
                finest_cell_m,
            }),
        }
    }

    fn validate(&self) -> Result<(), MapError> {
        match *self {
            Self::Positional { frequencies } => {
                if frequencies > 20 {
                    return Err(MapError::config(
                        "encoding.frequencies",
                        format!("must be at most 20, found {frequencies}"),
                    ));
                }
            }
            Self::HashGrid {
                levels,
                features_per_level,
                log2_table_size,
                coarsest_cell_m,
                finest_cell_m,
            } => {
                if !(1..=32).contains(&levels) {
                    return Err(MapError::config(
                        "encoding.levels",
                        format!("must be in 1..=32, found {levels}"),
                    ));
                }
                if !(1..=8).contains(&features_per_level) {
                    return Err(MapError::config(
                        "encoding.features_per_level",
                        format!("must be in 1..=8, found {features_per_level}"),
                    ));
                }
                if !(4..=24).contains(&log2_table_size) {
                    return Err(MapError::config(
                        "encoding.log2_table_size",
                        format!("must be in 4..=24, found {log2_table_size}"),
                    ));
                }
                if !(finest_cell_m.is_finite() && finest_cell_m > 0.0) {
                    return Err(MapError::config(
                        "encoding.finest_cell_m",
                        format!("must be finite and > 0, found {finest_cell_m}"),
                    ));
                }
                if !(coarsest_cell_m.is_finite() && coarsest_cell_m >= finest_cell_m) {
                    return Err(MapError::config(
                        "encoding.coarsest_cell_m",
                        format!(
                            "must be finite and >= finest_cell_m = {finest_cell_m}, found \
                             {coarsest_cell_m}"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// What an object's semantic target embedding is made from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SemanticTarget {
    /// The class label ("floor").
    Label,
    /// The description when the object has one ("the grey tile floor of the kitchen"), else
    /// the label.
    Description,
    /// The normalised sum of the unit embeddings of the label and the description (the label
    /// alone without a description): a point answers both its class name and its
    /// description. With the description alone MiniLM puts "the grey tile floor of the
    /// kitchen" nearer to "kitchen counter" than to "floor" [default: the map's targets stay
    /// far apart; queries reach the affordance lexicon when they are decoded
    /// ([`super::QueryDecoding::Vocabulary`])].
    #[default]
    LabelAndDescription,
    /// As [`Self::LabelAndDescription`], plus the unit embeddings of every text the shipped
    /// [`super::AffordanceLexicon`] gives for the label (aliases such as "fridge", uses such
    /// as "keeps food and drinks cold"), each counted once. Trained towards these, the map
    /// learnt some small objects worse (apartment_1: label-query success 0.89 against 1.0,
    /// BENCHMARKS.md): the lexicon's shared phrasing brings targets closer together.
    LabelDescriptionAndAffordances,
}

/// What the contrastive loss contrasts each sample's embedding with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ContrastiveNegatives {
    /// The targets of the batch's other contrastive samples (the USA-Net implementation): a
    /// class is a negative only in the batches that happen to sample it.
    Batch,
    /// Every distinct target of the training data, in every batch: each sample is told apart
    /// from every class of the scene, rare small objects included, at `k` columns instead of
    /// `contrastive_samples` [default: label-query success of the 10 cm grid 0.857 -> 0.964 on
    /// apartment_4242 and 0.885 -> 0.962 on apartment_9001, paraphrases 0.845 -> 0.931 and
    /// 0.852 -> 0.889, where the side table, sink, desk and trash can had no sample classified
    /// as theirs (BENCHMARKS.md, session 8)].
    #[default]
    Vocabulary,
}

/// Which points the SDF targets are measured against.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SdfTargetSource {
    /// The back-projected points of the batch's frames (the USA-Net paper's choice). A batch
    /// misses surfaces its frames do not see, which lengthens distances and roughly cancels
    /// the noise's shortening: targets come out unbiased by accident (BENCHMARKS.md "Map
    /// training"), with no model that a correction could follow.
    Batch,
    /// The fused cloud of every frame: every surface seen, so the only bias is the noise's,
    /// which the `estimated` correction measures and removes (measured on the apartment:
    /// target error 3.2 cm vs 4.1 cm for batch targets, residual bias under 1 cm) [default].
    #[default]
    Global,
}

/// How the SDF targets are corrected for the underestimate caused by noisy points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum BiasCorrection {
    /// No correction.
    Off,
    /// Add a fixed amount to every free-space target.
    Constant {
        /// Metres added.
        correction_m: f32,
    },
    /// Add the expected error of a nearest-point distance on a noisy surface cloud
    /// ([`SurfaceCloudBias`](crate::sensor::SurfaceCloudBias)), with the point scatter of the
    /// data's noise model at the data's median depth and the surface density measured on the
    /// target clouds (stored in the checkpoint as `bias_estimate`), looked up at the observed
    /// distance. No correction when the data has no noise model.
    #[default]
    Estimated,
}

/// Everything that defines a map and its training. Defaults in brackets, each chosen by
/// measurement (BENCHMARKS.md "Map training"): a hash-grid encoding with 3 linear layers of
/// 128, Adam 3e-3 decaying to 3e-4, global targets with the measured bias correction,
/// contrastive samples near surfaces, label-and-description semantic targets. On the noisy
/// apartment scan it trains in 68 s on two CPU cores to 3.1 cm SDF error, semantic top-1 0.98
/// and navigable IoU 0.97 on the planner's grid over the map (0.70 from the SDF alone;
/// `eval::MapEvalReport`). [`MapConfig::usa_net`] gives the USA-Net implementation's
/// network and training (positional encoding, 4 linear layers of 256, constant Adam 3e-4,
/// batch targets).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MapConfig {
    /// Input encoding [hash grid, see [`EncodingConfig::hash_grid`]].
    pub encoding: EncodingConfig,
    /// Width of the hidden layers [128].
    pub hidden_width: usize,
    /// Number of linear layers, output layer included [3].
    pub layers: usize,
    /// Embedding dimension; must equal the text encoder's [384 = MiniLM].
    pub embedding_dim: usize,
    /// What each object's semantic target is embedded from [label and description].
    pub semantic_target: SemanticTarget,
    /// Weight of the SDF mean squared error [1].
    pub sdf_weight: f32,
    /// Weight of the contrastive semantic loss [1].
    pub semantic_weight: f32,
    /// Temperature dividing the cosine similarities of the contrastive loss [0.1].
    pub temperature: f32,
    /// Temperature of the softmax over `-|sdf target|` that weights each contrastive row [0.1]
    /// (points near surfaces count most).
    pub sdf_weight_temperature_m: f32,
    /// Ray samples per batch [4096].
    pub samples_per_batch: usize,
    /// How many of the batch's samples enter the contrastive loss [512].
    pub contrastive_samples: usize,
    /// The contrastive samples lie on camera rays at most this far in front of the observed
    /// surface, metres, where their semantic target (the nearest surface point's object) is
    /// reliable and where the map is queried for semantics; they enter the SDF loss too.
    /// 0 = drawn like the other samples, uniformly along the ray (the USA-Net
    /// implementation) [0.05].
    pub contrastive_band_m: f32,
    /// How the contrastive samples' pixels are drawn among the objects visible in the batch's
    /// frames: an object is chosen with probability proportional to its pixel count to this
    /// power, then one of its pixels [1: every pixel alike, the USA-Net implementation; 0 =
    /// every object alike. 0.5 did not help small objects: label-query success 0.96 / 0.85 /
    /// 0.86 on three apartments against 1.0 / 0.85 / 0.86 with 1, paraphrases 0.76-0.88
    /// against 0.83-0.90 (BENCHMARKS.md)].
    pub contrastive_balance: f32,
    /// What each contrastive sample is told apart from [vocabulary: every target of the
    /// data].
    pub contrastive_negatives: ContrastiveNegatives,
    /// Fraction of samples placed behind the observed surface with negative targets [0.1].
    pub behind_fraction: f32,
    /// How far behind the surface those samples go, metres [0.1].
    pub behind_max_m: f32,
    /// Free-space samples lie at a uniform fraction in `[min_depth_fraction, 1]` of the
    /// observed depth along the ray [0.1].
    pub min_depth_fraction: f32,
    /// Frames per batch [16].
    pub frames_per_batch: usize,
    /// Back-projected points kept per frame for the nearest-neighbour targets (a regular
    /// pixel stride, so every frame contributes evenly) [4096].
    pub points_per_frame: usize,
    /// Source of the SDF targets [global].
    pub sdf_target: SdfTargetSource,
    /// Points kept per frame in the global cloud (`sdf_target = global`; at most
    /// `points_per_frame`, a regular stride of them) [1024]. The nearest-point queries on a
    /// dense noisy cloud visit every point of the noise slab within reach, so their cost grows
    /// with the density: a quarter of the batch density keeps a step's queries near the cost
    /// of the batch tree, and the measured bias correction follows the density used.
    pub global_points_per_frame: usize,
    /// Adam learning rate at the first step [3e-3].
    pub learning_rate: f64,
    /// The learning rate decays exponentially to `learning_rate * final_lr_fraction` at step
    /// `steps` (and stays there beyond); 1 = constant (the USA-Net implementation) [0.1].
    pub final_lr_fraction: f64,
    /// Training steps [3000].
    pub steps: usize,
    /// Write a checkpoint every this many steps (0 = only at the end) [500].
    pub checkpoint_every: usize,
    /// Seed of the weights and of every sample [0].
    pub seed: u64,
    /// Bias correction of the SDF targets [estimated].
    pub bias_correction: BiasCorrection,
    /// The free space and obstacle evidence saved beside the map ([`ObservedSpaceConfig`]
    /// defaults).
    pub observed: super::ObservedSpaceConfig,
}

impl Default for MapConfig {
    fn default() -> Self {
        Self {
            encoding: EncodingConfig::hash_grid(),
            hidden_width: 128,
            layers: 3,
            embedding_dim: 384,
            semantic_target: SemanticTarget::LabelAndDescription,
            sdf_weight: 1.0,
            semantic_weight: 1.0,
            temperature: 0.1,
            sdf_weight_temperature_m: 0.1,
            samples_per_batch: 4096,
            contrastive_samples: 512,
            contrastive_band_m: 0.05,
            contrastive_balance: 1.0,
            contrastive_negatives: ContrastiveNegatives::Vocabulary,
            behind_fraction: 0.1,
            behind_max_m: 0.1,
            min_depth_fraction: 0.1,
            frames_per_batch: 16,
            points_per_frame: 4096,
            sdf_target: SdfTargetSource::Global,
            global_points_per_frame: 1024,
            learning_rate: 3e-3,
            final_lr_fraction: 0.1,
            steps: 3000,
            checkpoint_every: 500,
            seed: 0,
            bias_correction: BiasCorrection::Estimated,
            observed: super::ObservedSpaceConfig::default(),
        }
    }
}

impl MapConfig {
    /// The USA-Net implementation's network and training: NeRF positional encoding (6
    /// frequencies), 4 linear layers of 256 (the JAX anchor's network), constant Adam 3e-4,
    /// batch targets, contrastive samples drawn along the rays like the others; other fields
    /// default.
    pub fn usa_net() -> Self {
        Self {
            encoding: EncodingConfig::Positional { frequencies: 6 },
            hidden_width: 256,
            layers: 4,
            learning_rate: 3e-4,
            final_lr_fraction: 1.0,
            sdf_target: SdfTargetSource::Batch,
            contrastive_band_m: 0.0,
            contrastive_balance: 1.0,
            contrastive_negatives: ContrastiveNegatives::Batch,
            ..Self::default()
        }
    }

    /// Reads a config from a JSON file (missing fields take their defaults).
    ///
    /// # Errors
    /// [`MapError::Io`] / [`MapError::Json`] naming the file, or an invalid field.
    pub fn from_file(path: &std::path::Path) -> Result<Self, MapError> {
        let text = std::fs::read_to_string(path).map_err(|source| MapError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let c: Self = serde_json::from_str(&text).map_err(|e| MapError::Json {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        c.validate()?;
        Ok(c)
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`MapError::InvalidConfig`] naming the first bad field.
    pub fn validate(&self) -> Result<(), MapError> {
        self.observed.validate()?;
        let positive = [
            ("hidden_width", self.hidden_width),
            ("embedding_dim", self.embedding_dim),
            ("samples_per_batch", self.samples_per_batch),
            ("contrastive_samples", self.contrastive_samples),
            ("frames_per_batch", self.frames_per_batch),
            ("points_per_frame", self.points_per_frame),
            ("global_points_per_frame", self.global_points_per_frame),
        ];
        for (field, v) in positive {
            if v == 0 {
                return Err(MapError::config(field, "must be at least 1, found 0"));
            }
        }
        if self.layers < 2 {
            return Err(MapError::config(
                "layers",
                format!("must be at least 2, found {}", self.layers),
            ));
        }
        if self.contrastive_samples > self.samples_per_batch {
            return Err(MapError::config(
                "contrastive_samples",
                format!(
                    "must be at most samples_per_batch = {}, found {}",
                    self.samples_per_batch, self.contrastive_samples
                ),
            ));
        }
        if !(0.0..=1.0).contains(&self.contrastive_balance) {
            return Err(MapError::config(
                "contrastive_balance",
                format!("must be in [0, 1], found {}", self.contrastive_balance),
            ));
        }
        self.encoding.validate()?;
        for (field, v) in [
            ("sdf_weight", self.sdf_weight),
            ("semantic_weight", self.semantic_weight),
            ("behind_max_m", self.behind_max_m),
            ("contrastive_band_m", self.contrastive_band_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(MapError::config(
                    field,
                    format!("must be finite and >= 0, found {v}"),
                ));
            }
        }
        for (field, v) in [
            ("temperature", self.temperature),
            ("sdf_weight_temperature_m", self.sdf_weight_temperature_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(MapError::config(
                    field,
                    format!("must be finite and > 0, found {v}"),
                ));
            }
        }
        if !(0.0..=1.0).contains(&self.behind_fraction) {
            return Err(MapError::config(
                "behind_fraction",
                format!("must be in [0, 1], found {}", self.behind_fraction),
            ));
        }
        if !(self.min_depth_fraction > 0.0 && self.min_depth_fraction <= 1.0) {
            return Err(MapError::config(
                "min_depth_fraction",
                format!("must be in (0, 1], found {}", self.min_depth_fraction),
            ));
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return Err(MapError::config(
                "learning_rate",
                format!("must be finite and > 0, found {}", self.learning_rate),
            ));
        }
        if !(self.final_lr_fraction.is_finite()
            && self.final_lr_fraction > 0.0
            && self.final_lr_fraction <= 1.0)
        {
            return Err(MapError::config(
                "final_lr_fraction",
                format!("must be in (0, 1], found {}", self.final_lr_fraction),
            ));
        }
        if let BiasCorrection::Constant { correction_m } = self.bias_correction
            && !correction_m.is_finite()
        {
            return Err(MapError::config(
                "bias_correction.correction_m",
                format!("must be finite, found {correction_m}"),
            ));
        }
        Ok(())
    }

    /// The learning rate of step `step` (0-based): [`MapConfig::learning_rate`] decayed
    /// exponentially to `learning_rate * final_lr_fraction` at step `steps`.
    pub fn learning_rate_at(&self, step: u64) -> f64 {
        let t = (step as f64 / self.steps.max(1) as f64).min(1.0);
        self.learning_rate * self.final_lr_fraction.powf(t)
    }

    /// The network's output width: one SDF value plus the embedding.
    pub fn output_width(&self) -> usize {
        1 + self.embedding_dim
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_and_validate() {
        let c = MapConfig::default();
        c.validate().unwrap();
        assert_eq!(c.encoding.width(), 24);
        assert_eq!(MapConfig::usa_net().encoding.width(), 39);
        let j = serde_json::to_string(&c).unwrap();
        assert_eq!(serde_json::from_str::<MapConfig>(&j).unwrap(), c);
        assert_eq!(c.learning_rate_at(0), 3e-3);
        assert!((c.learning_rate_at(c.steps as u64) - 3e-4).abs() < 1e-12);
        assert!((c.learning_rate_at(c.steps as u64 / 2) - 3e-3 * 0.1f64.sqrt()).abs() < 1e-12);
        assert_eq!(
            c.learning_rate_at(10 * c.steps as u64),
            c.learning_rate_at(c.steps as u64)
        );
        let bad = MapConfig {
            layers: 1,
            ..MapConfig::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(MapError::InvalidConfig {
                field: "layers",
                ..
            })
        ));
    }
}
