//! [`SpaceSpec`]: every observation lies inside the declared space, and actions outside the
//! action space are errors naming the component.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use usanet::env::{
    ActionMode, ActionScale, ActionSpace, ActionValue, CollisionMode, Dtype, NavEnv, ResetOptions,
    SceneContext, SpaceSpec,
};

use super::{apartment_env, room, room_spec};

/// A random value of `spec`'s declared action space.
fn random_value(spec: &SpaceSpec, rng: &mut ChaCha8Rng) -> ActionValue {
    match &spec.action {
        ActionSpace::Discrete { n } => ActionValue::Index(rng.random_range(0..*n as i64)),
        ActionSpace::Box { low, high, .. } => {
            let mut v: [f32; 3] = std::array::from_fn(|k| rng.random_range(low[k]..=high[k]));
            // Rarely stop, so that episodes run on.
            v[2] = if rng.random_range(0..20) == 0 {
                high[2]
            } else {
                low[2]
            };
            ActionValue::Vector(v)
        }
    }
}

/// Steps `env` with random actions of its declared space on `scale`, checking every
/// observation against the space.
fn every_observation_is_inside(env: &mut NavEnv, scale: ActionScale, steps: usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (obs, _) = env.reset(Some(3), &ResetOptions::default()).unwrap();
    let spec = env.space_spec(scale);
    spec.check_observation(&obs).unwrap();
    for step in 0..steps {
        let action = spec.action(random_value(&spec, &mut rng)).unwrap();
        let s = env.step(&action).unwrap();
        if let Err(e) = spec.check_observation(&s.observation) {
            panic!("step {step} of `{}`: {e}", env.spec().id);
        }
        if s.terminated || s.truncated {
            let (obs, _) = env.reset(None, &ResetOptions::default()).unwrap();
            spec.check_observation(&obs).unwrap();
        }
    }
}

#[test]
fn the_space_spec_has_the_observations_shapes_and_bounds() {
    let mut spec = room_spec(ActionMode::Continuous, CollisionMode::Block);
    spec.sensor.semantic = true;
    spec.sensor.class = true;
    let ctx = SceneContext::from_scene(room(), &spec).unwrap();
    let mut env = NavEnv::with_context(spec, ctx, usanet::env::default_encoder().unwrap());
    let s = env.space_spec(ActionScale::Physical);
    let keys: Vec<&str> = s.observation.iter().map(|o| o.key.as_str()).collect();
    assert_eq!(keys, ["rgb", "depth", "pose", "goal", "semantic", "class"]);
    let rgb = s.observation_space("rgb").unwrap();
    assert_eq!(
        (rgb.shape.as_slice(), rgb.dtype),
        (&[16, 16, 3][..], Dtype::Uint8)
    );
    let goal = s.observation_space("goal").unwrap();
    assert_eq!(goal.shape, [env.embedding_dim()]);
    let pose = s.observation_space("pose").unwrap();
    assert_eq!(pose.high, [1000.0, 1000.0, f64::from(std::f32::consts::PI)]);
    assert_eq!(s.observation_space("class").unwrap().dtype, Dtype::Uint32);
    assert_eq!(
        s.physical_action,
        ActionSpace::Box {
            names: ["linear_mps", "angular_radps", "stop"].map(String::from),
            low: [-0.3, -1.9, 0.0],
            high: [0.3, 1.9, 1.0],
        }
    );
    let (obs, _) = env.reset(Some(0), &ResetOptions::default()).unwrap();
    s.check_observation(&obs).unwrap();
    every_observation_is_inside(&mut env, ActionScale::Normalized, 40);
}

#[test]
fn every_observation_lies_inside_its_declared_space_in_every_mode() {
    for (mode, scale) in [
        (ActionMode::Discrete, ActionScale::Normalized),
        (ActionMode::Continuous, ActionScale::Physical),
        (ActionMode::Waypoint, ActionScale::Normalized),
    ] {
        let spec = room_spec(mode, CollisionMode::Block);
        let ctx = SceneContext::from_scene(room(), &spec).unwrap();
        let mut env = NavEnv::with_context(spec, ctx, usanet::env::default_encoder().unwrap());
        every_observation_is_inside(&mut env, scale, 30);
    }
    // A shipped scene with the shipped sensor noise.
    let mut env = apartment_env(5);
    every_observation_is_inside(&mut env, ActionScale::Normalized, 30);
}

#[test]
fn an_action_outside_the_space_or_nan_is_an_error_naming_the_component() {
    let bad = |mode: ActionMode, scale: ActionScale, v: [f32; 3], field: &str| {
        let spec = room_spec(mode, CollisionMode::Block);
        let ctx = SceneContext::from_scene(room(), &spec).unwrap();
        let mut env = NavEnv::with_context(spec, ctx, usanet::env::default_encoder().unwrap());
        env.reset(Some(1), &ResetOptions::default()).unwrap();
        let before = env.pose();
        let e = env
            .space_spec(scale)
            .action(ActionValue::Vector(v))
            .and_then(|a| env.step(&a).map(|_| ()))
            .unwrap_err();
        let text = e.to_string();
        assert!(text.contains(field), "{v:?} ({mode:?}, {scale:?}): {text}");
        assert!(text.starts_with("invalid action"), "{text}");
        assert_eq!(env.pose(), before, "a rejected action leaves the state");
    };
    use ActionMode::{Continuous, Waypoint};
    use ActionScale::{Normalized, Physical};
    bad(Continuous, Physical, [0.5, 0.0, 0.0], "linear_mps = 0.5");
    bad(
        Continuous,
        Physical,
        [0.0, f32::NAN, 0.0],
        "angular_radps = NaN",
    );
    bad(Continuous, Physical, [0.0, 0.0, 2.0], "stop = 2");
    bad(Continuous, Normalized, [1.5, 0.0, 0.0], "linear_mps");
    bad(Continuous, Normalized, [0.0, 0.0, 1.01], "s = 1.01");
    bad(Continuous, Normalized, [0.0, 0.0, f32::NAN], "s = NaN");
    bad(Waypoint, Physical, [1e6, 0.0, 0.0], "waypoint (1000000, 0)");
    bad(
        Waypoint,
        Physical,
        [f32::INFINITY, 0.0, 0.0],
        "finite coordinates",
    );
    bad(
        Waypoint,
        Normalized,
        [0.0, -1.5, 0.0],
        "within the scene's bounds",
    );
    // Normalised and physical actions at the box's edges are valid.
    for (mode, scale, v) in [
        (Continuous, Normalized, [1.0, -1.0, -1.0]),
        (Continuous, Physical, [0.3, -1.9, 0.0]),
        (Waypoint, Normalized, [1.0, -1.0, -1.0]),
    ] {
        let spec = room_spec(mode, CollisionMode::Block);
        let ctx = SceneContext::from_scene(room(), &spec).unwrap();
        let mut env = NavEnv::with_context(spec, ctx, usanet::env::default_encoder().unwrap());
        env.reset(Some(1), &ResetOptions::default()).unwrap();
        let a = env
            .space_spec(scale)
            .action(ActionValue::Vector(v))
            .unwrap();
        env.step(&a).unwrap();
    }
}
