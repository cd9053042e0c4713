//! The procedural scene generator: reachability on the generated geometry, determinism,
//! class coverage, and a read-back of the written Habitat dataset with the `gltf` crate.

use std::collections::{BTreeSet, VecDeque};
use std::path::Path;

use usanet::math::{Quat, Vec2, Vec3, z_up_from_y_up};
use usanet::scene::Scene;
use usanet::scene::generate::{GeneratedScene, GeneratorConfig, Preset, generate, write_dataset};

const ROBOT_RADIUS_M: f32 = 0.28;
const ROBOT_HEIGHT_M: f32 = 1.4;
const CELL_M: f32 = 0.05;

/// An independent occupancy grid built from the scene's triangles: a cell is blocked when its
/// centre is within the robot radius of the 2-D bounding box of any triangle that reaches into
/// the robot's height band. Returns (origin, nx, ny, blocked).
fn grid_from_triangles(scene: &Scene) -> (Vec2, usize, usize, Vec<bool>) {
    let (lo, hi) = scene.bounds().unwrap();
    let origin = lo.truncate();
    let nx = ((hi.x - lo.x) / CELL_M).ceil() as usize;
    let ny = ((hi.y - lo.y) / CELL_M).ceil() as usize;
    let mut blocked = vec![false; nx * ny];
    for mesh in scene.objects.iter().flat_map(|o| &o.meshes) {
        for t in 0..mesh.triangles.len() {
            let tri = mesh.triangle(t);
            let zmin = tri.iter().map(|p| p.z).fold(f32::INFINITY, f32::min);
            let zmax = tri.iter().map(|p| p.z).fold(f32::NEG_INFINITY, f32::max);
            if zmax < 0.05 || zmin > ROBOT_HEIGHT_M {
                continue;
            }
            let bmin = tri
                .iter()
                .fold(Vec2::splat(f32::INFINITY), |a, p| a.min(p.truncate()));
            let bmax = tri
                .iter()
                .fold(Vec2::splat(f32::NEG_INFINITY), |a, p| a.max(p.truncate()));
            let i0 = (((bmin.x - ROBOT_RADIUS_M - origin.x) / CELL_M)
                .floor()
                .max(0.0)) as usize;
            let j0 = (((bmin.y - ROBOT_RADIUS_M - origin.y) / CELL_M)
                .floor()
                .max(0.0)) as usize;
            let i1 =
                ((((bmax.x + ROBOT_RADIUS_M - origin.x) / CELL_M).ceil()) as usize).min(nx - 1);
            let j1 =
                ((((bmax.y + ROBOT_RADIUS_M - origin.y) / CELL_M).ceil()) as usize).min(ny - 1);
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let c =
                        origin + Vec2::new((i as f32 + 0.5) * CELL_M, (j as f32 + 0.5) * CELL_M);
                    let d = (bmin - c).max(c - bmax).max(Vec2::ZERO).length();
                    if d <= ROBOT_RADIUS_M {
                        blocked[j * nx + i] = true;
                    }
                }
            }
        }
    }
    (origin, nx, ny, blocked)
}

fn flood(nx: usize, ny: usize, blocked: &[bool], start: usize) -> Vec<bool> {
    let mut reached = vec![false; blocked.len()];
    let mut queue = VecDeque::from([start]);
    reached[start] = true;
    while let Some(k) = queue.pop_front() {
        let (i, j) = (k % nx, k / nx);
        let mut next = Vec::new();
        if i > 0 {
            next.push(k - 1);
        }
        if i + 1 < nx {
            next.push(k + 1);
        }
        if j > 0 {
            next.push(k - nx);
        }
        if j + 1 < ny {
            next.push(k + nx);
        }
        for n in next {
            if !blocked[n] && !reached[n] {
                reached[n] = true;
                queue.push_back(n);
            }
        }
    }
    reached
}

/// Checks that every room is reachable and every object approachable; returns the centres of
/// the reached cells.
fn check_reachability(g: &GeneratedScene) -> Vec<Vec2> {
    let scene = g.to_scene();
    let (origin, nx, ny, blocked) = grid_from_triangles(&scene);
    let center =
        |k: usize| origin + Vec2::new((k % nx) as f32 + 0.5, (k / nx) as f32 + 0.5) * CELL_M;
    let inside = |k: usize, min: Vec2, max: Vec2| {
        let c = center(k);
        c.x >= min.x && c.y >= min.y && c.x <= max.x && c.y <= max.y
    };
    let first = &g.layout.rooms[0].rect;
    let start = (0..blocked.len())
        .filter(|&k| !blocked[k] && inside(k, first.min, first.max))
        .min_by(|&a, &b| {
            center(a)
                .distance(first.center())
                .total_cmp(&center(b).distance(first.center()))
        })
        .unwrap_or_else(|| panic!("{}: no free cell in {}", g.name, g.layout.rooms[0].name));
    let reached = flood(nx, ny, &blocked, start);
    for room in &g.layout.rooms {
        let n = (0..reached.len())
            .filter(|&k| reached[k] && inside(k, room.rect.min, room.rect.max))
            .count();
        let area = n as f32 * CELL_M * CELL_M;
        assert!(
            area >= 1.0,
            "{}: room {} reachable area {area} m^2",
            g.name,
            room.name
        );
    }
    // Every standing object can be approached to within 0.8 m of its bounding box.
    for o in scene
        .objects
        .iter()
        .filter(|o| !["floor", "wall", "ceiling", "rug"].contains(&o.label.as_str()))
    {
        let (lo, hi) = o.bounds().unwrap();
        if lo.z > ROBOT_HEIGHT_M {
            continue;
        }
        let near = (0..reached.len()).any(|k| {
            reached[k]
                && (lo.truncate() - center(k))
                    .max(center(k) - hi.truncate())
                    .max(Vec2::ZERO)
                    .length()
                    <= ROBOT_RADIUS_M + 0.8
        });
        assert!(near, "{}: {} cannot be approached", g.name, o.name);
    }
    (0..reached.len())
        .filter(|&k| reached[k])
        .map(center)
        .collect()
}

#[test]
fn every_room_is_reachable_by_the_robot() {
    // USANET_GEN_SEEDS=N soaks more seeds (default 12 per preset).
    let seeds: u64 = std::env::var("USANET_GEN_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(12);
    for preset in Preset::ALL {
        for seed in 0..seeds {
            let g = generate(&GeneratorConfig::new(preset, seed)).unwrap();
            assert!(g.layout.doors.iter().all(|d| d.width >= 0.9));
            let _ = check_reachability(&g);
        }
    }
}

#[test]
fn houses_with_a_hallway_are_reachable_along_it_from_the_rendered_geometry() {
    use usanet::scene::generate::{RoomKind, hallway_clear_width_m};
    let mut with = 0;
    for seed in 0..50 {
        let g = generate(&GeneratorConfig::new(Preset::House, seed)).unwrap();
        let Some(h) = g
            .layout
            .rooms
            .iter()
            .position(|r| r.kind == RoomKind::Hallway)
        else {
            continue;
        };
        with += 1;
        let rect = g.layout.rooms[h].rect;
        let clear = hallway_clear_width_m(&rect, g.config.wall_thickness_m);
        assert!((1.1..=1.6).contains(&clear), "house {seed}: {clear}");
        // From the triangles: every room reached from the first, and the hallway reached
        // from end to end, every cross-section (no furniture cuts it).
        let reached = check_reachability(&g);
        let interior = rect.inflated(-0.05);
        let mut x = interior.min.x + ROBOT_RADIUS_M + 0.1;
        while x < interior.max.x - ROBOT_RADIUS_M - 0.1 {
            let near = reached
                .iter()
                .any(|c| (c.x - x).abs() <= CELL_M && c.y > interior.min.y && c.y < interior.max.y);
            assert!(near, "house {seed}: the hallway is cut at x = {x}");
            x += 0.1;
        }
        // Doors into the hallway from at least two other rooms.
        let onto = g
            .layout
            .doors
            .iter()
            .filter(|d| d.rooms.contains(&h))
            .count();
        assert!(onto >= 2, "house {seed}: {onto} doors into the hallway");
    }
    assert!(with >= 30, "{with} of 50 houses with a hallway");
}

#[test]
fn a_wall_without_a_door_would_be_caught() {
    // The check above must be able to fail: close one door with a solid wall piece.
    let mut g = generate(&GeneratorConfig::new(Preset::Kitchen, 3)).unwrap();
    assert!(g.layout.rooms.len() >= 2);
    let door = g.layout.doors[0];
    let o = door.opening(&g.layout.walls, 0.1);
    let plug = usanet::scene::generate::cuboid(o.min.extend(0.0), o.max.extend(2.6));
    usanet::scene::generate::append(
        &mut g
            .stage
            .iter_mut()
            .find(|p| p.name == "walls")
            .unwrap()
            .meshes[0],
        &plug,
    );
    let result = std::panic::catch_unwind(|| {
        check_reachability(&g);
    });
    assert!(result.is_err(), "a closed door went unnoticed");
}

#[test]
fn generation_is_deterministic_and_seeds_differ() {
    let dir = tempfile::tempdir().unwrap();
    let config = GeneratorConfig::new(Preset::Apartment, 5);
    let a = generate(&config).unwrap();
    let b = generate(&config).unwrap();
    assert_eq!(a, b);
    write_dataset(&a, &dir.path().join("a"), false, &usanet::progress::Silent).unwrap();
    write_dataset(&b, &dir.path().join("b"), false, &usanet::progress::Silent).unwrap();
    let files = |root: &Path| -> Vec<(String, Vec<u8>)> {
        let mut out = Vec::new();
        let mut stack = vec![root.to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else {
                    out.push((
                        p.strip_prefix(root).unwrap().display().to_string(),
                        std::fs::read(&p).unwrap(),
                    ));
                }
            }
        }
        out.sort();
        out
    };
    let (fa, fb) = (files(&dir.path().join("a")), files(&dir.path().join("b")));
    assert!(fa.len() > 10);
    assert_eq!(fa.len(), fb.len());
    for ((na, da), (nb, db)) in fa.iter().zip(&fb) {
        assert_eq!(na, nb);
        assert!(da == db, "{na} differs between two runs");
    }
    // Different seeds give different layouts.
    let layouts: BTreeSet<String> = (0..6)
        .map(|s| {
            format!(
                "{:?}",
                generate(&GeneratorConfig::new(Preset::Apartment, s))
                    .unwrap()
                    .layout
            )
        })
        .collect();
    assert_eq!(layouts.len(), 6);
    // Writing into a non-empty folder needs `overwrite`.
    let err =
        write_dataset(&a, &dir.path().join("a"), false, &usanet::progress::Silent).unwrap_err();
    assert!(err.to_string().contains("not empty"), "{err}");
    write_dataset(&a, &dir.path().join("a"), true, &usanet::progress::Silent).unwrap();
}

#[test]
fn presets_cover_at_least_25_classes_and_stay_moderate_in_size() {
    let mut labels = BTreeSet::new();
    for preset in Preset::ALL {
        for seed in 0..6 {
            let g = generate(&GeneratorConfig::new(preset, seed)).unwrap();
            let tris = g.triangle_count();
            assert!(
                (1_000..60_000).contains(&tris),
                "{}: {tris} triangles",
                g.name
            );
            for o in &g.objects {
                assert!(!o.description.is_empty());
                labels.insert(o.label.clone());
            }
        }
    }
    assert!(labels.len() >= 25, "{} classes: {labels:?}", labels.len());
}

/// Reads a written dataset back with the `gltf` crate and serde_json alone (no usanet loader)
/// and compares it with the in-memory scene.
#[test]
fn written_dataset_reads_back_with_the_gltf_crate() {
    let dir = tempfile::tempdir().unwrap();
    let g = generate(&GeneratorConfig::new(Preset::Office, 2)).unwrap();
    let paths = write_dataset(&g, dir.path(), false, &usanet::progress::Silent).unwrap();
    let expected = g.to_scene();
    let instance: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&paths.scene_instance).unwrap()).unwrap();
    let dataset: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&paths.dataset_config).unwrap()).unwrap();
    let lexicon_rel = dataset["semantic_scene_descriptor_instances"]
        [instance["semantic_scene_instance"].as_str().unwrap()]
    .as_str()
    .unwrap();
    let lexicon: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join(lexicon_rel)).unwrap())
            .unwrap();
    let to_z = z_up_from_y_up();
    let mut loaded = Vec::new();
    // Stage: one node per part, stage config Y-up.
    let stage_template = instance["stage_instance"]["template_name"]
        .as_str()
        .unwrap();
    let stage_cfg: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            dir.path()
                .join(format!("{stage_template}.stage_config.json")),
        )
        .unwrap(),
    )
    .unwrap();
    assert_eq!(stage_cfg["up"], serde_json::json!([0.0, 1.0, 0.0]));
    let stage_glb = Path::new(stage_template)
        .parent()
        .map(|p| dir.path().join(p))
        .unwrap()
        .join(stage_cfg["render_asset"].as_str().unwrap());
    let read_nodes =
        |path: &Path,
         world: &dyn Fn(Vec3) -> Vec3,
         out: &mut Vec<(String, String, String, usize, Vec<Vec3>)>| {
            let (doc, buffers, _) = gltf::import(path).unwrap();
            for node in doc.nodes() {
                let extras: serde_json::Value =
                    serde_json::from_str(node.extras().as_ref().unwrap().get()).unwrap();
                let mut tris = 0;
                let mut positions = Vec::new();
                for prim in node.mesh().unwrap().primitives() {
                    let reader = prim.reader(|b| Some(&buffers[b.index()]));
                    tris += reader.read_indices().unwrap().into_u32().count() / 3;
                    positions.extend(
                        reader
                            .read_positions()
                            .unwrap()
                            .map(|p| world(to_z.transform_point3(Vec3::from_array(p)))),
                    );
                }
                out.push((
                    node.name().unwrap().to_string(),
                    extras["label"].as_str().unwrap().to_string(),
                    extras["description"].as_str().unwrap().to_string(),
                    tris,
                    positions,
                ));
            }
        };
    read_nodes(&stage_glb, &|p| p, &mut loaded);
    for inst in instance["object_instances"].as_array().unwrap() {
        assert_eq!(inst["motion_type"], "STATIC");
        assert_eq!(inst["translation_origin"], "asset_local");
        let template = format!("objects/{}", inst["template_name"].as_str().unwrap());
        let cfg: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join(format!("{template}.object_config.json")))
                .unwrap(),
        )
        .unwrap();
        let t: Vec<f32> = inst["translation"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap() as f32)
            .collect();
        let r: Vec<f32> = inst["rotation"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap() as f32)
            .collect();
        // Habitat world (Y-up): p_world = R p_local + t, with R from [w, x, y, z].
        let rot = Quat::from_xyzw(r[1], r[2], r[3], r[0]);
        let t = Vec3::new(t[0], t[1], t[2]);
        let world = move |p_z: Vec3| {
            let p_y = Vec3::new(p_z.x, p_z.z, -p_z.y);
            to_z.transform_point3(rot * p_y + t)
        };
        let glb = dir
            .path()
            .join("objects")
            .join(cfg["render_asset"].as_str().unwrap());
        let before = loaded.len();
        read_nodes(&glb, &world, &mut loaded);
        assert_eq!(loaded.len(), before + 1);
        // The semantic id names the same class as the label.
        let id = cfg["semantic_id"].as_u64().unwrap();
        let class = lexicon["classes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["id"].as_u64() == Some(id))
            .unwrap();
        assert_eq!(class["name"].as_str().unwrap(), loaded[before].1);
    }
    assert_eq!(loaded.len(), expected.objects.len());
    for (obj, (name, label, description, tris, positions)) in expected.objects.iter().zip(&loaded) {
        assert_eq!(&obj.name, name);
        assert_eq!(&obj.label, label);
        assert_eq!(obj.description.as_deref(), Some(description.as_str()));
        assert_eq!(obj.triangle_count(), *tris, "{name}");
        let exp: Vec<Vec3> = obj
            .meshes
            .iter()
            .flat_map(|m| m.positions.iter().copied())
            .collect();
        assert_eq!(exp.len(), positions.len());
        for (a, b) in exp.iter().zip(positions) {
            assert!((*a - *b).length() < 1e-5, "{name}: {a} vs {b}");
        }
    }
}

/// Writes top-down PNG renders of a few scenes into `$USANET_RENDER_DIR` (for eyeballing
/// layouts; run with `--ignored`).
#[test]
#[ignore]
fn render_top_views() {
    let Ok(out) = std::env::var("USANET_RENDER_DIR") else {
        println!("set USANET_RENDER_DIR to write renders");
        return;
    };
    for preset in Preset::ALL {
        for seed in 0..3 {
            let g = generate(&GeneratorConfig::new(preset, seed)).unwrap();
            let mut scene = g.to_scene();
            scene.objects.retain(|o| o.label != "ceiling");
            let (lo, hi) = scene.bounds().unwrap();
            let px = 60.0;
            let (w, h) = (
                ((hi.x - lo.x) * px) as u32 + 1,
                ((hi.y - lo.y) * px) as u32 + 1,
            );
            let mut zbuf = vec![f32::NEG_INFINITY; (w * h) as usize];
            let mut img = image::RgbImage::new(w, h);
            for mesh in scene.objects.iter().flat_map(|o| &o.meshes) {
                let c = mesh.material.base_color;
                for t in 0..mesh.triangles.len() {
                    let [a, b, cc] = mesh.triangle(t);
                    if a.z.min(b.z).min(cc.z) > 2.0 {
                        continue;
                    }
                    let n = (b - a).cross(cc - a).normalize_or_zero();
                    let shade = 0.55 + 0.45 * n.z.abs();
                    let to_px = |p: Vec3| Vec2::new((p.x - lo.x) * px, (hi.y - p.y) * px);
                    let (pa, pb, pc) = (to_px(a), to_px(b), to_px(cc));
                    let bmin = pa.min(pb).min(pc).max(Vec2::ZERO);
                    let bmax = pa
                        .max(pb)
                        .max(pc)
                        .min(Vec2::new(w as f32 - 1.0, h as f32 - 1.0));
                    let area = (pb - pa).perp_dot(pc - pa);
                    if area.abs() < 1e-9 {
                        continue;
                    }
                    for y in bmin.y as u32..=bmax.y as u32 {
                        for x in bmin.x as u32..=bmax.x as u32 {
                            let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                            let w0 = (pc - pb).perp_dot(p - pb) / area;
                            let w1 = (pa - pc).perp_dot(p - pc) / area;
                            let w2 = 1.0 - w0 - w1;
                            if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                                continue;
                            }
                            let z = w0 * a.z + w1 * b.z + w2 * cc.z;
                            let k = (y * w + x) as usize;
                            if z > zbuf[k] {
                                zbuf[k] = z;
                                let col = [c.x, c.y, c.z]
                                    .map(|v| (v * shade * 255.0).clamp(0.0, 255.0) as u8);
                                img.put_pixel(x, y, image::Rgb(col));
                            }
                        }
                    }
                }
            }
            // Solid wall pieces (door openings left out) in dark grey.
            for piece in g.layout.wall_pieces(0.1) {
                let (x0, x1) = (
                    ((piece.min.x - lo.x) * px) as u32,
                    ((piece.max.x - lo.x) * px) as u32,
                );
                let (y0, y1) = (
                    ((hi.y - piece.max.y) * px) as u32,
                    ((hi.y - piece.min.y) * px) as u32,
                );
                for y in y0..=y1.min(h - 1) {
                    for x in x0..=x1.min(w - 1) {
                        img.put_pixel(x, y, image::Rgb([60, 60, 60]));
                    }
                }
            }
            img.save(Path::new(&out).join(format!("{}.png", g.name)))
                .unwrap();
        }
    }
}

/// The generated scene in memory equals what `usanet::scene::load_scene` reads back from the
/// written dataset (via the dataset config + scene name, and via the scene instance).
#[test]
fn generated_dataset_round_trips_through_load_scene() {
    for preset in Preset::ALL {
        let dir = tempfile::tempdir().unwrap();
        let g = generate(&GeneratorConfig::new(preset, 4)).unwrap();
        let paths = write_dataset(&g, dir.path(), false, &usanet::progress::Silent).unwrap();
        let expected = g.to_scene();
        let by_dataset = usanet::scene::load_scene(&paths.dataset_config, Some(&g.name)).unwrap();
        let by_instance = usanet::scene::load_scene(&paths.scene_instance, None).unwrap();
        for loaded in [by_dataset, by_instance] {
            let names: Vec<&str> = loaded.objects.iter().map(|o| o.name.as_str()).collect();
            assert_eq!(
                loaded.objects.len(),
                expected.objects.len(),
                "{}: {names:?}",
                g.name
            );
            for (e, l) in expected.objects.iter().zip(&loaded.objects) {
                assert_eq!(e.name, l.name);
                assert_eq!(e.label, l.label, "{}", e.name);
                assert_eq!(e.description, l.description, "{}", e.name);
                assert_eq!(e.triangle_count(), l.triangle_count(), "{}", e.name);
                assert_eq!(e.meshes.len(), l.meshes.len(), "{}", e.name);
                assert_eq!(e.instance_id, l.instance_id, "{}", e.name);
                assert!(
                    e.world_from_object.abs_diff_eq(l.world_from_object, 1e-6),
                    "{}: {} vs {}",
                    e.name,
                    e.world_from_object,
                    l.world_from_object
                );
                for (me, ml) in e.meshes.iter().zip(&l.meshes) {
                    assert_eq!(me.triangles, ml.triangles, "{}", e.name);
                    assert!(ml.is_closed(), "{}: loaded mesh is open", e.name);
                    assert_eq!(me.material.base_color, ml.material.base_color, "{}", e.name);
                    assert_eq!(me.positions.len(), ml.positions.len());
                    for (a, b) in me.positions.iter().zip(&ml.positions) {
                        assert!((*a - *b).length() < 1e-5, "{}: {a} vs {b}", e.name);
                    }
                }
            }
        }
    }
}

/// The scenes shipped in `assets/` are exactly what the generator writes today (re-mint with the
/// commands in `assets/README.md`).
#[test]
fn shipped_assets_match_the_generator() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    for (preset, seed) in [
        (Preset::Apartment, 1),
        (Preset::Kitchen, 2),
        (Preset::Office, 1),
    ] {
        let shipped = root.join(preset.name());
        let dir = tempfile::tempdir().unwrap();
        let g = generate(&GeneratorConfig::new(preset, seed)).unwrap();
        let paths = write_dataset(&g, dir.path(), false, &usanet::progress::Silent).unwrap();
        let mut count = 0;
        let mut stack = vec![dir.path().to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                    continue;
                }
                let rel = p.strip_prefix(dir.path()).unwrap();
                let theirs = std::fs::read(shipped.join(rel)).unwrap_or_else(|e| {
                    panic!(
                        "assets/{}/{}: {e}; re-mint (see assets/README.md)",
                        preset.name(),
                        rel.display()
                    )
                });
                assert!(
                    theirs == std::fs::read(&p).unwrap(),
                    "assets/{}/{} is stale; re-mint (see assets/README.md)",
                    preset.name(),
                    rel.display()
                );
                count += 1;
            }
        }
        assert_eq!(count, paths.files);
        // And the shipped copy loads.
        let scene = usanet::scene::load_scene(
            &shipped.join(format!("{}.scene_dataset_config.json", g.name)),
            Some(&g.name),
        )
        .unwrap();
        assert_eq!(scene.objects.len(), g.stage.len() + g.objects.len());
    }
}

#[test]
fn bad_output_folders_and_configs_are_typed_errors() {
    let dir = tempfile::tempdir().unwrap();
    let g = generate(&GeneratorConfig::new(Preset::Kitchen, 0)).unwrap();
    // The output "folder" is a file.
    let file = dir.path().join("not_a_dir");
    std::fs::write(&file, b"x").unwrap();
    let err = write_dataset(&g, &file, true, &usanet::progress::Silent).unwrap_err();
    assert!(err.to_string().contains("not_a_dir"), "{err}");
    // A config the robot could not drive through is refused by field name.
    let config = GeneratorConfig {
        door_width_m: 0.8,
        ..GeneratorConfig::new(Preset::Apartment, 0)
    };
    let err = generate(&config).unwrap_err();
    assert!(err.to_string().contains("door_width_m"), "{err}");
    let config = GeneratorConfig {
        furniture_density: 1.5,
        ..GeneratorConfig::new(Preset::Apartment, 0)
    };
    assert!(
        generate(&config)
            .unwrap_err()
            .to_string()
            .contains("furniture_density")
    );
    // Density 0 leaves the rooms empty but still valid.
    let empty =
        generate(&GeneratorConfig::new(Preset::Apartment, 0).with_furniture_density(0.0)).unwrap();
    let full = generate(&GeneratorConfig::new(Preset::Apartment, 0)).unwrap();
    assert!(
        empty.objects.len() < full.objects.len() / 2,
        "{} vs {}",
        empty.objects.len(),
        full.objects.len()
    );
}

/// Writes a front-view catalogue of every furniture class into `$USANET_RENDER_DIR`
/// (`--ignored`; for eyeballing shapes).
#[test]
#[ignore]
fn render_furniture_catalogue() {
    use rand::SeedableRng;
    use usanet::scene::generate::FurnitureKind;
    let Ok(out) = std::env::var("USANET_RENDER_DIR") else {
        println!("set USANET_RENDER_DIR to write renders");
        return;
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let (cell, px) = (2.4f32, 50.0f32);
    let cols = 7;
    let rows = FurnitureKind::ALL.len().div_ceil(cols);
    let (w, h) = (
        (cols as f32 * cell * px) as u32,
        (rows as f32 * cell * px) as u32,
    );
    let mut img = image::RgbImage::from_pixel(w, h, image::Rgb([255, 255, 255]));
    let mut zbuf = vec![f32::NEG_INFINITY; (w * h) as usize];
    for (n, kind) in FurnitureKind::ALL.iter().enumerate() {
        let f = kind.build(&mut rng);
        let ox = (n % cols) as f32 * cell + cell / 2.0;
        let oy = (n / cols) as f32 * cell + cell - 0.2;
        // Three-quarter view: rotate 30 degrees about Z, tilt 20 degrees, look from +Y.
        let q = Quat::from_rotation_x(0.35) * Quat::from_rotation_z(0.5);
        for mesh in f
            .meshes
            .iter()
            .chain(f.attachments.iter().flat_map(|a| &a.meshes))
        {
            let c = mesh.material.base_color;
            for t in 0..mesh.triangles.len() {
                let tri = mesh.triangle(t).map(|p| q * p);
                let nrm = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize_or_zero();
                if nrm.y < 0.0 {
                    // Back faces (seen from +Y) are hidden.
                    continue;
                }
                let shade = 0.35 + 0.65 * (nrm.dot(Vec3::new(0.3, 0.8, 0.5).normalize())).max(0.0);
                let to_px = |p: Vec3| Vec2::new((ox + p.x) * px, (oy - p.z) * px);
                let (pa, pb, pc) = (to_px(tri[0]), to_px(tri[1]), to_px(tri[2]));
                let bmin = pa.min(pb).min(pc).max(Vec2::ZERO);
                let bmax = pa
                    .max(pb)
                    .max(pc)
                    .min(Vec2::new(w as f32 - 1.0, h as f32 - 1.0));
                let area = (pb - pa).perp_dot(pc - pa);
                if area.abs() < 1e-9 {
                    continue;
                }
                for y in bmin.y as u32..=bmax.y as u32 {
                    for x in bmin.x as u32..=bmax.x as u32 {
                        let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                        let w0 = (pc - pb).perp_dot(p - pb) / area;
                        let w1 = (pa - pc).perp_dot(p - pc) / area;
                        let w2 = 1.0 - w0 - w1;
                        if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                            continue;
                        }
                        let depth = w0 * tri[0].y + w1 * tri[1].y + w2 * tri[2].y;
                        let k = (y * w + x) as usize;
                        if depth > zbuf[k] {
                            zbuf[k] = depth;
                            let col = [c.x, c.y, c.z]
                                .map(|v| (v * shade * 255.0).clamp(0.0, 255.0) as u8);
                            img.put_pixel(x, y, image::Rgb(col));
                        }
                    }
                }
            }
        }
    }
    img.save(Path::new(&out).join("furniture.png")).unwrap();
}

/// Where the flood fill says the robot's centre may be, rapier's exact collision test of the
/// Stretch-sized collider agrees: no contact (checked on a sample of the reached cells).
#[test]
fn reached_cells_are_collision_free_in_rapier() {
    use usanet::physics::{PhysicsScene, RobotConfig, RobotPose};
    for preset in Preset::ALL {
        let g = generate(&GeneratorConfig::new(preset, 1)).unwrap();
        let cells = check_reachability(&g);
        let physics = PhysicsScene::new(&g.to_scene(), RobotConfig::default()).unwrap();
        assert!(
            physics.floor_z().abs() < 1e-3,
            "floor at {}",
            physics.floor_z()
        );
        let mut checked = 0;
        for c in cells.iter().step_by(11) {
            for yaw in [0.0, 1.0] {
                let contacts = physics.contacts_at(RobotPose::new(c.x, c.y, yaw)).unwrap();
                assert!(
                    contacts.is_empty(),
                    "{}: robot at {c} touches {contacts:?}",
                    g.name
                );
                checked += 1;
            }
        }
        assert!(checked > 500, "{checked}");
        // And the check can fail: the centre of a wall piece collides.
        let wall = g.layout.wall_pieces(0.1)[0];
        assert!(
            physics
                .collides_at(RobotPose::new(wall.center().x, wall.center().y, 0.0))
                .unwrap()
        );
    }
}

/// Every generated mesh is closed and outward-facing (so the ground truth can sign distances),
/// in the world frame after placement.
#[test]
fn every_generated_mesh_is_closed_in_the_world_frame() {
    for preset in Preset::ALL {
        for seed in 0..4 {
            let g = generate(&GeneratorConfig::new(preset, seed)).unwrap();
            for o in g.to_scene().objects {
                for m in &o.meshes {
                    assert!(m.is_closed(), "{}: {} has an open mesh", g.name, o.name);
                    let volume: f32 = (0..m.triangles.len())
                        .map(|i| {
                            let [a, b, c] = m.triangle(i);
                            a.dot(b.cross(c)) / 6.0
                        })
                        .sum();
                    assert!(volume > 0.0, "{}: {} faces inwards", g.name, o.name);
                }
            }
        }
    }
}

/// The command line: `usanet scene generate` (or the temporary top-level `scene-generate`).
#[test]
fn cli_writes_a_dataset_and_refuses_to_overwrite_without_force() {
    use std::process::Command;
    let exe = env!("CARGO_BIN_EXE_usanet");
    let nested = Command::new(exe)
        .args(["scene", "generate", "--help"])
        .output()
        .unwrap()
        .status
        .success();
    let prefix: &[&str] = if nested {
        &["scene", "generate"]
    } else {
        &["scene-generate"]
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("office");
    let run = |extra: &[&str]| {
        Command::new(exe)
            .args(prefix)
            .args(["--preset", "office", "--seed", "3", "--out"])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    let first = run(&[]);
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let stdout = String::from_utf8_lossy(&first.stdout);
    assert!(
        stdout.contains("office_3") && stdout.contains("objects"),
        "{stdout}"
    );
    assert!(out.join("office_3.scene_dataset_config.json").is_file());
    assert!(out.join("scenes/office_3.scene_instance.json").is_file());
    let again = run(&[]);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("not empty"));
    assert!(run(&["--force"]).status.success());
    // The same seed through the library gives the same scene instance file.
    let g = generate(&GeneratorConfig::new(Preset::Office, 3)).unwrap();
    let lib_dir = dir.path().join("lib");
    let paths = write_dataset(&g, &lib_dir, false, &usanet::progress::Silent).unwrap();
    assert_eq!(
        std::fs::read(&paths.scene_instance).unwrap(),
        std::fs::read(out.join("scenes/office_3.scene_instance.json")).unwrap()
    );
}
