//! [`evaluate_map`]: a trained map measured against the exact scene.

use std::collections::BTreeMap;
use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::embed::cosine_similarity;
use crate::math::Vec2;
use crate::math::Vec3;
use crate::plan::{GridPlanner, GridPlannerConfig, GroundTruthField, PlanError, SceneField};
use crate::scene::{GroundTruth, Scene};
use crate::viz::{fill_cell, heat_fraction, heat_rgb, save_png};

use crate::map::{MapError, TrainedMap};

/// How an evaluation samples the scene. Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MapEvalConfig {
    /// Random points drawn in the scene bounds for the SDF errors [20000].
    pub sdf_samples: usize,
    /// Only free-space points within this distance of a surface count, metres [2].
    pub max_distance_m: f32,
    /// "Near surface" threshold, metres [0.3].
    pub near_m: f32,
    /// Surface points for the semantic metrics [2000].
    pub surface_samples: usize,
    /// The free-space definition of the navigable area: exactly the grid planner's
    /// occupancy grid ([`GridPlannerConfig`] defaults: 0.1 m cells, SDF at the cell centre
    /// and 4 corners at 0.5 / 0.8 / 1.1 / 1.35 m above the floor must reach robot radius
    /// 0.28 m + buffer 0.05 m), over the map's SDF alone (`nav_iou`) and over the map as the
    /// planner reads it, SDF and observed space (`nav_iou_planner`).
    pub planner: GridPlannerConfig,
    /// A label's best point is a hit within this distance of an object with the label [0.5].
    pub hit_radius_m: f32,
    /// Seed of the sample points [0].
    pub seed: u64,
}

impl Default for MapEvalConfig {
    fn default() -> Self {
        Self {
            sdf_samples: 20000,
            max_distance_m: 2.0,
            near_m: 0.3,
            surface_samples: 2000,
            planner: GridPlannerConfig::default(),
            hit_radius_m: 0.5,
            seed: 0,
        }
    }
}

/// The metrics (JSON keys as named).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapEvalReport {
    /// Mean |sdf error| at free-space points within `max_distance_m` of a surface, metres
    /// (only points above the scene's footprint: something lies below them, so a scan from
    /// inside can observe them).
    pub sdf_mae_m: f32,
    /// The same for points within `near_m`.
    pub sdf_mae_near_m: f32,
    /// Navigable-area IoU over the cells of the scene's footprint: free cells of the grid
    /// planner's occupancy rule applied to the map's SDF alone vs to the exact SDF (what the
    /// network has learnt of the free space; a planner on the map also uses its observed
    /// space, see `nav_iou_planner`).
    pub nav_iou: f32,
    /// The same for a second map trained with the bias correction off on the same data
    /// (`null` when no such map was given).
    pub nav_iou_uncorrected: Option<f32>,
    /// Navigable-area IoU of the grid the planner builds over the map itself: the SDF and,
    /// for a learned map, its observed space (free space seen by the scan opens what the SDF
    /// closed; observed obstacles block) (`null` for the exact field, where it is `nav_iou`).
    #[serde(default)]
    pub nav_iou_planner: Option<f32>,
    /// Fraction of surface points whose most similar label is their object's label.
    pub semantic_top1: f32,
    /// Fraction of labels whose most similar surface point lies within `hit_radius_m` of an
    /// object with that label.
    pub label_hit_rate: f32,
    /// Points behind each mean (sdf, near, surface) and cells in the IoU region.
    pub counts: BTreeMap<String, usize>,
}

/// Embeddings of points (unit vectors, one per point).
type EmbedFn<'a> = dyn Fn(&[Vec3]) -> Result<Vec<Vec<f32>>, MapError> + 'a;

/// An SDF-only [`SceneField`] over a closure (for the planner's occupancy grid).
struct SdfField<'a>(&'a SdfFn<'a>);

impl SceneField for SdfField<'_> {
    fn sdf(&self, points: &[Vec3]) -> Result<Vec<f32>, PlanError> {
        (self.0)(points).map_err(|e| PlanError::Field {
            what: "the evaluated SDF".into(),
            message: e.to_string(),
        })
    }
    fn similarity(&self, _points: &[Vec3], query: &str) -> Result<Vec<f32>, PlanError> {
        Err(PlanError::UnknownQuery {
            query: query.to_string(),
            hint: "; the evaluation's SDF field has no semantics".into(),
        })
    }
}

/// A signed distance function over points.
type SdfFn<'a> = dyn Fn(&[Vec3]) -> Result<Vec<f32>, MapError> + Sync + 'a;

/// The exact field's SDF as an [`SdfFn`] (it cannot fail).
fn exact_sdf(gt: &GroundTruthField) -> impl Fn(&[Vec3]) -> Result<Vec<f32>, MapError> + Sync + '_ {
    move |p| {
        gt.sdf(p).map_err(|e| MapError::Data {
            message: e.to_string(),
        })
    }
}

/// Whether something lies below `p` within `depth_m` (the point is above the footprint).
fn above_footprint(truth: &GroundTruth, p: Vec3, depth_m: f32) -> bool {
    truth.cast_ray(p, -Vec3::Z, depth_m).is_some()
}

/// The navigable-area grid: the planner's occupancy grid over the scene bounds, and which of
/// its cells lie on the footprint.
struct NavGrid {
    footprint: Vec<bool>,
    lo: Vec2,
    hi: Vec2,
    floor_z: f32,
}

fn nav_grid(truth: &GroundTruth, planner: &GridPlannerConfig) -> Result<NavGrid, MapError> {
    let (lo, hi) = truth.bounds();
    let floor_z = truth.floor_z();
    let (lo, hi) = (lo.truncate(), hi.truncate());
    let grid = crate::grid::OccupancyGrid::covering(lo, hi, planner.cell_m, false);
    let footprint = (0..grid.data.len())
        .map(|i| {
            let c = grid.cell_center(grid.cell_of_index(i));
            above_footprint(truth, Vec3::new(c.x, c.y, floor_z + 2.0), 2.5)
        })
        .collect();
    Ok(NavGrid {
        footprint,
        lo,
        hi,
        floor_z,
    })
}

/// Free flags of the footprint cells in the planner's occupancy grid of `sdf`.
fn navigable(
    sdf: &SdfFn<'_>,
    grid: &NavGrid,
    planner: &GridPlannerConfig,
) -> Result<Vec<bool>, MapError> {
    navigable_in(&SdfField(sdf), grid, planner)
}

/// Free flags of the footprint cells in the planner's occupancy grid over `field` (for a
/// learned map: with the observed space the planner uses beside the SDF).
fn navigable_in<F: SceneField>(
    field: &F,
    grid: &NavGrid,
    planner: &GridPlannerConfig,
) -> Result<Vec<bool>, MapError> {
    let p =
        GridPlanner::new(field, grid.lo, grid.hi, grid.floor_z, planner.clone()).map_err(|e| {
            MapError::config(
                "planner",
                format!("the grid planner refused the config: {e}"),
            )
        })?;
    Ok(p.grid()
        .data
        .iter()
        .zip(&grid.footprint)
        .filter(|(_, f)| **f)
        .map(|(occupied, _)| !occupied)
        .collect())
}

fn iou(a: &[bool], b: &[bool]) -> f32 {
    let (mut inter, mut union) = (0usize, 0usize);
    for (&x, &y) in a.iter().zip(b) {
        inter += usize::from(x && y);
        union += usize::from(x || y);
    }
    if union == 0 {
        1.0
    } else {
        inter as f32 / union as f32
    }
}

/// Measures `field` (SDF + per-point embeddings via `embed`) against `scene`. `labels` are
/// the texts compared for the semantic metrics, with each object's label.
///
/// `embed(points)` gives unit embeddings; `label_vectors` the unit embeddings of `labels`.
#[allow(clippy::too_many_arguments)]
fn evaluate_parts(
    sdf: &SdfFn<'_>,
    sdf_uncorrected: Option<&SdfFn<'_>>,
    planner_field: Option<&TrainedMap>,
    embed: &EmbedFn<'_>,
    scene: &Scene,
    labels: &[String],
    label_vectors: &[Vec<f32>],
    config: &MapEvalConfig,
) -> Result<MapEvalReport, MapError> {
    let gt = GroundTruthField::new(scene)?;
    let truth = gt.truth();
    let (lo, hi) = truth.bounds();
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut counts = BTreeMap::new();

    // SDF errors.
    let candidates: Vec<Vec3> = (0..config.sdf_samples)
        .map(|_| {
            Vec3::new(
                rng.random_range(lo.x..=hi.x),
                rng.random_range(lo.y..=hi.y),
                rng.random_range(lo.z..=hi.z),
            )
        })
        .collect();
    let true_d = exact_sdf(&gt)(&candidates)?;
    let (pts, d): (Vec<Vec3>, Vec<f32>) = candidates
        .iter()
        .zip(&true_d)
        .filter(|(p, d)| {
            **d > 0.0 && **d <= config.max_distance_m && above_footprint(truth, **p, hi.z - lo.z)
        })
        .map(|(p, d)| (*p, *d))
        .unzip();
    let pred = sdf(&pts)?;
    let (mut sum, mut sum_near, mut n_near) = (0.0f64, 0.0f64, 0usize);
    for (p, t) in pred.iter().zip(&d) {
        let e = f64::from((p - t).abs());
        sum += e;
        if *t < config.near_m {
            sum_near += e;
            n_near += 1;
        }
    }
    counts.insert("sdf_points".into(), d.len());
    counts.insert("sdf_near_points".into(), n_near);

    // Navigable area.
    let grid = nav_grid(truth, &config.planner)?;
    let gt_sdf = exact_sdf(&gt);
    let truth_free = navigable(&gt_sdf, &grid, &config.planner)?;
    let map_free = navigable(sdf, &grid, &config.planner)?;
    let raw_free = match sdf_uncorrected {
        Some(f) => Some(navigable(f, &grid, &config.planner)?),
        None => None,
    };
    let planner_free = match planner_field {
        Some(f) => Some(navigable_in(f, &grid, &config.planner)?),
        None => None,
    };
    if let Some(p) = &planner_free {
        counts.insert(
            "nav_free_cells_planner".into(),
            p.iter().filter(|f| **f).count(),
        );
    }
    counts.insert("nav_cells".into(), truth_free.len());
    counts.insert(
        "nav_free_cells_truth".into(),
        truth_free.iter().filter(|f| **f).count(),
    );
    counts.insert(
        "nav_free_cells_map".into(),
        map_free.iter().filter(|f| **f).count(),
    );
    counts.insert(
        "nav_free_cells_both".into(),
        map_free
            .iter()
            .zip(&truth_free)
            .filter(|(m, t)| **m && **t)
            .count(),
    );

    // Semantics on surface points: closest points of random points near surfaces.
    let mut surface = Vec::new();
    let mut surface_label = Vec::new();
    let mut tries = 0;
    while surface.len() < config.surface_samples && tries < config.surface_samples * 50 {
        tries += 1;
        let p = Vec3::new(
            rng.random_range(lo.x..=hi.x),
            rng.random_range(lo.y..=hi.y),
            rng.random_range(lo.z..=hi.z),
        );
        let s = truth.distance(p);
        if s.signed_distance_m <= 0.0 || s.signed_distance_m > config.near_m {
            continue;
        }
        let Some(obj) = scene.object_by_id(s.instance_id) else {
            continue;
        };
        let Some(li) = labels.iter().position(|l| *l == obj.label) else {
            continue;
        };
        // Step 1 cm off the surface towards the sample (the map's zero level set).
        surface.push(s.closest_point + (p - s.closest_point).normalize_or_zero() * 0.01);
        surface_label.push(li);
    }
    let emb = embed(&surface)?;
    let scores: Vec<Vec<f32>> = emb
        .iter()
        .map(|e| {
            label_vectors
                .iter()
                .map(|l| cosine_similarity(e, l))
                .collect()
        })
        .collect();
    let mut correct = 0usize;
    for (s, &li) in scores.iter().zip(&surface_label) {
        let best = s
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, _)| i);
        correct += usize::from(best == Some(li));
    }
    let mut hits = 0usize;
    let mut present = 0usize;
    for (li, label) in labels.iter().enumerate() {
        if !surface_label.contains(&li) {
            continue;
        }
        present += 1;
        let best = scores
            .iter()
            .enumerate()
            .max_by(|a, b| a.1[li].total_cmp(&b.1[li]))
            .map(|(i, _)| surface[i]);
        if let Some(p) = best
            && let Ok(sim) = gt.similarity(&[p], label)
            && -sim[0] <= config.hit_radius_m
        {
            hits += 1;
        }
    }
    counts.insert("surface_points".into(), surface.len());
    counts.insert("labels".into(), present);

    let ratio = |a: f64, n: usize| {
        if n == 0 {
            f32::NAN
        } else {
            (a / n as f64) as f32
        }
    };
    Ok(MapEvalReport {
        sdf_mae_m: ratio(sum, d.len()),
        sdf_mae_near_m: ratio(sum_near, n_near),
        nav_iou: iou(&map_free, &truth_free),
        nav_iou_uncorrected: raw_free.map(|r| iou(&r, &truth_free)),
        nav_iou_planner: planner_free.map(|p| iou(&p, &truth_free)),
        semantic_top1: ratio(correct as f64, surface.len()),
        label_hit_rate: ratio(hits as f64, present),
        counts,
    })
}

/// Evaluates `map` against `scene` (labels: every distinct object label of the scene,
/// embedded with the map's encoder); `nav_iou_uncorrected` is `None` (see
/// [`evaluate_map_with_uncorrected`]).
///
/// # Errors
/// Scene, encoder or readback failures.
pub fn evaluate_map(
    map: &TrainedMap,
    scene: &Scene,
    config: &MapEvalConfig,
) -> Result<MapEvalReport, MapError> {
    evaluate_map_with_uncorrected(map, None, scene, config)
}

/// [`evaluate_map`], with `nav_iou_uncorrected` measured on `uncorrected`: a map trained on the
/// same data with [`BiasCorrection::Off`](super::BiasCorrection::Off).
///
/// # Errors
/// Scene, encoder or readback failures.
pub fn evaluate_map_with_uncorrected(
    map: &TrainedMap,
    uncorrected: Option<&TrainedMap>,
    scene: &Scene,
    config: &MapEvalConfig,
) -> Result<MapEvalReport, MapError> {
    let mut labels: Vec<String> = scene
        .objects
        .iter()
        .map(|o| o.label.clone())
        .filter(|l| !l.is_empty())
        .collect();
    labels.sort();
    labels.dedup();
    let refs: Vec<&str> = labels.iter().map(String::as_str).collect();
    let vectors = map.embedder().embed_batch(&refs)?;
    let raw = uncorrected.map(|m| move |p: &[Vec3]| m.try_sdf(p));
    evaluate_parts(
        &|p| map.try_sdf(p),
        raw.as_ref().map(|f| f as &SdfFn<'_>),
        Some(map),
        &|p| map.embedding(p),
        scene,
        &labels,
        &vectors,
        config,
    )
}

/// Evaluates the exact ground truth through the same code (every metric at its best value):
/// a check of the metrics themselves.
///
/// # Errors
/// Scene failures.
pub fn evaluate_map_ground_truth(
    scene: &Scene,
    config: &MapEvalConfig,
) -> Result<MapEvalReport, MapError> {
    let gt = GroundTruthField::new(scene)?;
    let mut labels: Vec<String> = scene.objects.iter().map(|o| o.label.clone()).collect();
    labels.sort();
    labels.dedup();
    // One-hot label vectors; a point's embedding is the one-hot of its nearest object's label.
    let vectors: Vec<Vec<f32>> = (0..labels.len())
        .map(|i| {
            (0..labels.len())
                .map(|j| f32::from(u8::from(i == j)))
                .collect()
        })
        .collect();
    let truth = gt.truth();
    evaluate_parts(
        &exact_sdf(&gt),
        Some(&exact_sdf(&gt)),
        None,
        &|p| {
            Ok(truth
                .distances(p)
                .iter()
                .map(|s| {
                    let label = scene
                        .object_by_id(s.instance_id)
                        .map(|o| o.label.as_str())
                        .unwrap_or("");
                    let li = labels.iter().position(|l| l == label);
                    (0..labels.len())
                        .map(|j| f32::from(u8::from(Some(j) == li)))
                        .collect()
                })
                .collect())
        },
        scene,
        &labels,
        &vectors,
        config,
    )
}

/// Writes a top view of `values` on a `width x height` grid as a PNG (blue = low, red =
/// high, between `lo` and `hi`; NaN black).
///
/// # Errors
/// I/O failures naming the file.
pub fn write_heat_png(
    path: &Path,
    values: &[f32],
    width: u32,
    height: u32,
    lo: f32,
    hi: f32,
) -> Result<(), MapError> {
    let mut img = image::RgbImage::new(width, height);
    for (i, v) in values.iter().enumerate() {
        let (x, y) = (i as u32 % width, i as u32 / width);
        if y >= height {
            break;
        }
        let px = if v.is_finite() {
            heat_rgb(heat_fraction(*v, lo, hi))
        } else {
            [0, 0, 0]
        };
        // Row 0 of the image is the largest y (north up).
        fill_cell(&mut img, (x, y), height, 1, px);
    }
    save_png(&img, path).map_err(|e| MapError::Io {
        path: e.path,
        source: std::io::Error::other(e.source.to_string()),
    })
}
