//! User feature vectors as semantic targets: per-instance rows beside a label table
//! ([`instance_features`]) and per-pixel feature images quantised to feature classes
//! ([`PixelCodebook`]).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::sensor::ObjectEntry;

use super::error::ImportError;
use super::npy::{NpyArray, read_npy};

/// Feature vectors drawn from the frames to fit the k-means codebook.
const KMEANS_SAMPLES: usize = 16_384;
/// Lloyd iterations of the k-means codebook.
const KMEANS_ITERATIONS: usize = 10;

fn check_dim(path: &Path, d: usize, dim: Option<usize>) -> Result<(), ImportError> {
    match dim {
        Some(want) if want != d => Err(ImportError::field(
            path,
            "shape",
            format!("feature dimension {d}, expected {want} (the map's text-embedding dimension)"),
        )),
        _ if d == 0 => Err(ImportError::field(path, "shape", "feature dimension 0")),
        _ => Ok(()),
    }
}

/// Sets each object's [`ObjectEntry::feature`] from the float32 `.npy` at `path`, of shape
/// `[N, D]`: row `i - 1` is the target embedding of instance id `i` (rows of ids without a
/// label are not used). `dim`, when given, is the `D` the map needs.
///
/// # Errors
/// The file's read errors; [`ImportError::Field`] naming the file for another rank, a `D`
/// other than `dim`, a labelled id without a row, or a row that is zero or not finite.
pub(crate) fn instance_features(
    path: &Path,
    objects: &mut [ObjectEntry],
    dim: Option<usize>,
) -> Result<(), ImportError> {
    let a = read_npy(path)?;
    let &[rows, d] = a.shape.as_slice() else {
        return Err(ImportError::field(
            path,
            "shape",
            format!(
                "{:?}, expected [num_instances, D] (row i - 1 = instance id i)",
                a.shape
            ),
        ));
    };
    check_dim(path, d, dim)?;
    for o in objects.iter_mut() {
        let row = o.instance_id as usize - 1;
        if row >= rows {
            return Err(ImportError::field(
                path,
                "shape",
                format!(
                    "[{rows}, {d}] has no row for instance id {} (row {row}) of the label table",
                    o.instance_id
                ),
            ));
        }
        let v = &a.data[row * d..(row + 1) * d];
        if !v.iter().all(|x| x.is_finite()) || v.iter().all(|&x| x == 0.0) {
            return Err(ImportError::field(
                path,
                format!("row {row}"),
                format!(
                    "the feature of instance id {} is zero or not finite",
                    o.instance_id
                ),
            ));
        }
        o.feature = Some(v.to_vec());
    }
    Ok(())
}

/// The per-pixel feature file of a frame: `{name}.npy`, `{index:06}.npy` or `{index}.npy`.
pub(crate) fn pixel_feature_file(
    dir: &Path,
    name: &str,
    index: usize,
) -> Result<PathBuf, ImportError> {
    let candidates = [
        dir.join(format!("{name}.npy")),
        dir.join(format!("{index:06}.npy")),
        dir.join(format!("{index}.npy")),
    ];
    candidates.into_iter().find(|p| p.is_file()).ok_or_else(|| {
        ImportError::field(
            dir,
            format!("features of frame {index}"),
            format!("none of {name}.npy, {index:06}.npy, {index}.npy exists"),
        )
    })
}

/// A per-pixel feature image: `[H', W', D]`.
struct FeatureImage {
    height: usize,
    width: usize,
    dim: usize,
    data: Vec<f32>,
}

impl FeatureImage {
    fn read(path: &Path, dim: Option<usize>) -> Result<Self, ImportError> {
        let NpyArray { shape, data } = read_npy(path)?;
        let &[height, width, d] = shape.as_slice() else {
            return Err(ImportError::field(
                path,
                "shape",
                format!("{shape:?}, expected [H, W, D] (a feature vector per pixel)"),
            ));
        };
        check_dim(path, d, dim)?;
        if height == 0 || width == 0 {
            return Err(ImportError::field(
                path,
                "shape",
                format!("{shape:?}: no pixel"),
            ));
        }
        if let Some(k) = data.iter().position(|x| !x.is_finite()) {
            return Err(ImportError::field(
                path,
                format!("pixel ({}, {})", k / d / width, k / d % width),
                "a feature value is not finite",
            ));
        }
        Ok(Self {
            height,
            width,
            dim: d,
            data,
        })
    }

    fn pixels(&self) -> impl Iterator<Item = &[f32]> {
        self.data.chunks_exact(self.dim)
    }
}

fn is_zero(v: &[f32]) -> bool {
    v.iter().all(|&x| x == 0.0)
}

fn unit(v: &[f32]) -> Vec<f32> {
    let n = v.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-12);
    v.iter().map(|x| x / n).collect()
}

fn dot(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The feature classes of a scan's per-pixel features: the distinct vectors when there are
/// at most `max_classes` of them, else a cosine k-means codebook of `max_classes` centroids
/// (seeded, deterministic) fitted on up to 16384 vectors drawn evenly from the frames. A zero
/// vector means "no feature" (no object).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PixelCodebook {
    /// The class vectors (exact vectors, or unit centroids).
    pub(crate) classes: Vec<Vec<f32>>,
    /// The distinct vectors' classes (by bit pattern) when the codebook is exact.
    exact: Option<HashMap<Vec<u32>, u32>>,
    /// The feature dimension.
    pub(crate) dim: usize,
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

impl PixelCodebook {
    /// Reads the feature files of every frame (`files`, in order) and builds the codebook.
    ///
    /// # Errors
    /// A file's read or shape errors, dimensions that differ between files, or no nonzero
    /// feature in any file.
    pub(crate) fn fit(
        files: &[PathBuf],
        max_classes: usize,
        dim: Option<usize>,
    ) -> Result<Self, ImportError> {
        let max_classes = max_classes.clamp(1, usize::from(u16::MAX));
        let per_frame = KMEANS_SAMPLES.div_ceil(files.len().max(1));
        let mut exact: Option<HashMap<Vec<u32>, u32>> = Some(HashMap::new());
        let mut distinct: Vec<Vec<f32>> = Vec::new();
        let mut samples: Vec<Vec<f32>> = Vec::new();
        let mut seen_dim = dim;
        for path in files {
            let img = FeatureImage::read(path, seen_dim)?;
            seen_dim = Some(img.dim);
            let n = img.height * img.width;
            let stride = n.div_ceil(per_frame).max(1);
            for (k, v) in img.pixels().enumerate() {
                if is_zero(v) {
                    continue;
                }
                if let Some(map) = exact.as_mut() {
                    let key = bits(v);
                    if !map.contains_key(&key) {
                        if map.len() == max_classes {
                            exact = None;
                        } else {
                            map.insert(key, distinct.len() as u32);
                            distinct.push(v.to_vec());
                        }
                    }
                }
                if k % stride == 0 {
                    samples.push(unit(v));
                }
            }
        }
        let dim = seen_dim.unwrap_or(0);
        if let Some(map) = exact {
            if distinct.is_empty() {
                return Err(ImportError::field(
                    files.first().map_or_else(PathBuf::new, |p| p.clone()),
                    "data",
                    "no pixel of any frame has a nonzero feature",
                ));
            }
            return Ok(Self {
                classes: distinct,
                exact: Some(map),
                dim,
            });
        }
        Ok(Self {
            classes: kmeans(&samples, max_classes),
            exact: None,
            dim,
        })
    }

    /// The class of each pixel of the feature file `path`, resampled (nearest) to
    /// `width x height`: 0 for a zero feature, class `c` as instance id `c + 1`.
    ///
    /// # Errors
    /// The file's read or shape errors, or a dimension other than the codebook's.
    pub(crate) fn instance_ids(
        &self,
        path: &Path,
        width: u32,
        height: u32,
    ) -> Result<Vec<u32>, ImportError> {
        let img = FeatureImage::read(path, Some(self.dim))?;
        let classes: Vec<u32> = img
            .data
            .par_chunks_exact(img.dim)
            .map(|v| {
                if is_zero(v) {
                    return 0;
                }
                if let Some(c) = self.exact.as_ref().and_then(|m| m.get(&bits(v))) {
                    return c + 1;
                }
                let u = unit(v);
                let mut best = (f32::NEG_INFINITY, 0u32);
                for (c, centre) in self.classes.iter().enumerate() {
                    let s = dot(&u, &unit(centre));
                    if s > best.0 {
                        best = (s, c as u32);
                    }
                }
                best.1 + 1
            })
            .collect();
        let mut out = Vec::with_capacity(width as usize * height as usize);
        for v in 0..height as usize {
            let sv = v * img.height / height as usize;
            for u in 0..width as usize {
                let su = u * img.width / width as usize;
                out.push(classes[sv * img.width + su]);
            }
        }
        Ok(out)
    }

    /// The object table: class `c` is instance id `c + 1`, labelled `feature class c`.
    pub(crate) fn objects(&self) -> Vec<ObjectEntry> {
        self.classes
            .iter()
            .enumerate()
            .map(|(c, v)| ObjectEntry {
                instance_id: c as u32 + 1,
                label: format!("feature class {c}"),
                description: None,
                feature: Some(v.clone()),
            })
            .collect()
    }
}

/// Cosine k-means of unit vectors: k-means++ seeding (seed 0), then Lloyd iterations;
/// unit centroids. Fewer samples than `k` give one centroid per sample.
fn kmeans(samples: &[Vec<f32>], k: usize) -> Vec<Vec<f32>> {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    if samples.len() <= k {
        return samples.to_vec();
    }
    let mut centres = vec![samples[rng.random_range(0..samples.len())].clone()];
    let mut dist: Vec<f32> = samples
        .iter()
        .map(|s| (1.0 - dot(s, &centres[0])).max(0.0))
        .collect();
    while centres.len() < k {
        let total: f64 = dist.iter().map(|&d| f64::from(d)).sum();
        let pick = if total <= 0.0 {
            rng.random_range(0..samples.len())
        } else {
            let mut u = rng.random::<f64>() * total;
            dist.iter()
                .position(|&d| {
                    u -= f64::from(d);
                    u <= 0.0
                })
                .unwrap_or(samples.len() - 1)
        };
        let c = samples[pick].clone();
        dist.par_iter_mut()
            .zip(samples)
            .for_each(|(d, s)| *d = d.min((1.0 - dot(s, &c)).max(0.0)));
        centres.push(c);
    }
    for _ in 0..KMEANS_ITERATIONS {
        let assign: Vec<usize> = samples
            .par_iter()
            .map(|s| {
                let mut best = (f32::NEG_INFINITY, 0);
                for (c, centre) in centres.iter().enumerate() {
                    let d = dot(s, centre);
                    if d > best.0 {
                        best = (d, c);
                    }
                }
                best.1
            })
            .collect();
        let dim = samples[0].len();
        let mut sums = vec![vec![0.0f32; dim]; k];
        for (s, &c) in samples.iter().zip(&assign) {
            sums[c].iter_mut().zip(s).for_each(|(a, x)| *a += x);
        }
        for (centre, sum) in centres.iter_mut().zip(&sums) {
            if !is_zero(sum) {
                *centre = unit(sum);
            }
        }
    }
    centres
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::import::npy::write_npy;

    #[test]
    fn kmeans_finds_well_separated_directions() {
        let dirs = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let samples: Vec<Vec<f32>> = (0..300)
            .map(|i| {
                let d = dirs[i % 3];
                unit(&d.map(|x| x + 0.05 * rng.random::<f32>()))
            })
            .collect();
        let centres = kmeans(&samples, 3);
        for d in dirs {
            let best = centres.iter().map(|c| dot(c, &d)).fold(f32::MIN, f32::max);
            assert!(best > 0.99, "{centres:?}");
        }
    }

    #[test]
    fn codebook_is_exact_for_few_vectors_and_quantises_many() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.npy");
        // A 2 x 2 image: two classes and a zero ("no feature") pixel.
        let data = [1.0, 0.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 0.0, 2.0];
        write_npy(&a, &[1, 5, 2], &data).unwrap();
        let book = PixelCodebook::fit(std::slice::from_ref(&a), 8, Some(2)).unwrap();
        assert_eq!(book.classes, vec![vec![1.0, 0.0], vec![0.0, 2.0]]);
        // Class 0 is id 1; the zero pixel is id 0; nearest resampling to 10 x 1.
        let ids = book.instance_ids(&a, 10, 1).unwrap();
        assert_eq!(ids, vec![1, 1, 2, 2, 1, 1, 0, 0, 2, 2]);
        let quantised = PixelCodebook::fit(std::slice::from_ref(&a), 1, None).unwrap();
        assert_eq!(quantised.classes.len(), 1);
        let err = PixelCodebook::fit(&[a], 8, Some(3))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("a.npy: shape: feature dimension 2, expected 3"),
            "{err}"
        );
    }
}
