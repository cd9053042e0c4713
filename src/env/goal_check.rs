//! The check [`super::NavEnv::new`] makes before any episode: the scene offers at least one goal
//! an episode can use, or the error says which labels it found and why none can be a goal.

use std::collections::BTreeMap;

use crate::scene::is_structural;

use super::context::SceneContext;
use super::error::EnvError;
use super::spec::EnvSpec;

/// `Ok` when some goal class has a free cell outside its goal region from which the region is
/// reachable (an episode can start there); otherwise [`EnvError::NoUsableGoal`] with every
/// label of the scene and the reason it is no goal: structural, excluded by the spec, no
/// triangles, no free cell within the success distance, or a goal region that covers every
/// free cell (the whole room as one object, e.g. a merged mesh: no start lies outside it).
///
/// # Errors
/// [`EnvError::NoUsableGoal`].
pub(crate) fn check_usable_goals(ctx: &SceneContext, spec: &EnvSpec) -> Result<(), EnvError> {
    let grid = ctx.grid();
    let free: Vec<(usize, usize)> = (0..grid.height)
        .flat_map(|y| (0..grid.width).map(move |x| (x, y)))
        .filter(|&c| grid.is_free(c))
        .collect();
    let mut reasons: BTreeMap<String, String> = BTreeMap::new();
    for class in ctx.classes() {
        let region: std::collections::HashSet<_> = class.region.iter().copied().collect();
        let start = free
            .iter()
            .any(|c| !region.contains(c) && class.field.get(*c).is_some_and(|d| d.is_finite()));
        if start {
            return Ok(());
        }
        let reason = if free.iter().all(|c| region.contains(c)) {
            format!(
                "its goal region (within {} m of it) covers all {} free cells of the grid, so \
                 no episode can start outside it (the whole room as one object?)",
                spec.task.success_distance_m,
                free.len()
            )
        } else {
            "no free cell outside its goal region reaches it".to_string()
        };
        reasons.insert(class.label.clone(), reason);
    }
    for o in &ctx.scene().objects {
        if reasons.contains_key(&o.label) {
            continue;
        }
        let reason = if is_structural(&o.label) {
            "structural (walls, floors and stage parts are never goals)".to_string()
        } else if spec.task.excludes(&o.label) {
            "excluded by the spec (task.excluded_labels)".to_string()
        } else if o.triangle_count() == 0 {
            "no triangles".to_string()
        } else {
            format!(
                "no free cell of the grid within {} m of it (task.success_distance_m)",
                spec.task.success_distance_m
            )
        };
        reasons.insert(o.label.clone(), reason);
    }
    let labels = if reasons.is_empty() {
        "none: the scene has no objects".to_string()
    } else {
        reasons
            .iter()
            .map(|(label, why)| format!("`{label}`: {why}"))
            .collect::<Vec<_>>()
            .join("; ")
    };
    Err(EnvError::NoUsableGoal {
        id: spec.id.clone(),
        labels,
    })
}
