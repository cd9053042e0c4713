//! [`DifferentiableField`]: a [`SceneField`] that also gives gradients with respect to the query
//! points, what the gradient planner optimises through.

use crate::math::Vec3;

use super::error::PlanError;
use super::field::{GroundTruthField, SceneField};

/// Values and their gradients with respect to the query points.
///
/// # Shapes
/// `points: [n]`; both returned vectors have length `n`, gradients in metres of value per metre.
pub type ValuesAndGradients = (Vec<f32>, Vec<Vec3>);

/// A [`SceneField`] with gradients with respect to the query points (the same shapes as
/// `TrainedMap::sdf_and_gradient` / `similarity_and_gradient`).
pub trait DifferentiableField: SceneField {
    /// Signed distance at each point and its gradient `d sdf / d point`.
    ///
    /// # Errors
    /// [`PlanError::Invalid`] when the field cannot be evaluated.
    fn sdf_and_gradient(&self, points: &[Vec3]) -> Result<ValuesAndGradients, PlanError>;

    /// Similarity to `query` at each point and its gradient `d similarity / d point`.
    ///
    /// # Errors
    /// [`PlanError::UnknownQuery`] when the field cannot score the query.
    fn similarity_and_gradient(
        &self,
        points: &[Vec3],
        query: &str,
    ) -> Result<ValuesAndGradients, PlanError>;
}

/// The unit direction from `closest` to `p` (zero when they coincide).
fn away_from(p: Vec3, closest: Vec3) -> Vec3 {
    let d = p - closest;
    let n = d.length();
    if n > 1e-9 { d / n } else { Vec3::ZERO }
}

impl DifferentiableField for GroundTruthField {
    /// The exact distance's gradient: the unit vector from the nearest surface point to the
    /// query point, flipped inside closed parts (where the signed distance is negative).
    fn sdf_and_gradient(&self, points: &[Vec3]) -> Result<ValuesAndGradients, PlanError> {
        let d = self.truth().distances(points);
        Ok(points
            .iter()
            .zip(&d)
            .map(|(p, s)| {
                let sign = if s.signed_distance_m < 0.0 { -1.0 } else { 1.0 };
                (s.signed_distance_m, sign * away_from(*p, s.closest_point))
            })
            .unzip())
    }

    /// Similarity is `exp(-d)` of the distance `d` to the nearest matching object, so its
    /// gradient, `exp(-d)` long, points from the point towards that object's nearest surface
    /// point.
    fn similarity_and_gradient(
        &self,
        points: &[Vec3],
        query: &str,
    ) -> Result<ValuesAndGradients, PlanError> {
        let targets = self.matching_or_error(query)?;
        Ok(points
            .iter()
            .map(|p| {
                let best = targets
                    .iter()
                    .map(|t| t.distance(*p))
                    .min_by(|a, b| a.distance_m().total_cmp(&b.distance_m()));
                match best {
                    Some(s) => {
                        let v = (-s.distance_m()).exp();
                        (v, -v * away_from(*p, s.closest_point))
                    }
                    None => (0.0, Vec3::ZERO),
                }
            })
            .unzip())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Mesh, Scene, SceneObject};

    fn cube_scene() -> Scene {
        // A closed unit cube [0,1]^3 labelled "box".
        let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
        let positions = vec![
            p(0., 0., 0.),
            p(1., 0., 0.),
            p(1., 1., 0.),
            p(0., 1., 0.),
            p(0., 0., 1.),
            p(1., 0., 1.),
            p(1., 1., 1.),
            p(0., 1., 1.),
        ];
        let triangles = vec![
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
        ];
        let object = SceneObject {
            name: "box".into(),
            label: "box".into(),
            description: None,
            instance_id: 1,
            meshes: vec![Mesh::new(positions, triangles)],
            world_from_object: crate::math::Mat4::IDENTITY,
        };
        Scene::from_objects(vec![object])
    }

    #[test]
    fn gradients_match_finite_differences_of_the_exact_distance() {
        let field = GroundTruthField::new(&cube_scene()).unwrap();
        let points = [
            Vec3::new(1.7, 0.4, 0.5),
            Vec3::new(-0.3, -0.4, 0.2),
            Vec3::new(0.5, 0.5, 1.9),
            Vec3::new(0.8, 0.5, 0.5),
        ];
        let (v, g) = field.sdf_and_gradient(&points).unwrap();
        // Analytic values: outside the face, outside the edge, above, inside (0.2 to x = 1).
        let expect = [0.7, 0.5, 0.9, -0.2];
        for i in 0..points.len() {
            assert!(
                (v[i] - expect[i]).abs() < 1e-5,
                "{i}: {} vs {}",
                v[i],
                expect[i]
            );
            let h = 1e-3;
            for axis in 0..3 {
                let mut e = Vec3::ZERO;
                e[axis] = h;
                let plus = field.sdf(&[points[i] + e]).unwrap()[0];
                let minus = field.sdf(&[points[i] - e]).unwrap()[0];
                let fd = (plus - minus) / (2.0 * h);
                assert!(
                    (fd - g[i][axis]).abs() < 1e-2,
                    "{i} axis {axis}: {fd} vs {}",
                    g[i][axis]
                );
            }
        }
        let (s, gs) = field
            .similarity_and_gradient(&[Vec3::new(1.7, 0.4, 0.5)], "the box")
            .unwrap();
        let e = (-0.7f32).exp();
        assert!((s[0] - e).abs() < 1e-5);
        assert!((gs[0] - Vec3::new(-e, 0.0, 0.0)).length() < 1e-5);
        assert!(matches!(
            field.similarity_and_gradient(&[Vec3::ZERO], "a piano"),
            Err(PlanError::UnknownQuery { .. })
        ));
    }
}
