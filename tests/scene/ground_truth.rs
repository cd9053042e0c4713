//! Ground-truth distance and ray casts against analytic geometry and brute force.

use rand::{Rng, SeedableRng};
use usanet::math::Vec3;
use usanet::scene::{GroundTruth, Mesh, Scene, SceneObject};

/// A closed axis-aligned box mesh, outward (counter-clockwise) winding.
pub fn box_mesh(lo: Vec3, hi: Vec3) -> Mesh {
    let c = |i: usize| {
        Vec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        )
    };
    let positions = (0..8).map(c).collect();
    let quads = [
        [0, 2, 3, 1], // -z
        [4, 5, 7, 6], // +z
        [0, 1, 5, 4], // -y
        [2, 6, 7, 3], // +y
        [0, 4, 6, 2], // -x
        [1, 3, 7, 5], // +x
    ];
    let triangles = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    Mesh::new(positions, triangles)
}

fn two_object_scene() -> Scene {
    let cube = SceneObject {
        name: "cube".into(),
        label: "box".into(),
        instance_id: 1,
        meshes: vec![box_mesh(Vec3::ZERO, Vec3::ONE)],
        ..Default::default()
    };
    let floor = SceneObject {
        name: "floor".into(),
        label: "floor".into(),
        instance_id: 2,
        meshes: vec![Mesh::new(
            vec![
                Vec3::new(-10.0, -10.0, -1.0),
                Vec3::new(10.0, -10.0, -1.0),
                Vec3::new(10.0, 10.0, -1.0),
                Vec3::new(-10.0, 10.0, -1.0),
            ],
            vec![[0, 1, 2], [0, 2, 3]],
        )],
        ..Default::default()
    };
    Scene::from_objects(vec![cube, floor])
}

/// Closest point on triangle (Ericson, Real-Time Collision Detection 5.1.5).
fn closest_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

#[test]
fn distances_are_exact_and_signed_inside_closed_parts() {
    let scene = two_object_scene();
    let gt = GroundTruth::new(&scene).unwrap();
    assert_eq!(
        gt.closed_part_count(),
        1,
        "the cube is closed, the floor quad is not"
    );
    let d = gt.distance(Vec3::new(2.0, 0.5, 0.5));
    assert!((d.signed_distance_m - 1.0).abs() < 1e-6);
    assert_eq!(d.instance_id, 1);
    let inside = gt.distance(Vec3::new(0.5, 0.5, 0.3));
    assert!((inside.signed_distance_m + 0.3).abs() < 1e-6, "{inside:?}");
    let near_floor = gt.distance(Vec3::new(5.0, 5.0, -0.8));
    assert!((near_floor.signed_distance_m - 0.2).abs() < 1e-6);
    assert_eq!(near_floor.instance_id, 2);
    // Below the open floor the distance is positive (no inside for open surfaces).
    assert!(gt.distance(Vec3::new(5.0, 5.0, -1.5)).signed_distance_m > 0.0);
    // Corner region: distance to the corner vertex.
    let corner = gt.distance(Vec3::new(2.0, 2.0, 2.0));
    assert!((corner.distance_m() - 3.0f32.sqrt()).abs() < 1e-6);
}

#[test]
fn distances_match_brute_force() {
    let scene = two_object_scene();
    let gt = GroundTruth::new(&scene).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let points: Vec<Vec3> = (0..500)
        .map(|_| {
            Vec3::new(
                rng.random_range(-3.0..4.0),
                rng.random_range(-3.0..4.0),
                rng.random_range(-2.0..3.0),
            )
        })
        .collect();
    let got = gt.distances(&points);
    for (p, d) in points.iter().zip(&got) {
        let mut best = f32::INFINITY;
        let mut best_id = 0;
        for o in &scene.objects {
            for m in &o.meshes {
                for i in 0..m.triangles.len() {
                    let [a, b, c] = m.triangle(i);
                    let dist = (closest_on_triangle(*p, a, b, c) - *p).length();
                    if dist < best {
                        best = dist;
                        best_id = o.instance_id;
                    }
                }
            }
        }
        assert!(
            (d.distance_m() - best).abs() < 1e-5,
            "{p:?}: {} vs {best}",
            d.distance_m()
        );
        if best > 1e-3 {
            let tie = (p.z + 1.0 - best).abs() < 1e-4 && best_id == 1;
            assert!(d.instance_id == best_id || tie, "{p:?}");
        }
        let inside = p.cmpgt(Vec3::ZERO).all() && p.cmplt(Vec3::ONE).all();
        assert_eq!(d.signed_distance_m < 0.0, inside, "{p:?}");
    }
}

#[test]
fn ray_casts_hit_the_analytic_surface() {
    let gt = GroundTruth::new(&two_object_scene()).unwrap();
    let hit = gt
        .cast_ray(Vec3::new(-1.0, 0.5, 0.5), Vec3::X, 100.0)
        .unwrap();
    assert!((hit.t - 1.0).abs() < 1e-6);
    assert_eq!(hit.instance_id, 1);
    assert!((hit.normal - Vec3::NEG_X).length() < 1e-5);
    let down = gt
        .cast_ray(Vec3::new(5.0, 5.0, 0.0), Vec3::NEG_Z, 100.0)
        .unwrap();
    assert!((down.t - 1.0).abs() < 1e-6);
    assert_eq!(down.instance_id, 2);
    assert!(
        gt.cast_ray(Vec3::new(5.0, 5.0, 0.0), Vec3::Z, 100.0)
            .is_none()
    );
    assert!(
        gt.cast_ray(Vec3::new(-1.0, 0.5, 0.5), Vec3::X, 0.5)
            .is_none(),
        "max_t is honoured"
    );
    assert_eq!(gt.floor_z(), -1.0);
}
