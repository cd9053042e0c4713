//! [`HashGrid`]: a multiresolution hash encoding of 3-D points (Instant-NGP, Müller et al.
//! 2022), in world coordinates.
//!
//! Level `l` has cells of `cell_m(l) = coarsest_cell_m * b^-l` (geometric between the
//! coarsest and finest cell sizes); a point's feature at a level is the trilinear
//! interpolation of the learned feature vectors at the 8 corners of its cell, looked up in the
//! level's table of `2^log2_table_size` rows by the spatial hash
//! `(x * 1) ^ (y * 2654435761) ^ (z * 805459861) mod 2^log2_table_size` of the corner's
//! integer coordinates. The encoding is the concatenation of the levels' features.
//!
//! The corner indices are integers computed from the coordinates on the CPU; the
//! interpolation weights are tensor operations on the points, so gradients reach both the
//! table and (when the points require them) the points.

use burn::module::{Module, Param};
use burn::nn::Initializer;
use burn::tensor::{Device, Int, Tensor, TensorData};

use crate::math::Vec3;

/// The hash grid's shape (see [`EncodingConfig::HashGrid`](super::EncodingConfig::HashGrid)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HashGridShape {
    /// Levels.
    pub levels: usize,
    /// Features per level.
    pub features_per_level: usize,
    /// log2 of the rows of each level's table.
    pub log2_table_size: u32,
    /// Cell edge of the coarsest level, metres.
    pub coarsest_cell_m: f32,
    /// Cell edge of the finest level, metres.
    pub finest_cell_m: f32,
}

impl HashGridShape {
    /// Rows per level table.
    pub fn table_size(&self) -> usize {
        1usize << self.log2_table_size
    }

    /// Width of the encoding: `levels * features_per_level`.
    pub fn width(&self) -> usize {
        self.levels * self.features_per_level
    }

    /// Cells per metre at each level (`1 / cell_m(l)`).
    pub fn scales(&self) -> Vec<f32> {
        let l = self.levels.max(1);
        let growth = if l == 1 {
            1.0
        } else {
            (f64::from(self.coarsest_cell_m) / f64::from(self.finest_cell_m))
                .powf(1.0 / (l - 1) as f64)
        };
        (0..l)
            .map(|i| (growth.powi(i as i32) / f64::from(self.coarsest_cell_m)) as f32)
            .collect()
    }

    /// Row of corner `(x, y, z)` (integer cell coordinates) of `level` in the flat table
    /// (level-major).
    pub fn row(&self, level: usize, x: i64, y: i64, z: i64) -> usize {
        let h = (x as u64).wrapping_mul(1)
            ^ (y as u64).wrapping_mul(2_654_435_761)
            ^ (z as u64).wrapping_mul(805_459_861);
        level * self.table_size() + (h & (self.table_size() as u64 - 1)) as usize
    }

    /// For each point, level and corner (`c = bx + 2 by + 4 bz`): the table row; and for each
    /// point and level the cell's lower corner (as floats). Row-major `[n, levels, 8]` and
    /// `[n, levels, 3]`.
    pub fn corners(&self, points: &[Vec3]) -> (Vec<i64>, Vec<f32>) {
        let scales = self.scales();
        let mut rows = Vec::with_capacity(points.len() * self.levels * 8);
        let mut lower = Vec::with_capacity(points.len() * self.levels * 3);
        for p in points {
            for (l, s) in scales.iter().enumerate() {
                let f = [(p.x * s).floor(), (p.y * s).floor(), (p.z * s).floor()];
                lower.extend_from_slice(&f);
                let (x, y, z) = (f[0] as i64, f[1] as i64, f[2] as i64);
                for c in 0..8i64 {
                    rows.push(self.row(l, x + (c & 1), y + ((c >> 1) & 1), z + (c >> 2)) as i64);
                }
            }
        }
        (rows, lower)
    }
}

/// The learned feature tables of every level: one `[levels * 2^log2_table_size,
/// features_per_level]` parameter, initialised uniformly in `[-1e-4, 1e-4]`.
#[derive(Module, Debug)]
pub struct HashGrid {
    /// Level-major feature table.
    pub table: Param<Tensor<2>>,
}

/// Which corner bit each of the 8 corners has on each axis.
pub(super) const CORNER_BITS: [[i64; 8]; 3] = [
    [0, 1, 0, 1, 0, 1, 0, 1],
    [0, 0, 1, 1, 0, 0, 1, 1],
    [0, 0, 0, 0, 1, 1, 1, 1],
];

impl HashGrid {
    /// Tables holding `table` (row-major `[shape.levels * shape.table_size(),
    /// shape.features_per_level]`).
    pub fn from_table(shape: &HashGridShape, table: &[f32], device: &Device) -> Self {
        Self {
            table: Param::from_tensor(Tensor::<2>::from_data(
                TensorData::new(
                    table.to_vec(),
                    [shape.levels * shape.table_size(), shape.features_per_level],
                ),
                device,
            )),
        }
    }

    /// Fresh tables drawn from `device`'s RNG.
    pub fn new(shape: &HashGridShape, device: &Device) -> Self {
        let table = Initializer::Uniform {
            min: -1e-4,
            max: 1e-4,
        }
        .init(
            [shape.levels * shape.table_size(), shape.features_per_level],
            device,
        );
        Self { table }
    }

    /// Encodes `points`. With `points_t` (the same points as a `[n, 3]` tensor) the weights
    /// are tensor operations on it, so gradients reach it; without, they are computed here
    /// and enter as constants (training: only the table needs gradients).
    ///
    /// # Shapes
    /// - `points_t`: `[n, 3]`
    /// - output: `[n, levels * features_per_level]`, level-major.
    pub fn encode(
        &self,
        shape: &HashGridShape,
        points: &[Vec3],
        points_t: Option<Tensor<2>>,
        dev: &Device,
    ) -> Tensor<2> {
        let n = points.len();
        let (l, f) = (shape.levels, shape.features_per_level);
        let (rows, lower) = shape.corners(points);
        let rows = Tensor::<1, Int>::from_data(TensorData::new(rows, [n * l * 8]), dev);
        let Some(points_t) = points_t else {
            let scales = shape.scales();
            let mut w = Vec::with_capacity(n * l * 8);
            for (p, low) in points.iter().zip(lower.chunks(3 * l)) {
                for (s, c) in scales.iter().zip(low.chunks(3)) {
                    let t = [p.x * s - c[0], p.y * s - c[1], p.z * s - c[2]];
                    for k in 0..8 {
                        let mut v = 1.0;
                        for (axis, bits) in CORNER_BITS.iter().enumerate() {
                            v *= if bits[k] == 1 { t[axis] } else { 1.0 - t[axis] };
                        }
                        w.push(v);
                    }
                }
            }
            let w = Tensor::<4>::from_data(TensorData::new(w, [n, l, 8, 1]), dev);
            let feats = self.table.val().select(0, rows).reshape([n, l, 8, f]);
            return (feats * w).sum_dim(2).reshape([n, l * f]);
        };
        let dev = &points_t.device();
        let lower = Tensor::<3>::from_data(TensorData::new(lower, [n, l, 3]), dev);
        let scales = Tensor::<3>::from_data(TensorData::new(shape.scales(), [1, l, 1]), dev);
        // Fractional position inside the cell, [n, l, 3].
        let frac = points_t.reshape([n, 1, 3]) * scales - lower;
        let mut weights: Option<Tensor<3>> = None;
        for (axis, bits) in CORNER_BITS.iter().enumerate() {
            let t = frac.clone().narrow(2, axis, 1);
            let pair = Tensor::cat(vec![t.clone().neg() + 1.0, t], 2);
            let pick = Tensor::<1, Int>::from_data(TensorData::new(bits.to_vec(), [8]), dev);
            let w = pair.select(2, pick);
            weights = Some(match weights {
                Some(acc) => acc * w,
                None => w,
            });
        }
        let Some(weights) = weights else {
            return Tensor::zeros([n, l * f], dev);
        };
        let feats = self.table.val().select(0, rows).reshape([n, l, 8, f]);
        (feats * weights.reshape([n, l, 8, 1]))
            .sum_dim(2)
            .reshape([n, l * f])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape() -> HashGridShape {
        HashGridShape {
            levels: 3,
            features_per_level: 2,
            log2_table_size: 6,
            coarsest_cell_m: 1.0,
            finest_cell_m: 0.25,
        }
    }

    #[test]
    fn scales_are_geometric() {
        let s = shape().scales();
        assert_eq!(s.len(), 3);
        assert!(
            (s[0] - 1.0).abs() < 1e-6 && (s[1] - 2.0).abs() < 1e-6 && (s[2] - 4.0).abs() < 1e-5
        );
    }

    #[test]
    fn exact_at_vertices_and_trilinear_between() {
        let sh = shape();
        let dev = Device::flex();
        dev.seed(3);
        let grid = HashGrid::new(&sh, &dev);
        let table = grid.table.val().into_data().try_to_vec::<f32>().unwrap();
        let f = sh.features_per_level;
        let at = |l: usize, x: i64, y: i64, z: i64, k: usize| table[sh.row(l, x, y, z) * f + k];
        // A vertex of every level (scales 1, 2, 4 cells/m): (1.5, -0.75, 2.25) m is (6, -3, 9)
        // at level 2, not a vertex at levels 0 and 1.
        let vertex = Vec3::new(1.5, -0.75, 2.25);
        let mid = Vec3::new(0.3, 0.6, -0.2);
        let pts = [vertex, mid];
        let pt = Tensor::<2>::from_data(
            TensorData::new(pts.iter().flat_map(|p| [p.x, p.y, p.z]).collect(), [2, 3]),
            &dev,
        );
        let e = grid
            .encode(&sh, &pts, Some(pt), &dev)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        let constant = grid
            .encode(&sh, &pts, None, &dev)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        for (a, b) in e.iter().zip(&constant) {
            assert!((a - b).abs() <= 1e-9 + 1e-6 * a.abs(), "{a} {b}");
        }
        assert_eq!(e.len(), 2 * 6);
        for k in 0..f {
            assert!(
                (e[2 * f + k] - at(2, 6, -3, 9, k)).abs() < 1e-9,
                "vertex level 2"
            );
        }
        // Hand-computed trilinear interpolation at level 0 (cell (0, 0, -1), fractions
        // (0.3, 0.6, 0.8)).
        let (fx, fy, fz) = (0.3f32, 0.6f32, 0.8f32);
        for k in 0..f {
            let mut want = 0.0;
            for (bx, wx) in [(0, 1.0 - fx), (1, fx)] {
                for (by, wy) in [(0, 1.0 - fy), (1, fy)] {
                    for (bz, wz) in [(-1, 1.0 - fz), (0, fz)] {
                        want += wx * wy * wz * at(0, bx, by, bz, k);
                    }
                }
            }
            let got = e[6 + k];
            assert!(
                (got - want).abs() < 1e-9 + 1e-5 * want.abs(),
                "{got} vs {want}"
            );
        }
    }
}
