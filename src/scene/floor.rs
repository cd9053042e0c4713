//! [`FloorProfile`]: how flat a scene's floor is, for a robot model that drives on one flat
//! floor with a small ground clearance.

use serde::Serialize;

use super::Scene;

/// Upward-facing floor area by height around [`Scene::floor_z`]. Only objects that hold part of
/// the flat floor count (a box standing on the floor is an obstacle, not floor; a whole room
/// merged into one mesh is all floor object).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FloorProfile {
    /// The floor height, metres.
    pub floor_z: f32,
    /// The tolerance the profile was measured with, metres.
    pub tolerance_m: f32,
    /// Area within `tolerance_m` of the floor height, m².
    pub flat_m2: f64,
    /// Area more than `tolerance_m` and at most [`FloorProfile::BAND_M`] above it, m².
    pub raised_m2: f64,
    /// Area more than `tolerance_m` and at most [`FloorProfile::BAND_M`] below it, m².
    pub sunk_m2: f64,
    /// Highest point of that raised area above the floor height, metres (0 when none).
    pub max_rise_m: f32,
}

impl FloorProfile {
    /// Heights farther than this from the floor are steps, furniture or another level, not
    /// unevenness of the floor, metres.
    pub const BAND_M: f32 = 0.15;

    /// Share of the floor objects' area near the floor height that lies off it (raised or
    /// sunk beyond the tolerance).
    pub fn uneven_share(&self) -> f64 {
        let total = self.flat_m2 + self.raised_m2 + self.sunk_m2;
        if total > 0.0 {
            (self.raised_m2 + self.sunk_m2) / total
        } else {
            0.0
        }
    }
}

impl Scene {
    /// The profile of the floor around [`Scene::floor_z`] with `tolerance_m`; `None` when the
    /// scene has no floor.
    pub fn floor_profile(&self, tolerance_m: f32) -> Option<FloorProfile> {
        let floor_z = self.floor_z()?;
        let mut profile = FloorProfile {
            floor_z,
            tolerance_m,
            flat_m2: 0.0,
            raised_m2: 0.0,
            sunk_m2: 0.0,
            max_rise_m: 0.0,
        };
        for object in &self.objects {
            let (mut flat, mut raised, mut sunk, mut rise) = (0.0f64, 0.0f64, 0.0f64, 0.0f32);
            for ([a, b, c], area) in object.meshes.iter().flat_map(|m| m.upward_triangles()) {
                let area = f64::from(area);
                let dz = (a.z + b.z + c.z) / 3.0 - floor_z;
                if dz.abs() <= tolerance_m {
                    flat += area;
                } else if dz > tolerance_m && dz <= FloorProfile::BAND_M {
                    raised += area;
                    rise = rise.max(a.z.max(b.z).max(c.z) - floor_z);
                } else if dz < -tolerance_m && dz >= -FloorProfile::BAND_M {
                    sunk += area;
                }
            }
            if flat > 0.0 {
                profile.flat_m2 += flat;
                profile.raised_m2 += raised;
                profile.sunk_m2 += sunk;
                profile.max_rise_m = profile.max_rise_m.max(rise);
            }
        }
        Some(profile)
    }
}
