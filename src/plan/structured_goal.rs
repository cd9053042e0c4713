//! Instance and room goals on a map, answered from what it learned: "the lamp next to the
//! bed", "the plant in the bedroom", "go to the kitchen".
//!
//! A map knows objects, not rooms or instances: each surface sample is classified against the
//! map's [`Vocabulary`] (its margins, [`Vocabulary::margins`]). The samples classified as one
//! label, linked where they lie within [`INSTANCE_LINK_M`] of each other in the floor plane,
//! are that label's instances on the map ([`map_instances`]), the way VLMaps reads object
//! masks off its map. Then:
//! - an **instance goal** (a target that names its label, a relation and an anchor,
//!   [`parse_relation`]) is the target instance whose centre lies nearest an anchor instance;
//! - a room named as the anchor ("in the bedroom") or as the goal itself ("go to the kitchen",
//!   [`room_asked_for`]) is read through its typical objects (the shipped
//!   [`crate::language::RoomPrior`]: a bed for a bedroom; a stove, an oven, a refrigerator for a
//!   kitchen) that name labels of the map, else through the labels the text encoder puts
//!   nearest the room's name: the anchor's instances are theirs, and a room goal is the
//!   instance with the most of them around it.
//!
//! [`structured_scores`] gives the planner's per-sample scores for such a goal: the target's
//! margins on the chosen instance only, so the usual peak search ends beside it.

use std::collections::BTreeMap;

use crate::language::{LabelScore, MatchKind, parse_relation, room_asked_for, shipped_prior};
use crate::map::Vocabulary;
use crate::math::{Vec2, Vec3};

use super::error::PlanError;

/// Samples of one label closer than this in the floor plane belong to one instance, metres.
pub const INSTANCE_LINK_M: f32 = 0.3;

/// An instance needs at least this many samples (fewer are stray classifications).
pub const INSTANCE_MIN_SAMPLES: usize = 3;

/// A room is read through at most this many labels ...
const ROOM_LABELS: usize = 3;

/// ... each scoring within this of the best label for the room's name.
const ROOM_LABEL_MARGIN: f32 = 0.05;

/// Instances of a room's labels within this of each other count as one room's furniture,
/// metres.
const ROOM_CLUSTER_M: f32 = 3.0;

/// One object as the map sees it: samples classified as one label, linked in the floor plane.
#[derive(Clone, Debug, PartialEq)]
pub struct MapInstance {
    /// The label its samples are classified as.
    pub label: String,
    /// Indices of its samples, ascending.
    pub samples: Vec<usize>,
    /// The mean floor position of its samples.
    pub centre: Vec2,
}

/// The instances of `label` on a map: the samples whose `margins` are positive (classified as
/// `label`), linked where two lie within [`INSTANCE_LINK_M`] in the floor plane, keeping
/// groups of at least [`INSTANCE_MIN_SAMPLES`]; ordered by their first sample.
pub fn map_instances(samples: &[Vec3], margins: &[f32], label: &str) -> Vec<MapInstance> {
    let inside: Vec<usize> = (0..samples.len().min(margins.len()))
        .filter(|&i| margins[i] > 0.0)
        .collect();
    let bucket_of = |p: Vec3| {
        (
            (p.x / INSTANCE_LINK_M).floor() as i64,
            (p.y / INSTANCE_LINK_M).floor() as i64,
        )
    };
    let mut buckets: BTreeMap<(i64, i64), Vec<usize>> = BTreeMap::new();
    for (k, &i) in inside.iter().enumerate() {
        buckets.entry(bucket_of(samples[i])).or_default().push(k);
    }
    let mut parent: Vec<usize> = (0..inside.len()).collect();
    fn root(parent: &mut [usize], mut k: usize) -> usize {
        while parent[k] != k {
            parent[k] = parent[parent[k]];
            k = parent[k];
        }
        k
    }
    for (k, &i) in inside.iter().enumerate() {
        let p = samples[i].truncate();
        let (bx, by) = bucket_of(samples[i]);
        for dx in -1..=1 {
            for dy in -1..=1 {
                let Some(others) = buckets.get(&(bx + dx, by + dy)) else {
                    continue;
                };
                for &m in others {
                    if m < k && samples[inside[m]].truncate().distance(p) <= INSTANCE_LINK_M {
                        let (a, b) = (root(&mut parent, k), root(&mut parent, m));
                        if a != b {
                            parent[a.max(b)] = a.min(b);
                        }
                    }
                }
            }
        }
    }
    let mut groups: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    for (k, &i) in inside.iter().enumerate() {
        let r = root(&mut parent, k);
        groups.entry(r).or_default().push(i);
    }
    let mut out: Vec<MapInstance> = groups
        .into_values()
        .filter(|g| g.len() >= INSTANCE_MIN_SAMPLES)
        .map(|g| {
            let sum = g
                .iter()
                .fold(Vec2::ZERO, |acc, &i| acc + samples[i].truncate());
            MapInstance {
                label: label.to_string(),
                centre: sum / g.len() as f32,
                samples: g,
            }
        })
        .collect();
    out.sort_by_key(|m| m.samples[0]);
    out
}

/// A text's embedding, `None` when the field has no encoder.
pub(crate) type TextEmbedding<'a> = dyn Fn(&str) -> Result<Option<Vec<f32>>, PlanError> + 'a;

/// The per-sample scores of `query` when it is an instance or a room goal: `margins` of the
/// target's label on the chosen instance, `-inf` elsewhere; `None` when `query` is neither
/// (or the map sees none of its target), so that it is read as a whole.
///
/// `scores` are the samples' scores against every target of `vocabulary` (row-major);
/// `embed` gives a text's embedding (`None` when the field has no encoder).
///
/// # Errors
/// The encoder's, through `embed`.
pub(crate) fn structured_scores(
    query: &str,
    samples: &[Vec3],
    vocabulary: &Vocabulary,
    scores: &[f32],
    embed: &TextEmbedding<'_>,
) -> Result<Option<Vec<f32>>, PlanError> {
    let Some(resolver) = vocabulary.resolver.as_deref() else {
        return Ok(None);
    };
    let rank = |text: &str| -> Result<Vec<LabelScore>, PlanError> {
        Ok(embed(text)?
            .map(|e| resolver.rank_embedded(text, &e))
            .unwrap_or_default())
    };
    let named = |ranking: &[LabelScore]| {
        ranking
            .first()
            .filter(|s| matches!(s.kind, MatchKind::Name | MatchKind::Typo))
            .map(|s| s.label.clone())
    };
    let instances = |label: &str| map_instances(samples, &vocabulary.margins(scores, label), label);
    if let Some(relation) = parse_relation(query)
        && let Some(target) = named(&rank(&relation.target)?)
    {
        let anchors: Vec<(String, f32)> = match room_asked_for(&relation.anchor) {
            Some(room) => room_reading(room, &rank)?,
            None => rank(&relation.anchor)?
                .first()
                .map(|s| vec![(s.label.clone(), s.score)])
                .unwrap_or_default(),
        };
        let anchors: Vec<MapInstance> = anchors
            .iter()
            .filter(|(label, _)| *label != target)
            .flat_map(|(label, _)| instances(label))
            .collect();
        if anchors.is_empty() {
            return Ok(None);
        }
        let margins = vocabulary.margins(scores, &target);
        let chosen = map_instances(samples, &margins, &target)
            .into_iter()
            .map(|t| {
                let d = anchors
                    .iter()
                    .map(|a| a.centre.distance(t.centre))
                    .fold(f32::INFINITY, f32::min);
                (d, t)
            })
            .min_by(|a, b| a.0.total_cmp(&b.0));
        return Ok(chosen.map(|(_, t)| only_on(&t, &margins)));
    }
    let Some(room) = room_asked_for(query) else {
        return Ok(None);
    };
    if named(&rank(query)?).is_some() {
        return Ok(None);
    }
    let labels = room_reading(room, &rank)?;
    let candidates: Vec<(MapInstance, f32)> = labels
        .iter()
        .flat_map(|(label, w)| instances(label).into_iter().map(move |m| (m, *w)))
        .collect();
    let chosen = candidates
        .iter()
        .map(|(m, _)| {
            let density: f32 = candidates
                .iter()
                .filter(|(o, _)| o.centre.distance(m.centre) <= ROOM_CLUSTER_M)
                .map(|(_, w)| w)
                .sum();
            (density, m)
        })
        .fold(None::<(f32, &MapInstance)>, |best, (d, m)| match best {
            Some((b, _)) if b >= d => best,
            _ => Some((d, m)),
        });
    Ok(chosen.map(|(_, m)| only_on(m, &vocabulary.margins(scores, &m.label))))
}

/// The map labels a room is read through, weighted: the labels its typical objects
/// ([`crate::language::RoomPrior`]) name (by name or alias, a [`MatchKind::Name`] or typo),
/// weighted from 1 down by 0.05 a place in the prior's order; for a room the prior does not
/// know, or whose objects name no label of the map, [`room_labels`] of the room's name.
///
/// # Errors
/// The encoder's, through `rank`.
fn room_reading(
    room: &str,
    rank: &dyn Fn(&str) -> Result<Vec<LabelScore>, PlanError>,
) -> Result<Vec<(String, f32)>, PlanError> {
    let mut out: Vec<(String, f32)> = Vec::new();
    if let Some(objects) = shipped_prior().and_then(|p| p.objects_of(room)) {
        for (i, object) in objects.iter().enumerate() {
            let ranking = rank(object)?;
            let Some(best) = ranking
                .first()
                .filter(|s| matches!(s.kind, MatchKind::Name | MatchKind::Typo))
            else {
                continue;
            };
            if !out.iter().any(|(l, _)| *l == best.label) {
                out.push((best.label.clone(), 1.0 - 0.05 * i as f32));
            }
        }
    }
    if out.is_empty() {
        out = room_labels(&rank(room)?);
    }
    Ok(out)
}

/// The labels a room's name is read through: the best of `ranking` and those within
/// [`ROOM_LABEL_MARGIN`] of it, at most [`ROOM_LABELS`], with their scores.
fn room_labels(ranking: &[LabelScore]) -> Vec<(String, f32)> {
    let Some(best) = ranking.first().map(|s| s.score) else {
        return Vec::new();
    };
    ranking
        .iter()
        .take_while(|s| s.score >= best - ROOM_LABEL_MARGIN)
        .take(ROOM_LABELS)
        .map(|s| (s.label.clone(), s.score))
        .collect()
}

/// `margins` on `instance`'s samples, `-inf` elsewhere.
fn only_on(instance: &MapInstance, margins: &[f32]) -> Vec<f32> {
    let mut out = vec![f32::NEG_INFINITY; margins.len()];
    for &i in &instance.samples {
        out[i] = margins[i];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classified_samples_split_into_linked_instances() {
        // Two groups of three samples 2 m apart, a stray sample, and unclassified ones.
        let samples: Vec<Vec3> = [0.0, 0.1, 0.2, 2.0, 2.1, 2.25, 5.0, 1.0]
            .iter()
            .map(|&x| Vec3::new(x, 0.0, 0.5))
            .collect();
        let margins = [0.2, 0.1, 0.3, 0.1, 0.4, 0.2, 0.5, -0.1];
        let found = map_instances(&samples, &margins, "lamp");
        assert_eq!(found.len(), 2, "{found:?}");
        assert_eq!(found[0].samples, vec![0, 1, 2]);
        assert_eq!(found[1].samples, vec![3, 4, 5]);
        assert!((found[0].centre.x - 0.1).abs() < 1e-6);
        assert!(found.iter().all(|m| m.label == "lamp"));
    }

    #[test]
    fn a_chain_of_close_samples_is_one_instance_whatever_the_order() {
        let xs = [0.75, 0.0, 0.5, 0.25, 1.0];
        let samples: Vec<Vec3> = xs.iter().map(|&x| Vec3::new(x, 1.0, 0.3)).collect();
        let found = map_instances(&samples, &[1.0; 5], "sofa");
        assert_eq!(found.len(), 1);
        assert_eq!(found[0].samples, vec![0, 1, 2, 3, 4]);
    }

    #[test]
    fn a_room_is_read_through_its_best_labels_only() {
        let s = |label: &str, score: f32| LabelScore {
            label: label.into(),
            score,
            kind: MatchKind::Meaning,
        };
        let ranking = [
            s("stove", 0.60),
            s("refrigerator", 0.58),
            s("sink", 0.56),
            s("counter", 0.555),
            s("bed", 0.30),
        ];
        let labels: Vec<String> = room_labels(&ranking).into_iter().map(|l| l.0).collect();
        assert_eq!(labels, ["stove", "refrigerator", "sink"]);
        assert!(room_labels(&[]).is_empty());
    }
}
