//! Instance and room goals drawn from a scene's ground truth ([`instance_and_room_queries`]):
//! "the lamp next to the bed" where one lamp is clearly the one beside a bed, "the plant in the
//! bedroom" where plants stand in other rooms too, and "go to the kitchen" for each kind of
//! room the scene knows, each phrased by one of a few templates (GOAT-Bench's language goals
//! the same way).
//!
//! Only unambiguous goals are drawn: a near-goal's target is within [`NEAR_MAX_M`] of its
//! anchor and every other object of its label is at least [`NEAR_MARGIN_M`] farther from any
//! anchor; an in-room goal's label has objects outside rooms of that kind as well.

use rand::SeedableRng;
use rand::seq::{IndexedRandom, SliceRandom};
use rand_chacha::ChaCha8Rng;

use crate::math::Vec2;
use crate::scene::{Scene, SceneObject, is_structural};

use super::queries::QuerySpec;

/// A near-goal's target lies at most this far (bounds centres, floor plane) from its anchor,
/// metres.
pub const NEAR_MAX_M: f32 = 2.0;

/// Every other object of the target's label lies at least this much farther from the anchor
/// label's objects than the target, metres.
pub const NEAR_MARGIN_M: f32 = 1.0;

/// Phrasings of a near-goal: `{t}` the target's label, `{a}` the anchor's.
const NEAR_TEMPLATES: &[&str] = &[
    "the {t} next to the {a}",
    "go to the {t} beside the {a}",
    "the {t} closest to the {a}",
    "take me to the {t} near the {a}",
    "find the {t} by the {a}",
];

/// Phrasings of an in-room goal: `{t}` the target's label, `{r}` the room kind.
const IN_ROOM_TEMPLATES: &[&str] = &["the {t} in the {r}", "go to the {t} in the {r}"];

/// Phrasings of a room goal: `{r}` the room kind.
const ROOM_TEMPLATES: &[&str] = &[
    "go to the {r}",
    "take me to the {r}",
    "head to the {r} please",
];

/// How many goals of each kind a scene gives at most.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StructuredQueryCounts {
    /// Near-goals ("the lamp next to the bed").
    pub near: usize,
    /// In-room goals ("the plant in the bedroom").
    pub in_room: usize,
    /// Room goals ("go to the kitchen").
    pub rooms: usize,
}

impl Default for StructuredQueryCounts {
    fn default() -> Self {
        Self {
            near: 8,
            in_room: 4,
            rooms: 6,
        }
    }
}

/// The goal objects of a scene: non-structural, with triangles and bounds; (label, floor
/// centre of the bounds, room kind it stands in).
fn goal_objects(scene: &Scene) -> Vec<(&SceneObject, Vec2, Option<String>)> {
    scene
        .objects
        .iter()
        .filter(|o| !is_structural(&o.label) && !o.label.trim().is_empty())
        .filter(|o| o.triangle_count() > 0)
        .filter_map(|o| {
            let (lo, hi) = o.bounds()?;
            let centre = (0.5 * (lo + hi)).truncate();
            let room = scene
                .rooms
                .iter()
                .find(|r| r.contains(centre))
                .map(|r| r.kind());
            Some((o, centre, room))
        })
        .collect()
}

/// The instance of `label` nearest (bounds centres, floor plane) to an object labelled one of
/// `near` in `scene` ([`QuerySpec::near`]'s rule), with its distance; ties: the lower id.
pub fn nearest_instance(scene: &Scene, label: &str, near: &[String]) -> Option<(u32, f32)> {
    let objects = goal_objects(scene);
    let anchors: Vec<Vec2> = objects
        .iter()
        .filter(|(o, _, _)| near.iter().any(|n| n.eq_ignore_ascii_case(&o.label)))
        .map(|(_, c, _)| *c)
        .collect();
    objects
        .iter()
        .filter(|(o, _, _)| o.label.eq_ignore_ascii_case(label))
        .map(|(o, c, _)| {
            let d = anchors
                .iter()
                .map(|a| a.distance(*c))
                .fold(f32::INFINITY, f32::min);
            (o.instance_id, d)
        })
        .filter(|(_, d)| d.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
}

/// The instances of `label` whose bounds centre lies inside a room of kind `room`.
pub fn instances_in_room(scene: &Scene, label: &str, room: &str) -> Vec<u32> {
    goal_objects(scene)
        .into_iter()
        .filter(|(o, _, r)| o.label.eq_ignore_ascii_case(label) && r.as_deref() == Some(room))
        .map(|(o, _, _)| o.instance_id)
        .collect()
}

/// Instance and room goals of `scene` (see the module docs), at most `counts` of each kind,
/// drawn and phrased by `seed`; none of a kind the scene cannot give (room goals need
/// rooms).
pub fn instance_and_room_queries(
    scene: &Scene,
    seed: u64,
    counts: StructuredQueryCounts,
) -> Vec<QuerySpec> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_1a57_0b1e_c7ed);
    let objects = goal_objects(scene);
    let mut labels: Vec<String> = objects.iter().map(|(o, _, _)| o.label.clone()).collect();
    labels.sort();
    labels.dedup();
    let count = |l: &str| objects.iter().filter(|(o, _, _)| o.label == l).count();
    let phrase = |template: &str, t: &str, a: &str| {
        template
            .replace("{t}", t)
            .replace("{a}", a)
            .replace("{r}", a)
    };

    // Near-goals: per label with two or more instances, the anchor label that singles one
    // out by the widest margin.
    let mut near = Vec::new();
    for target in labels.iter().filter(|l| count(l) >= 2) {
        let best = labels
            .iter()
            .filter(|a| *a != target)
            .filter_map(|anchor| {
                let anchors: Vec<Vec2> = objects
                    .iter()
                    .filter(|(o, _, _)| o.label == *anchor)
                    .map(|(_, c, _)| *c)
                    .collect();
                let mut d: Vec<f32> = objects
                    .iter()
                    .filter(|(o, _, _)| o.label == *target)
                    .map(|(_, c, _)| {
                        anchors
                            .iter()
                            .map(|a| a.distance(*c))
                            .fold(f32::INFINITY, f32::min)
                    })
                    .collect();
                d.sort_by(f32::total_cmp);
                let margin = d[1] - d[0];
                (d[0] <= NEAR_MAX_M && margin >= NEAR_MARGIN_M).then_some((margin, anchor))
            })
            .max_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(a.1)));
        if let Some((_, anchor)) = best {
            near.push((target.clone(), anchor.clone()));
        }
    }
    near.shuffle(&mut rng);
    let mut out: Vec<QuerySpec> = Vec::new();
    for (target, anchor) in near.into_iter().take(counts.near) {
        let template = NEAR_TEMPLATES
            .choose(&mut rng)
            .unwrap_or(&NEAR_TEMPLATES[0]);
        out.push(QuerySpec::instance(
            phrase(template, &target, &anchor),
            [target],
            [anchor],
        ));
    }

    // In-room goals: a label with objects inside rooms of one kind and outside them.
    let mut in_room = Vec::new();
    for target in &labels {
        let mut kinds: Vec<String> = objects
            .iter()
            .filter(|(o, _, _)| o.label == *target)
            .filter_map(|(_, _, r)| r.clone())
            .collect();
        kinds.sort();
        kinds.dedup();
        for kind in kinds {
            let outside = objects
                .iter()
                .any(|(o, _, r)| o.label == *target && r.as_deref() != Some(kind.as_str()));
            if outside {
                in_room.push((target.clone(), kind));
            }
        }
    }
    in_room.shuffle(&mut rng);
    for (target, kind) in in_room.into_iter().take(counts.in_room) {
        let template = IN_ROOM_TEMPLATES
            .choose(&mut rng)
            .unwrap_or(&IN_ROOM_TEMPLATES[0]);
        out.push(QuerySpec::in_room(
            phrase(template, &target, &kind),
            [target],
            kind,
        ));
    }

    // Room goals: each kind of room.
    let mut kinds: Vec<String> = scene.rooms.iter().map(|r| r.kind()).collect();
    kinds.sort();
    kinds.dedup();
    kinds.shuffle(&mut rng);
    for kind in kinds.into_iter().take(counts.rooms) {
        let template = ROOM_TEMPLATES
            .choose(&mut rng)
            .unwrap_or(&ROOM_TEMPLATES[0]);
        out.push(QuerySpec::room(phrase(template, "", &kind), kind));
    }
    out
}

/// The instance ids of `query`'s target objects in `scene`: for a category goal every object
/// of its labels; for an instance goal the object [`nearest_instance`] picks, or those
/// [`instances_in_room`] gives; for a room goal the goal objects inside its rooms (what an
/// oracle may aim for: success is still judged by the room).
pub fn target_instances(scene: &Scene, query: &super::queries::ResolvedQuery) -> Vec<u32> {
    use super::queries::QueryGoal;
    let objects = goal_objects(scene);
    match query.goal() {
        QueryGoal::Category => objects
            .iter()
            .filter(|(o, _, _)| query.labels.contains(&o.label))
            .map(|(o, _, _)| o.instance_id)
            .collect(),
        QueryGoal::Instance => match &query.room {
            Some(room) => {
                let mut ids: Vec<u32> = query
                    .labels
                    .iter()
                    .flat_map(|l| instances_in_room(scene, l, room))
                    .collect();
                ids.sort_unstable();
                ids.dedup();
                ids
            }
            None => query
                .labels
                .iter()
                .filter_map(|l| nearest_instance(scene, l, &query.near))
                .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
                .map(|(id, _)| vec![id])
                .unwrap_or_default(),
        },
        QueryGoal::Room => objects
            .iter()
            .filter(|(_, _, r)| r.is_some() && *r == query.room)
            .map(|(o, _, _)| o.instance_id)
            .collect(),
    }
}

/// The exact scene as a field told what each of `queries` means, the oracle `usanet eval`
/// runs without a map: a category goal its labels
/// ([`crate::plan::GroundTruthField::with_query_labels`], so that a paraphrase scores), an
/// instance or room goal its objects ([`target_instances`],
/// [`crate::plan::GroundTruthField::with_query_instances`]).
///
/// # Errors
/// When the scene has no triangles.
pub fn oracle_field(
    scene: &Scene,
    queries: &[super::queries::ResolvedQuery],
) -> Result<crate::plan::GroundTruthField, crate::scene::SceneError> {
    use super::queries::QueryGoal;
    let mut field = crate::plan::GroundTruthField::new(scene)?;
    for q in queries {
        field = match q.goal() {
            QueryGoal::Category => field.with_query_labels(&q.text, &q.labels),
            QueryGoal::Instance | QueryGoal::Room => {
                field.with_query_instances(&q.text, target_instances(scene, q))
            }
        };
    }
    Ok(field)
}
