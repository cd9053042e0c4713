//! The trained USA-Net map as a [`SceneField`] and a [`DifferentiableField`], by delegation to
//! its batched and autodiff queries.

use crate::map::{ObservedSpace, QueryDecoding, TrainedMap, Vocabulary};
use crate::math::Vec3;

use super::differentiable::{DifferentiableField, ValuesAndGradients};
use super::error::PlanError;
use super::field::SceneField;

impl DifferentiableField for TrainedMap {
    fn sdf_and_gradient(&self, points: &[Vec3]) -> Result<ValuesAndGradients, PlanError> {
        TrainedMap::sdf_and_gradient(self, points).map_err(|e| PlanError::Field {
            what: "map SDF gradient".into(),
            message: e.to_string(),
        })
    }

    fn similarity_and_gradient(
        &self,
        points: &[Vec3],
        query: &str,
    ) -> Result<ValuesAndGradients, PlanError> {
        TrainedMap::similarity_and_gradient(self, points, query).map_err(|e| PlanError::Field {
            what: format!("map similarity gradient to `{query}`"),
            message: e.to_string(),
        })
    }
}

impl SceneField for TrainedMap {
    /// Predicted SDF.
    fn sdf(&self, points: &[Vec3]) -> Result<Vec<f32>, PlanError> {
        self.try_sdf(points).map_err(|e| PlanError::Field {
            what: "map SDF".into(),
            message: e.to_string(),
        })
    }

    fn similarity(&self, points: &[Vec3], query: &str) -> Result<Vec<f32>, PlanError> {
        self.try_similarity(points, query)
            .map_err(|e| PlanError::Field {
                what: format!("map similarity to `{query}`"),
                message: e.to_string(),
            })
    }

    fn observed(&self) -> Option<&ObservedSpace> {
        TrainedMap::observed(self)
    }

    /// With [`QueryDecoding::Vocabulary`] only.
    fn vocabulary(&self) -> Option<Result<Vocabulary, PlanError>> {
        (self.query_decoding() == QueryDecoding::Vocabulary).then(|| {
            TrainedMap::vocabulary(self)
                .cloned()
                .map_err(|e| PlanError::Field {
                    what: "map vocabulary".into(),
                    message: e.to_string(),
                })
        })
    }

    fn embeddings(&self, points: &[Vec3]) -> Option<Result<Vec<f32>, PlanError>> {
        Some(self.unit_embeddings(points).map_err(|e| PlanError::Field {
            what: "map embeddings".into(),
            message: e.to_string(),
        }))
    }

    /// The text's own embedding (the grid decodes it with [`SceneField::vocabulary`]).
    fn query_embedding(&self, query: &str) -> Option<Result<Vec<f32>, PlanError>> {
        Some(self.embedder().embed(query).map_err(|e| PlanError::Field {
            what: format!("text encoder on `{query}`"),
            message: e.to_string(),
        }))
    }
}
