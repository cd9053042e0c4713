//! Houses at scale (`[scene.houses]`): split disjointness, determinism whatever the thread
//! count, the cache's bound, a house per env of a vector env, errors naming the field.

use std::collections::BTreeSet;
use std::path::Path;
use std::sync::Arc;

use usanet::embed::{EncoderConfig, HashedConfig};
use usanet::env::{
    Action, DiscreteAction, EnvSpec, HouseId, HouseSplit, HousesSpec, NavEnv, ResetOptions,
    StepInfo, VecEnv,
};

/// The shipped houses spec at 24 x 24 pixels with the hashed encoder (fast), `split`.
fn houses_spec(split: HouseSplit) -> EnvSpec {
    let mut spec = EnvSpec::find("LangNavHouses-v0", &EnvSpec::shipped_dir()).unwrap();
    spec.sensor.width = 24;
    spec.sensor.height = 24;
    spec.encoder = EncoderConfig::Hashed(HashedConfig::default());
    spec.scene.houses.as_mut().unwrap().split = split;
    spec
}

/// Reset with `seed`, then 12 fixed actions: every observation and info.
fn episode(env: &mut NavEnv, seed: u64) -> Vec<(usanet::env::Observation, StepInfo)> {
    let (o, i) = env.reset(Some(seed), &ResetOptions::default()).unwrap();
    let mut out = vec![(o, i)];
    let actions = [
        DiscreteAction::MoveForward,
        DiscreteAction::TurnLeft,
        DiscreteAction::MoveForward,
        DiscreteAction::TurnRight,
    ];
    for k in 0..12 {
        let s = env.step(&Action::Discrete(actions[k % 4])).unwrap();
        out.push((s.observation, s.info));
        if s.terminated || s.truncated {
            break;
        }
    }
    out
}

#[test]
fn house_splits_are_disjoint_by_construction_and_by_content() {
    let h = HousesSpec::default();
    let val = h.houses(HouseSplit::Val, "t").unwrap().unwrap();
    let test = h.houses(HouseSplit::Test, "t").unwrap().unwrap();
    assert_eq!((val.len(), test.len()), (100, 100));
    assert!(h.houses(HouseSplit::Train, "t").unwrap().is_none());
    let val_seeds: BTreeSet<u64> = val.iter().map(HouseId::seed).collect();
    let test_seeds: BTreeSet<u64> = test.iter().map(HouseId::seed).collect();
    assert_eq!(val_seeds.len() + test_seeds.len(), 200);
    assert!(val_seeds.is_disjoint(&test_seeds));
    // Train envs draw only train seeds (none of the val or test ones), under train names.
    let mut env = NavEnv::new(houses_spec(HouseSplit::Train)).unwrap();
    for seed in 0..6 {
        let (_, info) = env.reset(Some(seed), &ResetOptions::default()).unwrap();
        let id = HouseId::parse(&info.scene_id).unwrap();
        assert_eq!(
            (info.split.as_str(), id.split),
            ("train", HouseSplit::Train)
        );
        assert!(!val_seeds.contains(&id.seed()) && !test_seeds.contains(&id.seed()));
        assert_eq!(HouseSplit::of_seed(id.seed()), Some(HouseSplit::Train));
    }
    // By content: no two of these houses of the three splits are the same scene.
    let mut keys = BTreeSet::new();
    let ids = val[..6]
        .iter()
        .chain(&test[..6])
        .copied()
        .chain((0..6).map(|i| h.house(HouseSplit::Train, i, "t").unwrap()));
    for id in ids {
        let key = id.generate().unwrap().to_scene().content_key().to_string();
        assert!(keys.insert(key), "{id} repeats a house");
    }
    // Val and test envs stay in their split.
    for split in [HouseSplit::Val, HouseSplit::Test] {
        let mut env = NavEnv::new(houses_spec(split)).unwrap();
        for seed in 0..3 {
            let (_, info) = env.reset(Some(seed), &ResetOptions::default()).unwrap();
            let id = HouseId::parse(&info.scene_id).unwrap();
            assert_eq!(info.split, split.name());
            let set = if split == HouseSplit::Val {
                &val
            } else {
                &test
            };
            assert!(set.contains(&id), "{id}");
        }
    }
}

#[test]
fn same_seed_same_house_same_episode_whatever_the_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut env = NavEnv::new(houses_spec(HouseSplit::Val)).unwrap();
            let a = episode(&mut env, 11);
            // Other episodes in between (other houses) change nothing.
            episode(&mut env, 3);
            let again = episode(&mut env, 11);
            assert_eq!(a, again);
            a
        })
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one.len(), two.len());
    assert!(one == two, "1 and 2 threads differ");
    assert!(!one[0].1.scene_id.is_empty());
}

#[test]
fn houses_switch_every_n_episodes_and_the_cache_is_bounded() {
    let mut spec = houses_spec(HouseSplit::Val);
    let h = spec.scene.houses.as_mut().unwrap();
    h.switch_every_episodes = 2;
    h.cache_houses = 2;
    let mut env = NavEnv::new(spec).unwrap();
    let mut houses = Vec::new();
    env.reset(Some(5), &ResetOptions::default()).unwrap();
    houses.push(env.house().unwrap());
    for _ in 0..7 {
        env.reset(None, &ResetOptions::default()).unwrap();
        houses.push(env.house().unwrap());
        let cache = env.house_cache().unwrap();
        assert!(cache.ids().len() <= 2, "{:?}", cache.ids());
    }
    // Pairs of episodes share a house.
    for pair in houses.chunks(2) {
        assert_eq!(pair[0], pair[1], "{houses:?}");
    }
    let distinct: BTreeSet<String> = houses.iter().map(HouseId::name).collect();
    assert!(distinct.len() >= 3, "{houses:?}");
    let cache = env.house_cache().unwrap();
    assert_eq!(cache.capacity(), 2);
    // A house still cached is not built again.
    let built = cache.built();
    let last = *houses.last().unwrap();
    let spec = env.spec().clone();
    cache.get_or_build(last, &spec).unwrap();
    assert_eq!(cache.built(), built);
}

#[test]
fn a_vector_env_holds_a_house_per_env_and_takes_per_env_scenes() {
    let mut v = VecEnv::new(houses_spec(HouseSplit::Train), 4).unwrap();
    let step = v.reset(Some(0)).unwrap();
    let ids: BTreeSet<&str> = step.infos.iter().map(|i| i.scene_id.as_str()).collect();
    assert_eq!(ids.len(), 4, "{ids:?}");
    // One cache for every env.
    let first = v.envs()[0].house_cache().unwrap().clone();
    assert!(
        v.envs()
            .iter()
            .all(|e| Arc::ptr_eq(e.house_cache().unwrap(), &first))
    );
    // One house per env (the vector env's first world is built outside the cache).
    assert_eq!(first.built(), 4);
    // Per-env scenes: houses by name and a scene file, as a reset option each.
    let apartment = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/kitchen/kitchen_2.scene_dataset_config.json");
    let names = ["apartment-val-3", "kitchen-test-0", "office-train-42"];
    let mut options: Vec<ResetOptions> = names
        .iter()
        .map(|n| ResetOptions {
            scene: Some(n.into()),
            ..ResetOptions::default()
        })
        .collect();
    options.push(ResetOptions {
        scene: Some(apartment),
        scene_name: Some("kitchen_2".into()),
        ..ResetOptions::default()
    });
    let step = v.reset_each(Some(1), &options).unwrap();
    let got: Vec<&str> = step.infos.iter().map(|i| i.scene_id.as_str()).collect();
    assert_eq!(got, [names[0], names[1], names[2], "kitchen_2"]);
    let splits: Vec<&str> = step.infos.iter().map(|i| i.split.as_str()).collect();
    assert_eq!(splits, ["val", "test", "train", ""]);
    // The same houses in a single env give the same first observation.
    let mut single = NavEnv::new(houses_spec(HouseSplit::Train).with_seed(1)).unwrap();
    let (o, _) = single.reset(Some(1), &options[0]).unwrap();
    let n = o.rgb.len();
    assert_eq!(&step.rgb[..n], &o.rgb[..]);
}

#[test]
fn bad_house_fields_name_the_field() {
    let dir = std::env::temp_dir().join(format!("usanet-houses-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("h.toml");
    std::fs::write(&file, "id = \"H-v0\"\n[scene.houses]\nsplit = \"dev\"\n").unwrap();
    let e = EnvSpec::from_file(&file).unwrap_err().to_string();
    assert!(e.contains("split") && e.contains("dev"), "{e}");
    std::fs::write(
        &file,
        "id = \"H-v0\"\n[scene.houses]\npresets = { castle = 1.0 }\n",
    )
    .unwrap();
    let e = EnvSpec::from_file(&file).unwrap_err().to_string();
    assert!(
        e.contains("scene.houses.presets") && e.contains("castle"),
        "{e}"
    );
    std::fs::write(&file, "id = \"H-v0\"\n[scene.houses]\nval_size = 0\n").unwrap();
    let e = EnvSpec::from_file(&file).unwrap_err().to_string();
    assert!(e.contains("scene.houses.val_size"), "{e}");
    let e = HouseSplit::from_name("training", "H-v0")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("scene.houses.split") && e.contains("\"train\""),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn house_episode_sets_replay_in_their_house_with_their_bins_and_goal_splits() {
    use usanet::env::{
        EpisodeChoice, EpisodeSet, GoalSplit, HouseEpisodesConfig, goal_split_of,
        house_episode_sets,
    };
    let spec = houses_spec(HouseSplit::Val);
    let config = HouseEpisodesConfig {
        houses: Some(3),
        per_house: 3,
        ..HouseEpisodesConfig::default()
    };
    let sets =
        house_episode_sets(&spec, HouseSplit::Val, &config, &usanet::progress::Silent).unwrap();
    let again =
        house_episode_sets(&spec, HouseSplit::Val, &config, &usanet::progress::Silent).unwrap();
    assert_eq!(sets, again, "deterministic");
    let dir = std::env::temp_dir().join(format!("usanet-house-eps-{}", std::process::id()));
    let mut env = NavEnv::new(houses_spec(HouseSplit::Val)).unwrap();
    let mut bins = BTreeSet::new();
    for (goal_split, set) in &sets {
        assert!(!set.is_empty(), "{goal_split:?}");
        let path = dir.join(format!("{}.json.gz", goal_split.name()));
        set.write(&path).unwrap();
        let read = EpisodeSet::read(&path).unwrap();
        assert_eq!(&read, set, "house scene ids survive the file");
        for ep in &read.episodes {
            let id = HouseId::parse(&ep.scene_id).unwrap();
            assert_eq!(id.split, HouseSplit::Val);
            assert!(id.index < 3);
            let want = match goal_split {
                GoalSplit::Unseen => GoalSplit::Unseen,
                _ => GoalSplit::Seen,
            };
            assert_eq!(goal_split_of(&ep.object_category), want, "{ep:?}");
            let text = ep.goal_text().unwrap();
            if *goal_split == GoalSplit::Synonyms {
                assert!(!text.contains(&ep.object_category), "{text}");
            }
            let d = ep.info.geodesic_distance.unwrap();
            let bin = ep.info.difficulty.as_deref().unwrap();
            assert_eq!(config.difficulty(d), bin);
            bins.insert(bin.to_string());
            assert_eq!(ep.info.goal_split.as_deref(), Some(goal_split.name()));
            // Replayed: its house, its start, its goal, its distance.
            let options = ResetOptions {
                episode: Some(EpisodeChoice::Episode(Box::new(ep.clone()))),
                ..ResetOptions::default()
            };
            let (_, info) = env.reset(Some(1), &options).unwrap();
            assert_eq!(info.scene_id, ep.scene_id);
            assert_eq!(info.goal_label, ep.object_category);
            assert_eq!(info.goal_text, text);
            assert!(
                (info.start_geodesic_m - d).abs() < 1e-4,
                "{} vs {d}",
                info.start_geodesic_m
            );
            let pose = env.pose().unwrap();
            assert_eq!(pose, ep.start_pose());
        }
    }
    assert!(bins.len() >= 2, "{bins:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn train_houses_never_make_an_unseen_category_a_goal() {
    use usanet::env::{GoalSplit, goal_split_of};
    let mut env = NavEnv::new(houses_spec(HouseSplit::Train)).unwrap();
    let mut val = NavEnv::new(houses_spec(HouseSplit::Val)).unwrap();
    let mut unseen_in_val = 0;
    for seed in 0..4 {
        env.reset(Some(seed), &ResetOptions::default()).unwrap();
        for c in env.context().classes() {
            assert_ne!(goal_split_of(&c.label), GoalSplit::Unseen, "{}", c.label);
        }
        val.reset(Some(seed), &ResetOptions::default()).unwrap();
        unseen_in_val += val
            .context()
            .classes()
            .iter()
            .filter(|c| goal_split_of(&c.label) == GoalSplit::Unseen)
            .count();
    }
    assert!(unseen_in_val > 0, "val houses hold unseen categories");
}

#[test]
fn val_and_test_houses_span_1_to_10_rooms_with_and_without_hallways_and_hold_every_category_in_4() {
    let h = HousesSpec::default();
    let categories: Vec<String> = usanet::scene::generate::semantic_classes()
        .into_iter()
        .map(|c| c.0)
        .filter(|l| !usanet::scene::is_structural(l))
        .collect();
    for split in [HouseSplit::Val, HouseSplit::Test] {
        let mut rooms = BTreeSet::new();
        let mut houses_of = std::collections::BTreeMap::<String, usize>::new();
        let (mut with_hallway, mut houses) = (0, 0);
        for id in h.houses(split, "t").unwrap().unwrap() {
            let s = id.generate().unwrap().stats();
            assert!((1..=usanet::scene::generate::MAX_ROOMS).contains(&s.rooms));
            assert!(s.hallways <= 1);
            with_hallway += s.hallways;
            houses += 1;
            rooms.insert(s.rooms);
            for c in s.categories {
                *houses_of.entry(c).or_default() += 1;
            }
        }
        assert!(
            rooms.contains(&1) && rooms.iter().any(|&r| r >= 9),
            "{split}: {rooms:?}"
        );
        // Some houses with a hallway (corridor), most without (kitchens, studios, many flats).
        assert!(
            with_hallway * 5 >= houses && with_hallway * 3 <= houses * 2,
            "{split}: {with_hallway} of {houses} houses with a hallway"
        );
        // Every category in 4 houses at least (5 before hallways; the rooms along a hallway
        // are narrower, so the rarest big pieces, piano and bicycle, are in 4 of some split).
        for c in &categories {
            let n = houses_of.get(c).copied().unwrap_or(0);
            assert!(n >= 4, "{split}: `{c}` in {n} houses");
        }
    }
}

#[test]
fn a_category_has_one_class_id_in_every_house() {
    let mut env = NavEnv::new(houses_spec(HouseSplit::Test)).unwrap();
    let want: std::collections::BTreeMap<u32, String> = usanet::scene::generate::semantic_classes()
        .into_iter()
        .map(|(n, i)| (i, n))
        .collect();
    for seed in 0..3 {
        env.reset(Some(seed), &ResetOptions::default()).unwrap();
        let table = env.context().class_table();
        assert_eq!(table.labels(), &want);
        for o in &env.context().scene().objects {
            let id = table.class_of_instance(o.instance_id);
            assert_eq!(want.get(&id), Some(&o.label), "{}", o.name);
        }
    }
}
