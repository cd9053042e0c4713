//! Habitat-Lab's navigation measures, [`spl`] and [`soft_spl`]: written into every step's
//! [`super::StepInfo`] and averaged by [`super::rollout`], so both report the same numbers.

/// SPL (Anderson et al. 2018; Habitat-Lab's `SPL` measure): `success * l / max(l, p)`, with
/// `l` the shortest (geodesic) path length from the start to the goal region and `p` the
/// length driven, metres. A success with `l = p = 0` scores 1.
pub fn spl(success: bool, shortest_m: f32, travelled_m: f32) -> f32 {
    if !success {
        return 0.0;
    }
    let longest = shortest_m.max(travelled_m);
    if longest > 0.0 {
        shortest_m / longest
    } else {
        1.0
    }
}

/// Soft SPL (Habitat-Lab's `SoftSPL` measure): `max(0, 1 - d / l) * l / max(l, p)`, with `d`
/// the geodesic distance still to go, `l` and `p` as in [`spl`]: progress in place of
/// success. An unknown `d` (goal unreachable from here) counts as no progress; with `l = 0`
/// the score is 1 at the goal (`d = 0`), else 0.
pub fn soft_spl(distance_to_goal_m: Option<f32>, shortest_m: f32, travelled_m: f32) -> f32 {
    if shortest_m <= 0.0 {
        return if distance_to_goal_m == Some(0.0) {
            1.0
        } else {
            0.0
        };
    }
    let progress = distance_to_goal_m.map_or(0.0, |d| (1.0 - d / shortest_m).max(0.0));
    progress * shortest_m / shortest_m.max(travelled_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spl_and_soft_spl_follow_habitat() {
        assert_eq!(spl(false, 4.0, 4.0), 0.0);
        assert_eq!(spl(true, 4.0, 8.0), 0.5);
        assert_eq!(spl(true, 4.0, 2.0), 1.0);
        assert_eq!(spl(true, 0.0, 0.0), 1.0);
        // Half way, along a path twice the shortest: 0.5 * 0.5.
        assert_eq!(soft_spl(Some(2.0), 4.0, 8.0), 0.25);
        assert_eq!(soft_spl(Some(0.0), 4.0, 4.0), 1.0);
        // Further away than at the start: no progress, never negative.
        assert_eq!(soft_spl(Some(6.0), 4.0, 1.0), 0.0);
        assert_eq!(soft_spl(None, 4.0, 1.0), 0.0);
        assert_eq!(soft_spl(Some(0.0), 0.0, 0.0), 1.0);
        assert_eq!(soft_spl(None, 0.0, 0.0), 0.0);
    }
}
