//! Scene switching: files and dataset scenes through the env's scene cache, generated houses
//! through the shared [`crate::env::HouseCache`].

use std::path::PathBuf;
use std::sync::Arc;

use super::state::NavEnv;
use crate::env::context::SceneContext;
use crate::env::error::Result;
use crate::env::house_split::{HOUSES_DATASET, HouseId};

/// Scenes an env keeps loaded after a [`ResetOptions::scene`] switch (least recently used
/// dropped first).
pub const SCENE_CACHE_SIZE: usize = 4;

impl NavEnv {
    /// Makes `path` (dataset scene `name`) the env's scene, loading it unless it is the current
    /// one or cached.
    pub(super) fn switch_scene(&mut self, path: PathBuf, name: Option<String>) -> Result<()> {
        match HouseId::of_scene(&path, name.as_deref()) {
            Some(id) => self.switch_house(id),
            None => self.switch_scene_with(path, name, None),
        }
    }

    /// Makes house `id` the env's scene: from the house cache of a `[scene.houses]` env
    /// (built into it unless there), else through the env's own scene cache.
    pub(super) fn switch_house(&mut self, id: HouseId) -> Result<()> {
        if self.house() == Some(id) {
            return Ok(());
        }
        let Some(draw) = &self.houses else {
            return self.switch_scene_with(HOUSES_DATASET.into(), Some(id.name()), None);
        };
        let ctx = draw.cache().get_or_build(id, &self.spec)?;
        self.ctx = ctx;
        self.spec = self
            .spec
            .clone()
            .with_scene(HOUSES_DATASET, Some(id.name()));
        self.episode = None;
        Ok(())
    }

    /// The house of the reset about to start ([`crate::env::HousesSpec::switch_every_episodes`];
    /// a reset with `seed` draws from it alone), switched to; nothing without
    /// `[scene.houses]`.
    pub(super) fn draw_house(&mut self, seed: Option<u64>) -> Result<()> {
        let Some(draw) = self.houses.as_mut() else {
            return Ok(());
        };
        let id = draw.next(seed)?;
        self.switch_house(id)
    }

    /// As a [`ResetOptions::scene`] switch, with an already built context of that scene (a
    /// [`crate::env::VecEnv`] loads a scene once for all its envs). The next call must be a reset.
    ///
    /// # Errors
    /// Scene loading errors when `ctx` is `None` and the scene is neither current nor cached.
    pub fn switch_scene_with(
        &mut self,
        path: PathBuf,
        name: Option<String>,
        ctx: Option<Arc<SceneContext>>,
    ) -> Result<()> {
        let key = (Some(path.clone()), name.clone());
        let current = (self.spec.scene.path.clone(), self.spec.scene.name.clone());
        if key == current {
            return Ok(());
        }
        let cached = self.scenes.iter().position(|(k, _)| *k == key);
        let ctx = match (ctx, cached) {
            (Some(c), i) => {
                if let Some(i) = i {
                    self.scenes.remove(i);
                }
                c
            }
            (None, Some(i)) => self.scenes.remove(i).1,
            (None, None) => {
                SceneContext::from_spec(&self.spec.clone().with_scene(path.clone(), name.clone()))?
            }
        };
        let old = std::mem::replace(&mut self.ctx, ctx);
        self.scenes.push((current, old));
        if self.scenes.len() > SCENE_CACHE_SIZE {
            self.scenes.remove(0);
        }
        self.spec = self.spec.clone().with_scene(path, name);
        self.episode = None;
        Ok(())
    }
}
