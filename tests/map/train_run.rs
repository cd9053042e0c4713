//! [`MapRecipe::train_run`], the training run `usanet train` is: a scene's run stores the
//! recipe's map under the key [`MapRecipe::build`] looks up, resumed runs and bad hold-outs
//! do not, and a dataset's held-out frames are listed in the map folder.

use std::path::Path;
use std::sync::Arc;

use usanet::embed::{EncoderConfig, HashedConfig};
use usanet::map::{
    HELD_OUT_FILE, MapConfig, MapError, MapRecipe, ScanSubject, TrainRunOptions, TrainingSource,
};
use usanet::progress::Silent;
use usanet::sensor::CaptureConfig;
use usanet::store::{ArtefactKind, ArtefactStore};

const KITCHEN: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/kitchen/kitchen_2.scene_dataset_config.json"
);

/// A recipe small enough to train in a second: 4 frames of 32x24, a 2-step network.
fn tiny_recipe() -> MapRecipe {
    MapRecipe {
        capture: CaptureConfig {
            frames: 4,
            width: 32,
            height: 24,
            ..CaptureConfig::default()
        },
        map: serde_json::from_str::<MapConfig>(
            r#"{"hidden_width": 32, "samples_per_batch": 256, "contrastive_samples": 64,
                "frames_per_batch": 2, "points_per_frame": 256, "steps": 2}"#,
        )
        .unwrap(),
        encoder: EncoderConfig::Hashed(HashedConfig::default()),
    }
}

/// A temporary folder, an artefact store in it and the shipped kitchen.
fn kitchen_in_a_store() -> (tempfile::TempDir, ArtefactStore, Arc<usanet::scene::Scene>) {
    let dir = tempfile::tempdir().unwrap();
    let store = ArtefactStore::at(dir.path().join("store"));
    let scene = Arc::new(usanet::scene::load_scene(Path::new(KITCHEN), None).unwrap());
    (dir, store, scene)
}

#[test]
fn a_scene_run_stores_the_map_that_build_then_reuses_and_a_resumed_run_stores_nothing() {
    let (dir, store, scene) = kitchen_in_a_store();
    let subject = ScanSubject {
        scene: &scene,
        source: KITCHEN,
        name: None,
    };
    let recipe = tiny_recipe();
    let out = dir.path().join("map");
    let options = TrainRunOptions::default();
    let run = recipe
        .train_run(
            TrainingSource::Scene(subject),
            &out,
            &store,
            &options,
            &Silent,
        )
        .unwrap();
    assert_eq!((run.start_step, run.steps), (0, 2));
    assert_eq!(run.held_out, 0);
    let key = recipe.map_key(&recipe.scan_key(&scene).unwrap()).unwrap();
    let stored = run
        .stored
        .expect("a scene's one-go CPU run is the recipe's map");
    assert_eq!(Some(stored.clone()), store.lookup(ArtefactKind::Map, &key));
    let built = recipe.build(subject, &store, &Silent).unwrap();
    assert!(built.record.reused, "build trained again: {built:?}");
    assert_eq!(built.record.dir, stored);

    // Resumed to more steps: a map the recipe does not describe, so it is not stored.
    let mut longer = recipe.clone();
    longer.map.steps = 3;
    let resumed = longer
        .train_run(
            TrainingSource::Scene(subject),
            &out,
            &store,
            &options,
            &Silent,
        )
        .unwrap();
    assert_eq!((resumed.start_step, resumed.steps), (2, 3));
    assert_eq!(resumed.stored, None);
}

#[test]
fn hold_outs_are_listed_for_datasets_and_refused_for_scenes_or_below_two() {
    let (dir, store, scene) = kitchen_in_a_store();
    let subject = ScanSubject {
        scene: &scene,
        source: KITCHEN,
        name: None,
    };
    let recipe = tiny_recipe();
    let scan = recipe.scan(subject, &store, &Silent).unwrap();
    let frames = scan.data.frames.len();
    let dataset = scan.record.dir.clone();
    let source = TrainingSource::dataset(&dataset).expect("a stored scan is a dataset");
    let out = dir.path().join("map");
    let options = TrainRunOptions {
        hold_out_every: Some(3),
        ..TrainRunOptions::default()
    };
    let run = recipe
        .train_run(source, &out, &store, &options, &Silent)
        .unwrap();
    assert_eq!(run.held_out, frames / 3);
    assert_eq!(run.frames, frames - frames / 3);
    assert_eq!(run.stored, None, "a dataset's run is not the recipe's map");
    let listed: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join(HELD_OUT_FILE)).unwrap()).unwrap();
    let want: Vec<usize> = (0..frames).filter(|i| i % 3 == 2).collect();
    assert_eq!(listed["frames"], serde_json::json!(want), "{listed}");

    for (source, k) in [(TrainingSource::Scene(subject), 3), (source, 1)] {
        let options = TrainRunOptions {
            hold_out_every: Some(k),
            ..TrainRunOptions::default()
        };
        match recipe.train_run(source, &dir.path().join("bad"), &store, &options, &Silent) {
            Err(MapError::InvalidConfig { field, .. }) => assert_eq!(field, "hold_out_every"),
            other => panic!("expected a hold_out_every error, got {other:?}"),
        }
    }
}
