//! `TrainedMap::{sdf,similarity}_and_gradient` against central finite differences of
//! `try_sdf` / `try_similarity` on a small trained map.

use usanet::map::{EncodingConfig, MapConfig, TrainedMap, Trainer};
use usanet::math::Vec3;

use super::{frames, hashed, room, small_config};

/// Central differences of `f` at `p` with step `h` along each axis (the encoding's highest
/// frequency is 32 rad/m, so `h` must be well below 1 mm for the quotient to converge).
fn central(f: &dyn Fn(&[Vec3]) -> Vec<f32>, p: Vec3, h: f32) -> Vec3 {
    let probes: Vec<Vec3> = [Vec3::X, Vec3::Y, Vec3::Z]
        .iter()
        .flat_map(|a| [p + *a * h, p - *a * h])
        .collect();
    let v = f(&probes);
    Vec3::new(v[0] - v[1], v[2] - v[3], v[4] - v[5]) / (2.0 * h)
}

fn check(
    name: &str,
    values: &[f32],
    grads: &[Vec3],
    f: &dyn Fn(&[Vec3]) -> Vec<f32>,
    pts: &[Vec3],
) {
    let direct = f(pts);
    let mut bad = 0;
    let mut norm_sum = 0.0;
    for ((p, g), (v, d)) in pts.iter().zip(grads).zip(values.iter().zip(&direct)) {
        assert!(
            (v - d).abs() <= 1e-5 * (1.0 + d.abs()),
            "{name} value {v} vs {d}"
        );
        // A ReLU kink between the probes spoils a difference quotient; a smaller step moves
        // the probes off it, so a gradient passes when one of the steps agrees (1e-5 still
        // leaves the f32 rounding of the quotient, ~1e-2, inside the tolerance).
        let steps = [3e-4, 1e-4, 3e-5, 1e-5];
        let fds: Vec<Vec3> = steps.iter().map(|h| central(f, *p, *h)).collect();
        norm_sum += g.length();
        let agrees = |fd: &Vec3| (*g - *fd).length() <= 0.02 * g.length().max(fd.length()) + 5e-3;
        if !fds.iter().any(agrees) {
            eprintln!("{name} at {p}: autodiff {g} vs finite differences {fds:?}");
            bad += 1;
        }
    }
    assert!(bad <= 1, "{name}: {bad} of {} gradients off", pts.len());
    assert!(
        norm_sum / pts.len() as f32 > 1e-2,
        "{name}: gradients are ~0"
    );
}

#[test]
fn gradients_match_finite_differences() {
    gradients_match_for(MapConfig {
        encoding: EncodingConfig::default(),
        ..small_config(32)
    });
}

#[test]
fn hash_grid_gradients_match_finite_differences() {
    gradients_match_for(MapConfig {
        encoding: EncodingConfig::hash_grid(),
        ..small_config(32)
    });
}

fn gradients_match_for(config: MapConfig) {
    let scene = room();
    let data = frames(&scene);
    let dir = tempfile::tempdir().unwrap();
    let mut t = Trainer::new(config, &data, &hashed(32)).unwrap();
    t.train(&data, 40, &usanet::progress::Silent, Some(dir.path()))
        .unwrap();
    let map = TrainedMap::load(dir.path(), Box::new(hashed(32))).unwrap();
    let pts: Vec<Vec3> = (0..60)
        .map(|i| {
            let s = i as f32;
            // Off the hash grid's cell faces (multiples of its cell sizes are kinks).
            Vec3::new(
                0.3137 + 0.0613 * s,
                0.4071 + 0.0371 * s,
                0.1093 + 0.0291 * s,
            )
        })
        .collect();
    let (v, g) = map.sdf_and_gradient(&pts).unwrap();
    assert_eq!((v.len(), g.len()), (60, 60));
    check("sdf", &v, &g, &|q| map.try_sdf(q).unwrap(), &pts);
    let (v, g) = map.similarity_and_gradient(&pts, "table").unwrap();
    check(
        "similarity",
        &v,
        &g,
        &|q| map.try_similarity(q, "table").unwrap(),
        &pts,
    );
    assert!(map.sdf_and_gradient(&[]).unwrap().0.is_empty());
}
