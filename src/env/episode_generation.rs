//! [`EpisodeSet::generate`]: an episode set drawn by an env's own reset sampling (its own file:
//! the set's format knows nothing of the env that draws it).

use super::episodes::EpisodeSet;
use super::error::EnvError;
use super::goal::ResetOptions;
use super::nav_env::NavEnv;

impl EpisodeSet {
    /// `count` episodes drawn by `env`'s own reset sampling: episode `i` is what
    /// `reset(Some(seed + i))` starts in an env without an episode set
    /// ([`NavEnv::sample_episode`]; the seeds of `usanet rollout --seed`). Goals go to
    /// [`EpisodeSet::goals_by_category`], as Habitat writes them; the category maps hold the
    /// sorted categories' indices and the scene's category ids
    /// ([`super::SceneContext::class_table`]; 0 for a `a|b` category).
    ///
    /// # Errors
    /// As [`NavEnv::reset`].
    pub fn generate(env: &mut NavEnv, count: usize, seed: u64) -> Result<Self, EnvError> {
        let mut set = EpisodeSet::default();
        for i in 0..count {
            let ep = env.sample_episode(seed.wrapping_add(i as u64))?;
            set.push(ep, i);
        }
        set.fill_category_tables(env);
        Ok(set)
    }

    /// `count` episodes of the goal texts `goals` (episode `i` asks for `goals[i % len]`,
    /// drawn as `reset(Some(seed + i), options={"goal": text})` draws it): instance goals
    /// ("the lamp next to the bed") and room goals ("go to the kitchen") are written with
    /// [`super::NavEpisode::goal_object_id`] / [`super::NavEpisode::goal_room`] and their
    /// own goals, so that a replay scores that object or that room.
    ///
    /// # Errors
    /// As [`NavEnv::reset`] ([`EnvError::UnresolvedGoal`] for a text that names nothing);
    /// [`EnvError::UnknownGoal`] for an empty `goals` with `count > 0`.
    pub fn generate_for_goals(
        env: &mut NavEnv,
        goals: &[String],
        count: usize,
        seed: u64,
    ) -> Result<Self, EnvError> {
        if goals.is_empty() && count > 0 {
            return Err(EnvError::UnknownGoal {
                goal: "<no goal texts>".into(),
                labels: env.context().labels().join(", "),
            });
        }
        let mut set = EpisodeSet::default();
        for i in 0..count {
            let options = ResetOptions {
                goal: Some(goals[i % goals.len()].clone()),
                ..ResetOptions::default()
            };
            let ep = env.sample_episode_with(seed.wrapping_add(i as u64), &options)?;
            set.push(ep, i);
        }
        set.fill_category_tables(env);
        Ok(set)
    }

    /// Appends `ep` as episode `index`: a category goal's objects go to
    /// [`EpisodeSet::goals_by_category`], an instance or room goal keeps its own.
    fn push(&mut self, mut ep: super::NavEpisode, index: usize) {
        ep.episode_id = index.to_string();
        if ep.goal_object_id.is_none() && ep.goal_room.is_none() {
            let goals = std::mem::take(&mut ep.goals);
            self.goals_by_category
                .entry(ep.goals_key())
                .or_insert(goals);
        }
        self.episodes.push(ep);
    }

    /// The category maps: the sorted categories' indices and the scene's category ids.
    fn fill_category_tables(&mut self, env: &NavEnv) {
        let set = self;
        let mut categories: Vec<&str> = set
            .episodes
            .iter()
            .map(|e| e.object_category.as_str())
            .collect();
        categories.sort_unstable();
        categories.dedup();
        let table = env.context().class_table();
        for (i, c) in categories.iter().enumerate() {
            set.category_to_task_category_id
                .insert(c.to_string(), i as u32);
            set.category_to_scene_annotation_category_id
                .insert(c.to_string(), table.class_id_of_label(c).unwrap_or(0));
        }
    }
}
