//! Episode replay: the env's episode set and the replayed episode's scene, goal and start.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::state::NavEnv;
use crate::env::context::SceneContext;
use crate::env::episodes::{EpisodeSet, IN_MEMORY_SCENE, NavEpisode};
use crate::env::error::{EnvError, Result};
use crate::env::goal::{EpisodeChoice, GoalClass, ResetOptions};
use crate::env::house_split::HouseId;
use crate::physics::RobotPose;

impl NavEnv {
    /// The env's episode set (spec field `task.episodes_file`), read on first use; `None`
    /// when the spec names none.
    ///
    /// # Errors
    /// [`EnvError::EpisodesIo`] / [`EnvError::EpisodeFormat`] naming the file.
    pub fn episode_set(&mut self) -> Result<Option<Arc<EpisodeSet>>, EnvError> {
        if self.episodes.is_none()
            && let Some(path) = &self.spec.task.episodes_file
        {
            self.episodes = Some(Arc::new(EpisodeSet::read(path)?));
        }
        Ok(self.episodes.clone())
    }

    /// Makes `set` the env's episode set (instead of the spec's file), walked from its first
    /// episode.
    pub fn set_episode_set(&mut self, set: Arc<EpisodeSet>) {
        self.episodes = Some(set);
        self.next_episode = 0;
    }

    /// The episode a reset replays, if any (see [`NavEnv::reset`]).
    pub(super) fn episode_to_replay(
        &mut self,
        seed: Option<u64>,
        options: &ResetOptions,
    ) -> Result<Option<NavEpisode>, EnvError> {
        match &options.episode {
            Some(EpisodeChoice::Episode(ep)) => {
                ep.validate(Path::new("<reset options>"), "episode")?;
                Ok(Some((**ep).clone()))
            }
            Some(EpisodeChoice::Index(i)) => {
                let set = self.episode_set()?;
                let count = set.as_ref().map_or(0, |s| s.len());
                let ep = set
                    .and_then(|s| s.episodes.get(*i).cloned())
                    .ok_or(EnvError::NoSuchEpisode { index: *i, count })?;
                self.next_episode = i + 1;
                Ok(Some(ep))
            }
            None if options.scene.is_none()
                && options.goal.is_none()
                && options.goal_label.is_none() =>
            {
                let Some(set) = self.episode_set()? else {
                    return Ok(None);
                };
                if set.is_empty() {
                    return Err(EnvError::NoSuchEpisode { index: 0, count: 0 });
                }
                let n = set.len();
                let i = match seed {
                    Some(s) => (s % n as u64) as usize,
                    None => self.next_episode % n,
                };
                self.next_episode = i + 1;
                Ok(Some(set.episodes[i].clone()))
            }
            None => Ok(None),
        }
    }

    /// Where the scene file `path` of an episode is: `path` itself when it exists, else below
    /// the spec's [`crate::env::spec::SceneSpec::scenes_dir`] (the path, then its file name).
    ///
    /// # Errors
    /// [`EnvError::EpisodeSceneMissing`] naming every place tried.
    fn locate_episode_scene(&self, path: &Path) -> Result<PathBuf> {
        let mut tried = vec![path.to_path_buf()];
        if let Some(root) = &self.spec.scene.scenes_dir {
            let below: PathBuf = path
                .components()
                .filter(|c| matches!(c, std::path::Component::Normal(_)))
                .collect();
            tried.push(root.join(below));
            if let Some(file) = path.file_name() {
                tried.push(root.join(file));
            }
        }
        tried.dedup();
        match tried.iter().find(|p| p.is_file()) {
            Some(found) => Ok(found.clone()),
            None => Err(EnvError::EpisodeSceneMissing {
                scene: path.to_path_buf(),
                tried: tried
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
            }),
        }
    }

    /// Switches to `ep`'s scene unless it is the current one; its goal class, text and start.
    pub(super) fn replay_setup(
        &mut self,
        ep: &NavEpisode,
    ) -> Result<(GoalClass, String, RobotPose)> {
        if ep.scene_id != IN_MEMORY_SCENE {
            let (path, name) = ep.scene();
            let held = self.spec.scene.name.as_deref();
            let current = self.spec.scene.path.as_deref().is_some_and(|p| {
                (p == path
                    || matches!((p.canonicalize(), path.canonicalize()), (Ok(a), Ok(b)) if a == b))
                    && self.spec.scene.name == name
                    // By id: the held scene, whichever folder the episode file names it in.
                    || ep.names_scene(p, held)
            });
            if !current {
                match HouseId::of_scene(&path, name.as_deref()) {
                    Some(id) => self.switch_house(id)?,
                    None => {
                        let path = self.locate_episode_scene(&path)?;
                        self.switch_scene(path, name)?;
                    }
                }
            }
        }
        let ctx = self.ctx.clone();
        let unknown = |what: String| EnvError::UnknownGoal {
            goal: what,
            labels: ctx.labels().join(", "),
        };
        let is_label = ctx.classes().iter().any(|c| c.label == ep.object_category);
        let goal = match (ep.goal_object_id, &ep.goal_room) {
            (Some(id), _) => ctx
                .instance_goal(id)
                .filter(|g| g.label == ep.object_category)
                .ok_or_else(|| {
                    unknown(format!(
                        "{} (goal_object_id {id}: no goal object of that category)",
                        ep.object_category
                    ))
                })?,
            (None, Some(kind)) if !is_label && *kind == ep.object_category => {
                ctx.room_goal(kind).ok_or_else(|| {
                    unknown(format!("{kind} (goal_room: the scene has no such room)"))
                })?
            }
            (None, Some(kind)) => ctx
                .in_room_goal(std::slice::from_ref(&ep.object_category), kind)
                .ok_or_else(|| {
                    unknown(format!(
                        "{} in the {kind} (goal_room: no such object in such a room)",
                        ep.object_category
                    ))
                })?,
            (None, None) => self.category_goal(&ctx, ep)?,
        };
        let text = match ep.goal_text() {
            Some(t) => t.to_string(),
            None => goal.sample_phrasing(&self.phrasings, &self.spec.task.templates, &mut self.rng),
        };
        Ok((goal, text, ep.start_pose()))
    }

    /// The goal class of a category episode: its `object_category`'s, or what its goal text
    /// means when that is the category (a `a|b` union).
    fn category_goal(&self, ctx: &SceneContext, ep: &NavEpisode) -> Result<GoalClass> {
        Ok(
            match ctx.classes().iter().find(|c| c.label == ep.object_category) {
                Some(c) => c.clone(),
                None => {
                    let text = ep.goal_text().unwrap_or(&ep.object_category);
                    match ctx.class_for_text(text, &self.encoder) {
                        Ok(c) if c.label == ep.object_category => c,
                        _ => {
                            return Err(EnvError::UnknownGoal {
                                goal: ep.object_category.clone(),
                                labels: ctx.labels().join(", "),
                            });
                        }
                    }
                }
            },
        )
    }
}
