//! Fixed episode sets of generated houses ([`house_episode_sets`]): for each house of a split,
//! episodes in every geodesic distance bin (easy / medium / hard) and every goal split of the
//! HM3D-OVON kind ([`GoalSplit`]: `seen` categories, `synonyms` — seen categories phrased by a
//! lexicon alias — and `unseen` categories, never a goal in train houses).

use std::collections::BTreeMap;

use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::error::Result;
use crate::language::AffordanceLexicon;
use crate::math::Vec3;
use crate::progress::Progress;

use super::episodes::{
    EpisodeInfo, EpisodeSet, Instruction, NavEpisode, habitat_from_usanet,
    habitat_rotation_from_yaw,
};
use super::error::EnvError;
use super::goal::ResetOptions;
use super::house_split::{GoalSplit, HOUSES_DATASET, HouseSplit, goal_split_of};
use super::nav_env::NavEnv;
use super::spec::EnvSpec;

/// Templates of the `synonyms` goal split (`{alias}`: a lexicon alias of the category).
pub const SYNONYM_TEMPLATES: [&str; 3] = [
    "find the {alias}",
    "go to the {alias}",
    "navigate to the {alias}",
];

/// How [`house_episode_sets`] draws episodes. Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HouseEpisodesConfig {
    /// Episodes per house and goal split, cycling through easy, medium, hard [3].
    pub per_house: usize,
    /// Houses of the split, from index 0 [none: every house of a fixed split; 100 for train].
    pub houses: Option<u64>,
    /// Seed of the draws [0].
    pub seed: u64,
    /// Episodes with a start geodesic distance below this are `easy`, metres [3.0].
    pub easy_below_m: f32,
    /// ... from this on `hard` (`medium` between), metres [6.0].
    pub hard_from_m: f32,
    /// Starts tried per episode to hit its bin (the last is kept, with its own bin) [40].
    pub tries: usize,
}

impl Default for HouseEpisodesConfig {
    fn default() -> Self {
        Self {
            per_house: 3,
            houses: None,
            seed: 0,
            easy_below_m: 3.0,
            hard_from_m: 6.0,
            tries: 40,
        }
    }
}

/// The distance bins, in order.
pub const DIFFICULTIES: [&str; 3] = ["easy", "medium", "hard"];

impl HouseEpisodesConfig {
    /// The bin of a start geodesic distance (`easy`, `medium`, `hard`).
    pub fn difficulty(&self, geodesic_m: f32) -> &'static str {
        if geodesic_m < self.easy_below_m {
            DIFFICULTIES[0]
        } else if geodesic_m < self.hard_from_m {
            DIFFICULTIES[1]
        } else {
            DIFFICULTIES[2]
        }
    }
}

/// One episode set per goal split of `split`'s houses: `env`'s houses (an env of a
/// `[scene.houses]` spec), each house built once for the three. Episode `k` of a house aims at
/// bin `k mod 3`; its `scene_id` is the house's name, its `info` holds `difficulty`,
/// `goal_split` and the reset seed it replays. A house without a category of a goal split
/// gives none of it. Deterministic in the spec, `split` and `config`.
///
/// # Errors
/// [`EnvError::InvalidSpec`] for a spec without `[scene.houses]`; env errors.
pub fn house_episode_sets(
    spec: &EnvSpec,
    split: HouseSplit,
    config: &HouseEpisodesConfig,
    progress: &dyn Progress,
) -> Result<BTreeMap<GoalSplit, EpisodeSet>> {
    let mut spec = spec.clone();
    let houses_spec = spec
        .scene
        .houses
        .as_mut()
        .ok_or_else(|| EnvError::InvalidSpec {
            id: spec.id.clone(),
            field: "scene.houses",
            value: "none".into(),
            expected: "a [scene.houses] section (e.g. LangNavHouses-v0)".into(),
        })?;
    houses_spec.split = split;
    let houses_spec = houses_spec.clone();
    // Episodes hold poses and texts, not frames: a tiny camera.
    spec.sensor.width = 8;
    spec.sensor.height = 8;
    spec.task.episodes_file = None;
    let count = config
        .houses
        .or(houses_spec.size(split))
        .unwrap_or(100)
        .min(houses_spec.size(split).unwrap_or(u64::MAX));
    let lexicon = AffordanceLexicon::shipped()?;
    let mut env = NavEnv::new(spec.clone())?;
    let mut sets: BTreeMap<GoalSplit, EpisodeSet> = GoalSplit::ALL
        .into_iter()
        .map(|g| (g, EpisodeSet::default()))
        .collect();
    progress.begin(&format!("{} episodes", split.name()), Some(count));
    for index in 0..count {
        let house = houses_spec.house(split, index, &spec.id)?;
        let name = house.name();
        let labels: Vec<String> = {
            let switch = ResetOptions {
                scene: Some(name.clone().into()),
                ..ResetOptions::default()
            };
            env.reset(Some(config.seed), &switch)?;
            env.context()
                .classes()
                .iter()
                .map(|c| c.label.clone())
                .collect()
        };
        for goal_split in GoalSplit::ALL {
            let eligible: Vec<(&String, Vec<String>)> = labels
                .iter()
                .filter(|l| match goal_split {
                    GoalSplit::Unseen => goal_split_of(l) == GoalSplit::Unseen,
                    _ => goal_split_of(l) == GoalSplit::Seen,
                })
                .map(|l| (l, synonyms(&lexicon, l)))
                .filter(|(_, s)| goal_split != GoalSplit::Synonyms || !s.is_empty())
                .collect();
            if eligible.is_empty() {
                continue;
            }
            let salt = (goal_split as u64 + 1) << 56;
            let mut rng =
                ChaCha8Rng::seed_from_u64(config.seed ^ house.seed().rotate_left(17) ^ salt);
            for k in 0..config.per_house {
                let want = DIFFICULTIES[k % DIFFICULTIES.len()];
                let (label, aliases) = eligible
                    .choose(&mut rng)
                    .ok_or(EnvError::NoStart { tries: 0 })?;
                let mut best = None;
                for _ in 0..config.tries.max(1) {
                    let seed: u64 = rng.random();
                    // The house named (a reset with a seed would draw another).
                    let options = ResetOptions {
                        scene: Some(name.clone().into()),
                        goal_label: Some((*label).clone()),
                        ..ResetOptions::default()
                    };
                    let (_, info) = env.reset(Some(seed), &options)?;
                    let bin = config.difficulty(info.start_geodesic_m);
                    best = Some((seed, info, bin));
                    if bin == want {
                        break;
                    }
                }
                let Some((seed, info, bin)) = best else {
                    continue;
                };
                let text = match goal_split {
                    GoalSplit::Synonyms => {
                        let alias = aliases.choose(&mut rng).cloned().unwrap_or_default();
                        let t = SYNONYM_TEMPLATES
                            .choose(&mut rng)
                            .copied()
                            .unwrap_or("{alias}");
                        t.replace("{alias}", &alias)
                    }
                    _ => info.goal_text.clone(),
                };
                let set = sets
                    .get_mut(&goal_split)
                    .ok_or(EnvError::NoStart { tries: 0 })?;
                let ep = episode_here(&env, &name, seed, text, bin, goal_split, set.len())?;
                let goals = env.goal().map(|g| env.goals_of(g)).unwrap_or_default();
                set.goals_by_category.entry(ep.goals_key()).or_insert(goals);
                set.episodes.push(ep);
            }
        }
        progress.advance(1);
    }
    progress.end();
    for set in sets.values_mut() {
        let mut categories: Vec<String> = set
            .episodes
            .iter()
            .map(|e| e.object_category.clone())
            .collect();
        categories.sort_unstable();
        categories.dedup();
        let classes = crate::scene::generate::semantic_classes();
        for (i, c) in categories.iter().enumerate() {
            set.category_to_task_category_id.insert(c.clone(), i as u32);
            let id = classes.iter().find(|k| &k.0 == c).map_or(0, |k| k.1);
            set.category_to_scene_annotation_category_id
                .insert(c.clone(), id);
        }
    }
    Ok(sets)
}

/// The lexicon aliases of `label` that are not the label itself (lower case).
fn synonyms(lexicon: &AffordanceLexicon, label: &str) -> Vec<String> {
    let own = label.to_lowercase();
    lexicon
        .entry(label)
        .map(|e| {
            e.aliases
                .iter()
                .map(|a| a.to_lowercase())
                .filter(|a| *a != own && !a.contains(&own))
                .collect()
        })
        .unwrap_or_default()
}

/// The episode `env` has just started, as a [`NavEpisode`] of house `house`.
fn episode_here(
    env: &NavEnv,
    house: &str,
    seed: u64,
    text: String,
    bin: &str,
    goal_split: GoalSplit,
    index: usize,
) -> Result<NavEpisode, EnvError> {
    let pose = env.pose().ok_or(EnvError::NeedsReset("before reset"))?;
    let goal = env.goal().ok_or(EnvError::NeedsReset("before reset"))?;
    let info = env.info().ok_or(EnvError::NeedsReset("before reset"))?;
    let floor_z = env.context().floor_z();
    Ok(NavEpisode {
        episode_id: index.to_string(),
        scene_id: house.to_string(),
        scene_dataset_config: HOUSES_DATASET.to_string(),
        start_position: habitat_from_usanet(Vec3::new(pose.x, pose.y, floor_z)),
        start_rotation: habitat_rotation_from_yaw(pose.yaw),
        info: EpisodeInfo {
            geodesic_distance: Some(info.start_geodesic_m),
            seed: Some(seed),
            difficulty: Some(bin.to_string()),
            goal_split: Some(goal_split.name().to_string()),
        },
        object_category: goal.label.clone(),
        instruction: Some(Instruction {
            instruction_text: text,
        }),
        goals: Vec::new(),
        goal_object_id: None,
        goal_room: None,
    })
}
