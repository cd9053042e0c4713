//! Path metrics against ground truth: collisions swept with rapier, SPL.

use serde::Serialize;

use crate::math::Vec2;
use crate::physics::{PhysicsError, PhysicsScene};

/// Collisions of one path in the true scene.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PathCollisions {
    /// Separate collisions: the path is cut into pieces of at most `piece_m`, each piece swept
    /// with the robot's collider; a collision is a run of consecutive colliding pieces.
    pub collisions: usize,
    /// Distance along the path of the first contact, metres.
    pub first_contact_m: Option<f32>,
    /// The robot's position `(x, y)` at the first contact, metres.
    pub first_contact_at: Option<[f32; 2]>,
    /// Instance id of the object the robot first touches.
    pub first_contact_instance: Option<u32>,
    /// Path length, metres.
    pub length_m: f32,
}

/// Sweeps the robot along `waypoints` in `physics` (the true scene), piece by piece (pieces of
/// at most `piece_m` metres, each swept continuously by
/// [`PhysicsScene::first_collision_along`]), and counts separate collisions.
///
/// # Errors
/// [`PhysicsError::InvalidQuery`] for non-finite waypoints or a non-positive `piece_m`.
pub fn path_collisions(
    physics: &PhysicsScene,
    waypoints: &[Vec2],
    piece_m: f32,
) -> Result<PathCollisions, PhysicsError> {
    if !(piece_m.is_finite() && piece_m > 0.0) {
        return Err(PhysicsError::InvalidQuery(format!(
            "piece length {piece_m} must be positive"
        )));
    }
    let mut collisions = 0;
    let mut first_contact_m = None;
    let mut first_contact = None;
    let mut travelled = 0.0f32;
    let mut in_contact = false;
    if waypoints.len() == 1 {
        let p = waypoints[0];
        if let Some(hit) = physics.first_collision_along(&[[p.x, p.y]])? {
            return Ok(PathCollisions {
                collisions: 1,
                first_contact_m: Some(0.0),
                first_contact_at: Some([p.x, p.y]),
                first_contact_instance: Some(hit.instance_id),
                length_m: 0.0,
            });
        }
    }
    for w in waypoints.windows(2) {
        let (a, b) = (w[0], w[1]);
        let length = (b - a).length();
        let pieces = ((length / piece_m).ceil() as usize).max(1);
        for k in 0..pieces {
            let p = a + (b - a) * (k as f32 / pieces as f32);
            let q = a + (b - a) * ((k + 1) as f32 / pieces as f32);
            let hit = physics.first_collision_along(&[[p.x, p.y], [q.x, q.y]])?;
            match hit {
                Some(h) => {
                    if !in_contact {
                        collisions += 1;
                        first_contact_m.get_or_insert(travelled + h.distance_m);
                        first_contact.get_or_insert(h);
                    }
                    in_contact = true;
                }
                None => in_contact = false,
            }
            travelled += length / pieces as f32;
        }
    }
    Ok(PathCollisions {
        collisions,
        first_contact_m,
        first_contact_at: first_contact.map(|h| [h.pose.x, h.pose.y]),
        first_contact_instance: first_contact.map(|h| h.instance_id),
        length_m: travelled,
    })
}

/// Success weighted by path length (Anderson et al. 2018) over episodes
/// `(success, geodesic_m, path_m)`: `mean(S * l / max(p, l))`; `None` without episodes.
/// An episode with a zero geodesic and success scores 1.
pub fn spl(episodes: &[(bool, f32, f32)]) -> Option<f64> {
    if episodes.is_empty() {
        return None;
    }
    let sum: f64 = episodes
        .iter()
        .map(|&(s, l, p)| {
            if !s {
                0.0
            } else if l <= 0.0 {
                1.0
            } else {
                f64::from(l) / f64::from(p.max(l))
            }
        })
        .sum();
    Some(sum / episodes.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spl_on_hand_computed_episodes() {
        // Success on the shortest path: 1; success at twice the length: 0.5; failure: 0;
        // a path shorter than the geodesic (goal region reached early) counts as 1.
        let e = [
            (true, 4.0, 4.0),
            (true, 3.0, 6.0),
            (false, 2.0, 2.0),
            (true, 5.0, 4.0),
        ];
        assert_eq!(spl(&e), Some((1.0 + 0.5 + 0.0 + 1.0) / 4.0));
        assert_eq!(spl(&[]), None);
        assert_eq!(spl(&[(true, 0.0, 0.0)]), Some(1.0));
    }
}
