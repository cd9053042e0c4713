//! Text goals in the env: resolved by meaning through `usanet::language` (MiniLM + the
//! lexicon), the shipped held-out paraphrases, unknown goals, phrasing sets.

use std::sync::Arc;

use usanet::embed::{Embedder, EncoderConfig};
use usanet::env::{EnvError, NavEnv, ResetOptions};
use usanet::eval::PhrasingSet;
use usanet::language::LanguageError;

/// The env's MiniLM encoder, or `None` (a skip, a failure under `USANET_REQUIRE_MODEL`).
fn minilm() -> Option<Arc<dyn Embedder>> {
    let files = usanet::embed::ModelFiles::locate().ok()?;
    if !files.is_complete() {
        assert!(
            std::env::var_os("USANET_REQUIRE_MODEL").is_none(),
            "USANET_REQUIRE_MODEL is set but the MiniLM files are missing"
        );
        eprintln!("SKIPPED: MiniLM model files absent (run `usanet models fetch`)");
        return None;
    }
    Some(usanet::env::encoder_for("test", &EncoderConfig::MiniLm(Default::default())).unwrap())
}

fn apartment_minilm() -> Option<NavEnv> {
    let encoder = minilm()?;
    let (mut spec, ctx) = super::apartment();
    spec.encoder = EncoderConfig::MiniLm(Default::default());
    Some(NavEnv::with_context(spec, ctx, encoder))
}

fn goal(text: &str) -> ResetOptions {
    ResetOptions {
        goal: Some(text.into()),
        ..Default::default()
    }
}

#[test]
fn everyday_words_reach_the_scene_labels() {
    let Some(mut env) = apartment_minilm() else {
        return;
    };
    for (text, label) in [
        ("go to the fridge", "refrigerator"),
        ("the couch", "sofa"),
        ("go to the tv", "television"),
        ("a place to take a nap", "bed"),
        ("I want to sleep", "bed"),
        ("the bedside table", "nightstand"),
        ("take me to the refridgerator", "refrigerator"),
        ("go to the bed", "bed"),
    ] {
        let (_, info) = env.reset(Some(0), &goal(text)).unwrap();
        assert_eq!(info.goal_label, label, "{text}");
        assert_eq!(info.goal_text, text);
        // Success is measured to the resolved objects.
        assert!(info.distance_to_goal_m.is_finite());
    }
}

#[test]
fn every_shipped_heldout_paraphrase_resolves_to_its_objects() {
    let Some(mut env) = apartment_minilm() else {
        return;
    };
    let labels = env.context().labels();
    let queries = usanet::eval::shipped_phrasings(PhrasingSet::Heldout, &labels).unwrap();
    assert!(queries.len() >= 60, "{}", queries.len());
    let mut wrong = Vec::new();
    for q in &queries {
        let truth = q.labels.clone().unwrap();
        match env.reset(Some(0), &goal(&q.text)) {
            Ok((_, info)) => {
                if !info
                    .goal_label
                    .split('|')
                    .all(|l| truth.iter().any(|t| t == l))
                {
                    wrong.push(format!(
                        "{:?} -> {} (expected {truth:?})",
                        q.text, info.goal_label
                    ));
                }
            }
            Err(e) => wrong.push(format!("{:?} -> error {e}", q.text)),
        }
    }
    assert!(
        wrong.is_empty(),
        "{} of {}:\n{}",
        wrong.len(),
        queries.len(),
        wrong.join("\n")
    );
}

#[test]
fn a_goal_matching_nothing_names_the_nearest_candidates() {
    let Some(mut env) = apartment_minilm() else {
        return;
    };
    match env.reset(Some(0), &goal("recite the periodic table of elements")) {
        Err(EnvError::UnresolvedGoal {
            goal,
            source:
                LanguageError::NoMatch {
                    nearest,
                    best,
                    threshold,
                    ..
                },
        }) => {
            assert_eq!(goal, "recite the periodic table of elements");
            assert!(best < threshold);
            // Three candidates with their scores.
            assert_eq!(nearest.matches(", ").count(), 2, "{nearest}");
            let first = nearest.split(' ').next().unwrap();
            assert!(
                env.context().labels().iter().any(|l| l.starts_with(first)),
                "{nearest}"
            );
        }
        other => panic!("expected UnresolvedGoal, got {other:?}"),
    }
    // The env stays usable.
    assert!(env.reset(Some(1), &goal("the sofa")).is_ok());
    assert!(matches!(
        env.reset(Some(1), &goal("  ")),
        Err(EnvError::UnresolvedGoal {
            source: LanguageError::EmptyGoal,
            ..
        })
    ));
}

#[test]
fn sampled_goals_come_from_the_chosen_phrasing_set() {
    let (mut spec, ctx) = super::apartment();
    spec.task.phrasings = Some(PhrasingSet::Heldout);
    let heldout = PhrasingSet::Heldout.queries().unwrap();
    let mut env = NavEnv::with_context(spec, ctx, usanet::env::default_encoder().unwrap());
    let mut from_set = 0;
    for seed in 0..20 {
        let (_, info) = env.reset(Some(seed), &ResetOptions::default()).unwrap();
        if let Some(q) = heldout.iter().find(|q| q.text == info.goal_text) {
            // The phrasing is one of the goal label's.
            assert!(
                q.labels.iter().flatten().any(|l| *l == info.goal_label),
                "{info:?}"
            );
            from_set += 1;
        }
    }
    // Every label of the apartment with a held-out phrasing draws from the set.
    assert!(from_set >= 15, "{from_set} of 20 from the held-out set");
}

/// The object of `label` whose bounds centre is nearest (floor plane) to one of `anchor`'s.
fn nearest_instance(scene: &usanet::scene::Scene, label: &str, anchor: &str) -> u32 {
    let centre = |o: &usanet::scene::SceneObject| {
        let (lo, hi) = o.bounds().unwrap();
        ((lo + hi) * 0.5).truncate()
    };
    let anchors: Vec<_> = scene
        .objects
        .iter()
        .filter(|o| o.label == anchor)
        .map(centre)
        .collect();
    scene
        .objects
        .iter()
        .filter(|o| o.label == label)
        .min_by(|a, b| {
            let d = |o| {
                anchors
                    .iter()
                    .map(|c| c.distance(centre(o)))
                    .fold(f32::INFINITY, f32::min)
            };
            d(a).total_cmp(&d(b))
        })
        .unwrap()
        .instance_id
}

#[test]
fn instance_goals_pick_the_object_nearest_the_anchor() {
    let (spec, ctx) = super::apartment();
    let scene = ctx.scene().clone();
    let mut env = NavEnv::with_context(spec, ctx, usanet::env::default_encoder().unwrap());
    let mut chosen = Vec::new();
    for (text, label, anchor) in [
        (
            "go to the trash can next to the toilet",
            "trash can",
            "toilet",
        ),
        ("the trash can closest to the stove", "trash can", "stove"),
        ("the nightstand by the sofa", "nightstand", "sofa"),
    ] {
        let (_, info) = env.reset(Some(3), &goal(text)).unwrap();
        assert_eq!(info.goal_label, label, "{text}");
        let want = nearest_instance(&scene, label, anchor);
        let goal_class = env.goal().unwrap();
        assert_eq!(goal_class.instance_ids, [want], "{text}");
        // Success is judged against that one object.
        let pose = env.pose().unwrap();
        let d = env
            .context()
            .distance_to_objects(usanet::math::Vec2::new(pose.x, pose.y), &[want]);
        assert_eq!(info.distance_to_goal_m, d, "{text}");
        chosen.push(want);
    }
    // The apartment has three trash cans: the anchor decides which one.
    assert_ne!(chosen[0], chosen[1]);
    // A relation whose anchor is nothing in the scene is read as a whole: any trash can.
    let (_, info) = env
        .reset(Some(3), &goal("the trash can near xyzzy"))
        .unwrap();
    assert_eq!(info.goal_label, "trash can");
    assert_eq!(env.goal().unwrap().instance_ids.len(), 3);
}

#[test]
fn room_goals_end_inside_the_room_and_objects_can_be_asked_for_by_room() {
    let (spec, ctx) = super::apartment();
    assert_eq!(
        ctx.room_kinds(),
        ["bathroom", "bedroom", "kitchen", "living room"]
    );
    let mut env = NavEnv::with_context(spec, ctx, usanet::env::default_encoder().unwrap());
    // A room by name: its rooms, a start outside them, success exactly when stopping inside.
    let ctx = env.context().clone();
    let planner = ctx.grid_planner(env.spec()).unwrap();
    let mut successes = 0;
    for seed in 5..9 {
        let (_, info) = env.reset(Some(seed), &goal("go to the kitchen")).unwrap();
        assert_eq!(info.goal_label, "kitchen");
        let kitchen = env.goal().unwrap().rooms.clone();
        assert_eq!(kitchen.len(), 1);
        assert!(env.goal().unwrap().instance_ids.is_empty());
        assert!(info.distance_to_goal_m > 0.0, "{info:?}");
        let mut last = info;
        for _ in 0..300 {
            let at_goal = last.distance_to_goal_m <= env.goal().unwrap().success_radius_m(1.0);
            let path = env.plan(&planner).unwrap();
            let a = usanet::env::expert_action(
                usanet::env::ActionMode::Discrete,
                &env.spec().motion,
                env.pose().unwrap(),
                &path,
                at_goal,
            );
            let s = env.step(&a).unwrap();
            last = s.info;
            if s.terminated || s.truncated {
                break;
            }
        }
        let pose = env.pose().unwrap();
        let inside = kitchen[0].contains(usanet::math::Vec2::new(pose.x, pose.y));
        assert_eq!(last.success, inside && last.episode_step < 300, "{last:?}");
        assert_eq!(last.distance_to_goal_m == 0.0, inside);
        successes += usize::from(last.success);
    }
    assert!(
        successes >= 3,
        "the expert reached the kitchen {successes}/4 times"
    );
    let kitchen = env.goal().unwrap().rooms.clone();
    // Both bedrooms are "bedroom".
    env.reset(Some(5), &goal("take me to the bedroom")).unwrap();
    assert_eq!(env.goal().unwrap().rooms.len(), 2);
    // An object by room: only the trash can inside the kitchen.
    let (_, info) = env
        .reset(Some(5), &goal("the trash can in the kitchen"))
        .unwrap();
    assert_eq!(info.goal_label, "trash can");
    let ids = env.goal().unwrap().instance_ids.clone();
    assert_eq!(ids.len(), 1, "{ids:?}");
    let scene = env.context().scene().clone();
    let can = scene
        .objects
        .iter()
        .find(|o| o.instance_id == ids[0])
        .unwrap();
    let (lo, hi) = can.bounds().unwrap();
    assert!(kitchen[0].contains(((lo + hi) * 0.5).truncate()));
    // A room the scene lacks is not a room goal; an object named beside a room word stays one.
    let (_, info) = env.reset(Some(5), &goal("go to the sofa")).unwrap();
    assert_eq!(info.goal_label, "sofa");
    assert!(env.goal().unwrap().rooms.is_empty());
}

/// The same env with `encoder = "mpnet"` (the spec's name for all-mpnet-base-v2) resolves the
/// everyday words by meaning too, through the same `reset(options={"goal": ...})`.
#[test]
fn an_env_with_the_mpnet_encoder_resolves_everyday_words() {
    let config = usanet::env::encoder_from_name("test", "mpnet").unwrap();
    assert_eq!(config.kind(), "mpnet");
    let files = config.model_files().unwrap().unwrap();
    if !files.is_complete() {
        assert!(
            std::env::var_os("USANET_REQUIRE_MODEL").is_none(),
            "USANET_REQUIRE_MODEL is set but the MPNet files are missing"
        );
        eprintln!("SKIPPED: MPNet model files absent (run `usanet models fetch --model mpnet`)");
        return;
    }
    let encoder = usanet::env::encoder_for("test", &config).unwrap();
    assert_eq!(encoder.dim(), 768);
    let (mut spec, ctx) = super::apartment();
    spec.encoder = config;
    let mut env = NavEnv::with_context(spec, ctx, encoder);
    for (text, label) in [
        ("go to the fridge", "refrigerator"),
        ("the couch", "sofa"),
        ("go to the tv", "television"),
        ("I want to sleep", "bed"),
    ] {
        let (_, info) = env.reset(Some(0), &goal(text)).unwrap();
        assert_eq!(info.goal_label, label, "{text}");
    }
    let err = env.reset(Some(0), &goal("the spaceship")).unwrap_err();
    assert!(matches!(err, EnvError::UnresolvedGoal { .. }), "{err}");
}
