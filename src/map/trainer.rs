//! [`Trainer`]: trains a [`FieldNet`] with burn autodiff on the flex CPU backend.

use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};

use rayon::prelude::*;

use crate::embed::Embedder;
use crate::math::Vec3;
use crate::sensor::SdfBias;

use super::ObservedSpace;
use super::bias::measure_surface_bias;
use super::checkpoint::{StoredObject, write_atomically, write_meta};
use super::checkpoint::{load_moments, save_moments};
use super::dense_training::{DenseLosses, DenseTraining, LossTargets};
use super::grid_training::GridTraining;
use super::hash_grid::HashGrid;
use super::semantic_targets::target_embeddings;
use super::targets::{Batch, batch_targets, frame_cloud, sample_points};
use super::{
    BiasCorrection, BiasTable, CHECKPOINT_MOMENTS, CHECKPOINT_OPTIM, CHECKPOINT_WEIGHTS,
    CheckpointMeta, ContrastiveNegatives, EncodingConfig, FieldNet, KdTree, MapConfig, MapError,
    SdfTargetSource, TrainingData, contrastive_mask, encode_positional, map_loss, one_hot,
    sdf_softmax_weights,
};

/// Surface density the estimated bias correction of old checkpoints (without a measured
/// [`CheckpointMeta::bias_estimate`]) assumed, points per m^2 of surface.
const BIAS_POINTS_PER_M2: f64 = 2000.0;
/// Typical observation depth old checkpoints' estimated bias correction assumed, metres.
const BIAS_TYPICAL_DEPTH_M: f64 = 2.0;
/// Batch clouds the density of batch targets is measured on.
const BIAS_BATCH_CLOUDS: u64 = 4;

/// Wall time spent in each part of the steps so far (seconds, summed over steps).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct StepTimings {
    /// Steps timed.
    pub steps: u64,
    /// Drawing frames and ray samples (done beside the previous step's network pass, so
    /// not part of the step's wall time unless waited for).
    pub sampling_s: f64,
    /// Gathering the batch cloud, building its k-d tree, nearest-neighbour queries (beside
    /// the previous step's network pass, like `sampling_s`).
    pub targets_s: f64,
    /// Waiting for the step's batch (the whole drawing when it was not prefetched: the first
    /// step, or after a resume).
    pub waiting_s: f64,
    /// Encoding, target embeddings, mask and weights, uploads to tensors.
    pub inputs_s: f64,
    /// Forward pass, loss, loss readback and backward pass.
    pub forward_backward_s: f64,
    /// Adam update (of the network, and of the hash-grid tables with their gradient
    /// scattered from the encoding's).
    pub optimizer_s: f64,
}

impl StepTimings {
    /// Wall time of the steps, seconds (batch drawing overlaps the network pass; only the
    /// wait for it counts).
    pub fn total_s(&self) -> f64 {
        self.waiting_s + self.inputs_s + self.forward_backward_s + self.optimizer_s
    }
}

/// Where training runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MapDevice {
    /// burn's flex CPU backend (measured faster here than the deprecated ndarray backend).
    #[default]
    Cpu,
    /// burn's wgpu backend on the default adapter (needs the crate feature `gpu`; burn's
    /// CUDA backend cannot build offline: its build script downloads LLVM).
    Gpu,
}

impl MapDevice {
    /// The burn device (with autodiff) for training.
    ///
    /// # Errors
    /// [`MapError::InvalidConfig`] for `Gpu` in a build without the `gpu` feature.
    pub fn training_device(self) -> Result<Device, MapError> {
        match self {
            Self::Cpu => Ok(Device::flex().autodiff()),
            #[cfg(feature = "gpu")]
            Self::Gpu => Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice).autodiff()),
            #[cfg(not(feature = "gpu"))]
            Self::Gpu => Err(MapError::config(
                "device",
                "gpu: this build has no GPU backend (rebuild with `--features gpu`)",
            )),
        }
    }
}

/// Losses of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepStats {
    /// Step index (0-based).
    pub step: u64,
    /// Total loss.
    pub loss: f32,
    /// SDF MSE, m^2.
    pub sdf_loss: f32,
    /// Contrastive loss.
    pub semantic_loss: f32,
}

/// Training state: network, optimizer, step counter and the fixed targets of the data.
pub struct Trainer {
    config: MapConfig,
    device: Device,
    /// The network; for a hash-grid encoding without its tables, which train in `grid`.
    model: FieldNet,
    optim: ModuleOptimizer,
    /// The hash-grid tables and their Adam state, for a hash-grid encoding.
    grid: Option<GridTraining>,
    /// On the CPU: the network's layers and their Adam state, trained without burn's graph
    /// (`model`'s layers and `optim` are then stale until synced by [`Trainer::model`]).
    dense: Option<DenseTraining>,
    step: u64,
    /// Per object index (and the unknown row): the index of its target text among the
    /// distinct texts, so that samples of two objects with the same text (five floors, three
    /// nightstands) are not each other's negatives.
    target_text: Vec<u32>,
    /// The distinct unit targets, row-major, then a row of zeros for unknown ids: the
    /// negatives of [`ContrastiveNegatives::Vocabulary`].
    distinct_targets: Vec<f32>,
    id_to_object: HashMap<u32, u32>,
    bias: BiasTable,
    /// What the `estimated` correction measured on the data (stored in checkpoints).
    bias_estimate: Option<crate::sensor::SurfaceCloudBias>,
    global: Option<(KdTree, Vec<u32>)>,
    /// The batch of the next step, drawn during this step's network pass, with its
    /// (sampling, targets) seconds.
    prefetched: Option<(u64, Batch, (f64, f64))>,
    /// Per frame: its strided surface points and their object indices (computed once).
    clouds: Vec<(Vec<Vec3>, Vec<u32>)>,
    timings: StepTimings,
    meta_objects: Vec<StoredObject>,
    source: String,
    noise: Option<crate::sensor::NoiseConfig>,
    last_loss: Option<f32>,
    /// What the scan saw of the floor plan (`None` when the data shows no floor).
    observed: Option<ObservedSpace>,
}

impl std::fmt::Debug for Trainer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Trainer")
            .field("step", &self.step)
            .field("source", &self.source)
            .finish()
    }
}

/// What a batch is drawn from (shared with the prefetch beside the network pass).
struct BatchSources<'a> {
    config: &'a MapConfig,
    global: Option<&'a (KdTree, Vec<u32>)>,
    clouds: &'a [(Vec<Vec3>, Vec<u32>)],
    bias: &'a BiasTable,
}

impl BatchSources<'_> {
    /// Batch number `step` and its (sampling, targets) seconds.
    fn batch(&self, data: &dyn TrainingData, step: u64) -> (Batch, (f64, f64)) {
        let t0 = Instant::now();
        let samples = sample_points(data, self.config, step);
        let t1 = Instant::now();
        let batch = match self.global {
            Some((tree, objects)) => batch_targets(samples, tree, objects, self.bias),
            None => {
                let size: usize = samples.frames.iter().map(|&f| self.clouds[f].0.len()).sum();
                let mut cloud = Vec::with_capacity(size);
                let mut objects = Vec::with_capacity(size);
                for &f in &samples.frames {
                    cloud.extend_from_slice(&self.clouds[f].0);
                    objects.extend_from_slice(&self.clouds[f].1);
                }
                batch_targets(samples, &KdTree::new(&cloud), &objects, self.bias)
            }
        };
        let t2 = Instant::now();
        (batch, ((t1 - t0).as_secs_f64(), (t2 - t1).as_secs_f64()))
    }
}

/// Moves `model`'s hash-grid tables (for a hash-grid `config`) out of burn into a
/// [`GridTraining`] (fresh moments) after `steps` Adam steps.
fn take_grid(
    config: &MapConfig,
    model: &mut FieldNet,
    steps: u64,
) -> Result<Option<GridTraining>, MapError> {
    let (Some(shape), Some(grid)) = (config.encoding.hash_grid_shape(), model.grid.take()) else {
        return Ok(None);
    };
    let table = grid
        .table
        .val()
        .into_data()
        .try_into_vec_as::<f32>()
        .map_err(|e| MapError::Readback {
            message: format!("hash-grid table: {e:?}"),
        })?;
    GridTraining::new(shape, table, steps)
        .map(Some)
        .ok_or_else(|| MapError::config("encoding", "the hash-grid table does not match its shape"))
}

/// The bias table a config asks for, given the data's noise.
pub(crate) fn bias_table(
    config: &MapConfig,
    noise: Option<&crate::sensor::NoiseConfig>,
) -> Result<BiasTable, MapError> {
    Ok(match (&config.bias_correction, noise) {
        (BiasCorrection::Off, _) | (BiasCorrection::Estimated, None) => BiasTable::none(),
        (BiasCorrection::Constant { correction_m }, _) => BiasTable::constant(*correction_m),
        (BiasCorrection::Estimated, Some(n)) => BiasTable::from_bias(
            &SdfBias::from_noise(n, BIAS_TYPICAL_DEPTH_M, BIAS_POINTS_PER_M2)?,
            3.0,
            0.01,
        )?,
    })
}

/// A batch's loss targets as plain buffers (see [`LossTargets`]).
struct LossInputs {
    sdf_m: Vec<f32>,
    contrastive: usize,
    /// The distinct targets `[d, e]`.
    targets: Vec<f32>,
    /// With batch negatives: the row of `targets` of each of the `m` samples
    /// ([`LossTargets::in_batch`]).
    in_batch: Option<Vec<u32>>,
    /// `[m, k]` (empty with `in_batch`).
    mask: Vec<f32>,
    /// `[m, k]` (empty with `in_batch`).
    positives: Vec<f32>,
    /// `[m]`.
    weights: Vec<f32>,
}

impl LossInputs {
    fn targets<'a>(&'a self, c: &MapConfig) -> LossTargets<'a> {
        LossTargets {
            sdf_m: &self.sdf_m,
            contrastive: self.contrastive,
            targets: &self.targets,
            in_batch: self.in_batch.as_deref(),
            mask: &self.mask,
            positives: &self.positives,
            weights: &self.weights,
            temperature: c.temperature,
            sdf_weight: c.sdf_weight,
            semantic_weight: c.semantic_weight,
        }
    }
}

/// What one network pass updates (borrowed from the [`Trainer`] beside the batch prefetch).
struct NetworkState<'a> {
    config: &'a MapConfig,
    device: &'a Device,
    model: &'a mut FieldNet,
    optim: &'a mut ModuleOptimizer,
    dense: Option<&'a mut DenseTraining>,
    grid: Option<&'a mut GridTraining>,
}

impl NetworkState<'_> {
    /// Forward, loss, backward and Adam on `points`; returns the losses and the seconds the
    /// optimizer took.
    fn pass(
        self,
        points: &[Vec3],
        inputs: &LossInputs,
        lr: f64,
    ) -> Result<(DenseLosses, f64), MapError> {
        let c = self.config;
        let n = points.len();
        let mut grid_encoding = self.grid.as_ref().map(|g| g.encode(points));
        let x = match (&mut grid_encoding, &c.encoding) {
            (Some(e), _) => std::mem::take(&mut e.encoded),
            (None, &EncodingConfig::Positional { frequencies }) => {
                encode_positional(points, frequencies)
            }
            // Not reached: a hash-grid config always has its tables in `grid`.
            (None, EncodingConfig::HashGrid { .. }) => vec![0.0; n * c.encoding.width()],
        };
        let (losses, d_x, t_opt) = match self.dense {
            Some(dense) => {
                let (losses, d_x) =
                    dense.gradients(x, &inputs.targets(c), grid_encoding.is_some())?;
                let t = Instant::now();
                dense.apply(lr as f32);
                (losses, d_x, t)
            }
            None => {
                let (losses, d_x, grads) = burn_pass(
                    self.model,
                    self.device,
                    x,
                    n,
                    inputs,
                    c,
                    grid_encoding.is_some(),
                )?;
                let t = Instant::now();
                *self.model = self.optim.step(lr, self.model.clone(), grads);
                (losses, d_x, t)
            }
        };
        if let (Some(grid), Some(encoding), Some(d)) = (self.grid, grid_encoding, d_x) {
            grid.step(&encoding, &d, lr as f32);
        }
        Ok((losses, t_opt.elapsed().as_secs_f64()))
    }
}

/// The step through burn's autodiff (the GPU backend): losses, the encoding's gradient
/// (with `input_gradient`) and the network's gradients.
fn burn_pass(
    model: &FieldNet,
    dev: &Device,
    x: Vec<f32>,
    n: usize,
    inputs: &LossInputs,
    c: &MapConfig,
    input_gradient: bool,
) -> Result<(DenseLosses, Option<Vec<f32>>, GradientsParams), MapError> {
    let m = inputs.contrastive;
    let e = c.embedding_dim;
    // burn reads one target row per logit column, and the in-batch mask and positives.
    let (targets, mask, positives) = match &inputs.in_batch {
        Some(texts) => {
            let targets = texts
                .iter()
                .flat_map(|&r| {
                    inputs.targets[r as usize * e..(r as usize + 1) * e]
                        .iter()
                        .copied()
                })
                .collect();
            let mut eye = vec![0.0; m * m];
            (0..m).for_each(|i| eye[i * m + i] = 1.0);
            (targets, contrastive_mask(texts), eye)
        }
        None => (
            inputs.targets.clone(),
            inputs.mask.clone(),
            inputs.positives.clone(),
        ),
    };
    let k = targets.len() / e.max(1);
    let t2 = |v: &[f32], shape: [usize; 2]| {
        Tensor::<2>::from_data(TensorData::new(v.to_vec(), shape), dev)
    };
    let t1 = |v: &[f32]| Tensor::<1>::from_data(TensorData::new(v.to_vec(), [v.len()]), dev);
    let width = x.len() / n.max(1);
    let mut x = Tensor::<2>::from_data(TensorData::new(x, [n, width]), dev);
    if input_gradient {
        x = x.require_grad();
    }
    let (pred_sdf, pred_emb) = model.forward_sdf_and_head(x.clone(), m);
    let loss = map_loss(
        pred_sdf,
        t1(&inputs.sdf_m),
        pred_emb,
        t2(&targets, [k, e]),
        t2(&mask, [m, k]),
        t2(&positives, [m, k]),
        t1(&inputs.weights),
        c.temperature,
        c.sdf_weight,
        c.semantic_weight,
    );
    let read = |t: Tensor<1>, what: &str| -> Result<Vec<f32>, MapError> {
        t.into_data()
            .try_into_vec_as::<f32>()
            .map_err(|e| MapError::Readback {
                message: format!("{what}: {e:?}"),
            })
    };
    let scalar = |t: Tensor<1>| -> Result<f32, MapError> {
        read(t, "loss")?
            .first()
            .copied()
            .ok_or_else(|| MapError::Readback {
                message: "empty loss".into(),
            })
    };
    let losses = DenseLosses {
        total: scalar(loss.total.clone())?,
        sdf: scalar(loss.sdf)?,
        semantic: scalar(loss.semantic)?,
    };
    let mut grads = loss.total.backward();
    let d_x = if input_gradient {
        let d = x
            .grad_remove(&mut grads)
            .ok_or_else(|| MapError::Readback {
                message: "no gradient reached the hash-grid encoding".into(),
            })?;
        let len: usize = d.dims().iter().product();
        Some(read(d.reshape([len]), "hash-grid encoding gradient")?)
    } else {
        None
    };
    Ok((losses, d_x, GradientsParams::from_grads(grads, model)))
}

impl Trainer {
    /// A fresh trainer for `data`: weights drawn from `config.seed`, object texts embedded
    /// with `embedder` (whose dimension must equal `config.embedding_dim`).
    ///
    /// # Errors
    /// Invalid config, empty data, or an encoder failure.
    pub fn new(
        config: MapConfig,
        data: &dyn TrainingData,
        embedder: &dyn Embedder,
    ) -> Result<Self, MapError> {
        Self::new_on(config, data, embedder, MapDevice::Cpu)
    }

    /// [`Trainer::new`] on `device`.
    ///
    /// # Errors
    /// As [`Trainer::new`], or a device this build cannot use.
    pub fn new_on(
        config: MapConfig,
        data: &dyn TrainingData,
        embedder: &dyn Embedder,
        device: MapDevice,
    ) -> Result<Self, MapError> {
        config.validate()?;
        if embedder.dim() != config.embedding_dim {
            return Err(MapError::config(
                "embedding_dim",
                format!(
                    "must equal the text encoder's dimension {}, found {}",
                    embedder.dim(),
                    config.embedding_dim
                ),
            ));
        }
        if data.frame_count() == 0
            || (0..data.frame_count()).all(|i| data.frame(i).points.is_empty())
        {
            return Err(MapError::Data {
                message: format!("{}: no frame has a valid pixel", data.source()),
            });
        }
        let objects = data.objects();
        let (vectors, mut target_text) =
            target_embeddings(objects, config.semantic_target, embedder).map_err(|e| match e {
                MapError::Data { message } => MapError::Data {
                    message: format!("{}: {message}", data.source()),
                },
                e => e,
            })?;
        target_text.push(vectors.len() as u32);
        let mut distinct_targets: Vec<f32> = vectors.iter().flatten().copied().collect();
        distinct_targets.extend(std::iter::repeat_n(0.0, config.embedding_dim));
        let id_to_object = objects
            .iter()
            .enumerate()
            .map(|(i, o)| (o.instance_id, i as u32))
            .collect::<HashMap<_, _>>();
        // The `estimated` correction is measured on the target clouds, once they exist below.
        let estimating =
            config.bias_correction == BiasCorrection::Estimated && data.noise().is_some();
        let bias = if estimating {
            BiasTable::none()
        } else {
            bias_table(&config, data.noise())?
        };
        let on_cpu = device == MapDevice::Cpu;
        let device = device.training_device()?;
        device.seed(config.seed);
        let mut model = FieldNet::new(&config, &device);
        let grid = take_grid(&config, &mut model, 0)?;
        let dense = if on_cpu {
            Some(DenseTraining::from_net(&model, 0)?)
        } else {
            None
        };
        let optim = AdamConfig::new().init();
        let mut t = Self {
            device,
            model,
            optim,
            grid,
            dense,
            step: 0,
            target_text,
            distinct_targets,
            id_to_object,
            bias,
            bias_estimate: None,
            global: None,
            prefetched: None,
            clouds: Vec::new(),
            timings: StepTimings::default(),
            meta_objects: objects
                .iter()
                .map(|o| StoredObject {
                    instance_id: o.instance_id,
                    label: o.label.clone(),
                    description: o.description.clone(),
                    feature: o.feature.clone(),
                })
                .collect(),
            source: data.source().to_string(),
            noise: data.noise().copied(),
            last_loss: None,
            observed: match ObservedSpace::from_data(data, config.observed.clone()) {
                Ok(space) => Some(space),
                Err(MapError::Data { .. }) => None,
                Err(e) => return Err(e),
            },
            config,
        };
        t.derive_from_frames(data, estimating)?;
        Ok(t)
    }

    /// Resumes from the checkpoint folder `dir` (written by [`Trainer::save`]) on the same
    /// data and encoder.
    ///
    /// # Errors
    /// Missing or unreadable files, or a checkpoint whose config does not fit the data.
    pub fn resume(
        dir: &Path,
        data: &dyn TrainingData,
        embedder: &dyn Embedder,
    ) -> Result<Self, MapError> {
        Self::resume_on(dir, data, embedder, MapDevice::Cpu)
    }

    /// [`Trainer::resume`] on `device`.
    ///
    /// # Errors
    /// As [`Trainer::resume`], or a device this build cannot use.
    pub fn resume_on(
        dir: &Path,
        data: &dyn TrainingData,
        embedder: &dyn Embedder,
        device: MapDevice,
    ) -> Result<Self, MapError> {
        let meta = CheckpointMeta::load(dir)?;
        let mut t = Self::new_on(meta.config.clone(), data, embedder, device)?;
        let weights = dir.join(CHECKPOINT_WEIGHTS);
        let mut model = FieldNet::new(&t.config, &t.device)
            .try_load_file(&weights)
            .map_err(|e| MapError::Record {
                path: weights.clone(),
                message: format!("{e:?}"),
            })?;
        t.grid = take_grid(&t.config, &mut model, meta.step)?;
        if t.dense.is_some() {
            t.dense = Some(DenseTraining::from_net(&model, meta.step)?);
        } else {
            let optim = dir.join(CHECKPOINT_OPTIM);
            t.optim = t.optim.load(&optim).map_err(|e| MapError::Record {
                path: optim.clone(),
                message: format!("{e:?}"),
            })?;
        }
        t.model = model;
        let lengths: Vec<usize> = t
            .dense
            .iter()
            .flat_map(|d| d.tensors().map(|x| x.value.len()))
            .chain(t.grid.iter().map(|g| g.table().len()))
            .collect();
        if !lengths.is_empty() {
            let path = dir.join(CHECKPOINT_MOMENTS);
            let mut moments = load_moments(&path, &lengths, &t.device)?.into_iter();
            let mismatch = || MapError::Record {
                path: path.clone(),
                message: "the moments do not fit the network".into(),
            };
            if let Some(dense) = &mut t.dense {
                for x in dense.tensors_mut() {
                    let (a, b) = moments.next().ok_or_else(mismatch)?;
                    if !x.set_moments(a, b) {
                        return Err(mismatch());
                    }
                }
            }
            if let Some(grid) = &mut t.grid {
                let (a, b) = moments.next().ok_or_else(mismatch)?;
                if !grid.set_moments(a, b) {
                    return Err(mismatch());
                }
            }
        }
        t.step = meta.step;
        t.last_loss = meta.last_loss;
        Ok(t)
    }

    /// Recomputes what the trainer derives from the frames of `data` (each frame's strided
    /// cloud, the global target cloud and, when `estimating`, the measured bias correction),
    /// and forgets the prefetched batch.
    fn derive_from_frames(
        &mut self,
        data: &dyn TrainingData,
        estimating: bool,
    ) -> Result<(), MapError> {
        let t = self;
        t.prefetched = None;
        t.global = None;
        let unknown = t.meta_objects.len() as u32;
        let map = t.id_to_object.clone();
        let lookup = |id| map.get(&id).copied().unwrap_or(unknown);
        t.clouds = (0..data.frame_count())
            .into_par_iter()
            .map(|f| frame_cloud(data, &[f], t.config.points_per_frame, &lookup))
            .collect();
        let mut clouds: Vec<Vec<Vec3>> = Vec::new();
        if t.config.sdf_target == SdfTargetSource::Global {
            let keep = |c: &(Vec<Vec3>, Vec<u32>)| {
                let stride = c.0.len().div_ceil(t.config.global_points_per_frame).max(1);
                (0..c.0.len()).step_by(stride)
            };
            let cloud: Vec<Vec3> = t
                .clouds
                .iter()
                .flat_map(|c| keep(c).map(|i| c.0[i]))
                .collect();
            let objs: Vec<u32> = t
                .clouds
                .iter()
                .flat_map(|c| keep(c).map(|i| c.1[i]))
                .collect();
            t.global = Some((KdTree::new(&cloud), objs));
            clouds.push(cloud);
        } else if estimating {
            for step in 0..BIAS_BATCH_CLOUDS {
                let frames = sample_points(data, &t.config, step).frames;
                clouds.push(frames.iter().flat_map(|&f| t.clouds[f].0.clone()).collect());
            }
        }
        if let (true, Some(noise)) = (estimating, data.noise()) {
            let refs: Vec<&[Vec3]> = clouds.iter().map(Vec::as_slice).collect();
            let estimate = measure_surface_bias(noise, data, &refs)?;
            t.bias = BiasTable::from_surface_cloud(&estimate)?;
            t.bias_estimate = Some(estimate);
        }
        Ok(())
    }

    /// Takes the frames of `data` as the data from now on (an online map's replay after a
    /// frame arrived or left): the network, its optimizer state and the step counter are kept
    /// (a warm start), the per-frame clouds, the global target cloud and the `estimated`
    /// bias correction are rebuilt from these frames (the correction only when
    /// `estimate_bias`; else the last one is kept). `data` must describe the same objects
    /// as the data the trainer was made with (their target embeddings are kept).
    ///
    /// # Errors
    /// [`MapError::Data`] when `data` has other objects or no frame with a valid pixel; a
    /// failed bias measurement.
    pub fn set_frames(
        &mut self,
        data: &dyn TrainingData,
        estimate_bias: bool,
    ) -> Result<(), MapError> {
        let same_objects = data.objects().len() == self.meta_objects.len()
            && data
                .objects()
                .iter()
                .zip(&self.meta_objects)
                .all(|(a, b)| a.instance_id == b.instance_id && a.label == b.label);
        if !same_objects {
            return Err(MapError::Data {
                message: format!(
                    "{}: set_frames needs the objects the trainer was made with",
                    data.source()
                ),
            });
        }
        if (0..data.frame_count()).all(|i| data.frame(i).points.is_empty()) {
            return Err(MapError::Data {
                message: format!("{}: no frame has a valid pixel", data.source()),
            });
        }
        let estimating = estimate_bias
            && self.config.bias_correction == BiasCorrection::Estimated
            && data.noise().is_some();
        self.noise = data.noise().copied();
        self.derive_from_frames(data, estimating)
    }

    /// The bias correction applied to the SDF targets (measured on the frames with the
    /// `estimated` correction).
    pub fn bias(&self) -> &BiasTable {
        &self.bias
    }

    /// Raw outputs of the current network at `points`, row-major `[n, 1 + embedding_dim]`
    /// (column 0: the signed distance, metres; then the unnormalised embedding).
    ///
    /// # Errors
    /// [`MapError::Readback`].
    pub fn outputs(&self, points: &[Vec3]) -> Result<Vec<f32>, MapError> {
        let model = self.model();
        let mut out = Vec::with_capacity(points.len() * self.config.output_width());
        for chunk in points.chunks(16384) {
            let x = model.encode(&self.config.encoding, chunk, None, &self.device);
            let y = model
                .forward(x)
                .into_data()
                .try_into_vec_as::<f32>()
                .map_err(|e| MapError::Readback {
                    message: format!("{e:?}"),
                })?;
            out.extend(y);
        }
        Ok(out)
    }

    fn batch_sources(&self) -> BatchSources<'_> {
        BatchSources {
            config: &self.config,
            global: self.global.as_ref(),
            clouds: &self.clouds,
            bias: &self.bias,
        }
    }

    /// Steps done so far.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// The config.
    pub fn config(&self) -> &MapConfig {
        &self.config
    }

    /// Where the steps so far spent their time.
    pub fn timings(&self) -> StepTimings {
        self.timings
    }

    /// Forgets the timings so far (e.g. after warm-up steps).
    pub fn reset_timings(&mut self) {
        self.timings = StepTimings::default();
    }

    /// The network with its current hash-grid tables (a copy, on the autodiff device).
    pub fn model(&self) -> FieldNet {
        let mut model = self.model.clone();
        if let Some(dense) = &self.dense {
            dense.write_into(&mut model, &self.device);
        }
        if let Some(grid) = &self.grid {
            model.grid = Some(HashGrid::from_table(
                grid.shape(),
                grid.table(),
                &self.device,
            ));
        }
        model
    }

    /// One optimisation step on batch number `step_count()`.
    ///
    /// # Errors
    /// [`MapError::Readback`] when the loss cannot be read back.
    pub fn step(&mut self, data: &dyn TrainingData) -> Result<StepStats, MapError> {
        let t0 = Instant::now();
        let (batch, split) = match self.prefetched.take() {
            Some((step, batch, split)) if step == self.step => (batch, split),
            _ => self.batch_sources().batch(data, self.step),
        };
        let t2 = Instant::now();
        let inputs = self.loss_inputs(&batch);
        let lr = self.config.learning_rate_at(self.step);
        let t3 = Instant::now();
        // The next step's batch (its samples and nearest-point targets depend only on the
        // seed and the step) is drawn on the pool while this thread runs the network.
        let sources = BatchSources {
            config: &self.config,
            global: self.global.as_ref(),
            clouds: &self.clouds,
            bias: &self.bias,
        };
        let next_step = self.step + 1;
        let mut next = None;
        let net = NetworkState {
            config: &self.config,
            device: &self.device,
            model: &mut self.model,
            optim: &mut self.optim,
            dense: self.dense.as_mut(),
            grid: self.grid.as_mut(),
        };
        let network = rayon::in_place_scope(|scope| {
            scope.spawn(|_| next = Some(sources.batch(data, next_step)));
            net.pass(&batch.points, &inputs, lr)
        });
        let (losses, optimizer_s) = network?;
        self.prefetched = next.map(|(batch, split)| (next_step, batch, split));
        let t4 = Instant::now();
        let stats = StepStats {
            step: self.step,
            loss: losses.total,
            sdf_loss: losses.sdf,
            semantic_loss: losses.semantic,
        };
        let tm = &mut self.timings;
        tm.steps += 1;
        tm.sampling_s += split.0;
        tm.targets_s += split.1;
        tm.waiting_s += (t2 - t0).as_secs_f64();
        tm.inputs_s += (t3 - t2).as_secs_f64();
        tm.forward_backward_s += (t4 - t3).as_secs_f64() - optimizer_s;
        tm.optimizer_s += optimizer_s;
        self.step += 1;
        self.last_loss = Some(stats.loss);
        Ok(stats)
    }

    /// What the loss compares batch `batch`'s outputs with.
    fn loss_inputs(&self, batch: &Batch) -> LossInputs {
        let c = &self.config;
        let n = batch.points.len();
        let m = c.contrastive_samples.min(n);
        let e = c.embedding_dim;
        let classes: Vec<u32> = batch.object[..m]
            .iter()
            .map(|&o| self.target_text[o as usize])
            .collect();
        let k = self.distinct_targets.len() / e.max(1);
        let (mask, positives, in_batch) = match c.contrastive_negatives {
            // Each sample's own target (its text's row): the batch's rows are each other's
            // negatives.
            ContrastiveNegatives::Batch => (Vec::new(), Vec::new(), Some(classes)),
            ContrastiveNegatives::Vocabulary => (vec![0.0; m * k], one_hot(&classes, k), None),
        };
        LossInputs {
            sdf_m: batch.sdf_m.clone(),
            contrastive: m,
            targets: self.distinct_targets.clone(),
            in_batch,
            mask,
            positives,
            weights: sdf_softmax_weights(&batch.sdf_m[..m], c.sdf_weight_temperature_m),
        }
    }

    /// Trains until `steps` steps are done in total, reporting to `progress`,
    /// writing a checkpoint to `checkpoint` every `config.checkpoint_every` steps and at the
    /// end. Returns the per-step losses of this call.
    ///
    /// # Errors
    /// A failed step or checkpoint write.
    pub fn train(
        &mut self,
        data: &dyn TrainingData,
        steps: u64,
        progress: &dyn crate::progress::Progress,
        checkpoint: Option<&Path>,
    ) -> Result<Vec<StepStats>, MapError> {
        self.train_for(data, steps, None, progress, checkpoint)
    }

    /// [`Trainer::train`], stopping early (with its final checkpoint) once `max_seconds` of
    /// wall time have passed in this call.
    ///
    /// # Errors
    /// A failed step or checkpoint write.
    pub fn train_for(
        &mut self,
        data: &dyn TrainingData,
        steps: u64,
        max_seconds: Option<f64>,
        progress: &dyn crate::progress::Progress,
        checkpoint: Option<&Path>,
    ) -> Result<Vec<StepStats>, MapError> {
        progress.begin("training", Some(steps));
        progress.set_done(self.step.min(steps));
        let start = Instant::now();
        let first = self.step;
        let mut out = Vec::new();
        while self.step < steps {
            if max_seconds.is_some_and(|m| start.elapsed().as_secs_f64() >= m) {
                break;
            }
            let s = self.step(data)?;
            out.push(s);
            let rate = (self.step - first) as f64 / start.elapsed().as_secs_f64().max(1e-9);
            progress.set_done(self.step);
            progress.status(&format!(
                "loss {:.4} (sdf {:.5}, sem {:.3}) {rate:.2} steps/s",
                s.loss, s.sdf_loss, s.semantic_loss
            ));
            if let Some(dir) = checkpoint
                && self.config.checkpoint_every > 0
                && self
                    .step
                    .is_multiple_of(self.config.checkpoint_every as u64)
                && self.step < steps
            {
                self.save(dir)?;
            }
        }
        progress.end();
        if let Some(dir) = checkpoint {
            self.save(dir)?;
        }
        Ok(out)
    }

    /// Writes a checkpoint folder atomically (weights, optimizer state, [`CheckpointMeta`]).
    ///
    /// # Errors
    /// I/O or record errors naming the file.
    pub fn save(&self, dir: &Path) -> Result<(), MapError> {
        let meta = CheckpointMeta {
            config: self.config.clone(),
            step: self.step,
            source: self.source.clone(),
            noise: self.noise,
            objects: self.meta_objects.clone(),
            last_loss: self.last_loss,
            bias_estimate: self.bias_estimate,
        };
        write_atomically(dir, |tmp| {
            let w = tmp.join(CHECKPOINT_WEIGHTS);
            self.model().save_file(&w).map_err(|e| MapError::Record {
                path: w.clone(),
                message: format!("{e:?}"),
            })?;
            if self.dense.is_none() {
                let o = tmp.join(CHECKPOINT_OPTIM);
                self.optim.save(&o).map_err(|e| MapError::Record {
                    path: o.clone(),
                    message: format!("{e:?}"),
                })?;
            }
            let moments: Vec<(&[f32], &[f32])> = self
                .dense
                .iter()
                .flat_map(|d| d.tensors().map(|x| (&x.moment_1[..], &x.moment_2[..])))
                .chain(self.grid.iter().map(|g| g.moments()))
                .collect();
            if !moments.is_empty() {
                save_moments(&tmp.join(CHECKPOINT_MOMENTS), &moments, &self.device)?;
            }
            if let Some(space) = &self.observed {
                space.write(tmp)?;
            }
            write_meta(tmp, &meta)
        })
    }
}
