//! The vector env's autoreset modes against single envs stepped and reset by hand:
//! `SAME_STEP` resets in the step that ends an episode and keeps its end in `finals`,
//! `DISABLED` refuses to step an ended env until a masked reset, which resets only those envs;
//! `stop_hold_steps` makes a stop end the episode only when held.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use usanet::env::{Action, AutoresetMode, DiscreteAction, EnvError, NavEnv, ResetOptions, VecEnv};

use super::{STOP, apartment};

fn random_actions(rng: &mut ChaCha8Rng, n: usize) -> Vec<Action> {
    (0..n)
        .map(|_| Action::Discrete(DiscreteAction::from_index(rng.random_range(0..4)).unwrap()))
        .collect()
}

#[test]
fn same_step_equals_single_envs_reset_at_once() {
    let (mut spec, ctx) = apartment();
    spec.max_episode_steps = 6;
    let n = 3;
    let enc = usanet::env::default_encoder().unwrap();
    let mut vec = VecEnv::with_context(spec.clone(), ctx.clone(), enc.clone(), n)
        .with_autoreset(AutoresetMode::SameStep);
    let mut singles: Vec<NavEnv> = (0..n)
        .map(|i| NavEnv::with_context(spec.clone().with_seed(i as u64), ctx.clone(), enc.clone()))
        .collect();
    vec.reset(Some(40)).unwrap();
    for (i, env) in singles.iter_mut().enumerate() {
        env.reset(Some(40 + i as u64), &ResetOptions::default())
            .unwrap();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut ends = 0;
    for _ in 0..20 {
        let actions = random_actions(&mut rng, n);
        let v = vec.step(&actions).unwrap();
        let mut finals = v.finals.iter();
        for (i, env) in singles.iter_mut().enumerate() {
            let s = env.step(&actions[i]).unwrap();
            assert_eq!(v.reward[i].to_bits(), s.reward.to_bits());
            assert_eq!(
                (v.terminated[i], v.truncated[i]),
                (s.terminated, s.truncated)
            );
            if s.terminated || s.truncated {
                ends += 1;
                let last = finals.next().expect("a final step for every ended env");
                assert_eq!(last.env, i);
                assert_eq!(last.observation, s.observation);
                assert_eq!(last.info, s.info);
                let (o, info) = env.reset(None, &ResetOptions::default()).unwrap();
                assert_eq!(v.infos[i], info);
                assert_eq!(&v.pose[i * 3..(i + 1) * 3], &o.pose[..]);
            } else {
                assert_eq!(v.infos[i], s.info);
            }
        }
        assert!(finals.next().is_none());
    }
    assert!(ends > 0, "episodes ended");
}

#[test]
fn disabled_refuses_an_ended_env_until_a_masked_reset() {
    let (spec, ctx) = apartment();
    let enc = usanet::env::default_encoder().unwrap();
    let mut vec = VecEnv::with_context(spec, ctx, enc, 2).with_autoreset(AutoresetMode::Disabled);
    let fwd = Action::Discrete(DiscreteAction::MoveForward);
    assert!(matches!(
        vec.step(&[fwd, fwd]),
        Err(EnvError::NeedsReset(_))
    ));
    vec.reset(Some(1)).unwrap();
    let v = vec.step(&[STOP, fwd]).unwrap();
    assert!(v.terminated[0] && !v.terminated[1]);
    assert!(v.finals.is_empty());
    assert_eq!(vec.needs_reset(), &[true, false]);
    assert!(matches!(
        vec.step(&[fwd, fwd]),
        Err(EnvError::NeedsReset(_))
    ));
    let steps_before = vec.envs()[1].info().unwrap().episode_step;
    let opts = vec![ResetOptions::default(); 2];
    let r = vec
        .reset_masked(&[Some(9), Some(10)], &opts, Some(&[true, false]))
        .unwrap();
    assert_eq!(r.env_index, vec![0]);
    assert_eq!(r.infos.len(), 1);
    assert_eq!(vec.envs()[1].info().unwrap().episode_step, steps_before);
    vec.step(&[fwd, fwd]).unwrap();
    assert!(
        vec.reset_masked(&[None, None], &opts, Some(&[false, false]))
            .is_err()
    );
}

#[test]
fn autoreset_mode_names() {
    for m in AutoresetMode::ALL {
        assert_eq!(AutoresetMode::from_name(m.gymnasium_name()).unwrap(), m);
    }
    assert_eq!(
        AutoresetMode::from_name("SAME_STEP").unwrap(),
        AutoresetMode::SameStep
    );
    let e = AutoresetMode::from_name("sometimes")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("autoreset_mode") && e.contains("SameStep"),
        "{e}"
    );
}

#[test]
fn a_stop_must_be_held_for_stop_hold_steps() {
    let (mut spec, ctx) = apartment();
    spec.task.stop_hold_steps = 3;
    let enc = usanet::env::default_encoder().unwrap();
    let mut env = NavEnv::with_context(spec, ctx, enc);
    env.reset(Some(2), &ResetOptions::default()).unwrap();
    let start = env.pose().unwrap();
    for _ in 0..2 {
        let s = env.step(&STOP).unwrap();
        assert!(!s.terminated);
        assert_eq!(env.pose().unwrap(), start);
    }
    assert!(env.step(&STOP).unwrap().terminated);
}
