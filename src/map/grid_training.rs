//! [`GridTraining`]: the hash-grid tables while they train, outside burn's autodiff graph.
//!
//! Through burn, a hash-grid step gathered 8 table rows per point and level as a tensor,
//! scattered the gradient back into a dense tensor the size of the whole table (3.1 M values
//! by default) and ran Adam on it as a chain of whole-table tensor operations: two thirds of
//! the step. Here the encoding is computed directly (each point's 8 corner rows and
//! trilinear weights are kept for the backward pass), the network receives it as a leaf
//! tensor, and the gradient burn returns for that leaf is scattered into the table level by
//! level (each level's rows are its own, so the levels run in parallel without atomics) and
//! applied by one fused Adam pass: burn's Adam with its defaults (beta1 0.9, beta2 0.999,
//! epsilon 1e-5, every row updated every step, as burn did), in the same order of
//! operations.
//!
//! Results do not depend on the thread count: points are encoded independently, each level's
//! gradient is summed over the points in order, and Adam is elementwise.

use rayon::prelude::*;

use super::adam::{AdamStep, AdamTensor};
use super::hash_grid::{CORNER_BITS, HashGridShape};
use crate::math::Vec3;

/// Values per parallel task of the Adam pass.
const VALUES_PER_TASK: usize = 1 << 16;

/// The tables and their Adam moments, row-major `[levels * table_size, features_per_level]`
/// like [`HashGrid::table`](super::HashGrid::table).
#[derive(Clone, Debug, PartialEq)]
pub struct GridTraining {
    shape: HashGridShape,
    /// The tables, their moments and the gradient of the current step (which the scatter
    /// adds to and each Adam pass clears).
    table: AdamTensor,
    /// Adam steps taken.
    steps: u64,
}

/// One batch's encoding and what its backward pass needs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GridEncoding {
    /// Points encoded.
    pub points: usize,
    /// `[points, levels * features_per_level]`, level-major per point.
    pub encoded: Vec<f32>,
    /// Per level, point and corner: the row in the flat table, `[levels, points, 8]`.
    rows: Vec<u32>,
    /// Per level, point and corner: the trilinear weight, `[levels, points, 8]`.
    weights: Vec<f32>,
}

impl GridTraining {
    /// Training state for `table` (row-major, `shape.levels * shape.table_size()` rows of
    /// `shape.features_per_level`) with fresh moments, after `steps` Adam steps.
    ///
    /// Returns `None` when the length does not match the shape.
    pub fn new(shape: HashGridShape, table: Vec<f32>, steps: u64) -> Option<Self> {
        let rows = shape.levels * shape.table_size();
        if table.len() != rows * shape.features_per_level || u32::try_from(rows).is_err() {
            return None;
        }
        Some(Self {
            shape,
            table: AdamTensor::new(table),
            steps,
        })
    }

    /// Sets Adam's moments; `false` (and nothing changed) when a length differs.
    pub fn set_moments(&mut self, moment_1: Vec<f32>, moment_2: Vec<f32>) -> bool {
        self.table.set_moments(moment_1, moment_2)
    }

    /// The tables' shape.
    pub fn shape(&self) -> &HashGridShape {
        &self.shape
    }

    /// The tables.
    pub fn table(&self) -> &[f32] {
        &self.table.value
    }

    /// Adam's (first, second) moments.
    pub fn moments(&self) -> (&[f32], &[f32]) {
        (&self.table.moment_1, &self.table.moment_2)
    }

    /// Encodes `points` (the same arithmetic as [`HashGrid::encode`](super::HashGrid::encode)
    /// without point gradients, summed over the corners in order). One level per task, so
    /// that a task reads one level's table.
    pub fn encode(&self, points: &[Vec3]) -> GridEncoding {
        let sh = &self.shape;
        let (l, f) = (sh.levels, sh.features_per_level);
        let n = points.len();
        let scales = sh.scales();
        let mask = (sh.table_size() - 1) as u32;
        let table = &self.table.value;
        let mut rows = vec![0u32; n * l * 8];
        let mut weights = vec![0.0f32; n * l * 8];
        let mut by_level = vec![0.0f32; l * n * f];
        rows.par_chunks_mut(n * 8)
            .zip(weights.par_chunks_mut(n * 8))
            .zip(by_level.par_chunks_mut(n * f))
            .zip(scales.par_iter())
            .enumerate()
            .for_each(|(level, (((rows, weights), enc), &s))| {
                let first = (level * sh.table_size()) as u32;
                for (i, p) in points.iter().enumerate() {
                    let low = [(p.x * s).floor(), (p.y * s).floor(), (p.z * s).floor()];
                    let t = [p.x * s - low[0], p.y * s - low[1], p.z * s - low[2]];
                    // The spatial hash of `HashGridShape::row` in 32 bits (its mask keeps no
                    // more): per axis, the corner's two coordinate terms.
                    let (x, y, z) = (
                        low[0] as i64 as u32,
                        low[1] as i64 as u32,
                        low[2] as i64 as u32,
                    );
                    let hx = [x, x.wrapping_add(1)];
                    let hy = [
                        y.wrapping_mul(2_654_435_761),
                        y.wrapping_add(1).wrapping_mul(2_654_435_761),
                    ];
                    let hz = [
                        z.wrapping_mul(805_459_861),
                        z.wrapping_add(1).wrapping_mul(805_459_861),
                    ];
                    let out = &mut enc[i * f..(i + 1) * f];
                    for k in 0..8 {
                        let (bx, by, bz) = (k & 1, (k >> 1) & 1, k >> 2);
                        let row = first + ((hx[bx] ^ hy[by] ^ hz[bz]) & mask);
                        let mut w = 1.0f32;
                        for (axis, bits) in CORNER_BITS.iter().enumerate() {
                            w *= if bits[k] == 1 { t[axis] } else { 1.0 - t[axis] };
                        }
                        rows[i * 8 + k] = row;
                        weights[i * 8 + k] = w;
                        let row = row as usize;
                        for (o, v) in out.iter_mut().zip(&table[row * f..(row + 1) * f]) {
                            *o += v * w;
                        }
                    }
                }
            });
        // Level-major to point-major.
        let mut encoded = vec![0.0f32; n * l * f];
        for (i, out) in encoded.chunks_exact_mut(l * f).enumerate() {
            for (level, o) in out.chunks_exact_mut(f).enumerate() {
                o.copy_from_slice(&by_level[(level * n + i) * f..(level * n + i + 1) * f]);
            }
        }
        GridEncoding {
            points: n,
            encoded,
            rows,
            weights,
        }
    }

    /// One Adam step at learning rate `lr` given `d_encoded`, the loss's gradient with respect
    /// to `encoding.encoded` (same shape).
    ///
    /// # Panics
    /// Never for an `encoding` made by [`GridTraining::encode`] of this state and a
    /// `d_encoded` of its length; a shorter `d_encoded` leaves the missing points without
    /// gradient.
    pub fn step(&mut self, encoding: &GridEncoding, d_encoded: &[f32], lr: f32) {
        self.scatter_gradient(encoding, d_encoded);
        self.adam(lr);
    }

    /// Adds the table gradient of `d_encoded` to `self.grad`, one level per task.
    fn scatter_gradient(&mut self, encoding: &GridEncoding, d_encoded: &[f32]) {
        let sh = self.shape;
        let (l, f) = (sh.levels, sh.features_per_level);
        let n = encoding.points;
        self.table
            .grad
            .par_chunks_mut(sh.table_size() * f)
            .zip(encoding.rows.par_chunks(n * 8))
            .zip(encoding.weights.par_chunks(n * 8))
            .enumerate()
            .for_each(|(level, ((grad, rows), weights))| {
                let first = level * sh.table_size();
                for (p, d) in d_encoded.chunks_exact(l * f).enumerate().take(n) {
                    let d = &d[level * f..(level + 1) * f];
                    for k in 0..8 {
                        let row = rows[p * 8 + k] as usize - first;
                        let w = weights[p * 8 + k];
                        for (g, dv) in grad[row * f..(row + 1) * f].iter_mut().zip(d) {
                            *g += w * dv;
                        }
                    }
                }
            });
    }

    /// burn's Adam on every value, then clears the gradient.
    fn adam(&mut self, lr: f32) {
        self.steps += 1;
        let adam = AdamStep::new(self.steps, lr);
        let t = &mut self.table;
        t.value
            .par_chunks_mut(VALUES_PER_TASK)
            .zip(t.moment_1.par_chunks_mut(VALUES_PER_TASK))
            .zip(t.moment_2.par_chunks_mut(VALUES_PER_TASK))
            .zip(t.grad.par_chunks_mut(VALUES_PER_TASK))
            .for_each(|(((p, m), v), g)| {
                adam.apply(p, m, v, g);
                g.iter_mut().for_each(|x| *x = 0.0);
            });
    }
}

#[cfg(test)]
mod tests {
    use burn::module::Param;
    use burn::tensor::{Device, Tensor, TensorData};

    use super::*;
    use crate::map::HashGrid;

    fn shape() -> HashGridShape {
        HashGridShape {
            levels: 3,
            features_per_level: 2,
            log2_table_size: 6,
            coarsest_cell_m: 1.0,
            finest_cell_m: 0.25,
        }
    }

    fn points(n: usize) -> Vec<Vec3> {
        (0..n)
            .map(|i| {
                let t = i as f32;
                Vec3::new(
                    (t * 0.37).sin() * 3.0,
                    (t * 0.11).cos() * 2.0,
                    t * 0.013 - 1.0,
                )
            })
            .collect()
    }

    fn table(sh: &HashGridShape) -> Vec<f32> {
        (0..sh.levels * sh.table_size() * sh.features_per_level)
            .map(|i| ((i * 7919) % 1000) as f32 / 1000.0 - 0.5)
            .collect()
    }

    #[test]
    fn encoding_equals_burns() {
        let sh = shape();
        let dev = Device::flex();
        let t = table(&sh);
        let grid = HashGrid {
            table: Param::from_tensor(Tensor::<2>::from_data(
                TensorData::new(t.clone(), [sh.levels * sh.table_size(), 2]),
                &dev,
            )),
        };
        let pts = points(600);
        let want = grid
            .encode(&sh, &pts, None, &dev)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        let got = GridTraining::new(sh, t, 0).unwrap().encode(&pts);
        assert_eq!(got.encoded.len(), want.len());
        for (a, b) in got.encoded.iter().zip(&want) {
            assert!((a - b).abs() <= 1e-6 * (1.0 + b.abs()), "{a} vs {b}");
        }
    }

    /// The step equals burn: gradient through `HashGrid::encode` and burn's Adam, on a loss
    /// `sum(c * encoding)` with fixed `c`, for three steps.
    #[test]
    fn steps_equal_burns_autodiff_and_adam() {
        use burn::module::Module;
        use burn::optim::{AdamConfig, GradientsParams};

        #[derive(Module, Debug)]
        struct Holder {
            grid: HashGrid,
        }

        let sh = shape();
        let dev = Device::flex().autodiff();
        let t = table(&sh);
        let rows = sh.levels * sh.table_size();
        let mut holder = Holder {
            grid: HashGrid {
                table: Param::from_tensor(Tensor::<2>::from_data(
                    TensorData::new(t.clone(), [rows, 2]),
                    &dev,
                )),
            },
        };
        let mut optim = AdamConfig::new().init();
        let mut ours = GridTraining::new(sh, t, 0).unwrap();
        let pts = points(300);
        let c: Vec<f32> = (0..300 * 6)
            .map(|i| ((i % 13) as f32 - 6.0) / 7.0)
            .collect();
        let ct = Tensor::<2>::from_data(TensorData::new(c.clone(), [300, 6]), &dev);
        for step in 0..3 {
            let lr = 0.01 * (step + 1) as f64;
            let loss = (holder.grid.encode(&sh, &pts, None, &dev) * ct.clone()).sum();
            let grads = GradientsParams::from_grads(loss.backward(), &holder);
            holder = optim.step(lr, holder, grads);
            let enc = ours.encode(&pts);
            ours.step(&enc, &c, lr as f32);
        }
        let want = holder
            .grid
            .table
            .val()
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        let mut moved = 0;
        for (i, (a, b)) in ours.table().iter().zip(&want).enumerate() {
            assert!((a - b).abs() <= 1e-6, "value {i}: {a} vs {b}");
            moved += usize::from(*a != table(&sh)[i]);
        }
        assert!(moved > 100, "only {moved} values moved");
        assert_eq!(ours.steps, 3);
    }

    #[test]
    fn bit_identical_for_1_and_2_threads() {
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    let sh = shape();
                    let mut g = GridTraining::new(sh, table(&sh), 0).unwrap();
                    let pts = points(2000);
                    for _ in 0..3 {
                        let enc = g.encode(&pts);
                        let d: Vec<f32> = enc.encoded.iter().map(|v| v * 0.5 - 0.01).collect();
                        g.step(&enc, &d, 0.01);
                    }
                    g.table().iter().map(|v| v.to_bits()).collect::<Vec<_>>()
                })
        };
        assert_eq!(run(1), run(2));
    }

    #[test]
    fn mismatched_lengths_are_refused() {
        let sh = shape();
        assert!(GridTraining::new(sh, vec![0.0; 3], 0).is_none());
        let t = table(&sh);
        let mut g = GridTraining::new(sh, t, 1).unwrap();
        assert!(!g.set_moments(vec![0.0; 2], vec![0.0; 2]));
    }
}
