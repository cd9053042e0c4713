//! [`SceneField`]: what planners query — signed distance and text similarity at points.

use std::collections::HashMap;

use crate::map::Vocabulary;
use crate::math::Vec3;
use crate::scene::{GroundTruth, Scene};

use super::error::PlanError;

/// A continuous scene representation planners can query: the USA-Net map, or the exact ground
/// truth (an oracle used for tests and as the reference in evaluations).
pub trait SceneField: Sync {
    /// Signed distance to the nearest surface at each point, metres.
    ///
    /// # Errors
    /// [`PlanError::Field`] when the field cannot evaluate them (a map whose network output
    /// cannot be read back).
    fn sdf(&self, points: &[Vec3]) -> Result<Vec<f32>, PlanError>;

    /// Similarity of each point to the text `query` (higher is better; only the order matters).
    ///
    /// # Errors
    /// [`PlanError::UnknownQuery`] when the field cannot score the query.
    fn similarity(&self, points: &[Vec3], query: &str) -> Result<Vec<f32>, PlanError>;

    /// What the field's training scan observed of the floor plan (carved free space, obstacle
    /// points, floor height), when it has one [none: the exact field needs no evidence].
    fn observed(&self) -> Option<&crate::map::ObservedSpace> {
        None
    }

    /// The field's unit embeddings at `points`, row-major (a multiple of `points.len()`
    /// values), when similarity is a cosine against a text embedding [none]: planners that
    /// score many queries at the same points compute them once and score each query with
    /// [`Self::query_embedding`].
    ///
    /// # Errors
    /// The field's.
    fn embeddings(&self, _points: &[Vec3]) -> Option<Result<Vec<f32>, PlanError>> {
        None
    }

    /// The embedding of `query` that [`Self::embeddings`] are compared with (any norm; the
    /// similarity is the cosine) [none].
    ///
    /// # Errors
    /// The encoder's.
    fn query_embedding(&self, _query: &str) -> Option<Result<Vec<f32>, PlanError>> {
        None
    }

    /// The targets the field's embeddings were trained towards, when it decodes queries into
    /// them [none]: text goals then go where the points are classified as the label whose
    /// target is nearest the query (see [`Vocabulary`]).
    ///
    /// # Errors
    /// The encoder's.
    fn vocabulary(&self) -> Option<Result<Vocabulary, PlanError>> {
        None
    }
}

/// The exact scene as a field: SDF from the meshes; similarity of a point to a query is
/// `exp(-d)`, `d` its distance to the nearest object whose label the query contains (1 on
/// such an object, falling towards 0 away from it, like a cosine score's useful range), or,
/// for a query told its labels ([`Self::with_query_labels`]: a paraphrase names none), whose
/// label is one of those.
pub struct GroundTruthField {
    truth: GroundTruth,
    /// Per object: (label, description, truth of that object alone).
    objects: Vec<(String, Option<String>, GroundTruth)>,
    /// Per object of `objects`: its instance id.
    instance_ids: Vec<u32>,
    /// Lower-cased, trimmed query text -> lower-cased target labels.
    query_labels: HashMap<String, Vec<String>>,
    /// Lower-cased, trimmed query text -> the instance ids it means (an instance goal).
    query_instances: HashMap<String, Vec<u32>>,
}

impl std::fmt::Debug for GroundTruthField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GroundTruthField")
            .field("objects", &self.objects.len())
            .finish()
    }
}

impl GroundTruthField {
    /// Builds the field of `scene`.
    ///
    /// # Errors
    /// When the scene has no triangles.
    pub fn new(scene: &Scene) -> Result<Self, crate::scene::SceneError> {
        let truth = GroundTruth::new(scene)?;
        let mut objects = Vec::new();
        let mut instance_ids = Vec::new();
        for o in &scene.objects {
            if o.triangle_count() == 0 {
                continue;
            }
            instance_ids.push(o.instance_id);
            objects.push((
                o.label.clone(),
                o.description.clone(),
                GroundTruth::of_objects([o])?,
            ));
        }
        Ok(Self {
            truth,
            objects,
            instance_ids,
            query_labels: HashMap::new(),
            query_instances: HashMap::new(),
        })
    }

    /// Tells the field the objects the query `text` means by instance id (an instance goal,
    /// "the lamp next to the bed"): it then matches those objects only. Takes precedence over
    /// [`Self::with_query_labels`] for the same text.
    pub fn with_query_instances(mut self, text: &str, ids: impl IntoIterator<Item = u32>) -> Self {
        self.query_instances
            .insert(text.trim().to_lowercase(), ids.into_iter().collect());
        self
    }

    /// Tells the field the target labels of the query `text` (case-insensitive): it then
    /// matches the objects whose label is one of `labels` instead of those whose label the
    /// text contains, so that it can score a paraphrase ("a place to take a nap" -> `bed`).
    /// A later call for the same text replaces the labels.
    pub fn with_query_labels(
        mut self,
        text: &str,
        labels: impl IntoIterator<Item = impl AsRef<str>>,
    ) -> Self {
        self.query_labels.insert(
            text.trim().to_lowercase(),
            labels
                .into_iter()
                .map(|l| l.as_ref().trim().to_lowercase())
                .collect(),
        );
        self
    }

    /// The exact ground truth.
    pub fn truth(&self) -> &GroundTruth {
        &self.truth
    }

    /// The objects matching `query`: for a query told its instances
    /// ([`Self::with_query_instances`]), those; for a query told its labels
    /// ([`Self::with_query_labels`]), those with one of them; otherwise those whose label is
    /// contained in the query ("go to the refrigerator" matches "refrigerator") or equals it.
    fn matching(&self, query: &str) -> Vec<&GroundTruth> {
        let q = query.to_lowercase();
        if let Some(ids) = self.query_instances.get(q.trim()) {
            return self
                .objects
                .iter()
                .zip(&self.instance_ids)
                .filter(|(_, id)| ids.contains(id))
                .map(|((_, _, t), _)| t)
                .collect();
        }
        let told = self.query_labels.get(q.trim());
        self.objects
            .iter()
            .filter(|(label, _, _)| {
                let l = label.to_lowercase();
                match told {
                    Some(labels) => !l.is_empty() && labels.contains(&l),
                    None => !l.is_empty() && q.contains(&l),
                }
            })
            .map(|(_, _, t)| t)
            .collect()
    }

    /// [`Self::matching`], or [`PlanError::UnknownQuery`] listing the scene's labels when
    /// nothing matches.
    pub(crate) fn matching_or_error(&self, query: &str) -> Result<Vec<&GroundTruth>, PlanError> {
        let targets = self.matching(query);
        if targets.is_empty() {
            let mut labels: Vec<&str> = self.objects.iter().map(|(l, _, _)| l.as_str()).collect();
            labels.sort_unstable();
            labels.dedup();
            return Err(PlanError::UnknownQuery {
                query: query.to_string(),
                hint: format!("; labels in the scene: {}", labels.join(", ")),
            });
        }
        Ok(targets)
    }
}

impl SceneField for GroundTruthField {
    fn sdf(&self, points: &[Vec3]) -> Result<Vec<f32>, PlanError> {
        Ok(self
            .truth
            .distances(points)
            .iter()
            .map(|d| d.signed_distance_m)
            .collect())
    }

    fn similarity(&self, points: &[Vec3], query: &str) -> Result<Vec<f32>, PlanError> {
        let targets = self.matching_or_error(query)?;
        Ok(points
            .iter()
            .map(|p| {
                (-targets
                    .iter()
                    .map(|t| t.distance(*p).distance_m())
                    .fold(f32::INFINITY, f32::min))
                .exp()
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::Vocabulary;

    /// Two bed targets (different descriptions), a nightstand; keys differ from the vectors.
    fn vocabulary() -> Vocabulary {
        Vocabulary {
            labels: vec!["bed".into(), "bed".into(), "nightstand".into()],
            vectors: vec![
                vec![1.0, 0.0, 0.0],
                vec![0.8, 0.6, 0.0],
                vec![0.0, 0.0, 1.0],
            ],
            keys: vec![
                vec![0.0, 1.0, 0.0],
                vec![0.0, 1.0, 0.0],
                vec![1.0, 0.0, 0.0],
            ],
            resolver: None,
        }
    }

    #[test]
    fn queries_decode_by_key_and_points_score_by_label_margin() {
        let v = vocabulary();
        // Keys, not vectors, decide: [1, 0, 0] is the nightstand's key (and the bed's vector).
        assert_eq!(v.decode(&[2.0, 0.1, 0.0]), Some("nightstand"));
        assert_eq!(v.decode(&[0.0, 3.0, 0.0]), Some("bed"));
        // Scores per point against the three targets: a bed point, a nightstand point, a
        // point between them.
        let scores = [
            0.2, 0.9, 0.1, /**/ 0.3, 0.2, 0.8, /**/ 0.5, 0.4, 0.45,
        ];
        let bed = v.margins(&scores, "bed");
        let expected = [0.9 - 0.1, 0.3 - 0.8, 0.5 - 0.45];
        for (m, e) in bed.iter().zip(expected) {
            assert!((m - e).abs() < 1e-6, "{bed:?}");
        }
        let nightstand = v.margins(&scores, "nightstand");
        assert!(nightstand[1] > 0.0 && nightstand[0] < 0.0 && nightstand[2] < 0.0);
        assert_eq!(
            Vocabulary {
                labels: vec![],
                vectors: vec![],
                keys: vec![],
                resolver: None,
            }
            .decode(&[1.0]),
            None
        );
    }
}
