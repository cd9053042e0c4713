//! Optional sensors: `semantic` (instance ids) and `class` (category ids through the scene's
//! lexicon), against the renderer's ground truth and the shipped lexicon.

use std::collections::BTreeMap;

use usanet::env::{NavEnv, ResetOptions, VecEnv};

use super::apartment;

fn sensing_env() -> NavEnv {
    let (mut spec, ctx) = apartment();
    spec.sensor.semantic = true;
    spec.sensor.class = true;
    NavEnv::with_context(spec, ctx, usanet::env::default_encoder().unwrap())
}

#[test]
fn semantic_ids_are_the_renderers_instance_ids_and_classes_their_labels() {
    let mut env = sensing_env();
    let scene = env.context().scene().clone();
    let table = env.context().class_table().clone();
    let mut seen = std::collections::BTreeSet::new();
    for seed in 0..6 {
        let (o, _) = env.reset(Some(seed), &ResetOptions::default()).unwrap();
        let frame = env.context().renderer().render(&env.camera().unwrap());
        let semantic = o.semantic.clone().unwrap();
        let class = o.class_id.clone().unwrap();
        assert_eq!(semantic.len(), (o.width * o.height) as usize);
        assert_eq!(semantic, frame.instance_id, "seed {seed}");
        for (&i, &c) in semantic.iter().zip(&class) {
            if i == 0 {
                assert_eq!(c, 0);
                continue;
            }
            let label = &scene.object_by_id(i).unwrap().label;
            let name = &table.labels()[&c];
            assert_eq!(
                name.to_lowercase().replace('_', " "),
                label.to_lowercase().replace('_', " ")
            );
            seen.insert(i);
        }
        // A step observes the same way.
        let s = env
            .step(&usanet::env::Action::Discrete(
                usanet::env::DiscreteAction::TurnLeft,
            ))
            .unwrap();
        let frame = env.context().renderer().render(&env.camera().unwrap());
        assert_eq!(s.observation.semantic.unwrap(), frame.instance_id);
    }
    assert!(seen.len() >= 3, "only {seen:?} seen");
}

#[test]
fn class_ids_are_the_shipped_lexicons() {
    let (spec, ctx) = apartment();
    let lexicon_file = spec
        .scene
        .path
        .unwrap()
        .parent()
        .unwrap()
        .join("semantics/apartment_1_semantic_lexicon.json");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(lexicon_file).unwrap()).unwrap();
    let lexicon: BTreeMap<String, u32> = json["classes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["name"].as_str().unwrap().to_string(),
                c["id"].as_u64().unwrap() as u32,
            )
        })
        .collect();
    let table = ctx.class_table();
    let mut matched = 0;
    for o in &ctx.scene().objects {
        let c = table.class_of_instance(o.instance_id);
        assert_ne!(c, 0, "{}", o.label);
        if let Some(&id) = lexicon.get(&o.label.to_lowercase().replace('_', " ")) {
            assert_eq!(c, id, "{}", o.label);
            matched += 1;
        } else {
            assert!(c > *lexicon.values().max().unwrap(), "{} -> {c}", o.label);
        }
    }
    assert!(matched >= 20, "{matched} objects matched the lexicon");
    for (name, id) in &lexicon {
        assert_eq!(&table.labels()[id], name);
    }
}

#[test]
fn sensors_are_off_by_default_and_batched_in_the_vector_env() {
    let (spec, ctx) = apartment();
    let mut env = NavEnv::with_context(
        spec.clone(),
        ctx.clone(),
        usanet::env::default_encoder().unwrap(),
    );
    let (o, _) = env.reset(Some(0), &ResetOptions::default()).unwrap();
    assert!(o.semantic.is_none() && o.class_id.is_none());
    let mut spec = spec;
    spec.sensor.semantic = true;
    spec.sensor.class = true;
    let mut vec = VecEnv::with_context(
        spec.clone(),
        ctx.clone(),
        usanet::env::default_encoder().unwrap(),
        2,
    );
    let v = vec.reset_with(Some(4), &ResetOptions::default()).unwrap();
    let mut single = sensing_env();
    let (o, _) = single.reset(Some(5), &ResetOptions::default()).unwrap();
    let n = o.semantic.as_ref().unwrap().len();
    assert_eq!(v.semantic.len(), 2 * n);
    assert_eq!(&v.semantic[n..], &o.semantic.unwrap()[..]);
    assert_eq!(&v.class_id[n..], &o.class_id.unwrap()[..]);
}
