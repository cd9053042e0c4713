//! [`EpisodeSet::generate`]: an episode set drawn by an env's own reset sampling (its own file:
//! the set's format knows nothing of the env that draws it).

use super::episodes::EpisodeSet;
use super::error::EnvError;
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
            let mut ep = env.sample_episode(seed.wrapping_add(i as u64))?;
            ep.episode_id = i.to_string();
            let goals = std::mem::take(&mut ep.goals);
            set.goals_by_category.entry(ep.goals_key()).or_insert(goals);
            set.episodes.push(ep);
        }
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
        Ok(set)
    }
}
