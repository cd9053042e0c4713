//! The evaluation harness: collision sweeps against known obstacles, a whole run on the exact
//! field of a box scene, and open-vocabulary queries (queries files, the shipped paraphrases, a
//! paraphrase reached by the oracle).

use std::path::Path;

use usanet::eval::{
    EvalError, HarnessConfig, HarnessInputs, QuerySpec, object_labels, parse_queries,
    path_collisions, read_queries, resolve_queries, run_harness, shipped_paraphrases,
};
use usanet::math::{Vec2, Vec3};
use usanet::physics::{PhysicsScene, RobotConfig};
use usanet::plan::{
    GradientPlannerConfig, GridPlannerConfig, GroundTruthField, PlanError, SceneField,
};
use usanet::scene::generate::FurnitureKind;
use usanet::sensor::free_space_grid;

use crate::sensor::trajectory::{two_rooms, two_rooms_boxes};

#[test]
fn collision_sweep_counts_known_obstacles() {
    // Floor, and two posts 0.2 m wide on the x axis at x in [2, 2.2] and [4, 4.2].
    let scene = crate::common::scene_of_boxes(&[
        (
            "floor",
            Vec3::new(-1.0, -2.0, -0.1),
            Vec3::new(7.0, 2.0, 0.0),
        ),
        ("post", Vec3::new(2.0, -0.1, 0.0), Vec3::new(2.2, 0.1, 1.0)),
        ("post", Vec3::new(4.0, -0.1, 0.0), Vec3::new(4.2, 0.1, 1.0)),
    ]);
    let physics = PhysicsScene::new(&scene, RobotConfig::cylinder(0.28)).unwrap();
    let straight = [Vec2::new(0.0, 0.0), Vec2::new(6.0, 0.0)];
    let c = path_collisions(&physics, &straight, 0.1).unwrap();
    assert_eq!(c.collisions, 2);
    // First contact when the robot's edge reaches the post: 2.0 - 0.28 = 1.72 m.
    let first = c.first_contact_m.unwrap();
    assert!((first - 1.72).abs() < 0.01, "first contact at {first}");
    // Where and what: the robot's centre 0.28 m before the first post.
    let [x, y] = c.first_contact_at.unwrap();
    assert!((x - 1.72).abs() < 0.01 && y.abs() < 1e-4, "at ({x}, {y})");
    let first_post = scene.objects.iter().find(|o| o.label == "post").unwrap();
    assert_eq!(c.first_contact_instance, Some(first_post.instance_id));
    assert!((c.length_m - 6.0).abs() < 1e-4);
    // 0.4 m beside the posts' side (radius 0.28 + 0.1 half width < 0.4): free.
    let beside = [Vec2::new(0.0, 0.4), Vec2::new(6.0, 0.4)];
    assert_eq!(
        path_collisions(&physics, &beside, 0.1).unwrap().collisions,
        0
    );
    // 0.35 m beside: the 0.28 m robot overlaps the post by 0.03 m: one collision per post.
    let grazing = [Vec2::new(0.0, 0.35), Vec2::new(3.0, 0.35)];
    assert_eq!(
        path_collisions(&physics, &grazing, 0.1).unwrap().collisions,
        1
    );
    assert!(path_collisions(&physics, &straight, 0.0).is_err());
}

#[test]
fn harness_on_the_exact_field_of_two_rooms() {
    let scene = two_rooms();
    let field = GroundTruthField::new(&scene).unwrap();
    let physics = PhysicsScene::new(&scene, RobotConfig::default()).unwrap();
    // The baseline gets the exact free space (a perfect point cloud) at 10 cm.
    let baseline = free_space_grid(&physics, 0.1, 0.05).unwrap();
    let config = HarnessConfig {
        pairs: 6,
        starts_per_query: 2,
        seed: 3,
        gradient: GradientPlannerConfig {
            max_steps: 200,
            ..GradientPlannerConfig::default()
        },
        ..HarnessConfig::default()
    };
    let inputs = HarnessInputs {
        scene_name: "two_rooms".into(),
        scene: &scene,
        map: &field,
        baseline_grid: &baseline,
    };
    let report = run_harness(&inputs, &config, &usanet::progress::Silent).unwrap();
    let names: Vec<&str> = report.planners.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "baseline 10 cm",
            "grid 10 cm",
            "grid 20 cm",
            "grid 30 cm",
            "grid 40 cm",
            "gradient"
        ]
    );
    assert_eq!(report.pairs.len(), 6);
    // One query per object label: "the table".
    assert_eq!(report.queries.len(), 2);
    assert!(report.queries.iter().all(|q| q.query == "the table"));
    for pair in &report.pairs {
        let (s, g) = (Vec2::from(pair.start), Vec2::from(pair.goal));
        assert!((g - s).length() > 0.1 * (8.2f32.hypot(4.2)));
        // Nothing beats the straight line to where the path ends (a goal may snap to a free
        // cell), and the end is within the snapping distance of the goal.
        for p in pair.plans.iter().filter(|p| p.length_m.is_some()) {
            let end = *p.waypoints.last().unwrap();
            assert!(p.length_m.unwrap() >= (end - s).length() - 1e-4);
            assert!((end - g).length() <= config.snap_m + 1e-4);
        }
    }
    for r in &report.planners {
        if let Some(l) = r.length_ratio {
            assert!(l >= 1.0, "{}: {l}", r.name);
        }
    }
    let grid10 = report.row("grid 10 cm").unwrap();
    let gradient = report.row("gradient").unwrap();
    for r in [grid10, gradient] {
        assert_eq!(r.collision_rate, 0.0, "{} collides", r.name);
        assert_eq!(r.failed_plans, 0, "{}", r.name);
        assert_eq!(r.success, Some(1.0), "{}", r.name);
        assert!(r.spl.unwrap() > 0.5, "{}: spl {:?}", r.name, r.spl);
    }
    assert!(gradient.length_ratio.unwrap() <= grid10.length_ratio.unwrap() + 1e-6);
    assert_eq!(report.row("baseline 10 cm").unwrap().success, None);
    // Files.
    let dir = tempfile::tempdir().unwrap();
    let files = report.write_to(dir.path()).unwrap();
    for name in ["report.md", "report.json", "pairs.png", "query_0.png"] {
        assert!(
            files.iter().any(|f| f.ends_with(name)),
            "{name} in {files:?}"
        );
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("report.json")).unwrap())
            .unwrap();
    for key in [
        "length_ratio",
        "semantic_ratio",
        "failed_plans",
        "collision_rate",
        "collisions_per_m",
        "success",
        "spl",
        "plan_time_s",
    ] {
        assert!(json["planners"][0].get(key).is_some(), "{key}");
    }
    let md = report.markdown();
    assert!(
        md.contains("Table I") && md.contains("| gradient |"),
        "{md}"
    );
}

/// [`two_rooms`] with a bed in the left room (x in [0.5, 2.0], y in [0.5, 2.5]).
fn two_rooms_with_a_bed() -> usanet::scene::Scene {
    let mut boxes = two_rooms_boxes();
    boxes.push(("bed", Vec3::new(0.5, 0.5, 0.0), Vec3::new(2.0, 2.5, 0.5)));
    crate::common::scene_of_boxes(&boxes)
}

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

#[test]
fn queries_files_mix_json_lines_and_plain_lines() {
    let text = "# open vocabulary\n\
                \n\
                go to the table\n\
                {\"text\": \"a place to take a nap\", \"labels\": [\"bed\"]}\n\
                   {\"text\": \"the bed\"}  \n";
    let path = Path::new("q.jsonl");
    let lines = parse_queries(text, path).unwrap();
    let got: Vec<(usize, QuerySpec)> = lines.into_iter().map(|l| (l.line, l.spec)).collect();
    assert_eq!(
        got,
        [
            (3, QuerySpec::new("go to the table")),
            (4, QuerySpec::with_labels("a place to take a nap", ["bed"])),
            (5, QuerySpec::new("the bed")),
        ]
    );
    // Read from a file and checked against the scene's labels.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("queries.jsonl");
    std::fs::write(&file, text).unwrap();
    let scene_labels = object_labels(&two_rooms_with_a_bed());
    assert_eq!(scene_labels, strings(&["bed", "table"]));
    let specs = read_queries(&file, &scene_labels).unwrap();
    assert_eq!(specs.len(), 3);
    assert_eq!(specs[1].labels, Some(strings(&["bed"])));
}

#[test]
fn a_malformed_queries_line_is_an_error_naming_the_file_and_the_line() {
    let path = Path::new("/data/queries.jsonl");
    for (text, line, expected) in [
        (
            "the table\n{\"text\": \"a nap\", \"labels\": [\"bed\"]\n",
            2,
            "expected a JSON object",
        ),
        (
            "# c\n\n{\"labels\": [\"bed\"]}\n",
            3,
            "missing field `text`",
        ),
        (
            "{\"text\": \"a nap\", \"labels\": \"bed\"}\n",
            1,
            "expected a JSON object",
        ),
        (
            "{\"text\": \"a nap\", \"label\": [\"bed\"]}\n",
            1,
            "unknown field `label`",
        ),
        (
            "{\"text\": \"a nap\", \"labels\": []}\n",
            1,
            "at least one label",
        ),
        (
            "{\"text\": \"  \", \"labels\": [\"bed\"]}\n",
            1,
            "non-empty query text",
        ),
    ] {
        let e = parse_queries(text, path).unwrap_err();
        assert!(
            matches!(&e, EvalError::Queries { line: l, .. } if *l == line),
            "{text:?}: {e:?}"
        );
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("/data/queries.jsonl line {line}")) && msg.contains(expected),
            "{text:?}: {msg}"
        );
    }
}

#[test]
fn a_query_label_missing_from_the_scene_is_an_error_listing_the_scene_labels() {
    let dir = tempfile::tempdir().unwrap();
    let scene_labels = object_labels(&two_rooms_with_a_bed());
    let file = dir.path().join("queries.jsonl");
    std::fs::write(
        &file,
        "the table\n{\"text\": \"the couch\", \"labels\": [\"sofa\"]}\n",
    )
    .unwrap();
    let msg = read_queries(&file, &scene_labels).unwrap_err().to_string();
    assert!(
        msg.contains(&format!("{} line 2", file.display()))
            && msg.contains("label `sofa` is not in the scene")
            && msg.contains("labels: bed, table"),
        "{msg}"
    );
    // Plain lines are read as they are and labelled by the goal resolver over the scene:
    // by name ("go to the table"), or an error naming the nearest labels.
    let file = dir.path().join("plain.jsonl");
    std::fs::write(&file, "go to the table\nxyzzy plugh\n").unwrap();
    let plain = read_queries(&file, &scene_labels).unwrap();
    assert!(plain.iter().all(|q| q.labels.is_none()));
    let encoder = usanet::embed::HashedConfig::default().init().unwrap();
    let resolver = usanet::language::GoalResolver::new(
        &usanet::language::scene_candidates(&two_rooms_with_a_bed()),
        &encoder,
        usanet::language::ResolverConfig::default(),
    )
    .unwrap();
    let labelled = usanet::eval::label_plain_queries(&plain[..1], &resolver, &encoder).unwrap();
    assert_eq!(labelled[0].labels, Some(strings(&["table"])));
    let msg = usanet::eval::label_plain_queries(&plain, &resolver, &encoder)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("xyzzy plugh") && msg.contains("nearest candidates"),
        "{msg}"
    );
    // The harness checks a config's queries too.
    let config = HarnessConfig {
        queries: vec![QuerySpec::with_labels("the couch", ["sofa"])],
        ..HarnessConfig::default()
    };
    let msg = resolve_queries(&two_rooms_with_a_bed(), "two_rooms", &config)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("`sofa`") && msg.contains("bed, table"),
        "{msg}"
    );
}

#[test]
fn shipped_paraphrases_name_no_label_and_cover_every_furniture_label() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/queries/paraphrases.jsonl"
    ))
    .unwrap();
    let lines = parse_queries(&text, Path::new("paraphrases.jsonl")).unwrap();
    let furniture: Vec<&str> = FurnitureKind::ALL.iter().map(|k| k.label()).collect();
    for l in &lines {
        let labels = l
            .spec
            .labels
            .as_ref()
            .expect("every paraphrase gives its labels");
        for label in labels {
            assert!(
                furniture.contains(&label.as_str()),
                "line {}: `{label}`",
                l.line
            );
        }
        let lower = l.spec.text.to_lowercase();
        for f in &furniture {
            assert!(
                !lower.contains(f),
                "line {}: `{}` names `{f}`",
                l.line,
                l.spec.text
            );
        }
    }
    for f in &furniture {
        let n = lines
            .iter()
            .filter(|l| {
                l.spec
                    .labels
                    .as_ref()
                    .is_some_and(|v| v.iter().any(|x| x == f))
            })
            .count();
        assert!(n >= 2, "`{f}`: {n} paraphrases");
    }
    // For a scene: the paraphrases of its labels, multi-label ones cut to the scene's labels.
    let scene_labels = strings(&["bed", "chair", "table"]);
    let fit = shipped_paraphrases(&scene_labels).unwrap();
    assert!(
        fit.iter()
            .any(|q| q == &QuerySpec::with_labels("a place to take a nap", ["bed"]))
    );
    assert!(
        fit.iter()
            .any(|q| q == &QuerySpec::with_labels("somewhere to sit down", ["chair"]))
    );
    assert!(fit.iter().all(|q| {
        q.labels
            .as_ref()
            .is_some_and(|l| l.iter().all(|x| scene_labels.contains(x)))
    }));
    assert_eq!(
        fit.len(),
        lines
            .iter()
            .filter(|l| {
                l.spec
                    .labels
                    .as_ref()
                    .is_some_and(|v| v.iter().any(|x| x == "bed" || x == "chair"))
            })
            .count()
    );
    // `paraphrases: true` adds them to the default "the <label>" queries.
    let config = HarnessConfig {
        paraphrases: true,
        ..HarnessConfig::default()
    };
    let q = resolve_queries(&two_rooms_with_a_bed(), "two_rooms", &config).unwrap();
    assert_eq!(q[0].text, "the bed");
    assert_eq!(q[1].text, "the table");
    assert!(q[..2].iter().all(|q| !q.paraphrase));
    assert!(q.len() >= 4, "{q:?}");
    assert!(q[2..].iter().all(|q| q.paraphrase && q.labels == ["bed"]));
}

#[test]
fn the_oracle_reaches_a_paraphrase_told_its_labels_and_the_report_splits_success() {
    let scene = two_rooms_with_a_bed();
    let physics = PhysicsScene::new(&scene, RobotConfig::default()).unwrap();
    let baseline = free_space_grid(&physics, 0.1, 0.05).unwrap();
    let config = HarnessConfig {
        pairs: 0,
        starts_per_query: 2,
        seed: 5,
        queries: vec![
            QuerySpec::new("the table"),
            QuerySpec::with_labels("a place to take a nap", ["bed"]),
        ],
        grid_cells_m: vec![0.1],
        grid: GridPlannerConfig::default(),
        with_gradient: false,
        ..HarnessConfig::default()
    };
    // Without its labels the oracle cannot score a paraphrase.
    let plain = GroundTruthField::new(&scene).unwrap();
    let nap = [Vec3::new(1.0, 1.0, 0.6)];
    assert!(matches!(
        plain.similarity(&nap, "a place to take a nap"),
        Err(PlanError::UnknownQuery { .. })
    ));
    let queries = resolve_queries(&scene, "two_rooms", &config).unwrap();
    assert_eq!(
        queries.iter().map(|q| q.paraphrase).collect::<Vec<_>>(),
        [false, true]
    );
    let mut field = GroundTruthField::new(&scene).unwrap();
    for q in &queries {
        field = field.with_query_labels(&q.text, &q.labels);
    }
    // Told, it scores the bed (1 on it) and not the table; other queries still fail.
    let on_bed = field.similarity(&nap, "A place to take a nap ").unwrap()[0];
    assert!(on_bed > 0.9, "{on_bed}");
    let far = field
        .similarity(&[Vec3::new(6.0, 2.0, 0.75)], "a place to take a nap")
        .unwrap()[0];
    assert!(far < 0.05, "{far}");
    assert!(matches!(
        field.similarity(&nap, "somewhere to cook"),
        Err(PlanError::UnknownQuery { .. })
    ));
    let inputs = HarnessInputs {
        scene_name: "two_rooms_with_a_bed".into(),
        scene: &scene,
        map: &field,
        baseline_grid: &baseline,
    };
    let report = run_harness(&inputs, &config, &usanet::progress::Silent).unwrap();
    assert_eq!(report.queries.len(), 4);
    for q in &report.queries {
        let expected = if q.paraphrase { ["bed"] } else { ["table"] };
        assert_eq!(q.labels, expected, "{}", q.query);
        assert_eq!(q.paraphrase, q.query == "a place to take a nap");
    }
    let grid = report.row("grid 10 cm").unwrap();
    assert_eq!(grid.success, Some(1.0));
    assert_eq!(grid.label_success, Some(1.0));
    assert_eq!(grid.paraphrase_success, Some(1.0), "{:?}", report.queries);
    assert!(grid.paraphrase_spl.unwrap() > 0.3, "{grid:?}");
    // The paraphrase's paths end by the bed.
    for q in report.queries.iter().filter(|q| q.paraphrase) {
        let end = *q.plans[1].waypoints.last().unwrap();
        assert!(end.x < 3.2 && end.y < 3.7, "{end:?}");
    }
    let baseline_row = report.row("baseline 10 cm").unwrap();
    assert_eq!(
        (baseline_row.label_success, baseline_row.paraphrase_success),
        (None, None)
    );
    let md = report.markdown();
    assert!(
        md.contains("label success | label SPL | paraphrase success | paraphrase SPL")
            && md.contains("2 label-query episodes")
            && md.contains("2 paraphrase episodes")
            && md.contains("| grid 10 cm | 1.000 |"),
        "{md}"
    );
    let json = serde_json::to_value(&report).unwrap();
    for key in [
        "label_success",
        "label_spl",
        "paraphrase_success",
        "paraphrase_spl",
    ] {
        assert!(json["planners"][1].get(key).is_some(), "{key}");
    }
    assert_eq!(json["queries"][2]["paraphrase"], true);
    assert_eq!(
        json["config"]["queries"][1],
        serde_json::json!({"text": "a place to take a nap", "labels": ["bed"]})
    );
}

#[test]
fn instance_and_room_goals_are_drawn_from_the_truth_and_the_oracle_reaches_them() {
    use usanet::eval::{QueryGoal, target_instances};
    let scene = crate::plan::structured::bedroom_and_kitchen();
    let lamps: Vec<u32> = scene
        .objects
        .iter()
        .filter(|o| o.label == "lamp")
        .map(|o| o.instance_id)
        .collect();
    let config = HarnessConfig {
        pairs: 0,
        starts_per_query: 2,
        seed: 9,
        queries: vec![QuerySpec::new("the table")],
        instance_and_room_goals: true,
        grid_cells_m: vec![0.1],
        with_gradient: false,
        ..HarnessConfig::default()
    };
    let queries = resolve_queries(&scene, "bedroom_and_kitchen", &config).unwrap();
    let texts: Vec<&str> = queries.iter().map(|q| q.text.as_str()).collect();
    // The bedroom lamp is 1.7 m from the bed, the kitchen one 6.0 m: one near-goal, the lamp
    // by the bed (the counter is 2.2 m from its lamp, beyond NEAR_MAX_M; the table 1.95 m,
    // with a narrower margin than the bed's). Each lamp is the one in its room; two rooms.
    let near: Vec<_> = queries.iter().filter(|q| !q.near.is_empty()).collect();
    assert_eq!(near.len(), 1, "{texts:?}");
    assert_eq!(
        (near[0].labels.as_slice(), near[0].near.as_slice()),
        (&["lamp".to_string()][..], &["bed".to_string()][..])
    );
    assert_eq!(target_instances(&scene, near[0]), [lamps[0]]);
    let in_room: Vec<_> = queries
        .iter()
        .filter(|q| q.goal() == QueryGoal::Instance && q.room.is_some())
        .collect();
    assert!(!in_room.is_empty(), "{texts:?}");
    for q in &in_room {
        let expected = if q.room.as_deref() == Some("bedroom") {
            lamps[0]
        } else {
            lamps[1]
        };
        assert_eq!(target_instances(&scene, q), [expected], "{}", q.text);
    }
    let mut rooms: Vec<&str> = queries
        .iter()
        .filter(|q| q.goal() == QueryGoal::Room)
        .filter_map(|q| q.room.as_deref())
        .collect();
    rooms.sort_unstable();
    assert_eq!(rooms, ["bedroom", "kitchen"], "{texts:?}");
    // The same seed draws the same goals; the texts name what they ask for.
    let again = resolve_queries(&scene, "bedroom_and_kitchen", &config).unwrap();
    assert_eq!(again, queries);
    assert!(
        near[0].text.contains("lamp") && near[0].text.contains("bed"),
        "{}",
        near[0].text
    );

    // The oracle, told each goal's objects, reaches every one; the report counts them apart.
    let field = usanet::eval::oracle_field(&scene, &queries).unwrap();
    let physics = PhysicsScene::new(&scene, RobotConfig::default()).unwrap();
    let baseline = free_space_grid(&physics, 0.1, 0.05).unwrap();
    let inputs = HarnessInputs {
        scene_name: "bedroom_and_kitchen".into(),
        scene: &scene,
        map: &field,
        baseline_grid: &baseline,
    };
    let report = run_harness(&inputs, &config, &usanet::progress::Silent).unwrap();
    let grid = report.row("grid 10 cm").unwrap();
    assert_eq!(grid.instance_success, Some(1.0), "{:?}", report.queries);
    assert_eq!(grid.room_success, Some(1.0), "{:?}", report.queries);
    assert_eq!(grid.label_success, Some(1.0));
    assert_eq!(grid.collision_rate, 0.0);
    let md = report.markdown();
    assert!(
        md.contains("## Instance and room goals") && md.contains("instance success"),
        "{md}"
    );

    // Success is that object's: a path ending by the other lamp fails the near-goal. The
    // oracle told the wrong lamp ends there, and the report scores it a failure.
    let mut wrong = GroundTruthField::new(&scene).unwrap();
    for q in &queries {
        wrong = match q.goal() {
            QueryGoal::Instance if q.room.is_none() => {
                wrong.with_query_instances(&q.text, [lamps[1]])
            }
            QueryGoal::Category => wrong.with_query_labels(&q.text, &q.labels),
            _ => wrong.with_query_instances(&q.text, target_instances(&scene, q)),
        };
    }
    let inputs = HarnessInputs {
        map: &wrong,
        ..inputs
    };
    let report = run_harness(&inputs, &config, &usanet::progress::Silent).unwrap();
    let near_records: Vec<_> = report
        .queries
        .iter()
        .filter(|q| q.goal == QueryGoal::Instance && q.room.is_none())
        .collect();
    assert_eq!(near_records.len(), 2);
    assert!(
        near_records.iter().all(|q| q.successes[1] == Some(false)),
        "{near_records:?}"
    );
}

#[test]
fn bad_instance_and_room_goals_name_the_query_and_what_was_expected() {
    let scene = crate::plan::structured::bedroom_and_kitchen();
    let run = |q: QuerySpec| {
        let config = HarnessConfig {
            queries: vec![q],
            ..HarnessConfig::default()
        };
        resolve_queries(&scene, "s", &config)
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    let e = run(QuerySpec::room("go to the garage", "garage"));
    assert!(
        e.contains("`garage`") && e.contains("bedroom, kitchen"),
        "{e}"
    );
    let e = run(QuerySpec::instance(
        "the lamp by the piano",
        ["lamp"],
        ["piano"],
    ));
    assert!(e.contains("`near`") && e.contains("piano"), "{e}");
    let e =
        serde_json::from_str::<HarnessConfig>(r#"{"queries": [{"text": "x", "near": ["bed"]}]}"#)
            .unwrap()
            .validate()
            .unwrap_err()
            .to_string();
    assert!(e.contains("`near` needs the target's `labels`"), "{e}");
    // Without rooms, no room goals are drawn.
    let plain = crate::sensor::trajectory::two_rooms();
    let drawn = usanet::eval::instance_and_room_queries(&plain, 0, Default::default());
    assert!(drawn.iter().all(|q| q.room.is_none()), "{drawn:?}");
}

#[test]
fn goals_drawn_in_generated_houses_single_out_their_object_and_name_real_rooms() {
    use usanet::eval::{NEAR_MARGIN_M, NEAR_MAX_M, QueryGoal, target_instances};
    use usanet::scene::generate::{GeneratorConfig, Preset, generate};
    let (mut near, mut rooms) = (0, 0);
    for (preset, seed) in [
        (Preset::Apartment, 41),
        (Preset::House, 42),
        (Preset::Office, 43),
    ] {
        let scene = generate(&GeneratorConfig::new(preset, seed))
            .unwrap()
            .to_scene();
        let config = HarnessConfig {
            instance_and_room_goals: true,
            seed,
            ..HarnessConfig::default()
        };
        let queries = resolve_queries(&scene, "generated", &config).unwrap();
        let centre = |id: u32| {
            let o = scene.objects.iter().find(|o| o.instance_id == id).unwrap();
            let (lo, hi) = o.bounds().unwrap();
            (0.5 * (lo + hi)).truncate()
        };
        for q in queries.iter().filter(|q| !q.near.is_empty()) {
            near += 1;
            // Recomputed here from the objects: the target is within NEAR_MAX_M of an anchor
            // and every other object of its label is NEAR_MARGIN_M farther.
            let ids = target_instances(&scene, q);
            assert_eq!(ids.len(), 1, "{}", q.text);
            let to_anchor = |id: u32| {
                scene
                    .objects
                    .iter()
                    .filter(|o| q.near.contains(&o.label))
                    .map(|o| {
                        let (lo, hi) = o.bounds().unwrap();
                        (0.5 * (lo + hi)).truncate().distance(centre(id))
                    })
                    .fold(f32::INFINITY, f32::min)
            };
            let d = to_anchor(ids[0]);
            assert!(d <= NEAR_MAX_M, "{}: {d} m", q.text);
            for o in scene
                .objects
                .iter()
                .filter(|o| q.labels.contains(&o.label) && o.instance_id != ids[0])
            {
                assert!(
                    to_anchor(o.instance_id) >= d + NEAR_MARGIN_M - 1e-4,
                    "{}",
                    q.text
                );
            }
            assert!(
                q.text.contains(&q.labels[0]) && q.text.contains(&q.near[0]),
                "{}",
                q.text
            );
        }
        for q in queries.iter().filter(|q| q.goal() == QueryGoal::Room) {
            rooms += 1;
            let kind = q.room.as_deref().unwrap();
            assert!(scene.rooms.iter().any(|r| r.kind() == kind), "{}", q.text);
            assert!(
                q.text.ends_with(kind) || q.text.ends_with("please"),
                "{}",
                q.text
            );
        }
    }
    assert!(near >= 3 && rooms >= 9, "near {near}, rooms {rooms}");
}
