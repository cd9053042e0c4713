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
        Err(usanet::Error::Env(EnvError::UnresolvedGoal {
            goal,
            source:
                LanguageError::NoMatch {
                    nearest,
                    best,
                    threshold,
                    ..
                },
        })) => {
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
        Err(usanet::Error::Env(EnvError::UnresolvedGoal {
            source: LanguageError::EmptyGoal,
            ..
        }))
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
