//! The `usanet` binary: `scene info` JSON, error exits, and `eval` with open-vocabulary queries.

use std::process::Command;

fn usanet() -> Command {
    Command::new(env!("CARGO_BIN_EXE_usanet"))
}

#[test]
fn scene_info_json_has_the_documented_keys() {
    let dataset = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/apartment/apartment_1.scene_dataset_config.json"
    );
    let out = usanet()
        .args(["scene", "info", dataset, "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in ["objects", "triangles", "bbox_min", "bbox_max", "floor_z"] {
        assert!(v.get(key).is_some(), "missing `{key}`");
    }
    let objects = v["objects"].as_array().unwrap();
    assert!(objects.len() > 20);
    for o in objects {
        for key in [
            "name",
            "label",
            "description",
            "triangles",
            "bbox_min",
            "bbox_max",
        ] {
            assert!(o.get(key).is_some(), "object missing `{key}`: {o}");
        }
    }
    let total: u64 = objects
        .iter()
        .map(|o| o["triangles"].as_u64().unwrap())
        .sum();
    assert_eq!(total, v["triangles"].as_u64().unwrap());
    assert_eq!(v["floor_z"].as_f64(), Some(0.0));
    assert!(objects.iter().any(|o| o["label"] == "refrigerator"));
}

#[test]
fn scene_info_errors_exit_nonzero_with_the_file_named() {
    let out = usanet()
        .args(["scene", "info", "/nonexistent/room.glb"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nonexistent/room.glb"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn train_reads_a_captured_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let scene = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/kitchen/kitchen_2.scene_dataset_config.json"
    );
    let ds = dir.path().join("ds");
    let out = usanet()
        .args([
            "capture", scene, "--frames", "4", "--width", "48", "--height", "36",
        ])
        .arg("--out")
        .arg(&ds)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let config = dir.path().join("map.json");
    std::fs::write(
        &config,
        r#"{"hidden_width": 32, "samples_per_batch": 256, "contrastive_samples": 64,
            "frames_per_batch": 2, "points_per_frame": 256}"#,
    )
    .unwrap();
    let map = dir.path().join("map");
    let out = usanet()
        .arg("train")
        .arg(&ds)
        .arg("--out")
        .arg(&map)
        .arg("--config")
        .arg(&config)
        .args(["--steps", "2", "--encoder", "hashed"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        // 4 downward frames and the look-up frames of poses 0 and 3.
        stderr.contains("read 6 frames from the dataset"),
        "{stderr}"
    );
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(map.join(usanet::map::CHECKPOINT_META)).unwrap())
            .unwrap();
    assert_eq!(meta["step"], 2, "{meta}");
    // The checkpoint refers to the dataset it was trained from.
    assert_eq!(meta["source"], ds.display().to_string(), "{meta}");

    // `map observe` rebuilds the observed space from the same frames: the same bytes (the
    // counts are integer sums), also when the file was gone.
    let observed = map.join(usanet::map::OBSERVED_FILE);
    let trained = std::fs::read(&observed).unwrap();
    std::fs::remove_file(&observed).unwrap();
    let out = usanet()
        .args(["map", "observe"])
        .arg(&map)
        .arg(&ds)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(std::fs::read(&observed).unwrap(), trained);
    // A folder that is no map: an error naming the file it looked for.
    let out = usanet()
        .args(["map", "observe"])
        .arg(&ds)
        .arg(&ds)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("map.json"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// `usanet train SCENE` scans through the artefact store and stores its finished map there,
/// under the key the env's map expert computes for the same recipe: the env plans on it
/// without training.
#[test]
fn train_on_a_scene_stores_the_map_the_env_then_reuses() {
    use usanet::env::{EnvSpec, ExpertSource, ExpertSpec, SceneContext};
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store");
    let config = dir.path().join("map.json");
    let map_config = r#"{"hidden_width": 32, "samples_per_batch": 256, "contrastive_samples": 64,
        "frames_per_batch": 2, "points_per_frame": 256, "steps": 2}"#;
    std::fs::write(&config, map_config).unwrap();
    let train = |out: &str| {
        let o = usanet()
            .arg("train")
            .arg(KITCHEN)
            .arg("--out")
            .arg(dir.path().join(out))
            .arg("--config")
            .arg(&config)
            .arg("--cache")
            .arg(&store)
            .args([
                "--encoder",
                "hashed",
                "--frames",
                "4",
                "--resolution",
                "32x24",
            ])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(o.status.success(), "{stderr}");
        let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        (json, stderr)
    };
    let (first, stderr) = train("map");
    assert!(stderr.contains("captured 6 frames"), "{stderr}");
    let stored = std::path::PathBuf::from(first["stored"].as_str().expect("stored"));
    assert!(stored.starts_with(store.join("maps")), "{first}");
    assert!(stored.join(usanet::map::CHECKPOINT_META).is_file());
    let (_, stderr) = train("map2");
    assert!(
        stderr.contains("read the stored scan of 6 frames"),
        "{stderr}"
    );

    let mut spec = EnvSpec::find("LangNav-v0", &EnvSpec::shipped_dir()).unwrap();
    spec.encoder = usanet::embed::EncoderConfig::Hashed(Default::default());
    spec.expert = ExpertSpec {
        source: ExpertSource::Map,
        capture: usanet::sensor::CaptureConfig {
            frames: 4,
            width: 32,
            height: 24,
            ..Default::default()
        },
        map: serde_json::from_str(map_config).unwrap(),
        cache_dir: Some(store.clone()),
        map_dir: None,
    };
    let scene = usanet::scene::load_scene(std::path::Path::new(KITCHEN), None).unwrap();
    let ctx = SceneContext::from_scene(scene, &spec).unwrap();
    let _ = ctx.expert_planner(); // a 2-step map may leave no path; the map is what counts
    let entry = ctx.map_cache().expect("the env built its map");
    assert!(entry.reused, "the env trained again: {entry:?}");
    assert_eq!(entry.dir, stored);
}

/// Files below `dir` (recursively).
fn files_below(dir: &std::path::Path) -> usize {
    std::fs::read_dir(dir).map_or(0, |entries| {
        entries
            .flatten()
            .map(|e| {
                let p = e.path();
                if p.is_dir() { files_below(&p) } else { 1 }
            })
            .sum()
    })
}

/// `kill -9` of a run that is writing a scan into the store leaves no entry a later run would
/// take for complete (only a hidden staging folder), and the next run makes a whole one.
#[test]
fn the_store_is_atomic_under_kill_9() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store");
    let config = dir.path().join("map.json");
    std::fs::write(&config, r#"{"hidden_width": 32, "steps": 1}"#).unwrap();
    let run = |out: &str| {
        let mut c = usanet();
        c.arg("train")
            .arg(KITCHEN)
            .arg("--out")
            .arg(dir.path().join(out))
            .arg("--config")
            .arg(&config)
            .arg("--cache")
            .arg(&store)
            .args([
                "--encoder",
                "hashed",
                "--frames",
                "90",
                "--resolution",
                "160x120",
            ]);
        c
    };
    let captures = store.join("captures");
    let mut child = run("killed")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Kill once the staged dataset holds some files: mid-write.
    let start = std::time::Instant::now();
    loop {
        let staged: usize = std::fs::read_dir(&captures)
            .map(|d| d.flatten().map(|e| files_below(&e.path())).sum())
            .unwrap_or(0);
        if staged >= 3 {
            break;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it could be killed mid-write"
        );
        assert!(start.elapsed().as_secs() < 120, "no staged files appeared");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let names: Vec<String> = std::fs::read_dir(&captures)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(!names.is_empty());
    assert!(
        names
            .iter()
            .all(|n| n.starts_with('.') && n.contains(".stage-")),
        "only hidden staging is left after the kill: {names:?}"
    );
    // The next run does not take the leftovers for a scan: it captures a whole one.
    let o = run("whole").output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(stderr.contains("captured"), "{stderr}");
    let entries: Vec<_> = std::fs::read_dir(&captures)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| !p.file_name().unwrap().to_string_lossy().starts_with('.'))
        .collect();
    assert_eq!(entries.len(), 1, "{entries:?}");
    let reader = usanet::sensor::DatasetReader::open(&entries[0]).unwrap();
    assert_eq!(
        reader.len(),
        120,
        "90 downward frames and 30 look-up frames"
    );
    for i in [0, reader.len() - 1] {
        reader.frame(i).unwrap();
    }
}

const KITCHEN: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/kitchen/kitchen_2.scene_dataset_config.json"
);

#[test]
fn eval_queries_errors_name_the_file_the_line_and_the_scene_labels() {
    let dir = tempfile::tempdir().unwrap();
    for (text, expected) in [
        (
            "# mine\nthe refrigerator\n{\"text\": \"a nap\", \"labels\": [\"bed\"\n",
            "line 3: expected a JSON object",
        ),
        (
            "{\"text\": \"a place to take a nap\", \"labels\": [\"bed\"]}\n",
            "line 1: query `a place to take a nap`: label `bed` is not in the scene",
        ),
    ] {
        let queries = dir.path().join("queries.jsonl");
        std::fs::write(&queries, text).unwrap();
        let out = usanet()
            .args(["eval", "--scene", KITCHEN, "--oracle", "--queries"])
            .arg(&queries)
            .arg("--out")
            .arg(dir.path().join("out"))
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&queries.display().to_string()) && err.contains(expected),
            "{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        if text.contains("bed\"]}") {
            assert!(
                err.contains("refrigerator") && err.contains("stove"),
                "{err}"
            );
        }
    }
}

#[test]
fn eval_oracle_with_paraphrases_reports_label_queries_and_paraphrases() {
    let help = usanet().args(["eval", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&help.stdout);
    assert!(
        help.contains("--paraphrases") && help.contains("\"labels\""),
        "{help}"
    );
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("harness.json");
    std::fs::write(
        &config,
        r#"{"pairs": 1, "starts_per_query": 1, "grid_cells_m": [0.2], "with_gradient": false,
            "plotted_pairs": 1, "plotted_queries": 1}"#,
    )
    .unwrap();
    let queries = dir.path().join("queries.jsonl");
    std::fs::write(
        &queries,
        "the refrigerator\n{\"text\": \"where the dishes get washed\", \"labels\": [\"sink\"]}\n",
    )
    .unwrap();
    let out_dir = dir.path().join("out");
    let out = usanet()
        .args([
            "eval",
            "--scene",
            KITCHEN,
            "--oracle",
            "--paraphrases",
            "--config",
        ])
        .arg(&config)
        .arg("--queries")
        .arg(&queries)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("report.json")).unwrap()).unwrap();
    let records = report["queries"].as_array().unwrap();
    // The file's two queries, then the shipped paraphrases of the kitchen's labels.
    assert_eq!(records[0]["query"], "the refrigerator");
    assert_eq!(records[0]["paraphrase"], false);
    assert_eq!(records[1]["query"], "where the dishes get washed");
    assert_eq!(records[1]["paraphrase"], true);
    assert!(
        records
            .iter()
            .any(|q| q["query"] == "where the groceries stay cold"
                && q["labels"] == serde_json::json!(["refrigerator"]))
    );
    assert!(records.len() > 20, "{}", records.len());
    // The oracle scores every paraphrase (no unknown query).
    let grid = &report["planners"][1];
    assert_eq!(grid["name"], "grid 20 cm");
    assert_eq!(grid["failed_queries"], 0, "{grid}");
    assert!(grid["paraphrase_success"].is_number(), "{grid}");
    assert!(grid["label_success"].is_number(), "{grid}");
    let md = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    assert!(md.contains("paraphrase success"), "{md}");
}

#[test]
fn plan_works_from_a_map_folder_alone() {
    use usanet::map::{MapConfig, Trainer};
    use usanet::math::Vec3;
    // A map trained from frames whose source is no loadable scene: `plan` must take the
    // bounds and the floor from the map folder.
    let scene = crate::common::scene_of_boxes(&[
        (
            "floor",
            Vec3::new(-0.1, -0.1, -0.1),
            Vec3::new(5.1, 3.1, 0.0),
        ),
        ("wall", Vec3::new(-0.1, -0.1, 0.0), Vec3::new(5.1, 0.0, 2.0)),
        ("wall", Vec3::new(-0.1, 3.0, 0.0), Vec3::new(5.1, 3.1, 2.0)),
        ("wall", Vec3::new(-0.1, 0.0, 0.0), Vec3::new(0.0, 3.0, 2.0)),
        ("wall", Vec3::new(5.0, 0.0, 0.0), Vec3::new(5.1, 3.0, 2.0)),
        ("box", Vec3::new(2.2, 1.0, 0.0), Vec3::new(2.8, 2.0, 0.7)),
    ]);
    let data = crate::common::ring_frames(
        &scene,
        &[
            (1.0, 0.7),
            (1.0, 2.3),
            (2.5, 0.5),
            (2.5, 2.5),
            (4.0, 0.7),
            (4.0, 2.3),
        ],
    );
    let encoder = usanet::embed::HashedConfig::default().init().unwrap();
    let config = MapConfig {
        hidden_width: 32,
        layers: 2,
        samples_per_batch: 512,
        checkpoint_every: 0,
        ..MapConfig::default()
    };
    let dir = tempfile::tempdir().unwrap();
    let mut t = Trainer::new(config, &data, &encoder).unwrap();
    t.train(&data, 300, &usanet::progress::Silent, Some(dir.path()))
        .unwrap();
    let map = dir.path().to_str().unwrap();
    let out = usanet()
        .args([
            "plan",
            map,
            "--from",
            "1.0,0.7",
            "--to",
            "4.0,0.7",
            "--encoder",
            "hashed",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["length_m"].as_f64().unwrap() >= 3.0);
    // No scene to check against: said, not guessed.
    assert!(v["collides_in_true_scene"].is_null(), "{v}");
    // The baseline needs the scene, and says so.
    let out = usanet()
        .args([
            "plan",
            map,
            "--from",
            "1.0,0.7",
            "--to",
            "4.0,0.7",
            "--encoder",
            "hashed",
            "--planner",
            "baseline",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--dataset"));
}

/// The command line finds env ids by the Python package's rule ([`usanet::env::EnvSpec::locate`]):
/// a `.toml` path, else the folders of `$USANET_ENVS_DIR` in order, then the shipped specs;
/// an unknown id names the folders searched and the ids known.
#[test]
fn env_ids_are_found_as_the_python_package_finds_them() {
    use usanet::env::EnvSpec;
    let dir = tempfile::tempdir().unwrap();
    let shipped = EnvSpec::shipped_dir();
    let text = std::fs::read_to_string(shipped.join("LangNav-v0.toml")).unwrap();
    let assets = shipped.parent().unwrap().join("assets");
    let mine = text
        .replace("id = \"LangNav-v0\"", "id = \"Mine-v0\"")
        .replace(
            "path = \"../assets/",
            &format!("path = \"{}/", assets.display()),
        );
    std::fs::write(dir.path().join("Mine-v0.toml"), mine).unwrap();
    let dirs = [dir.path().to_path_buf(), shipped.clone()];
    assert_eq!(
        EnvSpec::locate("usanet/Mine-v0", &dirs).unwrap(),
        dir.path().join("Mine-v0.toml")
    );
    assert_eq!(
        EnvSpec::locate("LangNav-v0", &dirs).unwrap().parent(),
        Some(shipped.as_path())
    );
    let e = EnvSpec::locate("Nope-v0", &dirs).unwrap_err().to_string();
    assert!(
        e.contains("Nope-v0")
            && e.contains("Mine-v0, LangNav")
            && e.contains(&*dir.path().to_string_lossy()),
        "{e}"
    );
    let e = EnvSpec::locate("absent.toml", &dirs)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("absent.toml") && e.contains("does not exist"),
        "{e}"
    );
    let gone = dir.path().join("no-such-folder");
    let e = EnvSpec::locate("LangNav-v0", &[gone])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no-such-folder") && e.contains("USANET_ENVS_DIR"),
        "{e}"
    );

    let generate = |env: &str, var: Option<&std::path::Path>| {
        let mut c = usanet();
        c.args([
            "episodes", "generate", "--env", env, "--count", "1", "--out",
        ])
        .arg(dir.path().join("eps.json.gz"));
        match var {
            Some(v) => c.env("USANET_ENVS_DIR", v),
            None => c.env_remove("USANET_ENVS_DIR"),
        };
        c.output().unwrap()
    };
    let out = generate("usanet/Mine-v0", Some(dir.path()));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = generate(&dir.path().join("Mine-v0.toml").display().to_string(), None);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = generate("Mine-v0", None);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("known ids"), "{err}");
}

#[test]
fn episodes_of_instance_and_room_goals_are_written_with_their_object_and_room() {
    // The env resolves the goal texts with MiniLM (a skip without it, a failure in CI).
    if crate::embed::support::minilm().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out_file = dir.path().join("goals.json.gz");
    let out = usanet()
        .args([
            "episodes",
            "generate",
            "--env",
            "LangNav-v0",
            "--count",
            "6",
            "--seed",
            "2",
        ])
        .args([
            "--goal",
            "the trash can in the kitchen",
            "--goal",
            "go to the kitchen",
        ])
        .arg("--instance-and-room-goals")
        .arg("--out")
        .arg(&out_file)
        .env_remove("USANET_ENVS_DIR")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let set = usanet::env::EpisodeSet::read(&out_file).unwrap();
    assert_eq!(set.len(), 6);
    let texts: Vec<&str> = set.episodes.iter().filter_map(|e| e.goal_text()).collect();
    // The given texts first, then the drawn ones.
    assert_eq!(
        &texts[..2],
        ["the trash can in the kitchen", "go to the kitchen"]
    );
    let can = &set.episodes[0];
    assert_eq!(can.object_category, "trash can");
    assert!(
        can.goal_object_id.is_some() && can.goals.len() == 1,
        "{can:?}"
    );
    let room = &set.episodes[1];
    assert_eq!(
        (room.object_category.as_str(), room.goal_room.as_deref()),
        ("kitchen", Some("kitchen"))
    );
    // Drawn goals are instance or room goals too.
    for ep in &set.episodes[2..] {
        assert!(
            ep.goal_object_id.is_some() || ep.goal_room.is_some(),
            "{ep:?}"
        );
    }
    let bad = usanet()
        .args([
            "episodes",
            "generate",
            "--env",
            "LangNav-v0",
            "--count",
            "1",
        ])
        .args(["--goal", "xyzzy plugh"])
        .arg("--out")
        .arg(dir.path().join("bad.json.gz"))
        .env_remove("USANET_ENVS_DIR")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success() && err.contains("xyzzy"), "{err}");
}
