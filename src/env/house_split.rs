//! Houses at scale: an endless, seeded distribution of generated houses with fixed splits.
//!
//! A spec with a `[scene.houses]` section ([`HousesSpec`]) has no scene file: its resets draw
//! houses of one [`HouseSplit`] from the procedural generator ([`crate::scene::generate`]), in
//! memory, and build each house's world ([`SceneContext`]: BVH, rapier, ground truth) once
//! into a [`HouseCache`] bounded by count. A house is named by a [`HouseId`]
//! (`apartment-train-123`), which is also its `scene_id` in infos and episode sets
//! ([`HOUSES_DATASET`]).
//!
//! # Splits
//! The generator seed of a house is a function of its split and index, from disjoint ranges:
//! `train` uses seeds `0..TRAIN_SEEDS` (index `i` drawn open-endedly, seed `i`), `val`
//! seeds `VAL_SEED_BASE + i` and `test` seeds `TEST_SEED_BASE + i` for `i < size`
//! ([`MAX_FIXED_SPLIT`] at most). The preset of a house (by [`HousesSpec::presets`]'
//! weights) is drawn from its seed, so a split's houses are fixed by the spec.
//!
//! # Goal splits
//! The goal categories are partitioned once ([`goal_split_of`], a hash of the label): the
//! `unseen` ones are never a goal in `train` houses ([`HousesSpec::hold_out_unseen`]).
//!
//! Entry points: [`HousesSpec`], [`HouseSplit`], [`HouseId`], [`HouseCache`],
//! [`GoalSplit`], [`goal_split_of`]; the worlds: `SceneContext::from_house`, `HouseCache`.

use std::collections::BTreeMap;
use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::error::Result;
use crate::scene::generate::{GeneratedScene, GeneratorConfig, Preset, generate};

use super::error::EnvError;

/// The `scene_dataset_config` (and the spec's `scene.path` while a house is loaded) of
/// generated houses: their `scene_id` is the [`HouseId`]'s name.
pub const HOUSES_DATASET: &str = "usanet-houses";

/// Train houses use generator seeds `0..TRAIN_SEEDS`.
pub const TRAIN_SEEDS: u64 = 1_000_000_000;
/// Val house `i` uses generator seed `VAL_SEED_BASE + i`.
pub const VAL_SEED_BASE: u64 = 1_000_000_000;
/// Test house `i` uses generator seed `TEST_SEED_BASE + i`.
pub const TEST_SEED_BASE: u64 = 2_000_000_000;
/// The largest val or test split (so the seed ranges stay disjoint).
pub const MAX_FIXED_SPLIT: u64 = 1_000_000;

/// Salt of the generator that draws a house's preset from its seed.
const PRESET_SALT: u64 = 0x9e37_79b9_7f4a_7c15;
/// Salt of an env's house draws (a reset with seed `s` draws its house from `s ^ HOUSE_SALT`,
/// its episode from `s`).
pub(crate) const HOUSE_SALT: u64 = 0xd1b5_4a32_d192_ed03;

/// A split of the house distribution.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HouseSplit {
    /// Open-ended: any of [`TRAIN_SEEDS`] seeds.
    Train,
    /// Fixed: [`HousesSpec::val_size`] houses.
    Val,
    /// Fixed: [`HousesSpec::test_size`] houses.
    Test,
}

impl HouseSplit {
    /// Every split.
    pub const ALL: [Self; 3] = [Self::Train, Self::Val, Self::Test];

    /// The lower-case name (`train`, `val`, `test`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Train => "train",
            Self::Val => "val",
            Self::Test => "test",
        }
    }

    /// The split called `name` (`train`, `val` or `test`, case-insensitive).
    ///
    /// # Errors
    /// [`EnvError::InvalidSpec`] (field `scene.houses.split`) naming the accepted values.
    pub fn from_name(name: &str, id: &str) -> Result<Self, EnvError> {
        Self::ALL
            .into_iter()
            .find(|s| s.name().eq_ignore_ascii_case(name.trim()))
            .ok_or_else(|| EnvError::InvalidSpec {
                id: id.to_string(),
                field: "scene.houses.split",
                value: format!("{name:?}"),
                expected: "\"train\", \"val\" or \"test\"".into(),
            })
    }

    /// The generator seed of house `index` of this split (see the module docs).
    pub fn seed(self, index: u64) -> u64 {
        match self {
            Self::Train => index % TRAIN_SEEDS,
            Self::Val => VAL_SEED_BASE + index,
            Self::Test => TEST_SEED_BASE + index,
        }
    }

    /// The split whose seed range holds `seed` (`None` beyond them).
    pub fn of_seed(seed: u64) -> Option<Self> {
        match seed {
            s if s < TRAIN_SEEDS => Some(Self::Train),
            s if (VAL_SEED_BASE..VAL_SEED_BASE + MAX_FIXED_SPLIT).contains(&s) => Some(Self::Val),
            s if (TEST_SEED_BASE..TEST_SEED_BASE + MAX_FIXED_SPLIT).contains(&s) => {
                Some(Self::Test)
            }
            _ => None,
        }
    }
}

impl std::fmt::Display for HouseSplit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The `[scene.houses]` section of a spec: resets draw generated houses of one split.
/// Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HousesSpec {
    /// The split houses are drawn from: `train`, `val` or `test` [`train`].
    pub split: HouseSplit,
    /// Generator presets and their weights, e.g. `{ apartment = 2, kitchen = 1 }`; a house's
    /// preset is drawn from its seed by weight [apartment 2, house 2, kitchen 1, office 1,
    /// studio 1: 1 to 10 rooms].
    pub presets: BTreeMap<String, f32>,
    /// A reset draws a new house every this many episodes (a reset with a seed always draws
    /// one) [50: a switch, generate + build, 0.6-1.0 s on two cores, is then under 5 % of
    /// the time of 500-step episodes; see `docs/bench/houses.md`].
    pub switch_every_episodes: u32,
    /// Built houses kept (least recently used dropped first), shared by the envs of a vector
    /// env [16].
    pub cache_houses: usize,
    /// Houses of the `val` split [100].
    pub val_size: u64,
    /// Houses of the `test` split [100].
    pub test_size: u64,
    /// Never make an `unseen` goal category ([`goal_split_of`]) a goal in `train` houses
    /// [true].
    pub hold_out_unseen: bool,
}

impl Default for HousesSpec {
    fn default() -> Self {
        Self {
            split: HouseSplit::Train,
            presets: BTreeMap::from([
                ("apartment".to_string(), 2.0),
                ("house".to_string(), 2.0),
                ("kitchen".to_string(), 1.0),
                ("office".to_string(), 1.0),
                ("studio".to_string(), 1.0),
            ]),
            switch_every_episodes: 50,
            cache_houses: 16,
            val_size: 100,
            test_size: 100,
            hold_out_unseen: true,
        }
    }
}

impl HousesSpec {
    /// Checks every field.
    ///
    /// # Errors
    /// [`EnvError::InvalidSpec`] naming the field (`scene.houses.presets`, ...).
    pub fn validate(&self, id: &str) -> Result<(), EnvError> {
        let bad = |field: &'static str, value: String, expected: &str| EnvError::InvalidSpec {
            id: id.to_string(),
            field,
            value,
            expected: expected.into(),
        };
        self.weighted_presets(id)?;
        if self.switch_every_episodes == 0 {
            return Err(bad(
                "scene.houses.switch_every_episodes",
                "0".into(),
                "at least 1 (1: a new house every episode)",
            ));
        }
        if self.cache_houses == 0 {
            return Err(bad(
                "scene.houses.cache_houses",
                "0".into(),
                "at least 1 house",
            ));
        }
        for (field, size) in [
            ("scene.houses.val_size", self.val_size),
            ("scene.houses.test_size", self.test_size),
        ] {
            if !(1..=MAX_FIXED_SPLIT).contains(&size) {
                return Err(bad(
                    field,
                    size.to_string(),
                    &format!("1..={MAX_FIXED_SPLIT} houses"),
                ));
            }
        }
        Ok(())
    }

    /// The presets with positive weights, in name order.
    ///
    /// # Errors
    /// [`EnvError::InvalidSpec`] (field `scene.houses.presets`) for an unknown preset, a
    /// negative or non-finite weight, or no positive weight.
    pub fn weighted_presets(&self, id: &str) -> Result<Vec<(Preset, f32)>, EnvError> {
        let bad = |value: String, expected: &str| EnvError::InvalidSpec {
            id: id.to_string(),
            field: "scene.houses.presets",
            value,
            expected: expected.into(),
        };
        let mut out = Vec::new();
        for (name, &w) in &self.presets {
            let preset: Preset = name.parse().map_err(|_| {
                bad(
                    format!("{name:?}"),
                    "apartment, kitchen, office, studio or house",
                )
            })?;
            if !(w.is_finite() && w >= 0.0) {
                return Err(bad(format!("{name} = {w}"), "a finite weight >= 0"));
            }
            if w > 0.0 {
                out.push((preset, w));
            }
        }
        if out.is_empty() {
            return Err(bad(
                format!("{:?}", self.presets),
                "at least one preset with a positive weight",
            ));
        }
        Ok(out)
    }

    /// Houses of `split` (`None` for the open-ended `train`).
    pub fn size(&self, split: HouseSplit) -> Option<u64> {
        match split {
            HouseSplit::Train => None,
            HouseSplit::Val => Some(self.val_size),
            HouseSplit::Test => Some(self.test_size),
        }
    }

    /// House `index` of `split`: its preset drawn by weight from its seed.
    ///
    /// # Errors
    /// As [`Self::weighted_presets`].
    pub fn house(&self, split: HouseSplit, index: u64, id: &str) -> Result<HouseId, EnvError> {
        let presets = self.weighted_presets(id)?;
        let seed = split.seed(index);
        let total: f32 = presets.iter().map(|p| p.1).sum();
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ PRESET_SALT);
        let mut x = rng.random_range(0.0..total);
        let mut preset = presets[presets.len() - 1].0;
        for &(p, w) in &presets {
            if x < w {
                preset = p;
                break;
            }
            x -= w;
        }
        Ok(HouseId {
            preset,
            split,
            index: if split == HouseSplit::Train {
                index % TRAIN_SEEDS
            } else {
                index
            },
        })
    }

    /// Every house of a fixed split, in index order (`None` for `train`).
    ///
    /// # Errors
    /// As [`Self::weighted_presets`].
    pub fn houses(&self, split: HouseSplit, id: &str) -> Result<Option<Vec<HouseId>>, EnvError> {
        let Some(n) = self.size(split) else {
            return Ok(None);
        };
        (0..n)
            .map(|i| self.house(split, i, id))
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }
}

/// One generated house: preset, split and index within the split (its name,
/// `apartment-train-123`, is its `scene_id`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct HouseId {
    /// The generator preset.
    pub preset: Preset,
    /// The split.
    pub split: HouseSplit,
    /// The index within the split.
    pub index: u64,
}

impl HouseId {
    /// The generator seed ([`HouseSplit::seed`]).
    pub fn seed(&self) -> u64 {
        self.split.seed(self.index)
    }

    /// The name, `<preset>-<split>-<index>` (`apartment-train-123`).
    pub fn name(&self) -> String {
        format!(
            "{}-{}-{}",
            self.preset.name(),
            self.split.name(),
            self.index
        )
    }

    /// The house a name (`apartment-val-7`) names; `None` for any other text.
    pub fn parse(name: &str) -> Option<Self> {
        let mut parts = name.rsplitn(3, '-');
        let index: u64 = parts.next()?.parse().ok()?;
        let split = HouseSplit::from_name(parts.next()?, "").ok()?;
        let preset: Preset = parts.next()?.parse().ok()?;
        let limit = match split {
            HouseSplit::Train => TRAIN_SEEDS,
            _ => MAX_FIXED_SPLIT,
        };
        (index < limit).then_some(Self {
            preset,
            split,
            index,
        })
    }

    /// The house a scene `(path, dataset scene name)` names: the name in [`HOUSES_DATASET`],
    /// or a bare house name that is not an existing file.
    pub fn of_scene(path: &Path, name: Option<&str>) -> Option<Self> {
        if path == Path::new(HOUSES_DATASET) {
            return name.and_then(Self::parse);
        }
        if name.is_some() || path.exists() {
            return None;
        }
        path.to_str().and_then(Self::parse)
    }

    /// The generator's house (deterministic: the same id gives the same house, bit for bit).
    ///
    /// # Errors
    /// [`crate::scene::generate::GenerateError`] (not expected with the built-in presets).
    pub fn generate(&self) -> Result<GeneratedScene> {
        Ok(generate(&GeneratorConfig::new(self.preset, self.seed()))?)
    }
}

impl std::fmt::Display for HouseId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name())
    }
}

/// A goal category's split in the HM3D-OVON style: `seen` categories are training goals (and
/// their lexicon aliases the `synonyms` split's goal texts), `unseen` ones never are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GoalSplit {
    /// A training goal category, phrased as in training.
    Seen,
    /// A seen category phrased by one of its lexicon aliases (never a training text).
    Synonyms,
    /// A category never a training goal.
    Unseen,
}

impl GoalSplit {
    /// Every goal split.
    pub const ALL: [Self; 3] = [Self::Seen, Self::Synonyms, Self::Unseen];

    /// The lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Seen => "seen",
            Self::Synonyms => "synonyms",
            Self::Unseen => "unseen",
        }
    }

    /// The goal split called `name`.
    ///
    /// # Errors
    /// [`EnvError::InvalidSpec`] (field `goal_split`) naming the accepted values.
    pub fn from_name(name: &str) -> Result<Self, EnvError> {
        Self::ALL
            .into_iter()
            .find(|s| s.name().eq_ignore_ascii_case(name.trim()))
            .ok_or_else(|| EnvError::InvalidSpec {
                id: "<houses>".into(),
                field: "goal_split",
                value: format!("{name:?}"),
                expected: "\"seen\", \"synonyms\" or \"unseen\"".into(),
            })
    }
}

/// One in this many goal categories is `unseen` (by [`goal_split_of`]'s hash).
pub const UNSEEN_ONE_IN: u64 = 5;

/// Whether `label` is a `seen` or an `unseen` category: FNV-1a of the lower-case label, one
/// in [`UNSEEN_ONE_IN`] unseen. Fixed by the label alone (never [`GoalSplit::Synonyms`]).
pub fn goal_split_of(label: &str) -> GoalSplit {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in label.trim().to_lowercase().bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    if h.is_multiple_of(UNSEEN_ONE_IN) {
        GoalSplit::Unseen
    } else {
        GoalSplit::Seen
    }
}

/// The generator RNG of the house draws of an env seeded with `seed` (salted: the episode
/// draws use `seed` itself).
pub(crate) fn house_rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed ^ HOUSE_SALT)
}

/// A house of `houses`' split drawn from `rng` (env `id` named in errors).
///
/// # Errors
/// As [`HousesSpec::house`].
pub(crate) fn draw_house(
    houses: &HousesSpec,
    rng: &mut ChaCha8Rng,
    id: &str,
) -> Result<HouseId, EnvError> {
    let split = houses.split;
    let index = match houses.size(split) {
        Some(n) => rng.random_range(0..n),
        None => rng.random_range(0..TRAIN_SEEDS),
    };
    houses.house(split, index, id)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_seed_ranges_are_disjoint_and_round_trip() {
        let h = HousesSpec::default();
        for split in HouseSplit::ALL {
            for i in [0, 1, 99, MAX_FIXED_SPLIT - 1] {
                assert_eq!(HouseSplit::of_seed(split.seed(i)), Some(split));
            }
        }
        let val: Vec<u64> = (0..h.val_size).map(|i| HouseSplit::Val.seed(i)).collect();
        let test: Vec<u64> = (0..h.test_size).map(|i| HouseSplit::Test.seed(i)).collect();
        assert!(val.iter().all(|s| !test.contains(s) && *s >= TRAIN_SEEDS));
        assert!(test.iter().all(|s| *s >= TRAIN_SEEDS));
        let id = h.house(HouseSplit::Val, 7, "t").unwrap();
        assert_eq!(HouseId::parse(&id.name()), Some(id));
        assert_eq!(HouseId::parse("apartment-train-12").unwrap().seed(), 12);
        for bad in [
            "apartment-dev-1",
            "castle-val-1",
            "apartment-val-x",
            "x",
            "a-b",
        ] {
            assert_eq!(HouseId::parse(bad), None, "{bad}");
        }
    }

    #[test]
    fn presets_follow_their_weights() {
        let mut h = HousesSpec {
            presets: BTreeMap::from([("kitchen".into(), 1.0), ("office".into(), 0.0)]),
            ..HousesSpec::default()
        };
        for i in 0..20 {
            assert_eq!(
                h.house(HouseSplit::Test, i, "t").unwrap().preset,
                Preset::Kitchen
            );
        }
        h.presets = BTreeMap::from([("castle".into(), 1.0)]);
        let e = h.validate("t").unwrap_err().to_string();
        assert!(
            e.contains("scene.houses.presets") && e.contains("castle"),
            "{e}"
        );
        let e = HouseSplit::from_name("valid", "t").unwrap_err().to_string();
        assert!(
            e.contains("scene.houses.split") && e.contains("\"val\""),
            "{e}"
        );
    }

    #[test]
    fn goal_splits_partition_the_generator_categories() {
        let labels: Vec<String> = crate::scene::generate::semantic_classes()
            .into_iter()
            .map(|c| c.0)
            .filter(|l| !crate::scene::is_structural(l))
            .collect();
        let unseen = labels
            .iter()
            .filter(|l| goal_split_of(l) == GoalSplit::Unseen)
            .count();
        // Some, but most categories remain training goals.
        assert!(
            unseen >= 3 && unseen * 3 < labels.len(),
            "{unseen} of {}",
            labels.len()
        );
    }
}
