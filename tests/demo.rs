//! The demo pipeline end to end on the shipped kitchen with a tiny config: every stage runs or
//! says why not, the report has its sections and sane values, a rerun reuses the cache and
//! gives the same numbers, a config change retrains, a bad scene fails gracefully.

use std::path::{Path, PathBuf};

use usanet::demo::{
    DemoConfig, DemoOptions, DemoReport, RolloutSettings, Stage, StageStatus, run_demo,
};
use usanet::embed::{EncoderConfig, HashedConfig};
use usanet::eval::HarnessConfig;
use usanet::eval::MapEvalConfig;
use usanet::map::MapConfig;
use usanet::sensor::CaptureConfig;
use usanet::store::ArtefactStore;

fn kitchen() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/kitchen/kitchen_2.scene_dataset_config.json")
}

fn tiny() -> DemoConfig {
    let q = DemoConfig::quick();
    DemoConfig {
        capture: CaptureConfig {
            frames: 6,
            width: 32,
            height: 24,
            ..q.capture
        },
        map: MapConfig {
            steps: 3,
            hidden_width: 32,
            samples_per_batch: 256,
            contrastive_samples: 64,
            frames_per_batch: 2,
            points_per_frame: 256,
            ..q.map
        },
        map_eval: MapEvalConfig {
            sdf_samples: 300,
            surface_samples: 100,
            ..q.map_eval
        },
        encoder: EncoderConfig::Hashed(HashedConfig::default()),
        queries: vec!["refrigerator".into()],
        picture_cell_m: 0.25,
        planners: HarnessConfig {
            pairs: 2,
            queries: vec!["refrigerator".into()],
            grid_cells_m: vec![0.2],
            geodesic_cell_m: 0.1,
            plotted_pairs: 2,
            plotted_queries: 1,
            plot_cell_m: 0.2,
            ..q.planners
        },
        rollout: RolloutSettings {
            episodes: 1,
            ..q.rollout
        },
        ..q
    }
}

fn run(config: &DemoConfig, scene: PathBuf, out: &Path, cache: &Path) -> DemoReport {
    run_demo(
        config,
        DemoOptions {
            scene: Some(scene),
            scene_name: None,
            out: out.to_path_buf(),
            cache: ArtefactStore::at(cache),
            profile: "custom".into(),
        },
        &usanet::progress::Silent,
    )
    .unwrap()
}

fn stage(name: &str) -> Stage {
    Stage::ALL
        .into_iter()
        .find(|s| s.name() == name)
        .unwrap_or_else(|| panic!("no stage is called {name:?}"))
}

fn status<'a>(r: &'a DemoReport, name: &str) -> &'a StageStatus {
    &r.stage(stage(name))
        .unwrap_or_else(|| panic!("no stage {name}: {:?}", r.stages))
        .status
}

#[test]
fn tiny_demo_reports_every_stage_and_reuses_its_cache() {
    let dir = tempfile::tempdir().unwrap();
    let (out, cache) = (dir.path().join("report"), dir.path().join("cache"));
    let config = tiny();
    let r = run(&config, kitchen(), &out, &cache);
    for name in [
        "scene",
        "text encoder",
        "capture",
        "bias curve",
        "train map",
        "map eval",
        "pictures",
    ] {
        assert_eq!(
            status(&r, name),
            &StageStatus::Done,
            "{name}: {:?}",
            r.stages
        );
    }
    // A 3-step map may block every start; then the stage must say so, not vanish.
    let paths = status(&r, "paths");
    assert!(paths.is_ok() || paths.reason().is_some(), "{paths:?}");
    for name in ["planner eval", "rollout"] {
        let st = status(&r, name);
        assert!(st.is_ok() || st.reason().is_some(), "{name}: {st:?}");
    }
    if status(&r, "rollout").is_ok() {
        // Planning on the demo's map and, beside it, on the exact scene (the oracle).
        let all = r.rollout.as_ref().unwrap();
        let on_map = all.map.as_ref().expect("a rollout on the demo's map");
        for ro in [on_map, &all.oracle] {
            for v in [
                ro.success,
                ro.spl,
                ro.collision_rate,
                ro.contact_episode_rate,
            ] {
                assert!((0.0..=1.0).contains(&v), "rollout {ro:?}");
            }
            assert_eq!(ro.episodes, 1);
        }
        assert!(on_map.planner.contains("USA-Net map"), "{}", on_map.planner);
        assert!(
            all.oracle.planner.contains("oracle"),
            "{}",
            all.oracle.planner
        );
    }
    assert_eq!(r.stages.len(), Stage::ALL.len());
    if status(&r, "planner eval").is_ok() {
        let p = r.planners.as_ref().unwrap();
        assert!(!p.planners.is_empty());
        assert!(p.markdown.contains("Table I"));
        let raw: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join("planners/report.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(raw["pairs"].as_array().unwrap().len(), 2);
        assert!(out.join("planners/report.json").is_file());
        assert!(r.pictures.iter().any(|p| p.file.starts_with("planners/")));
    }

    let scene = r.scene.as_ref().unwrap();
    assert!(scene.labels.contains(&"refrigerator".to_string()));
    let cap = r.capture.as_ref().unwrap();
    // 6 downward frames and the look-up frames of poses 0 and 3.
    assert_eq!(cap.frames, 8);
    assert!(!cap.cached);
    // At most every pixel is valid.
    assert!(
        cap.points > 0 && cap.points <= 8 * 32 * 24,
        "{}",
        cap.points
    );
    let t = r.training.as_ref().unwrap();
    assert_eq!(t.steps, 3);
    assert!(!t.cached && t.steps_per_s.is_some_and(|s| s > 0.0));
    let e = r.map_eval.as_ref().unwrap();
    for v in [e.sdf_mae_m, e.sdf_mae_near_m] {
        assert!(v.is_finite() && (0.0..10.0).contains(&v), "{e:?}");
    }
    for v in [e.nav_iou, e.semantic_top1, e.label_hit_rate]
        .into_iter()
        .chain(e.nav_iou_uncorrected)
    {
        assert!((0.0..=1.0).contains(&v), "{e:?}");
    }
    let planner = e
        .nav_iou_planner
        .expect("the demo's map has a planner grid");
    assert!((0.0..=1.0).contains(&planner), "{e:?}");
    let b = r.bias.as_ref().unwrap();
    // The bias model: the underestimate grows with the number of points.
    assert!(
        b.curve.windows(2).all(|w| w[1][1] >= w[0][1] - 1e-9),
        "{:?}",
        b.curve
    );
    assert!(b.correction_m > 0.0 && b.correction_m < b.distance_m);
    for f in ["report.md", "report.html", "report.json"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    for p in &r.pictures {
        let img = image::open(out.join(&p.file)).unwrap();
        assert!(img.width() > 0, "{}", p.file);
    }
    let files: Vec<&str> = r.pictures.iter().map(|p| p.file.as_str()).collect();
    for f in [
        "bias.png",
        "top_view.png",
        "sdf_slice.png",
        "similarity_refrigerator.png",
    ] {
        assert!(files.contains(&f), "{f} not in {files:?}");
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for s in [
        "## Stages",
        "## Map vs ground truth",
        "| sdf_mae_m |",
        "![Scene top view",
    ] {
        assert!(md.contains(s), "{s} missing from report.md");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(json["stages"][0]["name"], "scene");
    assert_eq!(json["stages"][0]["status"], "done");
    assert!(json["map_eval"]["nav_iou"].is_number());

    // The env's map expert with the same recipe and store gets the demo's map: no training.
    env_reuses_the_demo_map(&config, &cache, &t.key);

    // Rerun: capture and map come from the cache, the numbers are the same.
    let out2 = dir.path().join("report2");
    let r2 = run(&config, kitchen(), &out2, &cache);
    assert_eq!(status(&r2, "capture"), &StageStatus::Cached);
    assert_eq!(status(&r2, "train map"), &StageStatus::Cached);
    assert!(r2.capture.as_ref().unwrap().cached);
    assert!(r2.training.as_ref().unwrap().cached);
    assert_eq!(r2.map_eval, r.map_eval);
    assert_eq!(r2.training.as_ref().unwrap().key, t.key);
    assert!(
        r2.stage(Stage::Capture).unwrap().notes[0].contains("reusing"),
        "the rerun says so"
    );

    // One more step: the capture is reused, the map is trained again.
    let more = DemoConfig {
        map: MapConfig {
            steps: 4,
            ..config.map.clone()
        },
        ..config.clone()
    };
    let r3 = run(&more, kitchen(), &dir.path().join("report3"), &cache);
    assert_eq!(status(&r3, "capture"), &StageStatus::Cached);
    assert_eq!(status(&r3, "train map"), &StageStatus::Done);
    assert_ne!(r3.training.as_ref().unwrap().key, t.key);
}

/// An env on the same scene whose `[expert]` table holds the demo's capture and map configs,
/// with the demo's store as its cache: its map is the demo's stored one.
fn env_reuses_the_demo_map(config: &DemoConfig, store: &Path, demo_key: &str) {
    use usanet::env::{EnvSpec, ExpertSource, ExpertSpec, SceneContext};
    let mut spec = EnvSpec::find("LangNav-v0", &EnvSpec::shipped_dir()).unwrap();
    spec.encoder = config.encoder.clone();
    spec.expert = ExpertSpec {
        source: ExpertSource::Map,
        capture: config.capture.clone(),
        map: config.map.clone(),
        cache_dir: Some(store.to_path_buf()),
        map_dir: None,
    };
    let scene = usanet::scene::load_scene(&kitchen(), None).unwrap();
    let ctx = SceneContext::from_scene(scene, &spec).unwrap();
    // A 3-step map may leave the expert no path; the map itself is what is compared.
    let _ = ctx.expert_planner();
    let entry = ctx.map_cache().expect("the env built its map");
    assert!(entry.reused, "the env trained its own map: {entry:?}");
    assert_eq!(entry.key, demo_key);
    assert!(entry.dir.starts_with(store), "{entry:?}");
}

#[test]
fn a_missing_scene_fails_its_stage_and_the_rest_say_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let r = run(
        &tiny(),
        dir.path().join("nowhere.glb"),
        &out,
        &dir.path().join("cache"),
    );
    let reason = status(&r, "scene").reason().unwrap();
    assert!(reason.contains("nowhere.glb"), "{reason}");
    assert!(matches!(status(&r, "scene"), StageStatus::Failed { .. }));
    for name in ["capture", "train map", "map eval", "paths", "pictures"] {
        assert!(
            matches!(status(&r, name), StageStatus::Skipped { .. }),
            "{name}: {:?}",
            status(&r, name)
        );
    }
    // Stages that do not need the scene still run.
    assert_eq!(status(&r, "bias curve"), &StageStatus::Done);
    assert_eq!(status(&r, "text encoder"), &StageStatus::Done);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("skipped: needs the scene"), "{md}");
    assert!(md.contains("| scene | failed |"), "{md}");
}
