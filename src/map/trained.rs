//! [`TrainedMap`]: a trained network answering batched queries (a
//! [`SceneField`](crate::plan::SceneField) through `plan`).

use std::path::Path;
use std::sync::{Arc, OnceLock};

use burn::module::Module;
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use crate::embed::{Embedder, cosine_similarity};
use crate::language::{GoalCandidate, GoalResolver, LanguageError, ResolverConfig};
use crate::math::Vec3;

use super::{
    BiasTable, CHECKPOINT_WEIGHTS, CheckpointMeta, FieldNet, MapConfig, MapError, ObjectInfo,
    ObservedSpace, SdfEvaluator, SemanticTarget, Vocabulary,
};

/// Points per forward pass of a query.
const QUERY_CHUNK: usize = 16384;

/// How a [`TrainedMap`] turns a query text into the vector its embeddings are compared with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QueryDecoding {
    /// The text's own embedding (the USA-Net paper's cosine similarity).
    Raw,
    /// The map's training target whose key is most similar to the text's embedding: the map
    /// can only reproduce the targets it was trained towards ([`super::target_embeddings`]),
    /// so a query is decoded into that vocabulary first, matched against each target's key
    /// (its texts plus the [`super::AffordanceLexicon`]'s texts of its label, see
    /// [`Vocabulary`]). Any text still works ("a place to take a nap" picks the bed's
    /// target); planners send the goal where points are classified as the decoded label,
    /// and [`TrainedMap::try_similarity`] scores against the chosen
    /// target [default].
    #[default]
    Vocabulary,
}

/// A trained USA-Net map on the flex CPU backend (no autodiff) with the text encoder that
/// embeds queries.
pub struct TrainedMap {
    config: MapConfig,
    model: FieldNet,
    device: Device,
    embedder: Box<dyn Embedder>,
    meta: CheckpointMeta,
    bias: BiasTable,
    observed: Option<ObservedSpace>,
    decoding: QueryDecoding,
    /// The distinct unit training targets with their labels and keys, computed on first use.
    vocabulary: OnceLock<Result<Vocabulary, String>>,
    /// The plain-Rust SDF gradient of a hash-grid network, read on first use.
    sdf_eval: OnceLock<Result<Option<SdfEvaluator>, String>>,
}

impl std::fmt::Debug for TrainedMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TrainedMap")
            .field("step", &self.meta.step)
            .field("source", &self.meta.source)
            .finish()
    }
}

impl TrainedMap {
    /// Loads a checkpoint folder; `embedder` must have the map's embedding dimension.
    ///
    /// # Errors
    /// Missing or unreadable files, or a dimension mismatch.
    pub fn load(dir: &Path, embedder: Box<dyn Embedder>) -> Result<Self, MapError> {
        let meta = CheckpointMeta::load(dir)?;
        if embedder.dim() != meta.config.embedding_dim {
            return Err(MapError::config(
                "embedding_dim",
                format!(
                    "{}: the map has {} dimensions but the text encoder {}",
                    dir.display(),
                    meta.config.embedding_dim,
                    embedder.dim()
                ),
            ));
        }
        let device = Device::flex();
        let path = dir.join(CHECKPOINT_WEIGHTS);
        let model = FieldNet::new(&meta.config, &device)
            .try_load_file(&path)
            .map_err(|e| MapError::Record {
                path: path.clone(),
                message: format!("{e:?}"),
            })?;
        let bias = match &meta.bias_estimate {
            Some(estimate) => BiasTable::from_surface_cloud(estimate)?,
            None => super::trainer::bias_table(&meta.config, meta.noise.as_ref())?,
        };
        let observed = ObservedSpace::load(dir)?;
        Ok(Self {
            config: meta.config.clone(),
            model,
            device,
            embedder,
            meta,
            bias,
            observed,
            decoding: QueryDecoding::default(),
            vocabulary: OnceLock::new(),
            sdf_eval: OnceLock::new(),
        })
    }

    /// The same map decoding queries with `decoding`.
    pub fn with_query_decoding(mut self, decoding: QueryDecoding) -> Self {
        self.decoding = decoding;
        self
    }

    /// How queries are decoded.
    pub fn query_decoding(&self) -> QueryDecoding {
        self.decoding
    }

    /// The distinct unit training targets of the map's objects with their labels (embedded
    /// once).
    ///
    /// # Errors
    /// [`MapError::Data`] with the encoder's message.
    pub fn vocabulary(&self) -> Result<&Vocabulary, MapError> {
        self.vocabulary
            .get_or_init(|| {
                let objects = self.objects();
                let targets = |t| {
                    super::target_embeddings(&objects, t, self.embedder.as_ref())
                        .map_err(|e| e.to_string())
                };
                let (vectors, index) = targets(self.config.semantic_target)?;
                let (with_lexicon, lexicon_index) =
                    targets(SemanticTarget::LabelDescriptionAndAffordances)?;
                let mut labels = vec![String::new(); vectors.len()];
                let mut keys = vec![Vec::new(); vectors.len()];
                for ((o, &k), &l) in objects.iter().zip(&index).zip(&lexicon_index).rev() {
                    labels[k as usize] = o.label.clone();
                    keys[k as usize] = with_lexicon[l as usize].clone();
                }
                let candidates: Vec<GoalCandidate> = objects
                    .iter()
                    .map(|o| GoalCandidate::new(&o.label).with_descriptions(o.description.clone()))
                    .collect();
                let resolver = match GoalResolver::new(
                    &candidates,
                    self.embedder.as_ref(),
                    ResolverConfig::default(),
                ) {
                    Ok(r) => Some(Arc::new(r)),
                    Err(LanguageError::NoCandidates) => None,
                    Err(e) => return Err(e.to_string()),
                };
                Ok(Vocabulary {
                    labels,
                    vectors,
                    keys,
                    resolver,
                })
            })
            .as_ref()
            .map_err(|message| MapError::Data {
                message: format!("the map's training targets: {message}"),
            })
    }

    /// The vector the map's embeddings are compared with for `text` (see [`QueryDecoding`]).
    ///
    /// # Errors
    /// Encoder failures.
    pub fn query_vector(&self, text: &str) -> Result<Vec<f32>, MapError> {
        let q = self.embedder.embed(text)?;
        if self.decoding == QueryDecoding::Raw {
            return Ok(q);
        }
        let vocabulary = self.vocabulary()?;
        Ok(match vocabulary.decode_text_index(text, &q) {
            Some(k) => vocabulary.vectors[k].clone(),
            None => q,
        })
    }

    /// The training config.
    pub fn config(&self) -> &MapConfig {
        &self.config
    }

    /// The checkpoint metadata (step, source, objects).
    pub fn meta(&self) -> &CheckpointMeta {
        &self.meta
    }

    /// The objects of the training data.
    pub fn objects(&self) -> Vec<ObjectInfo> {
        self.meta.objects_info()
    }

    /// What the training scan saw of the floor plan (floor height, extent, carved free space,
    /// obstacle points); `None` for maps saved before it was recorded or from data without a
    /// visible floor.
    pub fn observed(&self) -> Option<&ObservedSpace> {
        self.observed.as_ref()
    }

    /// The text encoder.
    pub fn embedder(&self) -> &dyn Embedder {
        self.embedder.as_ref()
    }

    /// The bias correction the map was trained with (`c(d)` added to targets).
    pub fn bias(&self) -> &BiasTable {
        &self.bias
    }

    /// Raw network outputs for `points`, row-major `[n, 1 + e]`.
    fn outputs(&self, points: &[Vec3]) -> Result<Vec<f32>, MapError> {
        let mut out = Vec::with_capacity(points.len() * self.config.output_width());
        for chunk in points.chunks(QUERY_CHUNK) {
            let x = self
                .model
                .encode(&self.config.encoding, chunk, None, &self.device);
            let y = self
                .model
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

    /// Predicted signed distance at each point, metres.
    ///
    /// # Errors
    /// [`MapError::Readback`].
    pub fn try_sdf(&self, points: &[Vec3]) -> Result<Vec<f32>, MapError> {
        let w = self.config.output_width();
        Ok(self.outputs(points)?.chunks(w).map(|r| r[0]).collect())
    }

    /// Predicted embedding at each point, L2-normalised.
    ///
    /// # Errors
    /// [`MapError::Readback`].
    pub fn embedding(&self, points: &[Vec3]) -> Result<Vec<Vec<f32>>, MapError> {
        let e = self.config.embedding_dim;
        Ok(self
            .unit_embeddings(points)?
            .chunks(e)
            .map(<[f32]>::to_vec)
            .collect())
    }

    /// [`Self::embedding`] row-major, `[n, embedding_dim]`.
    ///
    /// # Errors
    /// [`MapError`] when the network output cannot be read back.
    pub fn unit_embeddings(&self, points: &[Vec3]) -> Result<Vec<f32>, MapError> {
        let w = self.config.output_width();
        let mut out = Vec::with_capacity(points.len() * (w - 1));
        for r in self.outputs(points)?.chunks(w) {
            let e = &r[1..];
            let n = e.iter().map(|v| v * v).sum::<f32>().sqrt().max(1e-12);
            out.extend(e.iter().map(|v| v / n));
        }
        Ok(out)
    }

    /// Cosine similarity of each point's embedding to the embedding of `text`.
    ///
    /// # Errors
    /// Encoder or readback failures.
    pub fn try_similarity(&self, points: &[Vec3], text: &str) -> Result<Vec<f32>, MapError> {
        let q = self.query_vector(text)?;
        Ok(self
            .embedding(points)?
            .iter()
            .map(|e| cosine_similarity(e, &q))
            .collect())
    }
}

impl TrainedMap {
    /// Values of `head(network output)` and their gradients with respect to the points, by
    /// burn autodiff through the encoding and the network, in chunks of [`QUERY_CHUNK`].
    fn value_and_gradient(
        &self,
        points: &[Vec3],
        head: &dyn Fn(Tensor<2>) -> Tensor<1>,
    ) -> Result<(Vec<f32>, Vec<Vec3>), MapError> {
        let readback = |t: Tensor<1>| {
            t.into_data()
                .try_into_vec_as::<f32>()
                .map_err(|e| MapError::Readback {
                    message: format!("{e:?}"),
                })
        };
        let mut values = Vec::with_capacity(points.len());
        let mut grads = Vec::with_capacity(points.len());
        for chunk in points.chunks(QUERY_CHUNK) {
            let n = chunk.len();
            let flat: Vec<f32> = chunk.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
            let p = Tensor::<2>::from_data(TensorData::new(flat, [n, 3]), &self.device)
                .autodiff()
                .require_grad();
            let x = self
                .model
                .encode(&self.config.encoding, chunk, Some(p.clone()), &self.device);
            let v = head(self.model.forward(x));
            let g = v.clone().sum().backward();
            values.extend(readback(v.inner())?);
            let dp = p.grad(&g).ok_or_else(|| MapError::Readback {
                message: "no gradient reached the query points".into(),
            })?;
            let dp = readback(dp.reshape([3 * n]))?;
            grads.extend(dp.chunks(3).map(|c| Vec3::new(c[0], c[1], c[2])));
        }
        Ok((values, grads))
    }

    /// Predicted signed distance at each point (metres) and its gradient with respect to the
    /// point: for a hash-grid network by [`SdfEvaluator`] (plain Rust, the SDF column only;
    /// 7x faster than autodiff for a planner's few hundred points), else by burn autodiff
    /// through encoding and network, batched.
    ///
    /// # Errors
    /// [`MapError::Readback`].
    pub fn sdf_and_gradient(&self, points: &[Vec3]) -> Result<(Vec<f32>, Vec<Vec3>), MapError> {
        let eval = self.sdf_eval.get_or_init(|| {
            SdfEvaluator::new(&self.model, self.config.encoding.hash_grid_shape())
                .map_err(|e| e.to_string())
        });
        match eval {
            Ok(Some(e)) => return Ok(e.sdf_and_gradient(points)),
            Ok(None) => {}
            Err(message) => {
                return Err(MapError::Readback {
                    message: message.clone(),
                });
            }
        }
        self.value_and_gradient(points, &|y| {
            let n = y.dims()[0];
            y.slice([0..n, 0..1]).reshape([n])
        })
    }

    /// Cosine similarity of each point's embedding to the embedding of `text` (as
    /// [`try_similarity`](Self::try_similarity)) and its gradient with respect to the point.
    ///
    /// # Errors
    /// Encoder or readback failures.
    pub fn similarity_and_gradient(
        &self,
        points: &[Vec3],
        text: &str,
    ) -> Result<(Vec<f32>, Vec<Vec3>), MapError> {
        let q = self.query_vector(text)?;
        let e = self.config.embedding_dim;
        if q.len() != e {
            return Err(MapError::config(
                "embedding_dim",
                format!(
                    "the map has {e} dimensions but the query embedding {}",
                    q.len()
                ),
            ));
        }
        let norm = q.iter().map(|v| f64::from(*v).powi(2)).sum::<f64>().sqrt();
        let q: Vec<f32> = if norm > 0.0 {
            q.iter().map(|v| (f64::from(*v) / norm) as f32).collect()
        } else {
            q
        };
        let query = Tensor::<2>::from_data(TensorData::new(q, [e, 1]), &self.device);
        self.value_and_gradient(points, &|y| {
            let [n, w] = y.dims();
            let emb = y.slice([0..n, 1..w]);
            let len = emb
                .clone()
                .powi_scalar(2)
                .sum_dim(1)
                .sqrt()
                .clamp_min(1e-12);
            (emb / len).matmul(query.clone()).reshape([n])
        })
    }
}
