//! [`DifferentiableField`] for the trained USA-Net map, by delegation to its autodiff queries.

use crate::map::TrainedMap;
use crate::math::Vec3;

use super::differentiable::{DifferentiableField, ValuesAndGradients};
use super::error::PlanError;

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
