//! Expert demonstrations (`usanet demos`): recorded on a house split, written and read back,
//! replayed to the same poses, refused when they do not follow.

use usanet::embed::{EncoderConfig, HashedConfig};
use usanet::env::{
    ActionMode, DemonstrationSet, EnvError, EnvSpec, EpisodeSet, ExpertSource, GymAction,
    HouseSplit, NavEnv, record_demonstrations, replay_demonstration,
};

/// Train houses at 24 x 24 pixels, hashed encoder, the expert on the exact scene.
fn env() -> NavEnv {
    let mut spec = EnvSpec::find("LangNavHouses-v0", &EnvSpec::shipped_dir()).unwrap();
    spec.sensor.width = 24;
    spec.sensor.height = 24;
    spec.encoder = EncoderConfig::Hashed(HashedConfig::default());
    spec.expert.source = ExpertSource::GroundTruth;
    spec.scene.houses.as_mut().unwrap().split = HouseSplit::Train;
    NavEnv::new(spec).unwrap()
}

fn record(env: &mut NavEnv, count: usize) -> DemonstrationSet {
    let set = EpisodeSet::generate(env, count, 7).unwrap();
    let mut frames = 0;
    let demos = record_demonstrations(
        env,
        &set,
        7,
        &mut |_, _, obs| {
            assert_eq!(obs.rgb.len(), 24 * 24 * 3);
            frames += 1;
            Ok(())
        },
        &usanet::progress::Silent,
    )
    .unwrap();
    let steps: usize = demos.demonstrations.iter().map(|d| d.actions.len()).sum();
    assert_eq!(
        frames,
        steps + count,
        "one observation per reset and per step"
    );
    demos
}

#[test]
fn the_oracle_expert_succeeds_and_its_demonstrations_replay_to_the_same_poses() {
    let mut env = env();
    let demos = record(&mut env, 3);
    assert_eq!(demos.demonstrations.len(), 3);
    for d in &demos.demonstrations {
        assert!(
            d.success,
            "the oracle expert fails episode {}",
            d.episode.episode_id
        );
        assert!(!d.expert_gave_up);
        assert_eq!(d.poses.len(), d.actions.len() + 1);
        assert_eq!(
            d.actions.last(),
            Some(&GymAction::Index(0)),
            "a successful episode ends with the stop (index 0)"
        );
        // The robot moved: the path is not a standing stop.
        assert_ne!(d.poses.first(), d.poses.last());
    }
    // Written and read back unchanged; the same recording gives the same bytes.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("demos.json.gz");
    demos.write(&path).unwrap();
    let read = DemonstrationSet::read(&path).unwrap();
    assert_eq!(read, demos);
    let again = record(
        &mut usanet::env::NavEnv::new(env.spec().clone()).unwrap(),
        3,
    );
    let path2 = dir.path().join("again.json.gz");
    again.write(&path2).unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        std::fs::read(&path2).unwrap()
    );

    // A fresh env replays every demonstration to the recorded poses.
    let mut fresh = NavEnv::new(env.spec().clone()).unwrap();
    for d in &read.demonstrations {
        replay_demonstration(&mut fresh, d, &mut |_, _| Ok(())).unwrap();
    }
    // One action changed: the replay names the first pose that no longer follows.
    let mut tampered = read.demonstrations[0].clone();
    tampered.actions[0] = match tampered.actions[0] {
        GymAction::Index(2) => GymAction::Index(3),
        _ => GymAction::Index(2),
    };
    match replay_demonstration(&mut fresh, &tampered, &mut |_, _| Ok(())) {
        Err(EnvError::EpisodeFormat { field, .. }) => {
            assert_eq!(field, "demonstrations.poses[1]")
        }
        other => panic!("expected a pose mismatch, got {other:?}"),
    }
}

#[test]
fn stored_observations_are_png_files_per_step() {
    let mut env = env();
    let demos = record(&mut env, 1);
    let dir = tempfile::tempdir().unwrap();
    let written = demos.write_observations(&mut env, dir.path()).unwrap();
    let steps = demos.demonstrations[0].actions.len();
    assert_eq!(written, steps + 1);
    let depth = image::open(dir.path().join("0/0_depth.png")).unwrap();
    assert_eq!((depth.width(), depth.height()), (24, 24));
    assert!(matches!(depth, image::DynamicImage::ImageLuma16(_)));
    let rgb = image::open(dir.path().join(format!("0/{steps}_rgb.png"))).unwrap();
    assert_eq!((rgb.width(), rgb.height()), (24, 24));
}

#[test]
fn malformed_demonstration_files_are_errors_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("d.json");
    std::fs::write(
        &path,
        r#"{"format": "other", "env": "x", "planner": "p", "demonstrations": []}"#,
    )
    .unwrap();
    match DemonstrationSet::read(&path) {
        Err(EnvError::EpisodeFormat { field, .. }) => assert_eq!(field, "format"),
        other => panic!("expected a format error, got {other:?}"),
    }
    std::fs::write(&path, "not json").unwrap();
    match DemonstrationSet::read(&path) {
        Err(EnvError::EpisodeFormat { field, .. }) => assert_eq!(field, "<json>"),
        other => panic!("expected a JSON error, got {other:?}"),
    }
    let mut env = env();
    let mut demos = record(&mut env, 1);
    assert_eq!(demos.action_mode, ActionMode::Discrete);
    // A discrete index in a waypoint env is an action error, not a silent reinterpretation.
    assert!(matches!(
        GymAction::Index(1).action(ActionMode::Waypoint),
        Err(EnvError::InvalidAction(_))
    ));
    demos.demonstrations[0].poses.pop();
    demos.write(&path).unwrap();
    match DemonstrationSet::read(&path) {
        Err(EnvError::EpisodeFormat { field, .. }) => {
            assert_eq!(field, "demonstrations[0].poses")
        }
        other => panic!("expected a poses error, got {other:?}"),
    }
    assert!(matches!(
        DemonstrationSet::read(&dir.path().join("missing.json.gz")),
        Err(EnvError::EpisodesIo { .. })
    ));
}
