//! The navigation environment: motion against rapier, success, rewards, determinism, the
//! vector env, typed errors and the shipped specs.

mod autoreset;
mod demonstrations;
mod episodes;
mod goals;
mod houses;
mod sensors;
mod spaces;

use std::sync::{Arc, OnceLock};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use usanet::env::{
    Action, ActionMode, CollisionMode, DiscreteAction, EnvError, EnvSpec, NavEnv, ResetOptions,
    RolloutPolicy, SceneContext, VecEnv, expert_action, rollout_env,
};
use usanet::math::Vec3;
use usanet::physics::RobotPose;
use usanet::scene::{Mesh, Scene, SceneObject};

use crate::scene::ground_truth::box_mesh;

const FWD: Action = Action::Discrete(DiscreteAction::MoveForward);
const LEFT: Action = Action::Discrete(DiscreteAction::TurnLeft);
const RIGHT: Action = Action::Discrete(DiscreteAction::TurnRight);
const STOP: Action = Action::Discrete(DiscreteAction::Stop);

/// An 8 m x 8 m floor at z = 0, a wall (x in [2, 2.2], 2 m tall) and a chest at
/// x in [-3, -2.5], y in [-0.25, 0.25], 0.8 m tall.
fn room() -> Scene {
    let obj = |id: u32, label: &str, mesh: Mesh| SceneObject {
        name: format!("{label}_{id}"),
        label: label.into(),
        instance_id: id,
        meshes: vec![mesh],
        ..Default::default()
    };
    let floor = Mesh::new(
        vec![
            Vec3::new(-4.0, -4.0, 0.0),
            Vec3::new(4.0, -4.0, 0.0),
            Vec3::new(4.0, 4.0, 0.0),
            Vec3::new(-4.0, 4.0, 0.0),
        ],
        vec![[0, 1, 2], [0, 2, 3]],
    );
    Scene::from_objects(vec![
        obj(1, "floor", floor),
        obj(
            2,
            "wall",
            box_mesh(Vec3::new(2.0, -4.0, 0.0), Vec3::new(2.2, 4.0, 2.0)),
        ),
        obj(
            3,
            "chest",
            box_mesh(Vec3::new(-3.0, -0.25, 0.0), Vec3::new(-2.5, 0.25, 0.8)),
        ),
    ])
}

fn room_spec(mode: ActionMode, collision: CollisionMode) -> EnvSpec {
    let mut spec = EnvSpec {
        id: "Room-test".into(),
        ..EnvSpec::default()
    };
    // The env's mechanics are tested against the exact expert (the map expert has its own
    // tests below).
    spec.expert.source = usanet::env::ExpertSource::GroundTruth;
    spec.sensor.width = 16;
    spec.sensor.height = 16;
    spec.action_mode = mode;
    spec.motion.collision = collision;
    spec
}

/// A robot shut in a closet (beside the wall at x = 2) has no cell that reaches the goal: the
/// goal point is an `Unreachable` error naming the goal and where the robot stands.
#[test]
fn a_robot_shut_off_from_the_goal_gets_an_unreachable_error() {
    let mut scene = room();
    let wall = |id: u32, lo: Vec3, hi: Vec3| SceneObject {
        name: format!("closet_wall_{id}"),
        label: "wall".into(),
        instance_id: id,
        meshes: vec![box_mesh(lo, hi)],
        ..Default::default()
    };
    // A 1.2 m square closet (inside 1.0 m), walls 2 m high.
    let (x0, y0) = (0.0f32, 2.4f32);
    scene.objects.extend([
        wall(
            10,
            Vec3::new(x0 - 0.6, y0 - 0.6, 0.0),
            Vec3::new(x0 + 0.6, y0 - 0.5, 2.0),
        ),
        wall(
            11,
            Vec3::new(x0 - 0.6, y0 + 0.5, 0.0),
            Vec3::new(x0 + 0.6, y0 + 0.6, 2.0),
        ),
        wall(
            12,
            Vec3::new(x0 - 0.6, y0 - 0.5, 0.0),
            Vec3::new(x0 - 0.5, y0 + 0.5, 2.0),
        ),
        wall(
            13,
            Vec3::new(x0 + 0.5, y0 - 0.5, 0.0),
            Vec3::new(x0 + 0.6, y0 + 0.5, 2.0),
        ),
    ]);
    let spec = room_spec(ActionMode::Discrete, CollisionMode::Block);
    let ctx = SceneContext::from_scene(scene, &spec).unwrap();
    let mut env = NavEnv::with_context(spec, ctx, usanet::env::default_encoder().unwrap());
    let opts = ResetOptions {
        goal: Some("go to the chest".into()),
        ..Default::default()
    };
    env.reset(Some(1), &opts).unwrap();
    env.goal_point()
        .expect("a reachable start has a goal point");
    env.set_pose(RobotPose::new(x0, y0, 0.0)).unwrap();
    match env.goal_point() {
        Err(e @ EnvError::Unreachable { .. }) => {
            let text = e.to_string();
            assert!(
                text.contains("`chest`") && text.contains("(0.00, 2.40)"),
                "{text}"
            );
        }
        other => panic!("expected Unreachable, got {other:?}"),
    }
}

fn room_env(mode: ActionMode, collision: CollisionMode) -> NavEnv {
    let spec = room_spec(mode, collision);
    let ctx = SceneContext::from_scene(room(), &spec).unwrap();
    let mut env = NavEnv::with_context(spec, ctx, usanet::env::default_encoder().unwrap());
    let opts = ResetOptions {
        goal: Some("go to the chest".into()),
        ..Default::default()
    };
    env.reset(Some(1), &opts).unwrap();
    env
}

fn apartment() -> (EnvSpec, Arc<SceneContext>) {
    static CTX: OnceLock<(EnvSpec, Arc<SceneContext>)> = OnceLock::new();
    CTX.get_or_init(|| {
        let mut spec = EnvSpec::find("LangNav-v0", &EnvSpec::shipped_dir()).unwrap();
        spec.sensor.width = 32;
        spec.sensor.height = 32;
        let ctx = SceneContext::from_spec(&spec).unwrap();
        (spec, ctx)
    })
    .clone()
}

fn apartment_env(seed: u64) -> NavEnv {
    let (spec, ctx) = apartment();
    NavEnv::with_context(
        spec.with_seed(seed),
        ctx,
        usanet::env::default_encoder().unwrap(),
    )
}

#[test]
fn discrete_actions_move_the_pose_as_specified() {
    let mut env = room_env(ActionMode::Discrete, CollisionMode::Block);
    env.set_pose(RobotPose::new(0.0, 0.0, 0.3)).unwrap();
    let s = env.step(&FWD).unwrap();
    let p = env.pose().unwrap();
    assert!((p.x - 0.25 * 0.3f32.cos()).abs() < 1e-4, "{p:?}");
    assert!((p.y - 0.25 * 0.3f32.sin()).abs() < 1e-4, "{p:?}");
    assert_eq!(s.info.step_contacts, 0);
    assert!((s.info.path_length_m - 0.25).abs() < 1e-4);
    env.step(&LEFT).unwrap();
    let q = env.pose().unwrap();
    assert!((q.yaw - (0.3 + 30f32.to_radians())).abs() < 1e-5);
    assert_eq!((q.x, q.y), (p.x, p.y));
    env.step(&RIGHT).unwrap();
    env.step(&RIGHT).unwrap();
    let r = env.pose().unwrap();
    assert!((r.yaw - (0.3 - 30f32.to_radians())).abs() < 1e-5);
    assert_eq!(s.observation.pose, [p.x, p.y, p.yaw]);
}

#[test]
fn velocity_actions_integrate_a_unicycle() {
    let mut env = room_env(ActionMode::Continuous, CollisionMode::Block);
    env.set_pose(RobotPose::new(0.0, 0.0, 0.0)).unwrap();
    let a = Action::Velocity {
        linear_mps: 0.2,
        angular_radps: 1.0,
        stop: false,
    };
    env.step(&a).unwrap();
    let p = env.pose().unwrap();
    // dt = 1 s: half the turn, 0.2 m along heading 0.5 rad, the other half.
    assert!((p.x - 0.2 * 0.5f32.cos()).abs() < 1e-4, "{p:?}");
    assert!((p.y - 0.2 * 0.5f32.sin()).abs() < 1e-4, "{p:?}");
    assert!((p.yaw - 1.0).abs() < 1e-5);
}

#[test]
fn walls_block_motion_and_contacts_are_counted() {
    let mut env = room_env(ActionMode::Discrete, CollisionMode::Block);
    // Robot radius 0.28: its front is at 1.78, 0.22 m from the wall at x = 2.
    env.set_pose(RobotPose::new(1.5, 0.0, 0.0)).unwrap();
    let s = env.step(&FWD).unwrap();
    let p = env.pose().unwrap();
    assert!(p.x <= 2.0 - 0.28 + 1e-3, "went into the wall: {p:?}");
    assert!(p.x > 1.5 + 0.2, "stopped too early: {p:?}");
    assert!(s.info.step_contacts >= 1);
    assert_eq!(s.info.collisions, 1);
    // Ground truth: rapier sees no penetration at the final pose.
    let ctx = env.context().clone();
    let physics = ctx.physics();
    assert!(!physics.collides_at(p).unwrap());
    // Pushing on does not pass the wall.
    for _ in 0..5 {
        env.step(&FWD).unwrap();
    }
    let q = env.pose().unwrap();
    assert!(q.x <= 2.0 - 0.28 + 1e-3 && !physics.collides_at(q).unwrap());
    assert_eq!(env.info().unwrap().collisions, 6);
}

#[test]
fn sliding_moves_along_the_wall() {
    let mut env = room_env(ActionMode::Discrete, CollisionMode::Slide);
    env.set_pose(RobotPose::new(1.65, 0.0, std::f32::consts::FRAC_PI_4))
        .unwrap();
    let s = env.step(&FWD).unwrap();
    let p = env.pose().unwrap();
    assert!(s.info.step_contacts >= 1);
    assert!(p.x <= 2.0 - 0.28 + 1e-3, "{p:?}");
    // Sliding keeps the tangential part: more y progress than a blocked move would make.
    assert!(
        p.y > 0.25 * std::f32::consts::FRAC_PI_4.sin() * 0.9,
        "{p:?}"
    );
    let mut blocked = room_env(ActionMode::Discrete, CollisionMode::Block);
    blocked
        .set_pose(RobotPose::new(1.65, 0.0, std::f32::consts::FRAC_PI_4))
        .unwrap();
    blocked.step(&FWD).unwrap();
    assert!(blocked.pose().unwrap().y < p.y - 0.05);
}

#[test]
fn stop_near_the_goal_succeeds_and_far_fails() {
    let mut env = room_env(ActionMode::Discrete, CollisionMode::Block);
    // 0.5 m from the chest's +X face (x = -2.5).
    env.set_pose(RobotPose::new(-2.0, 0.0, 0.0)).unwrap();
    assert!((env.info().unwrap().distance_to_goal_m - 0.5).abs() < 0.02);
    let s = env.step(&STOP).unwrap();
    assert!(s.terminated && !s.truncated && s.info.success);
    assert!((s.reward - (2.5 - 0.01)).abs() < 1e-6);
    assert!(matches!(env.step(&FWD), Err(EnvError::NeedsReset(_))));

    let mut env = room_env(ActionMode::Discrete, CollisionMode::Block);
    // 1.2 m from the surface: outside the 1.0 m success distance.
    env.set_pose(RobotPose::new(-1.3, 0.0, 0.0)).unwrap();
    let s = env.step(&STOP).unwrap();
    assert!(s.terminated && !s.info.success);
    assert!((s.reward + 0.01).abs() < 1e-6);
}

#[test]
fn reward_sums_to_geodesic_progress() {
    let mut spec = room_spec(ActionMode::Discrete, CollisionMode::Block);
    spec.reward.time_penalty = 0.0;
    spec.reward.collision_penalty = 0.0;
    spec.reward.success_bonus = 0.0;
    let ctx = SceneContext::from_scene(room(), &spec).unwrap();
    let mut env = NavEnv::with_context(spec, ctx, usanet::env::default_encoder().unwrap());
    let opts = ResetOptions {
        goal: Some("the chest".into()),
        ..Default::default()
    };
    env.reset(Some(3), &opts).unwrap();
    env.set_pose(RobotPose::new(1.0, 0.5, std::f32::consts::PI))
        .unwrap();
    let start = env.info().unwrap().geodesic_distance_m.unwrap();
    // Open floor: the geodesic distance is the straight distance to the region (chest face at
    // x = -2.5 plus 1 m), up to grid discretisation.
    let straight = 1.0 - (-2.5 + 1.0);
    assert!((start - straight).abs() < 0.25, "{start} vs {straight}");
    let mut total = 0.0f64;
    for a in [FWD, FWD, LEFT, FWD, RIGHT, RIGHT, FWD, FWD, FWD] {
        total += f64::from(env.step(&a).unwrap().reward);
    }
    let end = env.info().unwrap().geodesic_distance_m.unwrap();
    assert!((total - f64::from(start - end)).abs() < 1e-4);
    assert!(
        start - end > 0.5,
        "moved towards the goal: {start} -> {end}"
    );
}

#[test]
fn observations_are_in_range() {
    let mut env = apartment_env(0);
    let (o, info) = env.reset(Some(5), &ResetOptions::default()).unwrap();
    assert_eq!(o.rgb.len(), 32 * 32 * 3);
    assert_eq!(o.depth_m.len(), 32 * 32);
    assert_eq!(o.goal_embedding.len(), 384);
    assert!(
        o.depth_m
            .iter()
            .all(|d| d.is_finite() && *d >= 0.0 && *d <= 5.0)
    );
    assert!(o.depth_m.iter().any(|d| *d > 0.0));
    assert!(!info.goal_text.is_empty());
    let label = info.goal_label.replace('_', " ");
    assert!(
        info.goal_text.contains(&label) || info.goal_text.starts_with("find the"),
        "{info:?}"
    );
    for s in ["wall", "floor", "ceiling"] {
        assert_ne!(info.goal_label, s);
    }
    // The start is free (rapier) and not already a success.
    let pose = env.pose().unwrap();
    assert!(!env.context().physics().collides_at(pose).unwrap());
    assert!(info.distance_to_goal_m > 1.0);
}

fn random_rollout(env: &mut NavEnv, seed: u64, steps: usize) -> Vec<String> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut log = Vec::new();
    let (o, info) = env.reset(Some(seed), &ResetOptions::default()).unwrap();
    log.push(format!("{:?}{:?}", o, info));
    for _ in 0..steps {
        let a = Action::Discrete(DiscreteAction::from_index(rng.random_range(1..4)).unwrap());
        let s = env.step(&a).unwrap();
        log.push(format!(
            "{:?}{}{:?}",
            s.observation,
            s.reward.to_bits(),
            s.info
        ));
        if s.terminated || s.truncated {
            break;
        }
    }
    log
}

#[test]
fn same_seed_is_bit_identical() {
    let a = random_rollout(&mut apartment_env(0), 11, 25);
    let b = random_rollout(&mut apartment_env(99), 11, 25);
    assert_eq!(a, b);
    let c = random_rollout(&mut apartment_env(0), 12, 25);
    assert_ne!(a, c);
}

#[test]
fn vec_env_equals_n_single_envs() {
    let (mut spec, ctx) = apartment();
    spec.max_episode_steps = 6;
    let n = 3;
    let enc = usanet::env::default_encoder().unwrap();
    let mut vec = VecEnv::with_context(spec.clone(), ctx.clone(), enc.clone(), n);
    let mut singles: Vec<NavEnv> = (0..n)
        .map(|i| NavEnv::with_context(spec.clone().with_seed(i as u64), ctx.clone(), enc.clone()))
        .collect();
    let v = vec.reset(Some(40)).unwrap();
    let hw = 32 * 32;
    for (i, env) in singles.iter_mut().enumerate() {
        let (o, info) = env
            .reset(Some(40 + i as u64), &ResetOptions::default())
            .unwrap();
        assert_eq!(&v.rgb[i * hw * 3..(i + 1) * hw * 3], &o.rgb[..]);
        assert_eq!(&v.depth_m[i * hw..(i + 1) * hw], &o.depth_m[..]);
        assert_eq!(v.infos[i], info);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut done = vec![false; n];
    let mut resets = 0;
    for _ in 0..15 {
        let actions: Vec<Action> = (0..n)
            .map(|_| Action::Discrete(DiscreteAction::from_index(rng.random_range(0..4)).unwrap()))
            .collect();
        let v = vec.step(&actions).unwrap();
        for (i, env) in singles.iter_mut().enumerate() {
            let (o, r, te, tr, info) = if done[i] {
                resets += 1;
                let (o, info) = env.reset(None, &ResetOptions::default()).unwrap();
                (o, 0.0, false, false, info)
            } else {
                let s = env.step(&actions[i]).unwrap();
                (s.observation, s.reward, s.terminated, s.truncated, s.info)
            };
            done[i] = te || tr;
            assert_eq!(&v.rgb[i * hw * 3..(i + 1) * hw * 3], &o.rgb[..]);
            assert_eq!(&v.depth_m[i * hw..(i + 1) * hw], &o.depth_m[..]);
            assert_eq!(&v.pose[i * 3..(i + 1) * 3], &o.pose[..]);
            assert_eq!(v.reward[i].to_bits(), r.to_bits());
            assert_eq!((v.terminated[i], v.truncated[i]), (te, tr));
            assert_eq!(v.infos[i], info);
        }
    }
    assert!(resets > 0, "auto-reset was exercised");
    assert!(matches!(vec.step(&[FWD]), Err(EnvError::BatchSize { .. })));
}

#[test]
fn bad_actions_are_typed_errors() {
    let mut env = room_env(ActionMode::Continuous, CollisionMode::Block);
    let before = env.pose().unwrap();
    for a in [
        Action::Velocity {
            linear_mps: f32::NAN,
            angular_radps: 0.0,
            stop: false,
        },
        Action::Velocity {
            linear_mps: 0.5,
            angular_radps: 0.0,
            stop: false,
        },
        Action::Velocity {
            linear_mps: 0.0,
            angular_radps: -2.5,
            stop: false,
        },
        FWD,
    ] {
        assert!(
            matches!(env.step(&a), Err(EnvError::InvalidAction(_))),
            "{a:?}"
        );
    }
    assert_eq!(
        env.pose().unwrap(),
        before,
        "a rejected action changes nothing"
    );
    assert!(DiscreteAction::from_index(7).is_err());
    let spec = room_spec(ActionMode::Discrete, CollisionMode::Block);
    let ctx = SceneContext::from_scene(room(), &spec).unwrap();
    let mut fresh = NavEnv::with_context(spec, ctx, usanet::env::default_encoder().unwrap());
    assert!(matches!(fresh.step(&FWD), Err(EnvError::NeedsReset(_))));
    let unknown = ResetOptions {
        goal: Some("go to the spaceship".into()),
        ..Default::default()
    };
    assert!(matches!(
        fresh.reset(Some(0), &unknown),
        Err(EnvError::UnresolvedGoal { .. })
    ));
}

#[test]
fn every_shipped_spec_loads() {
    let specs = EnvSpec::all_in(&EnvSpec::shipped_dir()).unwrap();
    let ids: Vec<&str> = specs.iter().map(|s| s.id.as_str()).collect();
    for id in ["LangNav-v0", "LangNavContinuous-v0", "LangNavCustom-v0"] {
        assert!(ids.contains(&id), "{ids:?}");
    }
    for s in &specs {
        if let Some(p) = &s.scene.path {
            assert!(p.exists(), "{}: scene {} missing", s.id, p.display());
        }
    }
    // The custom-scene env defaults to the shipped kitchen; without any scene it is a typed
    // error.
    let mut custom = EnvSpec::find("usanet/LangNavCustom-v0", &EnvSpec::shipped_dir()).unwrap();
    assert!(
        custom
            .scene
            .path
            .as_ref()
            .is_some_and(|p| p.ends_with("kitchen_2.scene_dataset_config.json"))
    );
    custom.scene.path = None;
    assert!(matches!(
        NavEnv::new(custom),
        Err(EnvError::MissingScene { .. })
    ));
    // Bad values name the field.
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "id = \"x\"\n[motion]\nforward_m = -1.0\n").unwrap();
    let e = EnvSpec::from_file(&bad).unwrap_err().to_string();
    assert!(e.contains("motion.forward_m"), "{e}");
    std::fs::write(&bad, "id = \"x\"\n[sensor]\nwidht = 3\n").unwrap();
    let e = EnvSpec::from_file(&bad).unwrap_err().to_string();
    assert!(e.contains("widht"), "{e}"); // A file without an id is an error naming the file, not LangNav-v0 with defaults.
    for text in ["[sensor]\nwidth = 64\n", "id = 3\n"] {
        std::fs::write(&bad, text).unwrap();
        let e = EnvSpec::from_file(&bad).unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains("`id"), "{e}");
    }
}

#[test]
fn expert_follows_the_grid_plan_to_success() {
    let mut successes = 0;
    for seed in 0..3u64 {
        let mut env = apartment_env(seed);
        env.reset(Some(seed), &ResetOptions::default()).unwrap();
        let ctx = env.context().clone();
        let planner = ctx.grid_planner(env.spec()).unwrap();
        let mut ok = false;
        for _ in 0..300 {
            let info = env.info().unwrap().clone();
            let at_goal = info.distance_to_goal_m <= 1.0;
            let path = env.plan(&planner).unwrap();
            let a = expert_action(
                ActionMode::Discrete,
                &env.spec().motion,
                env.pose().unwrap(),
                &path,
                at_goal,
            );
            let s = env.step(&a).unwrap();
            if s.terminated || s.truncated {
                ok = s.info.success;
                break;
            }
        }
        successes += usize::from(ok);
    }
    assert!(successes >= 2, "expert succeeded {successes}/3");
}

#[test]
fn custom_scene_from_real_assets() {
    let candidates = [
        "habitat-sim/data/test_assets/scenes/simple_room.glb",
        "webxr-samples/media/gltf/garage/garage.gltf",
        "webxr-samples/media/gltf/home-theater/home-theater.gltf",
    ];
    let mut stepped = 0;
    for rel in candidates {
        let Some(path) = crate::common::real_scene(rel) else {
            continue;
        };
        let mut spec = EnvSpec::find("LangNavCustom-v0", &EnvSpec::shipped_dir())
            .unwrap()
            .with_scene(path, None);
        spec.sensor.width = 16;
        spec.sensor.height = 16;
        let ctx = SceneContext::from_spec(&spec).unwrap();
        eprintln!("{rel}: goal labels {:?}", ctx.labels());
        let mut env =
            NavEnv::with_context(spec, ctx.clone(), usanet::env::default_encoder().unwrap());
        match env.reset(Some(0), &ResetOptions::default()) {
            Ok((o, _)) => {
                assert!(o.depth_m.iter().all(|d| d.is_finite() && *d >= 0.0));
                for _ in 0..5 {
                    env.step(&FWD).unwrap();
                    let p = env.pose().unwrap();
                    assert!(!ctx.physics().collides_at(p).unwrap(), "{rel}: {p:?}");
                }
                stepped += 1;
            }
            // One merged mesh (a whole room as one object) leaves no start outside the goal
            // region: a typed error, not a panic.
            Err(
                EnvError::NoStart { .. }
                | EnvError::Unreachable { from: None, .. }
                | EnvError::UnknownGoal { .. },
            ) => {
                eprintln!("{rel}: no goal episode possible (merged mesh)");
            }
            Err(e) => panic!("{rel}: {e}"),
        }
    }
    eprintln!("stepped in {stepped} real scenes");
}

#[test]
fn rollout_expert_succeeds_and_random_truncates() {
    // Expert over the exact field in the room: reaches the chest every time; SPL in (0.5, 1].
    let mut env = room_env(ActionMode::Discrete, CollisionMode::Block);
    let bar = usanet::progress::Silent;
    let r = rollout_env(&mut env, RolloutPolicy::Expert, 3, 5, &bar).unwrap();
    assert_eq!(r.rows.len(), 3);
    assert_eq!(r.success, 1.0, "{r:?}");
    assert!(r.spl > 0.5 && r.spl <= 1.0, "{r:?}");
    assert!(
        r.rows.iter().all(|row| row.goal_text.contains("chest")),
        "{r:?}"
    );
    assert_eq!(r.collision_rate, 0.0, "{r:?}");
    // Random never stops: every episode runs to max_episode_steps, no success, SPL 0.
    let mut spec = room_spec(ActionMode::Discrete, CollisionMode::Block);
    spec.max_episode_steps = 12;
    let ctx = SceneContext::from_scene(room(), &spec).unwrap();
    let mut env = NavEnv::with_context(spec, ctx, usanet::env::default_encoder().unwrap());
    let r = rollout_env(&mut env, RolloutPolicy::Random, 4, 0, &bar).unwrap();
    assert_eq!(r.success, 0.0);
    assert_eq!(r.spl, 0.0);
    assert!(r.rows.iter().all(|row| row.steps == 12), "{r:?}");
    assert_eq!(r.mean_steps, 12.0);
    let json = serde_json::to_value(&r).unwrap();
    for key in ["success", "spl", "collision_rate", "rows"] {
        assert!(json.get(key).is_some(), "{key} missing in {json}");
    }
}

#[test]
fn rollout_from_a_spec_in_the_apartment() {
    let mut spec = EnvSpec::find("LangNav-v0", &EnvSpec::shipped_dir()).unwrap();
    // The shipped spec's expert plans on the scene's map by default; this test of the
    // rollout from a spec uses the oracle (the map expert has its own test).
    assert_eq!(spec.expert.source, usanet::env::ExpertSource::Map);
    spec.expert.source = usanet::env::ExpertSource::GroundTruth;
    spec.sensor.width = 16;
    spec.sensor.height = 16;
    let r = usanet::env::rollout(&spec, RolloutPolicy::Expert, 2, 0).unwrap();
    assert_eq!(r.env, "LangNav-v0");
    assert_eq!(r.episodes, 2);
    assert!(r.success >= 0.5, "{r:?}");
}

#[test]
fn observed_pose_carries_the_spec_pose_noise() {
    let stats = |noise: &str| {
        let mut spec = room_spec(ActionMode::Discrete, CollisionMode::Block);
        spec.sensor.noise = noise.into();
        let ctx = SceneContext::from_scene(room(), &spec).unwrap();
        let mut env = NavEnv::with_context(spec, ctx, usanet::env::default_encoder().unwrap());
        let opts = ResetOptions {
            goal: Some("go to the chest".into()),
            ..Default::default()
        };
        let (o, info) = env.reset(Some(3), &opts).unwrap();
        let mut errs = vec![(o.pose, info.true_pose)];
        for _ in 0..300 {
            let s = env.step(&LEFT).unwrap();
            let p = env.pose().unwrap();
            assert_eq!(s.info.true_pose, [p.x, p.y, p.yaw]);
            assert_eq!(s.info.reported_pose, s.observation.pose);
            errs.push((s.observation.pose, s.info.true_pose));
        }
        let n = errs.len() as f64;
        let rms = |k: usize| {
            (errs
                .iter()
                .map(|(o, t)| {
                    let d = f64::from(usanet::physics::wrap_angle(o[k] - t[k]));
                    d * d
                })
                .sum::<f64>()
                / n)
                .sqrt()
        };
        (rms(0), rms(1), rms(2))
    };
    // No noise: the observation is the true pose, exactly.
    assert_eq!(stats("none"), (0.0, 0.0, 0.0));
    // RealSense preset: 1 cm per axis, 0.5 degrees per rotation component, no drift.
    let (x, y, yaw) = stats("realsense");
    for v in [x, y] {
        assert!((0.008..0.012).contains(&v), "translation rms {v}");
    }
    let deg = yaw.to_degrees();
    assert!((0.4..0.6).contains(&deg), "yaw rms {deg} degrees");
}

#[test]
fn reset_options_choose_the_scene_and_the_goal() {
    let Some(room_glb) =
        crate::common::real_scene("habitat-sim/data/test_assets/scenes/simple_room.glb")
    else {
        return;
    };
    let mut env = room_env(ActionMode::Discrete, CollisionMode::Block);
    assert_eq!(env.context().labels(), vec!["chest".to_string()]);
    let opts = ResetOptions {
        scene: Some(room_glb.clone()),
        goal: Some("go to the cube".into()),
        ..Default::default()
    };
    let (o, info) = env.reset(Some(0), &opts).unwrap();
    assert_eq!(env.context().labels(), vec!["cube".to_string()]);
    assert_eq!(info.goal_text, "go to the cube");
    assert_eq!(info.goal_label, "cube");
    assert!(o.depth_m.iter().any(|d| *d > 0.0));
    // The scene stays: a plain reset samples a goal of the new scene.
    let (_, info) = env.reset(Some(1), &ResetOptions::default()).unwrap();
    assert_eq!(info.goal_label, "cube");
    // An unknown goal is a typed error naming the scene's labels; the env stays usable.
    let bad = ResetOptions {
        goal: Some("go to the piano".into()),
        ..Default::default()
    };
    match env.reset(Some(0), &bad) {
        Err(EnvError::UnresolvedGoal { goal, source }) => {
            assert_eq!(goal, "go to the piano");
            assert!(source.to_string().contains("cube"), "{source}");
        }
        other => panic!("expected UnresolvedGoal, got {other:?}"),
    }
    // A named scene of a dataset (the shipped apartment, Habitat format).
    let apartment =
        EnvSpec::shipped_dir().join("../assets/apartment/apartment_1.scene_dataset_config.json");
    let opts = ResetOptions {
        scene: Some(apartment.clone()),
        scene_name: Some("apartment_1".into()),
        goal: Some("find the shoe rack".into()),
        ..Default::default()
    };
    let (_, info) = env.reset(Some(0), &opts).unwrap();
    assert_eq!(info.goal_label, "shoe rack");
    assert!(env.context().labels().len() > 5);
    // A scene that does not load is an error, not a panic.
    let missing = ResetOptions {
        scene: Some("/nonexistent/scene.glb".into()),
        ..Default::default()
    };
    assert!(env.reset(Some(0), &missing).is_err());
    // The vector env switches every env (scene loaded once); env i equals a single env.
    let mut vec = VecEnv::with_context(
        room_spec(ActionMode::Discrete, CollisionMode::Block),
        SceneContext::from_scene(
            room(),
            &room_spec(ActionMode::Discrete, CollisionMode::Block),
        )
        .unwrap(),
        usanet::env::default_encoder().unwrap(),
        2,
    );
    let opts = ResetOptions {
        scene: Some(room_glb),
        ..Default::default()
    };
    let v = vec.reset_with(Some(7), &opts).unwrap();
    assert!(v.infos.iter().all(|i| i.goal_label == "cube"));
    let mut single = room_env(ActionMode::Discrete, CollisionMode::Block);
    let (o, _) = single.reset(Some(8), &opts).unwrap();
    assert_eq!(&v.rgb[o.rgb.len()..], &o.rgb[..]);
}

#[test]
fn shipped_specs_and_the_default_spec_encode_goals_with_minilm() {
    let specs = EnvSpec::all_in(&EnvSpec::shipped_dir()).unwrap();
    assert!(specs.len() >= 4);
    for spec in specs.iter().chain([&EnvSpec::default()]) {
        assert!(
            matches!(&spec.encoder, usanet::embed::EncoderConfig::MiniLm(c) if c.fetch_if_missing),
            "{}: {:?}",
            spec.id,
            spec.encoder
        );
        assert!(usanet::env::encoder_warning(&spec.id, &spec.encoder).is_none());
    }
}

#[test]
fn encoder_is_chosen_in_the_spec_file() {
    let dir = std::env::temp_dir().join(format!("usanet-env-encoder-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let empty = dir.join("no-model");
    std::fs::create_dir_all(&empty).unwrap();
    let file = dir.join("Enc-v0.toml");
    std::fs::write(
        &file,
        format!(
            "id = \"Enc-v0\"\n[scene]\npath = \"{}\"\nname = \"apartment_1\"\n[encoder]\ntype = \"minilm\"\nmodel_dir = \"{}\"\nfetch_if_missing = false\n",
            EnvSpec::shipped_dir()
                .join("../assets/apartment/apartment_1.scene_dataset_config.json")
                .display(),
            empty.display()
        ),
    )
    .unwrap();
    let spec = EnvSpec::from_file(&file).unwrap();
    assert!(matches!(
        spec.encoder,
        usanet::embed::EncoderConfig::MiniLm(_)
    ));
    // No model files: a clear error that names the fetch command (and nothing is downloaded).
    let e = NavEnv::new(spec).unwrap_err();
    assert!(matches!(e, EnvError::EncoderModelMissing { .. }), "{e}");
    assert!(e.to_string().contains("usanet models fetch"), "{e}");
    // A bad encoder type names the field.
    std::fs::write(&file, "id = \"Enc-v0\"\n[encoder]\ntype = \"bert\"\n").unwrap();
    let e = EnvSpec::from_file(&file).unwrap_err().to_string();
    assert!(e.contains("encoder") || e.contains("bert"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn minilm_goal_embedding_matches_golden() {
    let files = usanet::embed::ModelFiles::locate().unwrap();
    if !files.is_complete() {
        // CI fetches the model and sets USANET_REQUIRE_MODEL: there the skip is a failure.
        assert!(
            std::env::var_os("USANET_REQUIRE_MODEL").is_none(),
            "USANET_REQUIRE_MODEL is set but the MiniLM files are missing"
        );
        eprintln!("SKIPPED: MiniLM model files absent (run `usanet models fetch`)");
        return;
    }
    let Some(shared) = crate::common::shared_dir() else {
        return;
    };
    let golden: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(shared.join("golden/minilm_embeddings.json")).unwrap(),
    )
    .unwrap();
    let want: Vec<f32> = golden["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["text"] == "potted plant")
        .unwrap()["embedding"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap() as f32)
        .collect();
    let (mut spec, ctx) = apartment();
    spec.encoder = usanet::embed::EncoderConfig::MiniLm(Default::default());
    let enc = usanet::env::encoder_for(&spec.id, &spec.encoder).unwrap();
    let mut env = NavEnv::with_context(spec, ctx, enc);
    let opts = ResetOptions {
        goal: Some("potted plant".into()),
        ..Default::default()
    };
    let (o, _) = env.reset(Some(0), &opts).unwrap();
    assert_eq!(o.goal_embedding.len(), 384);
    let cos = usanet::embed::cosine_similarity(&o.goal_embedding, &want);
    assert!(cos > 0.9999, "cosine to the golden vector {cos}");
}

fn waypoint(x_m: f32, y_m: f32) -> Action {
    Action::Waypoint {
        x_m,
        y_m,
        stop: false,
    }
}

#[test]
fn waypoint_actions_turn_then_drive_at_the_stretch_limits() {
    let mut env = room_env(ActionMode::Waypoint, CollisionMode::Slide);
    env.set_pose(RobotPose::new(0.0, 0.0, 0.0)).unwrap();
    let s = env.step(&waypoint(0.0, 1.5)).unwrap();
    let p = env.pose().unwrap();
    assert!(p.x.abs() < 1e-3 && (p.y - 1.5).abs() < 1e-3, "{p:?}");
    assert!((p.yaw - std::f32::consts::FRAC_PI_2).abs() < 1e-5, "{p:?}");
    assert_eq!(s.info.step_contacts, 0);
    assert!((s.info.path_length_m - 1.5).abs() < 1e-3);
    // A quarter turn at 1.9 rad/s, then 1.5 m at 0.3 m/s.
    let t = std::f32::consts::FRAC_PI_2 / 1.9 + 1.5 / 0.3;
    assert!(
        (s.info.sim_time_s - t).abs() < 1e-3,
        "{} vs {t}",
        s.info.sim_time_s
    );
    // Through the wall (x in [2, 2.2]): stops at the contact, even though the spec slides.
    env.set_pose(RobotPose::new(0.0, 0.0, 0.0)).unwrap();
    let s = env.step(&waypoint(3.0, 0.5)).unwrap();
    let p = env.pose().unwrap();
    assert!(s.info.step_contacts > 0, "{:?}", s.info);
    let r = env.spec().robot.bounding_radius_m();
    assert!(p.x < 2.0 && p.x > 2.0 - r - 0.2, "{p:?}");
    // On the straight line to the target: no sliding along the wall.
    assert!((p.y / p.x - 0.5 / 3.0).abs() < 1e-3, "{p:?}");
    assert!(!env.context().physics().collides_at(p).unwrap());
}

#[test]
fn bad_waypoints_are_typed_errors_and_change_nothing() {
    let mut env = room_env(ActionMode::Waypoint, CollisionMode::Block);
    env.set_pose(RobotPose::new(0.0, 0.0, 0.0)).unwrap();
    for (a, what) in [
        (waypoint(9.0, 0.0), "bounds"),
        (waypoint(f32::NAN, 0.0), "finite"),
        (waypoint(0.0, f32::INFINITY), "finite"),
        (
            Action::Velocity {
                linear_mps: 0.1,
                angular_radps: 0.0,
                stop: false,
            },
            "waypoint action",
        ),
        (FWD, "waypoint action"),
    ] {
        match env.step(&a) {
            Err(EnvError::InvalidAction(m)) => {
                assert!(m.contains(what), "{a:?}: {m}")
            }
            other => panic!("{a:?}: expected InvalidAction, got {other:?}"),
        }
    }
    let p = env.pose().unwrap();
    assert_eq!((p.x, p.y, p.yaw), (0.0, 0.0, 0.0));
    assert_eq!(env.info().unwrap().episode_step, 0);
}

#[test]
fn expert_reaches_the_goal_with_waypoints() {
    let bar = usanet::progress::Silent;
    let mut env = room_env(ActionMode::Waypoint, CollisionMode::Block);
    let r = rollout_env(&mut env, RolloutPolicy::Expert, 3, 2, &bar).unwrap();
    assert_eq!(r.success, 1.0, "{r:?}");
    assert_eq!(r.collision_rate, 0.0, "{r:?}");
    // A smoothed path has few corners: a handful of waypoint steps, not dozens of turns.
    assert!(r.mean_steps < 8.0, "{r:?}");
    let mut env = room_env(ActionMode::Waypoint, CollisionMode::Block);
    let r = rollout_env(&mut env, RolloutPolicy::Random, 2, 2, &bar).unwrap();
    assert_eq!(r.success, 0.0);
    let spec = EnvSpec::find("LangNavWaypoint-v0", &EnvSpec::shipped_dir()).unwrap();
    assert_eq!(spec.action_mode, ActionMode::Waypoint);
}

fn tiny_map_spec(cache: &std::path::Path) -> EnvSpec {
    let mut spec = room_spec(ActionMode::Waypoint, CollisionMode::Block);
    spec.expert = usanet::env::ExpertSpec {
        source: usanet::env::ExpertSource::Map,
        map: usanet::map::MapConfig {
            hidden_width: 64,
            layers: 3,
            samples_per_batch: 512,
            contrastive_samples: 64,
            frames_per_batch: 4,
            points_per_frame: 512,
            learning_rate: 3e-3,
            steps: 600,
            checkpoint_every: 0,
            bias_correction: usanet::map::BiasCorrection::Off,
            ..usanet::map::MapConfig::default()
        },
        capture: usanet::sensor::CaptureConfig {
            frames: 24,
            width: 48,
            height: 36,
            noise: usanet::sensor::NoiseConfig::none(),
            ..Default::default()
        },
        cache_dir: Some(cache.to_path_buf()),
        ..Default::default()
    };
    spec
}

#[test]
fn map_expert_is_trained_once_cached_and_close_to_the_truth() {
    let cache = tempfile::tempdir().unwrap();
    let spec = tiny_map_spec(cache.path());
    let ctx = SceneContext::from_scene(room(), &spec).unwrap();
    // The map is trained on the expert's first use, not when the env is built.
    assert!(ctx.map_cache().is_none());
    assert!(ctx.expert_planner_name().contains("USA-Net map"));
    ctx.expert_planner().unwrap();
    let entry = ctx.map_cache().unwrap().clone();
    assert!(!entry.reused);
    assert_eq!(entry.key.len(), 16);
    assert!(entry.dir.starts_with(cache.path()) && entry.dir.join("map.json").is_file());
    // Same scene content and configs: the entry is reused, and it is the same map.
    let again = SceneContext::from_scene(room(), &spec).unwrap();
    again.expert_planner().unwrap();
    assert!(again.map_cache().unwrap().reused);
    assert_eq!(again.map_cache().unwrap().key, entry.key);
    assert_eq!(
        again.expert_planner().unwrap().grid().data,
        ctx.expert_planner().unwrap().grid().data
    );
    // A map folder named in the spec is planned on as it is: no training, the same grid.
    let mut named = spec.clone();
    named.expert.map_dir = Some(entry.dir.clone());
    named.expert.cache_dir = Some(cache.path().join("unused"));
    let from_dir = SceneContext::from_scene(room(), &named).unwrap();
    assert_eq!(
        from_dir.expert_planner().unwrap().grid().data,
        ctx.expert_planner().unwrap().grid().data
    );
    assert_eq!(from_dir.map_cache().unwrap().key, "map_dir");
    assert!(!cache.path().join("unused").exists());
    // A folder that holds no map is an error that names it, not a training run.
    named.expert.map_dir = Some(cache.path().join("no-such-map"));
    let e = SceneContext::from_scene(room(), &named)
        .unwrap()
        .expert_planner()
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("no-such-map"), "{e}");
    // The store holds the scan and the map, one entry each, under the recipe's keys; the
    // key follows the map config and the scene content.
    for kind in ["captures", "maps"] {
        let entries: Vec<_> = std::fs::read_dir(cache.path().join(kind))
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .filter(|n| !n.to_string_lossy().starts_with('.'))
            .collect();
        assert_eq!(entries.len(), 1, "{kind}: {entries:?}");
    }
    let key_of = |s: &EnvSpec, scene: &usanet::scene::Scene| {
        let recipe = s.expert.recipe(&s.encoder);
        let scan = recipe.scan_key(scene).unwrap();
        recipe.map_key(&scan).unwrap().short().to_string()
    };
    assert_eq!(key_of(&spec, &room()), entry.key);
    let mut other = spec.clone();
    other.expert.map.seed = 1;
    assert_ne!(key_of(&other, &room()), entry.key);
    let mut moved = room();
    moved.objects[2].meshes[0].positions[0].x += 0.01;
    assert_ne!(key_of(&spec, &moved), entry.key);
    // Inside the scanned room (x < 2 m, the wall's near side), the map's occupancy grid
    // agrees with the exact one at the same clearance (the map expert keeps the grid
    // planner's 5 cm buffer, the env grid none) on most cells.
    let (lo, hi) = ctx.physics().bounds();
    let exact = usanet::plan::GridPlanner::new(
        ctx.field(),
        usanet::math::Vec2::new(lo.x, lo.y),
        usanet::math::Vec2::new(hi.x, hi.y),
        ctx.floor_z(),
        usanet::plan::GridPlannerConfig {
            cell_m: spec.task.grid_cell_m,
            robot_radius_m: spec.robot.bounding_radius_m(),
            ..usanet::plan::GridPlannerConfig::default()
        },
    )
    .unwrap();
    let g = exact.grid();
    let on_map = ctx.expert_planner().unwrap().grid();
    assert_eq!(g.data.len(), on_map.data.len());
    // Cells the scan saw (some voxel of their column hit or crossed by a ray): the rest of the
    // open 8 m floor is unknown to the map, and planned as blocked.
    let observed = usanet::map::ObservedSpace::load(&entry.dir)
        .unwrap()
        .unwrap();
    let seen = |c: usanet::math::Vec2| {
        let bins = observed.config.bins();
        observed.index_at(c).is_some_and(|k| {
            (0..bins).any(|b| observed.hits[k * bins + b] + observed.misses[k * bins + b] > 0)
        })
    };
    let (mut agree, mut total, mut false_free, mut false_occ) = (0usize, 0usize, 0usize, 0usize);
    for i in 0..g.data.len() {
        let c = g.cell_center(g.cell_of_index(i));
        if c.x >= 2.0 || !seen(c) {
            continue;
        }
        total += 1;
        match (g.data[i], on_map.data[i]) {
            (a, b) if a == b => agree += 1,
            (true, false) => false_free += 1,
            _ => false_occ += 1,
        }
    }
    let frac = agree as f64 / total as f64;
    eprintln!(
        "map grid agrees with the exact grid on {:.1}% of {total} observed room cells \
         ({false_free} falsely free, {false_occ} falsely occupied)",
        100.0 * frac
    );
    // A 600-step map of a 24-frame 48x36 scan: where its SDF is unsure and the scan did not
    // look, the expert stays off (falsely occupied), never on (falsely free). Measured: 74 %
    // (7 falsely free, 1162 falsely occupied of 4519) since surfaces from 1.8 cm up block the
    // robot (its ground clearance is 2 cm; with 3 cm it was 78 %).
    assert!(frac > 0.7, "{frac}");
    // Safety: cells the map calls free that an obstacle blocks are rare.
    assert!(false_free * 100 < total, "{false_free} falsely free cells");
    // The map expert drives to the chest.
    let mut env = NavEnv::with_context(spec, ctx, usanet::env::default_encoder().unwrap());
    let r = rollout_env(
        &mut env,
        RolloutPolicy::Expert,
        3,
        2,
        &usanet::progress::Silent,
    )
    .unwrap();
    eprintln!(
        "map expert: success {} spl {} gave up {}",
        r.success, r.spl, r.expert_gave_up
    );
    assert!(r.planner.contains("USA-Net map"), "{}", r.planner);
    assert!(r.success >= 2.0 / 3.0, "{r:?}");
}

/// The room with its wall opened by a door `width_m` wide around y = 0 and the chest behind it.
fn room_with_door(width_m: f32) -> Scene {
    let mut scene = room();
    let half = 0.5 * width_m;
    let wall = |y0: f32, y1: f32| box_mesh(Vec3::new(2.0, y0, 0.0), Vec3::new(2.2, y1, 2.0));
    scene.objects[1].meshes = vec![wall(-4.0, -half), wall(half, 4.0)];
    scene.objects[2].meshes = vec![box_mesh(
        Vec3::new(3.2, -0.25, 0.0),
        Vec3::new(3.7, 0.25, 0.8),
    )];
    Scene::from_objects(scene.objects)
}

#[test]
fn expert_falls_back_to_the_tight_grid_through_a_narrow_door() {
    // Waypoint actions drive the path's straight segments (discrete 30-degree headings would
    // graze a door with centimetres to spare on each side).
    let spec = room_spec(ActionMode::Waypoint, CollisionMode::Block);
    let grids = |scene: Scene| {
        let probe = SceneContext::from_scene(scene, &spec).unwrap();
        let (lo, hi) = probe.physics().bounds();
        let grid_with = |buffer_m: f32| {
            usanet::plan::GridPlanner::new(
                probe.field(),
                usanet::math::Vec2::new(lo.x, lo.y),
                usanet::math::Vec2::new(hi.x, hi.y),
                probe.floor_z(),
                usanet::plan::GridPlannerConfig {
                    cell_m: spec.task.grid_cell_m,
                    robot_radius_m: spec.robot.bounding_radius_m(),
                    buffer_m,
                    ..usanet::plan::GridPlannerConfig::default()
                },
            )
            .unwrap()
            .grid()
            .clone()
        };
        (grid_with(0.05), grid_with(0.0))
    };
    // Whether a grid connects the two sides of the wall.
    let connects = |g: &usanet::grid::OccupancyGrid| {
        let near = g.cell_at(usanet::math::Vec2::new(1.0, 0.0)).unwrap();
        let far = g.cell_at(usanet::math::Vec2::new(3.0, 1.5)).unwrap();
        g.is_free(near) && usanet::grid::reachable_from(g, near).get(far) == Some(&true)
    };
    // The narrowest door (2 cm steps from the robot's 0.56 m) that the robot passes but the
    // planners' 5 cm buffer closes.
    let (width, buffered, tight) = (0..10)
        .map(|k| 0.58 + 0.02 * k as f32)
        .find_map(|w| {
            let (b, t) = grids(room_with_door(w));
            (!connects(&b) && connects(&t)).then_some((w, b, t))
        })
        .expect("a door width that the buffer closes and the robot fits");
    eprintln!("door {width:.2} m");
    let run = |expert: usanet::env::ExpertPlanner| {
        let ctx =
            SceneContext::from_scene_with_expert(room_with_door(width), &spec, expert).unwrap();
        let mut env =
            NavEnv::with_context(spec.clone(), ctx, usanet::env::default_encoder().unwrap());
        let mut rows = Vec::new();
        for seed in 0..12u64 {
            env.reset(Some(seed), &ResetOptions::default()).unwrap();
            let start_x = env.pose().unwrap().x;
            let r = rollout_env(
                &mut env,
                RolloutPolicy::Expert,
                1,
                seed,
                &usanet::progress::Silent,
            )
            .unwrap();
            rows.push((start_x, r));
        }
        rows
    };
    let only_buffered = run(usanet::env::ExpertPlanner::new(
        buffered.clone(),
        "buffered",
    ));
    let with_fallback =
        run(usanet::env::ExpertPlanner::new(buffered, "buffered").with_fallback(tight));
    let behind_the_door = only_buffered.iter().filter(|(x, _)| *x < 2.0).count();
    assert!(
        behind_the_door >= 3,
        "{behind_the_door} starts before the door"
    );
    for ((x, a), (_, b)) in only_buffered.iter().zip(&with_fallback) {
        if *x < 2.0 {
            // The buffered grid alone cannot pass the door: the expert gives up.
            assert_eq!(a.expert_gave_up, 1, "start x {x}: {a:?}");
            assert_eq!(a.success, 0.0);
        }
        // With the tight grid behind it, every episode gets through without a contact.
        assert_eq!(b.success, 1.0, "start x {x}: {b:?}");
        assert_eq!(b.contact_episode_rate, 0.0, "start x {x}: {b:?}");
    }
}

/// The room with a post (10 cm square, 2 m tall) on the straight way to the chest's east face:
/// the goal region's nearest cells lie in front of the post, at 0.95 m from the chest, with
/// cells deeper inside the region a few centimetres beside the post.
fn room_with_post() -> Scene {
    let mut scene = room();
    let mut post = scene.objects[2].clone();
    post.name = "post_4".into();
    post.label = "post".into();
    post.instance_id = 4;
    post.meshes = vec![box_mesh(
        Vec3::new(-1.95, -0.05, 0.0),
        Vec3::new(-1.85, 0.05, 2.0),
    )];
    scene.objects.push(post);
    Scene::from_objects(scene.objects)
}

#[test]
fn expert_aims_inside_the_goal_region_not_at_its_edge() {
    // An edge cell leaves the robot, a few centimetres off its centre, just outside the
    // success distance; where the space in front of the object is closed, the expert then
    // had no free step further in and drove into the object (office_1, 3 of 50 episodes).
    let spec = room_spec(ActionMode::Discrete, CollisionMode::Block);
    let ctx = SceneContext::from_scene(room_with_post(), &spec).unwrap();
    let mut env = NavEnv::with_context(
        spec.clone(),
        ctx.clone(),
        usanet::env::default_encoder().unwrap(),
    );
    let opts = ResetOptions {
        goal: Some("go to the chest".into()),
        ..Default::default()
    };
    let success_m = spec.task.success_distance_m;
    for (k, y) in [-0.6f32, -0.3, 0.0, 0.2, 0.5].into_iter().enumerate() {
        env.reset(Some(k as u64), &opts).unwrap();
        env.set_pose(RobotPose::new(0.5, y, std::f32::consts::PI))
            .unwrap();
        let ids = env.goal().unwrap().instance_ids.clone();
        let path = env.expert_plan().unwrap();
        let end = *path.waypoints.last().unwrap();
        let depth = success_m - ctx.distance_to_objects(end, &ids);
        assert!(
            depth >= 0.1,
            "start y {y}: the path ends {depth:.3} m inside the success distance at {end:?}"
        );
        // Followed with discrete actions: success without a contact.
        let mut steps = 0;
        let info = loop {
            let a = env.expert_action().unwrap();
            let s = env.step(&a).unwrap();
            steps += 1;
            if s.terminated || s.truncated || steps > 200 {
                break s.info;
            }
        };
        assert!(info.success, "start y {y}: {info:?}");
        assert_eq!(info.contacts, 0, "start y {y}: {info:?}");
    }
}

#[test]
fn a_spec_file_names_its_map_folder_relative_to_itself() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("Mine-v0.toml");
    std::fs::write(
        &file,
        "id = \"Mine-v0\"\n[expert]\nsource = \"map\"\nmap_dir = \"maps/apartment\"\n",
    )
    .unwrap();
    let spec = EnvSpec::from_file(&file).unwrap();
    assert_eq!(
        spec.expert.map_dir,
        Some(dir.path().join("maps").join("apartment"))
    );
    // Absolute paths stay as they are.
    std::fs::write(
        &file,
        "id = \"Mine-v0\"\n[expert]\nmap_dir = \"/srv/maps/apartment\"\n",
    )
    .unwrap();
    let spec = EnvSpec::from_file(&file).unwrap();
    assert_eq!(
        spec.expert.map_dir.as_deref(),
        Some(std::path::Path::new("/srv/maps/apartment"))
    );
}

/// A scene with no object an episode can use as its goal fails at `NavEnv::new` with the
/// labels it found and why none is a goal: only structure (a floor and walls), or the whole
/// room as one object (the webxr garage, one merged mesh).
#[test]
fn an_env_without_usable_goals_says_which_labels_it_found_and_why() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bare-room.glb");
    let floor = box_mesh(Vec3::new(-3.0, -3.0, -0.1), Vec3::new(3.0, 3.0, 0.0));
    let wall = box_mesh(Vec3::new(-3.0, 2.8, 0.0), Vec3::new(3.0, 3.0, 2.5));
    let node = |name, label, meshes| usanet::scene::GlbNode {
        name,
        label: Some(label),
        description: None,
        meshes,
    };
    usanet::scene::write_glb(
        &path,
        &[
            node("floor_0", "floor", std::slice::from_ref(&floor)),
            node("wall_0", "wall", std::slice::from_ref(&wall)),
        ],
    )
    .unwrap();
    let custom = |path| {
        let mut spec = EnvSpec::find("LangNavCustom-v0", &EnvSpec::shipped_dir())
            .unwrap()
            .with_scene(path, None);
        spec.sensor.width = 16;
        spec.sensor.height = 16;
        spec
    };
    let e = NavEnv::new(custom(path)).unwrap_err();
    assert!(matches!(e, EnvError::NoUsableGoal { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("`floor`: structural") && msg.contains("`wall`: structural"),
        "{msg}"
    );
    // The garage: one object labelled `mesh` whose goal region is the whole floor.
    let Some(garage) = crate::common::real_scene("webxr-samples/media/gltf/garage/garage.gltf")
    else {
        return;
    };
    let msg = NavEnv::new(custom(garage)).unwrap_err().to_string();
    assert!(
        msg.contains("`mesh`: its goal region") && msg.contains("covers all"),
        "{msg}"
    );
}
