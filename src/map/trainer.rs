//! [`Trainer`]: trains a [`FieldNet`] with burn autodiff on the flex CPU backend.

use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};

use crate::embed::Embedder;
use crate::sensor::SdfBias;

use super::checkpoint::{StoredObject, write_atomically, write_meta};
use super::config::EncodingConfig;
use super::targets::frame_cloud;
use super::{
    BiasCorrection, BiasTable, CHECKPOINT_OPTIM, CHECKPOINT_WEIGHTS, CheckpointMeta, FieldNet,
    KdTree, MapConfig, MapError, SdfTargetSource, TrainingData, contrastive_mask,
    encode_positional, map_loss, sample_batch, sdf_softmax_weights,
};

/// Surface density assumed by the estimated bias correction, points per m^2 of surface.
const BIAS_POINTS_PER_M2: f64 = 2000.0;
/// Typical observation depth assumed by the estimated bias correction, metres.
const BIAS_TYPICAL_DEPTH_M: f64 = 2.0;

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
    model: FieldNet,
    optim: ModuleOptimizer,
    step: u64,
    /// Target embedding per object index (last row: zeros, for unknown ids).
    embeddings: Vec<f32>,
    id_to_object: HashMap<u32, u32>,
    bias: BiasTable,
    global: Option<(KdTree, Vec<u32>)>,
    meta_objects: Vec<StoredObject>,
    source: String,
    noise: Option<crate::sensor::NoiseConfig>,
    last_loss: Option<f32>,
}

impl std::fmt::Debug for Trainer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Trainer")
            .field("step", &self.step)
            .field("source", &self.source)
            .finish()
    }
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
        let texts: Vec<&str> = objects.iter().map(|o| o.text()).collect();
        let vectors = embedder.embed_batch(&texts)?;
        let mut embeddings: Vec<f32> = vectors.into_iter().flatten().collect();
        embeddings.extend(std::iter::repeat_n(0.0, config.embedding_dim));
        let id_to_object = objects
            .iter()
            .enumerate()
            .map(|(i, o)| (o.instance_id, i as u32))
            .collect::<HashMap<_, _>>();
        let bias = bias_table(&config, data.noise())?;
        let device = Device::flex().autodiff();
        device.seed(config.seed);
        let model = FieldNet::new(&config, &device);
        let optim = AdamConfig::new().init();
        let mut t = Self {
            device,
            model,
            optim,
            step: 0,
            embeddings,
            id_to_object,
            bias,
            global: None,
            meta_objects: objects
                .iter()
                .map(|o| StoredObject {
                    instance_id: o.instance_id,
                    label: o.label.clone(),
                    description: o.description.clone(),
                })
                .collect(),
            source: data.source().to_string(),
            noise: data.noise().copied(),
            last_loss: None,
            config,
        };
        if t.config.sdf_target == SdfTargetSource::Global {
            let all: Vec<usize> = (0..data.frame_count()).collect();
            let unknown = objects.len() as u32;
            let map = t.id_to_object.clone();
            let (cloud, objs) = frame_cloud(data, &all, t.config.points_per_frame, &|id| {
                map.get(&id).copied().unwrap_or(unknown)
            });
            t.global = Some((KdTree::new(&cloud), objs));
        }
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
        let meta = CheckpointMeta::load(dir)?;
        let mut t = Self::new(meta.config.clone(), data, embedder)?;
        let weights = dir.join(CHECKPOINT_WEIGHTS);
        t.model = t
            .model
            .try_load_file(&weights)
            .map_err(|e| MapError::Record {
                path: weights.clone(),
                message: format!("{e:?}"),
            })?;
        let optim = dir.join(CHECKPOINT_OPTIM);
        t.optim = t.optim.load(&optim).map_err(|e| MapError::Record {
            path: optim.clone(),
            message: format!("{e:?}"),
        })?;
        t.step = meta.step;
        t.last_loss = meta.last_loss;
        Ok(t)
    }

    /// Steps done so far.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// The config.
    pub fn config(&self) -> &MapConfig {
        &self.config
    }

    /// The network (on the autodiff device).
    pub fn model(&self) -> &FieldNet {
        &self.model
    }

    /// One optimisation step on batch number `step_count()`.
    ///
    /// # Errors
    /// [`MapError::Readback`] when the loss cannot be read back.
    pub fn step(&mut self, data: &dyn TrainingData) -> Result<StepStats, MapError> {
        let c = &self.config;
        let unknown = (self.embeddings.len() / c.embedding_dim - 1) as u32;
        let ids = &self.id_to_object;
        let lookup = move |id: u32| ids.get(&id).copied().unwrap_or(unknown);
        let global = self.global.as_ref().map(|(t, o)| (t, o.as_slice()));
        let batch = sample_batch(data, c, self.step, &self.bias, &lookup, global);
        let n = batch.points.len();
        let m = c.contrastive_samples.min(n);
        let EncodingConfig::Positional { frequencies } = c.encoding;
        let x = Tensor::<2>::from_data(
            TensorData::new(
                encode_positional(&batch.points, frequencies),
                [n, c.encoding.width()],
            ),
            &self.device,
        );
        let (pred_sdf, pred_emb) = FieldNet::split(self.model.forward(x));
        let e = c.embedding_dim;
        let mut target_emb = Vec::with_capacity(m * e);
        for &o in &batch.object[..m] {
            let o = o as usize;
            target_emb.extend_from_slice(&self.embeddings[o * e..(o + 1) * e]);
        }
        let dev = &self.device;
        let loss = map_loss(
            pred_sdf,
            Tensor::<1>::from_data(TensorData::new(batch.sdf_m.clone(), [n]), dev),
            pred_emb.slice([0..m, 0..e]),
            Tensor::<2>::from_data(TensorData::new(target_emb, [m, e]), dev),
            Tensor::<2>::from_data(
                TensorData::new(contrastive_mask(&batch.object[..m]), [m, m]),
                dev,
            ),
            Tensor::<1>::from_data(
                TensorData::new(
                    sdf_softmax_weights(&batch.sdf_m[..m], c.sdf_weight_temperature_m),
                    [m],
                ),
                dev,
            ),
            c.temperature,
            c.sdf_weight,
            c.semantic_weight,
        );
        let scalar = |t: Tensor<1>| -> Result<f32, MapError> {
            t.into_data()
                .try_into_vec_as::<f32>()
                .map_err(|e| MapError::Readback {
                    message: format!("{e:?}"),
                })?
                .first()
                .copied()
                .ok_or_else(|| MapError::Readback {
                    message: "empty loss".into(),
                })
        };
        let stats = StepStats {
            step: self.step,
            loss: scalar(loss.total.clone())?,
            sdf_loss: scalar(loss.sdf)?,
            semantic_loss: scalar(loss.semantic)?,
        };
        let grads = GradientsParams::from_grads(loss.total.backward(), &self.model);
        let lr = self.config.learning_rate;
        self.model = self.optim.step(lr, self.model.clone(), grads);
        self.step += 1;
        self.last_loss = Some(stats.loss);
        Ok(stats)
    }

    /// Trains until `steps` steps are done in total, with a progress bar when `progress`,
    /// writing a checkpoint to `checkpoint` every `config.checkpoint_every` steps and at the
    /// end. Returns the per-step losses of this call.
    ///
    /// # Errors
    /// A failed step or checkpoint write.
    pub fn train(
        &mut self,
        data: &dyn TrainingData,
        steps: u64,
        progress: bool,
        checkpoint: Option<&Path>,
    ) -> Result<Vec<StepStats>, MapError> {
        let bar = if progress {
            indicatif::ProgressBar::new(steps)
        } else {
            indicatif::ProgressBar::hidden()
        };
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:30} {pos}/{len} [{elapsed_precise}<{eta_precise}] {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar.set_position(self.step.min(steps));
        let start = Instant::now();
        let first = self.step;
        let mut out = Vec::new();
        while self.step < steps {
            let s = self.step(data)?;
            out.push(s);
            let rate = (self.step - first) as f64 / start.elapsed().as_secs_f64().max(1e-9);
            bar.set_position(self.step);
            bar.set_message(format!(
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
        bar.finish();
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
        };
        write_atomically(dir, |tmp| {
            let w = tmp.join(CHECKPOINT_WEIGHTS);
            self.model
                .clone()
                .save_file(&w)
                .map_err(|e| MapError::Record {
                    path: w.clone(),
                    message: format!("{e:?}"),
                })?;
            let o = tmp.join(CHECKPOINT_OPTIM);
            self.optim.save(&o).map_err(|e| MapError::Record {
                path: o.clone(),
                message: format!("{e:?}"),
            })?;
            write_meta(tmp, &meta)
        })
    }
}
