//! The agent that maps as it goes: its config errors, the online map's SDF against the exact
//! field as frames arrive, a goal reached without contact, determinism across thread counts.

use std::sync::Arc;

use usanet::agent::{MappingAgent, MappingAgentConfig, OnlineMapper};
use usanet::env::{EnvSpec, NavEnv, ResetOptions, SceneContext};
use usanet::map::ObjectInfo;
use usanet::math::Vec3;
use usanet::scene::{GroundTruth, Scene};

use crate::common::{ring_frames, scene_of_boxes};

/// A 6 m x 6 m room (floor at z = 0, walls 2 m high) with a sofa, a chest and a half wall
/// between them.
fn room() -> Scene {
    let v = Vec3::new;
    scene_of_boxes(&[
        ("floor", v(-3.0, -3.0, -0.05), v(3.0, 3.0, 0.0)),
        ("wall", v(-3.1, -3.0, 0.0), v(-3.0, 3.0, 2.0)),
        ("wall", v(3.0, -3.0, 0.0), v(3.1, 3.0, 2.0)),
        ("wall", v(-3.0, -3.1, 0.0), v(3.0, -3.0, 2.0)),
        ("wall", v(-3.0, 3.0, 0.0), v(3.0, 3.1, 2.0)),
        ("wall", v(-0.1, -3.0, 0.0), v(0.1, 0.5, 2.0)),
        ("sofa", v(1.8, -2.8, 0.0), v(2.8, -1.6, 0.8)),
        ("chest", v(-2.8, 2.0, 0.0), v(-2.2, 2.8, 0.7)),
    ])
}

fn room_env(seed: u64) -> NavEnv {
    let mut spec = EnvSpec {
        id: "AgentRoom-test".into(),
        ..EnvSpec::default()
    };
    spec.expert.source = usanet::env::ExpertSource::GroundTruth;
    spec.sensor.width = 64;
    spec.sensor.height = 48;
    spec.sensor.class = true;
    spec.max_episode_steps = 300;
    let spec = spec.with_seed(seed);
    let ctx = SceneContext::from_scene(room(), &spec).unwrap();
    NavEnv::with_context(spec, ctx, usanet::env::default_encoder().unwrap())
}

/// A small, fast agent config for tests.
fn config(seed: u64) -> MappingAgentConfig {
    let mut c = MappingAgentConfig::default().with_seed(seed);
    c.map.explored.extent_m = 16.0;
    c
}

#[test]
fn a_bad_config_value_names_its_field() {
    let mut c = MappingAgentConfig::default();
    c.explorer.clearance_m = -1.0;
    let e = c.validate().unwrap_err().to_string();
    assert!(
        e.contains("explorer.clearance_m") && e.contains("-1"),
        "{e}"
    );
    let mut c = MappingAgentConfig::default();
    c.map.replay_frames = 1;
    let e = c.validate().unwrap_err().to_string();
    assert!(
        e.contains("map.replay_frames") && e.contains("at least 2"),
        "{e}"
    );
    let mut c = MappingAgentConfig::default();
    c.map.map.samples_per_batch = 0;
    let e = c.validate().unwrap_err().to_string();
    assert!(e.contains("samples_per_batch"), "{e}");
    let c: Result<MappingAgentConfig, _> =
        serde_json::from_str(r#"{"explorer": {"clearance": 0.4}}"#);
    assert!(c.unwrap_err().to_string().contains("clearance"));
}

/// Mean |predicted - exact| SDF over fixed points of the room within 1 m of a surface.
fn sdf_error(mapper: &OnlineMapper, truth: &GroundTruth, points: &[Vec3]) -> f32 {
    let exact = truth.distances(points);
    let pred = mapper.sdf(points).unwrap();
    let mut sum = 0.0;
    let mut n = 0;
    for (e, p) in exact.iter().zip(&pred) {
        if e.distance_m() <= 1.0 {
            sum += (e.signed_distance_m - p).abs();
            n += 1;
        }
    }
    sum / n as f32
}

#[test]
fn the_online_sdf_gets_closer_to_the_exact_field_as_frames_arrive() {
    let scene = room();
    let truth = GroundTruth::new(&scene).unwrap();
    let data = ring_frames(
        &scene,
        &[(1.5, 1.5), (-1.5, 1.5), (1.5, -1.5), (-1.5, -1.5)],
    );
    let objects: Vec<ObjectInfo> = scene.objects.iter().map(ObjectInfo::from).collect();
    let mut mapper = OnlineMapper::new(
        config(3).map,
        objects,
        None,
        usanet::env::default_encoder().unwrap(),
    )
    .unwrap();
    let points: Vec<Vec3> = (0..20)
        .flat_map(|i| (0..20).map(move |j| (i, j)))
        .flat_map(|(i, j)| {
            let (x, y) = (-2.85 + 0.3 * i as f32, -2.85 + 0.3 * j as f32);
            [0.3f32, 1.0].map(|z| Vec3::new(x, y, z))
        })
        .collect();
    let mut errors = Vec::new();
    for (i, f) in data.frames.iter().enumerate() {
        let heading = (i % 8) as f32 * std::f32::consts::FRAC_PI_4;
        mapper.observe(f.clone(), heading, 0.0).unwrap();
        if i == 3 || i == data.frames.len() - 1 {
            errors.push(sdf_error(&mapper, &truth, &points));
        }
    }
    // A few more steps on the full replay (the budget of a few env steps).
    assert_eq!(mapper.frames_seen(), 32);
    let (early, late) = (errors[0], errors[1]);
    eprintln!("online SDF error: after 4 frames {early:.3} m, after 32 frames {late:.3} m");
    assert!(late < 0.75 * early, "{early} -> {late}");
    assert!(late < 0.25, "{late}");
}

/// Runs the agent in the room for one episode; returns (success, collisions, poses).
fn episode(seed: u64, goal: &str) -> (bool, u32, Vec<[u32; 3]>, Vec<u32>) {
    let mut env = room_env(0);
    let opts = ResetOptions {
        goal: Some(goal.into()),
        ..Default::default()
    };
    let (mut obs, _) = env.reset(Some(seed), &opts).unwrap();
    let mut agent =
        MappingAgent::for_episode(&env, &config(seed), usanet::env::default_encoder().unwrap())
            .unwrap();
    let mut poses = Vec::new();
    loop {
        let a = agent.act(&obs).unwrap();
        let s = env.step(&a).unwrap();
        poses.push(s.info.true_pose.map(f32::to_bits));
        obs = s.observation;
        if s.terminated || s.truncated {
            let probe = [Vec3::new(0.5, 0.5, 0.5), Vec3::new(-1.0, 2.0, 1.0)];
            let sdf = agent.mapper().sdf(&probe).unwrap();
            return (
                s.info.success,
                s.info.collisions,
                poses,
                sdf.into_iter().map(f32::to_bits).collect(),
            );
        }
    }
}

#[test]
fn the_agent_finds_the_sofa_in_a_room_it_has_never_seen_without_contact() {
    for seed in [1, 2] {
        let (success, collisions, poses, _) = episode(seed, "go to the sofa");
        assert!(success, "seed {seed}: no success in {} steps", poses.len());
        assert_eq!(collisions, 0, "seed {seed}");
    }
}

#[test]
fn the_agent_is_deterministic_whatever_the_thread_count() {
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| episode(5, "the chest"))
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.2.len(), b.2.len(), "episode lengths differ");
    assert_eq!(a.2, b.2, "trajectories differ");
    assert_eq!(a.3, b.3, "maps differ");
    let _ = Arc::new(());
}
