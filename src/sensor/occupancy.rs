//! The paper's baseline map: a 2-D occupancy grid from the raw point cloud.
//!
//! Each frame votes per cell: **occupied** (1) when one of its points lies in the robot's height
//! band above the cell, **free** (0) when the frame saw the floor there and nothing in the band.
//! A cell's value is the moving average of its votes over the frames that observed it
//! (`m <- m + alpha (vote - m)`, starting from the first vote); the map is that average
//! thresholded, with never-observed cells counted as occupied, then inflated by the robot
//! radius (Minkowski sum with a disc).

use serde::{Deserialize, Serialize};

use crate::grid::{Grid2, OccupancyGrid};
use crate::math::{Vec2, Vec3};

/// Occupancy-grid settings. Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OccupancyConfig {
    /// Cell size, metres [0.1, as in the paper].
    pub cell_m: f32,
    /// Bottom of the obstacle band above the floor, metres [0.05]: lower points are floor.
    pub band_min_m: f32,
    /// Top of the obstacle band above the floor, metres [1.4, the robot's height].
    pub band_max_m: f32,
    /// Moving-average rate per observing frame [0.3].
    pub alpha: f32,
    /// Cells whose average exceeds this are occupied [0.5].
    pub threshold: f32,
    /// Obstacles are grown by this radius, metres [0.28, the robot's turning radius].
    pub inflate_m: f32,
}

impl Default for OccupancyConfig {
    fn default() -> Self {
        Self {
            cell_m: 0.1,
            band_min_m: 0.05,
            band_max_m: 1.4,
            alpha: 0.3,
            threshold: 0.5,
            inflate_m: 0.28,
        }
    }
}

/// An occupancy map being built frame by frame.
#[derive(Clone, Debug)]
pub struct OccupancyMapBuilder {
    config: OccupancyConfig,
    floor_z: f32,
    average: Grid2<f32>,
    observed: Grid2<bool>,
}

impl OccupancyMapBuilder {
    /// An empty map over the rectangle `lo..hi` (world `(x, y)`, metres) for a floor at
    /// `floor_z`.
    pub fn new(lo: Vec2, hi: Vec2, floor_z: f32, config: OccupancyConfig) -> Self {
        let average = Grid2::covering(lo, hi, config.cell_m, 0.0f32);
        let observed = average.map(|_, _| false);
        Self {
            config,
            floor_z,
            average,
            observed,
        }
    }

    /// Adds one frame's world points (back-projected valid depth pixels).
    pub fn add_frame(&mut self, points_world: &[Vec3]) {
        const UNSEEN: u8 = 0;
        const FLOOR: u8 = 1;
        const OBSTACLE: u8 = 2;
        let mut vote = self.average.map(|_, _| UNSEEN);
        for p in points_world {
            if !p.is_finite() {
                continue;
            }
            let Some(cell) = vote.cell_at(p.truncate()) else {
                continue;
            };
            let h = p.z - self.floor_z;
            let v = if h < self.config.band_min_m {
                FLOOR
            } else if h <= self.config.band_max_m {
                OBSTACLE
            } else {
                continue;
            };
            if let Some(slot) = vote.get_mut(cell) {
                *slot = (*slot).max(v);
            }
        }
        let alpha = self.config.alpha;
        for i in 0..vote.data.len() {
            let x = match vote.data[i] {
                UNSEEN => continue,
                OBSTACLE => 1.0,
                _ => 0.0,
            };
            if self.observed.data[i] {
                self.average.data[i] += alpha * (x - self.average.data[i]);
            } else {
                self.average.data[i] = x;
                self.observed.data[i] = true;
            }
        }
    }

    /// Cells observed by at least one frame.
    pub fn observed(&self) -> &Grid2<bool> {
        &self.observed
    }

    /// The thresholded map before inflation (`true` = occupied or never observed).
    pub fn raw(&self) -> OccupancyGrid {
        self.average.map(|c, &m| {
            !self.observed.get(c).copied().unwrap_or(false) || m > self.config.threshold
        })
    }

    /// The map planners use: [`Self::raw`] inflated by `inflate_m`.
    pub fn build(&self) -> OccupancyGrid {
        self.raw().inflated(self.config.inflate_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn votes_average_and_unobserved_cells_are_occupied() {
        let config = OccupancyConfig {
            inflate_m: 0.0,
            ..OccupancyConfig::default()
        };
        let mut map = OccupancyMapBuilder::new(Vec2::ZERO, Vec2::new(1.0, 1.0), 0.0, config);
        // Floor seen everywhere in the left half, a post at (0.25, 0.55) in the band.
        let mut pts: Vec<Vec3> = (0..5)
            .flat_map(|i| {
                (0..10).map(move |j| Vec3::new(0.05 + 0.1 * i as f32, 0.05 + 0.1 * j as f32, 0.0))
            })
            .collect();
        pts.push(Vec3::new(0.25, 0.55, 0.8));
        pts.push(Vec3::new(0.35, 0.35, 2.5)); // above the band: ignored
        map.add_frame(&pts);
        let raw = map.raw();
        assert!(raw.get((2, 5)).copied().unwrap(), "the post");
        assert!(!raw.get((3, 3)).copied().unwrap(), "floor only");
        assert!(raw.get((8, 8)).copied().unwrap(), "never observed");
        // A spurious obstacle in one frame is voted down by later frames that see floor.
        let mut pts2: Vec<Vec3> = pts.clone();
        pts2.retain(|p| p.z < 0.01);
        for _ in 0..3 {
            map.add_frame(&pts2);
        }
        assert!(
            !map.raw().get((2, 5)).copied().unwrap(),
            "0.7^3 = 0.34 < 0.5"
        );
    }
}
