//! Fixed episode sets: generate → write → read round trip, replay equals `reset(seed)`,
//! determinism of the file, typed errors for malformed files, the spec's `episodes_file`
//! walk and rollouts over a set.

use std::io::Write;
use std::path::Path;
use std::sync::Arc;

use usanet::env::{
    EnvError, EnvSpec, EpisodeChoice, EpisodeSet, NavEnv, ResetOptions, RolloutPolicy, VecEnv,
    rollout_episodes,
};

use super::{apartment, apartment_env};

fn set_of(seed: u64, count: usize) -> EpisodeSet {
    let mut env = apartment_env(0);
    EpisodeSet::generate(&mut env, count, seed).unwrap()
}

fn gz(path: &Path, text: &str) {
    let f = std::fs::File::create(path).unwrap();
    let mut e = flate2::write::GzEncoder::new(f, flate2::Compression::default());
    e.write_all(text.as_bytes()).unwrap();
    e.finish().unwrap();
}

#[test]
fn generated_sets_round_trip_and_are_byte_identical_by_seed() {
    let dir = tempfile::tempdir().unwrap();
    let set = set_of(11, 6);
    assert_eq!(set.len(), 6);
    // Goals with view points, keyed as Habitat does; the episode lists stay empty.
    for ep in &set.episodes {
        assert!(ep.goals.is_empty());
        let goals = set.goals_of(ep);
        assert!(!goals.is_empty(), "{}", ep.goals_key());
        assert!(goals.iter().all(|g| !g.view_points.is_empty()));
        assert!(ep.goal_text().is_some());
        assert_eq!(ep.scene_id, "apartment_1");
    }
    let a = dir.path().join("a.json.gz");
    set.write(&a).unwrap();
    let back = EpisodeSet::read(&a).unwrap();
    for (x, y) in back.episodes.iter().zip(&set.episodes) {
        assert_eq!(x, y);
    }
    for (k, v) in &set.goals_by_category {
        assert_eq!(back.goals_by_category.get(k), Some(v), "{k}");
    }
    assert!(back == set);
    // Relative scene paths in the file.
    let ep0 = &back.episodes[0];
    assert!(Path::new(&ep0.scene_dataset_config).is_absolute());
    // Same seed, same bytes; another seed, other episodes.
    let b = dir.path().join("b.json.gz");
    set_of(11, 6).write(&b).unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert_ne!(set_of(12, 6).episodes, set.episodes);
    // Written atomically: nothing but the two files in the folder.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

#[test]
fn replay_starts_where_reset_with_the_seed_starts() {
    let set = set_of(3, 5);
    let mut sampled = apartment_env(0);
    let mut replayed = apartment_env(99);
    for ep in &set.episodes {
        let seed = ep.info.seed.unwrap();
        let (o1, i1) = sampled.reset(Some(seed), &ResetOptions::default()).unwrap();
        let opts = ResetOptions {
            episode: Some(EpisodeChoice::Episode(Box::new(ep.clone()))),
            ..Default::default()
        };
        let (o2, i2) = replayed.reset(None, &opts).unwrap();
        let (p1, p2) = (sampled.pose().unwrap(), replayed.pose().unwrap());
        assert_eq!(
            [p1.x.to_bits(), p1.y.to_bits(), p1.yaw.to_bits()],
            [p2.x.to_bits(), p2.y.to_bits(), p2.yaw.to_bits()],
            "episode {}",
            ep.episode_id
        );
        assert_eq!(i1.goal_text, i2.goal_text);
        assert_eq!(i1.goal_label, i2.goal_label);
        assert_eq!(
            sampled.goal().unwrap().instance_ids,
            replayed.goal().unwrap().instance_ids
        );
        assert_eq!(i1.start_geodesic_m, i2.start_geodesic_m);
        assert_eq!(ep.info.geodesic_distance, i1.geodesic_distance_m);
        // The noise-free env renders the same frame.
        assert_eq!(o1, o2);
    }
}

#[test]
fn vector_envs_replay_one_episode_per_env() {
    let set = set_of(21, 3);
    let (spec, ctx) = apartment();
    let enc = usanet::env::default_encoder().unwrap();
    let mut vec = VecEnv::with_context(spec, ctx, enc, 3);
    // Episodes 2, 0, 1 in envs 0, 1, 2.
    let order = [2usize, 0, 1];
    let opts: Vec<ResetOptions> = order
        .iter()
        .map(|&k| ResetOptions {
            episode: Some(EpisodeChoice::Episode(Box::new(set.episodes[k].clone()))),
            ..Default::default()
        })
        .collect();
    let v = vec.reset_each(Some(500), &opts).unwrap();
    let hw = 32 * 32;
    for (i, &k) in order.iter().enumerate() {
        let ep = &set.episodes[k];
        let mut single = apartment_env(0);
        let (o, info) = single
            .reset(ep.info.seed, &ResetOptions::default())
            .unwrap();
        assert_eq!(v.infos[i].goal_text, info.goal_text, "env {i}");
        assert_eq!(v.infos[i].goal_label, ep.object_category, "env {i}");
        assert_eq!(v.infos[i].true_pose, info.true_pose, "env {i}");
        assert_eq!(&v.rgb[i * hw * 3..(i + 1) * hw * 3], &o.rgb[..], "env {i}");
    }
    // Not one per env: a typed error, nothing reset.
    let e = vec.reset_each(None, &opts[..2]).unwrap_err();
    assert!(
        matches!(
            e,
            EnvError::ResetBatchSize {
                expected: 3,
                found: 2
            }
        ),
        "{e}"
    );
}

#[test]
fn malformed_files_are_typed_errors_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let good = set_of(5, 2);
    let file = dir.path().join("good.json.gz");
    good.write(&file).unwrap();
    let mut bytes = Vec::new();
    flate2::read::GzDecoder::new(&std::fs::read(&file).unwrap()[..])
        .read_to_end(&mut bytes)
        .unwrap();
    let json: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
    let expect = |name: &str, value: serde_json::Value, field: &str| {
        let path = dir.path().join(name);
        gz(&path, &value.to_string());
        match EpisodeSet::read(&path) {
            Err(EnvError::EpisodeFormat {
                path: p, field: f, ..
            }) => {
                assert_eq!(p, path);
                assert!(f.starts_with(field), "{f} vs {field}");
            }
            other => panic!("{name}: expected EpisodeFormat, got {other:?}"),
        }
        let msg = EpisodeSet::read(&path).unwrap_err().to_string();
        assert!(msg.contains(name) && msg.contains(field), "{msg}");
    };
    let mut v = json.clone();
    v["episodes"][1]
        .as_object_mut()
        .unwrap()
        .remove("start_rotation");
    expect("no_rotation.json.gz", v, "episodes[1]");
    let mut v = json.clone();
    v["episodes"][0]["start_rotation"] = serde_json::json!([0.0, 2.0, 0.0, 1.0]);
    expect("bad_rotation.json.gz", v, "episodes[0].start_rotation");
    let mut v = json.clone();
    v["episodes"][0]["start_position"] = serde_json::json!([0.0, "x", 0.0]);
    expect("bad_position.json.gz", v, "episodes[0]");
    let mut v = json.clone();
    v["episodes"][0]["object_category"] = serde_json::json!("");
    expect("no_category.json.gz", v, "episodes[0].object_category");
    expect(
        "no_episodes.json.gz",
        serde_json::json!({"goals": []}),
        "episodes",
    );
    expect(
        "not_an_array.json.gz",
        serde_json::json!({"episodes": 3}),
        "episodes",
    );
    let mut v = json.clone();
    v["goals_by_category"] = serde_json::json!({"k": [{"position": "up"}]});
    expect("bad_goals.json.gz", v, "goals_by_category.k");
    // Not JSON at all, a broken gzip stream, a missing file.
    let garbage = dir.path().join("garbage.json");
    std::fs::write(&garbage, "{ not json").unwrap();
    assert!(matches!(
        EpisodeSet::read(&garbage),
        Err(EnvError::EpisodeFormat { field, .. }) if field == "<json>"
    ));
    let broken = dir.path().join("broken.json.gz");
    std::fs::write(&broken, [0x1f, 0x8b, 8, 0, 1, 2, 3]).unwrap();
    assert!(matches!(
        EpisodeSet::read(&broken),
        Err(EnvError::EpisodeFormat { field, .. }) if field == "<gzip>"
    ));
    assert!(matches!(
        EpisodeSet::read(&dir.path().join("missing.json.gz")),
        Err(EnvError::EpisodesIo { .. })
    ));
    // A bad episode given to reset is an error too, and the env stays usable.
    let mut env = apartment_env(0);
    let mut ep = good.episodes[0].clone();
    ep.start_rotation = [f64::NAN, 0.0, 0.0, 1.0];
    let opts = ResetOptions {
        episode: Some(EpisodeChoice::Episode(Box::new(ep))),
        ..Default::default()
    };
    assert!(matches!(
        env.reset(None, &opts),
        Err(EnvError::EpisodeFormat { .. })
    ));
    let mut ep = good.episodes[0].clone();
    ep.object_category = "piano".into();
    ep.instruction = None;
    let opts = ResetOptions {
        episode: Some(EpisodeChoice::Episode(Box::new(ep))),
        ..Default::default()
    };
    assert!(matches!(
        env.reset(None, &opts),
        Err(EnvError::UnknownGoal { .. })
    ));
    // No set: an index is a typed error.
    let opts = ResetOptions {
        episode: Some(EpisodeChoice::Index(0)),
        ..Default::default()
    };
    assert!(matches!(
        env.reset(None, &opts),
        Err(EnvError::NoSuchEpisode { index: 0, count: 0 })
    ));
    env.reset(Some(0), &ResetOptions::default()).unwrap();
}

use std::io::Read;

#[test]
fn the_spec_file_names_a_set_that_resets_walk_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let set = set_of(20, 3);
    set.write(&dir.path().join("eps.json.gz")).unwrap();
    let (spec, _) = apartment();
    let scene = spec.scene.path.clone().unwrap().canonicalize().unwrap();
    let toml = format!(
        "id = \"Fixed-v0\"\n[scene]\npath = {:?}\nname = \"apartment_1\"\n[sensor]\nwidth = 16\nheight = 16\n[task]\nepisodes_file = \"eps.json.gz\"\n",
        scene.to_string_lossy()
    );
    let spec_file = dir.path().join("Fixed-v0.toml");
    std::fs::write(&spec_file, toml).unwrap();
    let spec = EnvSpec::from_file(&spec_file).unwrap();
    assert_eq!(
        spec.task.episodes_file,
        Some(dir.path().join("eps.json.gz"))
    );
    let mut env = NavEnv::new(spec).unwrap();
    let start = |env: &NavEnv| {
        let p = env.pose().unwrap();
        (p.x, p.y, p.yaw)
    };
    let want: Vec<_> = set.episodes.iter().map(|e| e.start_pose()).collect();
    let want: Vec<_> = want.iter().map(|p| (p.x, p.y, p.yaw)).collect();
    env.reset(Some(0), &ResetOptions::default()).unwrap();
    assert_eq!(start(&env), want[0]);
    let (_, info) = env.reset(None, &ResetOptions::default()).unwrap();
    assert_eq!(start(&env), want[1]);
    assert_eq!(info.goal_text, set.episodes[1].goal_text().unwrap());
    env.reset(None, &ResetOptions::default()).unwrap();
    assert_eq!(start(&env), want[2]);
    env.reset(None, &ResetOptions::default()).unwrap();
    assert_eq!(start(&env), want[0], "wraps around");
    // A seed picks episode seed mod len; an index picks that episode.
    env.reset(Some(5), &ResetOptions::default()).unwrap();
    assert_eq!(start(&env), want[2]);
    let opts = ResetOptions {
        episode: Some(EpisodeChoice::Index(1)),
        ..Default::default()
    };
    env.reset(Some(0), &opts).unwrap();
    assert_eq!(start(&env), want[1]);
    let opts = ResetOptions {
        episode: Some(EpisodeChoice::Index(3)),
        ..Default::default()
    };
    assert!(matches!(
        env.reset(None, &opts),
        Err(EnvError::NoSuchEpisode { index: 3, count: 3 })
    ));
    // Options naming a goal draw a fresh episode instead.
    let opts = ResetOptions {
        goal: Some("find the bed".into()),
        ..Default::default()
    };
    let (_, info) = env.reset(Some(0), &opts).unwrap();
    assert_eq!(info.goal_label, "bed");
    // A spec naming a missing file fails at construction, naming it.
    let mut bad = EnvSpec::from_file(&spec_file).unwrap();
    bad.task.episodes_file = Some(dir.path().join("nope.json.gz"));
    let err = NavEnv::new(bad).unwrap_err().to_string();
    assert!(err.contains("nope.json.gz"), "{err}");
}

#[test]
fn rollouts_run_each_episode_of_a_set_once() {
    let set = Arc::new(set_of(40, 3));
    let mut env = apartment_env(0);
    let bar = usanet::progress::Silent;
    let report = rollout_episodes(&mut env, RolloutPolicy::Expert, &set, 0, &bar).unwrap();
    assert_eq!(report.episodes, 3);
    for (row, ep) in report.rows.iter().zip(&set.episodes) {
        assert_eq!(row.episode_id.as_deref(), Some(ep.episode_id.as_str()));
        assert_eq!(Some(row.seed), ep.info.seed);
        assert_eq!(row.goal_text, ep.goal_text().unwrap());
        let p = ep.start_pose();
        assert_eq!(row.start_pose, [p.x, p.y, p.yaw]);
    }
    // The same episodes sampled by seed give the same rows (rollout's seeds are the set's).
    let sampled = usanet::env::rollout_env(&mut env, RolloutPolicy::Expert, 3, 40, &bar).unwrap();
    for (a, b) in report.rows.iter().zip(&sampled.rows) {
        assert_eq!(
            (a.success, a.steps, a.start_pose),
            (b.success, b.steps, b.start_pose)
        );
    }
}

/// An episode whose scene file is not where its file says (another machine's folder), and not
/// the env's own scene: an error naming every place tried, and with the spec's
/// `scene.scenes_dir` (Habitat's `scenes_dir`) the scene found there by file name.
#[test]
fn an_episode_scene_elsewhere_is_found_under_scenes_dir_or_named_in_the_error() {
    let set = set_of(5, 1);
    let mut ep = set.episodes[0].clone();
    let moved = "/nowhere/apartment/apartment_1.scene_dataset_config.json";
    ep.scene_dataset_config = moved.into();
    let choice = || ResetOptions {
        episode: Some(EpisodeChoice::Episode(Box::new(ep.clone()))),
        ..Default::default()
    };
    let mut spec = EnvSpec::find("LangNavCustom-v0", &EnvSpec::shipped_dir()).unwrap();
    spec.sensor.width = 32;
    spec.sensor.height = 32;
    let mut env = NavEnv::new(spec.clone()).unwrap();
    let e = env.reset(None, &choice()).unwrap_err().to_string();
    assert!(e.contains(moved) && e.contains("scenes_dir"), "{e}");
    spec.scene.scenes_dir = Some(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("assets")
            .join("apartment"),
    );
    let mut env = NavEnv::new(spec).unwrap();
    let (_, info) = env.reset(None, &choice()).unwrap();
    assert_eq!(info.goal_label, ep.object_category);
    let p = env.pose().unwrap();
    assert_eq!(
        [p.x.to_bits(), p.y.to_bits()],
        [ep.start_pose().x.to_bits(), ep.start_pose().y.to_bits()]
    );
}

#[test]
fn instance_and_room_goals_are_written_by_id_and_room_and_replay_as_such() {
    let texts: Vec<String> = [
        "the nightstand by the sofa",
        "the trash can in the kitchen",
        "go to the kitchen",
        "the sofa",
    ]
    .iter()
    .map(|t| t.to_string())
    .collect();
    let mut env = apartment_env(0);
    let set = EpisodeSet::generate_for_goals(&mut env, &texts, 8, 5).unwrap();
    assert_eq!(set.len(), 8);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("goals.json.gz");
    set.write(&path).unwrap();
    let back = EpisodeSet::read(&path).unwrap();
    assert!(back == set);
    let mut sampled = apartment_env(0);
    let mut replayed = apartment_env(7);
    for ep in &back.episodes {
        let text = ep.goal_text().unwrap().to_string();
        let opts = ResetOptions {
            goal: Some(text.clone()),
            ..Default::default()
        };
        let (_, drawn) = sampled.reset(ep.info.seed, &opts).unwrap();
        let want = sampled.goal().unwrap().clone();
        match text.as_str() {
            "the nightstand by the sofa" | "the trash can in the kitchen" => {
                // One object of its category: named by id, kept in the episode's own goals.
                assert_eq!(ep.goal_object_id, Some(want.instance_ids[0]), "{text}");
                assert_eq!(want.instance_ids.len(), 1);
                assert_eq!(ep.goal_room, None);
                assert_eq!(
                    ep.goals.iter().map(|g| g.object_id).collect::<Vec<_>>(),
                    want.instance_ids
                );
            }
            "go to the kitchen" => {
                assert_eq!(
                    (ep.goal_object_id, ep.goal_room.as_deref()),
                    (None, Some("kitchen"))
                );
                assert_eq!(ep.object_category, "kitchen");
                assert!(ep.goals.is_empty() && !want.rooms.is_empty());
            }
            _ => {
                assert_eq!((ep.goal_object_id, ep.goal_room.as_deref()), (None, None));
                assert!(ep.goals.is_empty() && !back.goals_of(ep).is_empty());
            }
        }
        // The replay scores the same object or room, whatever the goal text would resolve to
        // with another encoder.
        let mut no_text = ep.clone();
        no_text.instruction = None;
        let (_, info) = replayed
            .reset(
                None,
                &ResetOptions {
                    episode: Some(EpisodeChoice::Episode(Box::new(no_text))),
                    ..Default::default()
                },
            )
            .unwrap();
        let got = replayed.goal().unwrap();
        assert_eq!(got.instance_ids, want.instance_ids, "{text}");
        assert_eq!(got.rooms, want.rooms, "{text}");
        assert_eq!(info.distance_to_goal_m, drawn.distance_to_goal_m, "{text}");
    }
    // An id of another category, a room the scene lacks: errors naming the field.
    let mut bad = back.episodes[0].clone();
    bad.object_category = "sofa".into();
    let replay = |ep: &usanet::env::NavEpisode, env: &mut NavEnv| {
        env.reset(
            None,
            &ResetOptions {
                episode: Some(EpisodeChoice::Episode(Box::new(ep.clone()))),
                ..Default::default()
            },
        )
        .map(|_| ())
        .unwrap_err()
        .to_string()
    };
    let e = replay(&bad, &mut replayed);
    assert!(e.contains("goal_object_id"), "{e}");
    let mut bad = back.episodes[2].clone();
    bad.object_category = "garage".into();
    bad.goal_room = Some("garage".into());
    let e = replay(&bad, &mut replayed);
    assert!(e.contains("goal_room") && e.contains("garage"), "{e}");
    assert!(EpisodeSet::generate_for_goals(&mut env, &[], 1, 0).is_err());
}
