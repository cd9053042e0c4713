//! Scanning trajectories: the poses a robot takes to look around every reachable room.
//!
//! [`scan_trajectory`] builds a free-space grid from rapier collision tests, picks viewpoints
//! that cover the reachable region (farthest-point sampling on geodesic distance), orders them
//! into a tour, connects them with A* paths shortened by line of sight, and emits poses: a full
//! in-place turn at each viewpoint and forward steps between them. Every pose and every motion
//! between consecutive poses is checked collision-free against the rapier world.

use serde::{Deserialize, Serialize};

use crate::grid::{
    Cell, Grid2, OccupancyGrid, astar, distance_field, largest_free_region, smooth_path,
};
use crate::math::Vec2;
use crate::physics::{PhysicsError, PhysicsScene, RobotPose, wrap_angle};

/// How a scan trajectory is laid out. Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScanConfig {
    /// Free-space grid cell size, metres [0.1].
    pub cell_m: f32,
    /// Extra clearance kept around the robot's footprint, metres [0.05].
    pub margin_m: f32,
    /// Viewpoints are added until every reachable cell is within this geodesic distance of
    /// one, metres [1.5].
    pub viewpoint_spacing_m: f32,
    /// Heading change between frames of an in-place turn, degrees [30].
    pub turn_step_deg: f32,
    /// Distance between frames while driving, metres [0.25].
    pub drive_step_m: f32,
    /// Seed of the random start heading at each viewpoint [0].
    pub seed: u64,
}

impl Default for ScanConfig {
    fn default() -> Self {
        Self {
            cell_m: 0.1,
            margin_m: 0.05,
            viewpoint_spacing_m: 1.5,
            turn_step_deg: 30.0,
            drive_step_m: 0.25,
            seed: 0,
        }
    }
}

/// Why no scan trajectory could be made.
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryError {
    /// A physics query failed.
    #[error(transparent)]
    Physics(#[from] PhysicsError),
    /// The robot fits nowhere in the scene.
    #[error("no free space for the robot (radius {radius_m} m + margin {margin_m} m) in the scene")]
    NoFreeSpace {
        /// Robot bounding radius.
        radius_m: f32,
        /// Margin.
        margin_m: f32,
    },
    /// A config value is out of range.
    #[error("scan config `{field}`: {message}")]
    Config {
        /// The field.
        field: &'static str,
        /// What is expected.
        message: String,
    },
    /// A planned motion collided in rapier (should not happen with a positive margin).
    #[error("planned motion from {from:?} to {to:?} collides with object {instance_id}")]
    Collision {
        /// Start pose.
        from: RobotPose,
        /// End pose.
        to: RobotPose,
        /// Object hit.
        instance_id: u32,
    },
}

/// A scan: the poses, the free-space grid they were planned on, and the viewpoints.
#[derive(Clone, Debug)]
pub struct ScanTrajectory {
    /// Robot poses, in order; consecutive poses are connected by collision-free motions.
    pub poses: Vec<RobotPose>,
    /// The reachable free-space grid (`true` = blocked or unreachable).
    pub free_space: OccupancyGrid,
    /// The viewpoints in tour order (world `(x, y)`).
    pub viewpoints: Vec<Vec2>,
}

/// Builds the free-space grid: a cell is free when the robot (with `margin_m`) fits at its
/// centre; then keeps only the largest connected region that does not touch the grid border
/// (the inside of the building), or the largest region if every region touches it.
pub fn free_space_grid(
    physics: &PhysicsScene,
    cell_m: f32,
    margin_m: f32,
) -> Result<OccupancyGrid, PhysicsError> {
    let (lo, hi) = physics.bounds();
    let mut grid = Grid2::covering(lo.truncate(), hi.truncate(), cell_m, true);
    for i in 0..grid.data.len() {
        let c = grid.cell_center(grid.cell_of_index(i));
        grid.data[i] = physics.collides_with_margin(RobotPose::new(c.x, c.y, 0.0), margin_m)?;
    }
    // Regions touching the border are outside (or open to the outside).
    let mut blocked = grid.clone();
    let mut remaining = grid.clone();
    let mut best: Option<(usize, Grid2<bool>)> = None;
    for i in 0..grid.data.len() {
        let cell = grid.cell_of_index(i);
        if !remaining.is_free(cell) {
            continue;
        }
        let region = crate::grid::reachable_from(&remaining, cell);
        let mut size = 0;
        let mut touches = false;
        for (j, r) in region.data.iter().enumerate() {
            if *r {
                remaining.data[j] = true;
                size += 1;
                let (x, y) = grid.cell_of_index(j);
                touches |= x == 0 || y == 0 || x + 1 == grid.width || y + 1 == grid.height;
            }
        }
        if !touches && best.as_ref().is_none_or(|(s, _)| size > *s) {
            best = Some((size, region));
        }
    }
    let region = match best {
        Some((_, r)) => r,
        None => largest_free_region(&grid),
    };
    for (b, r) in blocked.data.iter_mut().zip(&region.data) {
        *b = !*r;
    }
    Ok(blocked)
}

/// Plans a scanning trajectory of at least `min_frames` poses (when `min_frames` is larger than
/// the natural tour, the turn and drive steps are refined until it is reached).
///
/// # Errors
/// [`TrajectoryError`] for an invalid config, no free space, or a failed physics query.
pub fn scan_trajectory(
    physics: &PhysicsScene,
    min_frames: usize,
    config: &ScanConfig,
) -> Result<ScanTrajectory, TrajectoryError> {
    for (field, v) in [
        ("cell_m", config.cell_m),
        ("viewpoint_spacing_m", config.viewpoint_spacing_m),
        ("turn_step_deg", config.turn_step_deg),
        ("drive_step_m", config.drive_step_m),
    ] {
        if !v.is_finite() || v <= 0.0 {
            return Err(TrajectoryError::Config {
                field,
                message: format!("must be finite and positive, found {v}"),
            });
        }
    }
    if !config.margin_m.is_finite() || config.margin_m < 0.0 {
        return Err(TrajectoryError::Config {
            field: "margin_m",
            message: format!("must be finite and >= 0, found {}", config.margin_m),
        });
    }
    let free = free_space_grid(physics, config.cell_m, config.margin_m)?;
    // A doorway that fits the robot but not the robot with the full margin cuts the rooms
    // behind it off the scan (a fresh apartment lost two of its four rooms that way): when a
    // thinner margin reaches clearly more of the floor, the scan plans on that grid. A gap the
    // robot fits with a few centimetres to spare can still fall between the cells' centres
    // (the trimesh apartment's kitchen, behind a 0.6 m gap beside a dog bed, was never
    // scanned, so its fridge never reached the map): when half cells with the thin margin
    // reach clearly more again, the scan plans on those. Each falls back to the coarser grid
    // if a motion there touches anything.
    let mut grids = vec![free];
    let thin_m = config.margin_m * THIN_MARGIN_SHARE;
    if thin_m < config.margin_m {
        let thin = free_space_grid(physics, config.cell_m, thin_m)?;
        if reaches_clearly_more(&thin, &grids[0]) {
            grids.push(thin);
        }
    }
    let fine = free_space_grid(physics, config.cell_m * FINE_CELL_SHARE, thin_m)?;
    if grids
        .last()
        .is_some_and(|coarse| reaches_clearly_more(&fine, coarse))
    {
        grids.push(fine);
    }
    while let Some(grid) = grids.pop() {
        match plan_on(physics, grid, min_frames, config) {
            Err(TrajectoryError::Collision { .. }) if !grids.is_empty() => {}
            other => return other,
        }
    }
    Err(TrajectoryError::NoFreeSpace {
        radius_m: physics.robot().bounding_radius_m(),
        margin_m: config.margin_m,
    })
}

/// The share of [`ScanConfig::margin_m`] the thinner grid keeps (see [`scan_trajectory`]).
const THIN_MARGIN_SHARE: f32 = 0.2;

/// The share of [`ScanConfig::cell_m`] the fine grid's cells take (see [`scan_trajectory`]).
const FINE_CELL_SHARE: f32 = 0.5;

/// The share of the thinner grid's free floor that must be cut off from the full-margin
/// grid's region for the scan to plan on the thinner one.
const CUT_OFF_SHARE: f32 = 0.05;

/// Whether more than [`CUT_OFF_SHARE`] of `wide`'s free floor lies away from `narrow`'s.
fn reaches_clearly_more(wide: &OccupancyGrid, narrow: &OccupancyGrid) -> bool {
    cut_off_cells(wide, narrow) as f32 > free_count(wide) as f32 * CUT_OFF_SHARE
}

/// Free cells of a grid.
fn free_count(grid: &OccupancyGrid) -> usize {
    grid.data.iter().filter(|b| !**b).count()
}

/// Free cells of `thin` with no free cell of `full` within two of `full`'s cells (the margins
/// differ by less than a cell, so a cell farther than that lies in a room `full` does not
/// reach); `thin`'s cells may be finer than `full`'s.
fn cut_off_cells(thin: &OccupancyGrid, full: &OccupancyGrid) -> usize {
    let near_full = |p: Vec2| {
        let Some((x, y)) = full.cell_at(p) else {
            return false;
        };
        let (x0, y0) = (x.saturating_sub(2), y.saturating_sub(2));
        let (x1, y1) = ((x + 2).min(full.width - 1), (y + 2).min(full.height - 1));
        (y0..=y1).any(|j| (x0..=x1).any(|i| full.is_free((i, j))))
    };
    (0..thin.data.len())
        .map(|i| thin.cell_of_index(i))
        .filter(|&c| thin.is_free(c) && !near_full(thin.cell_center(c)))
        .count()
}

/// The tour, legs and poses of a scan on the free-space grid `free`, verified in rapier.
fn plan_on(
    physics: &PhysicsScene,
    free: OccupancyGrid,
    min_frames: usize,
    config: &ScanConfig,
) -> Result<ScanTrajectory, TrajectoryError> {
    let free_cells: Vec<Cell> = (0..free.data.len())
        .map(|i| free.cell_of_index(i))
        .filter(|&c| free.is_free(c))
        .collect();
    if free_cells.is_empty() {
        return Err(TrajectoryError::NoFreeSpace {
            radius_m: physics.robot().bounding_radius_m(),
            margin_m: config.margin_m,
        });
    }
    let viewpoints = pick_viewpoints(&free, &free_cells, config.viewpoint_spacing_m);
    let tour = order_tour(&free, &viewpoints);
    let mut legs: Vec<Vec<Vec2>> = Vec::new();
    for pair in tour.windows(2) {
        let path = astar(&free, pair[0], pair[1]).unwrap_or_else(|| vec![pair[0], pair[1]]);
        let smooth = smooth_path(&free, &path);
        let waypoints: Vec<Vec2> = smooth.iter().map(|&c| free.cell_center(c)).collect();
        let as_arrays: Vec<[f32; 2]> = waypoints.iter().map(|p| [p.x, p.y]).collect();
        let waypoints = if physics.first_collision_along(&as_arrays)?.is_some() {
            path.iter().map(|&c| free.cell_center(c)).collect()
        } else {
            waypoints
        };
        legs.push(waypoints);
    }

    let mut turn_step = config.turn_step_deg.to_radians();
    let mut drive_step = config.drive_step_m;
    let mut poses;
    let mut attempts = 0;
    loop {
        poses = emit_poses(&free, &tour, &legs, turn_step, drive_step, config.seed);
        attempts += 1;
        if poses.len() >= min_frames || attempts >= 8 {
            break;
        }
        turn_step *= 0.5;
        drive_step *= 0.5;
    }
    verify(physics, &poses)?;
    Ok(ScanTrajectory {
        poses,
        viewpoints: tour.iter().map(|&c| free.cell_center(c)).collect(),
        free_space: free,
    })
}

/// Farthest-point sampling on geodesic distance, starting from the cell nearest the centroid.
fn pick_viewpoints(free: &OccupancyGrid, cells: &[Cell], spacing_m: f32) -> Vec<Cell> {
    let n = cells.len() as f32;
    let centroid = cells
        .iter()
        .fold(Vec2::ZERO, |acc, &c| acc + free.cell_center(c) / n);
    let first = cells
        .iter()
        .copied()
        .min_by(|a, b| {
            (free.cell_center(*a) - centroid)
                .length_squared()
                .total_cmp(&(free.cell_center(*b) - centroid).length_squared())
        })
        .unwrap_or(cells[0]);
    let mut picked = vec![first];
    loop {
        let field = distance_field(free, &picked);
        let far = cells
            .iter()
            .copied()
            .filter(|&c| field.get(c).is_some_and(|d| d.is_finite()))
            .max_by(|a, b| field.data[free.index(*a)].total_cmp(&field.data[free.index(*b)]));
        match far {
            Some(c) if field.data[free.index(c)] > spacing_m => picked.push(c),
            _ => return picked,
        }
    }
}

/// Greedy nearest-neighbour tour by geodesic distance, from the first viewpoint.
fn order_tour(free: &OccupancyGrid, viewpoints: &[Cell]) -> Vec<Cell> {
    let mut left: Vec<Cell> = viewpoints[1..].to_vec();
    let mut tour = vec![viewpoints[0]];
    while !left.is_empty() {
        let here = tour[tour.len() - 1];
        let field = distance_field(free, &[here]);
        let (k, _) = left
            .iter()
            .enumerate()
            .map(|(k, c)| (k, field.data[free.index(*c)]))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, 0.0));
        tour.push(left.remove(k));
    }
    tour
}

fn emit_poses(
    free: &OccupancyGrid,
    tour: &[Cell],
    legs: &[Vec<Vec2>],
    turn_step: f32,
    drive_step: f32,
    seed: u64,
) -> Vec<RobotPose> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut poses: Vec<RobotPose> = Vec::new();
    let turns = (std::f32::consts::TAU / turn_step).ceil() as usize;
    let mut yaw = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
    for (k, &view) in tour.iter().enumerate() {
        let p = free.cell_center(view);
        // A full turn in place, starting from the current heading.
        for t in 0..=turns {
            poses.push(RobotPose::new(
                p.x,
                p.y,
                wrap_angle(yaw + t as f32 * std::f32::consts::TAU / turns as f32),
            ));
        }
        let Some(leg) = legs.get(k) else { break };
        for seg in leg.windows(2) {
            let (a, b) = (seg[0], seg[1]);
            let d = b - a;
            let len = d.length();
            if len <= 0.0 {
                continue;
            }
            yaw = d.y.atan2(d.x);
            let steps = (len / drive_step).ceil() as usize;
            for s in 0..=steps {
                let q = a + d * (s as f32 / steps as f32);
                poses.push(RobotPose::new(q.x, q.y, yaw));
            }
        }
    }
    poses
}

/// Every pose is free and every motion between consecutive poses is swept free.
fn verify(physics: &PhysicsScene, poses: &[RobotPose]) -> Result<(), TrajectoryError> {
    for pair in poses.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let path = [[a.x, a.y], [b.x, b.y]];
        let same_place = (a.x - b.x).abs() < 1e-6 && (a.y - b.y).abs() < 1e-6;
        let hit = if same_place {
            physics.contacts_at(b)?.first().map(|c| c.instance_id)
        } else {
            physics.first_collision_along(&path)?.map(|c| c.instance_id)
        };
        if let Some(instance_id) = hit {
            return Err(TrajectoryError::Collision {
                from: a,
                to: b,
                instance_id,
            });
        }
    }
    Ok(())
}
