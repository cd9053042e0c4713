//! Built house worlds and an env's house draws: [`HouseCache`] (bounded, least recently used
//! dropped first, shared by a vector env's envs) and the draws that pick each reset's house
//! (see [`super::house_split`] for the splits and names).

use std::sync::{Arc, Mutex, PoisonError};

use rand_chacha::ChaCha8Rng;

use super::context::SceneContext;
use super::error::{EnvError, Result};
use super::house_split::{HouseId, HousesSpec, draw_house, house_rng};
use super::spec::EnvSpec;

/// The draws of an env of `spec` (a `[scene.houses]` spec) and the world of its first
/// house: the house `reset(Some(spec.seed))` plays in, built into the draws' cache.
///
/// # Errors
/// [`EnvError::MissingScene`] without `[scene.houses]`; as [`SceneContext::from_house`].
pub(crate) fn first_house(spec: &EnvSpec) -> Result<(HouseDraw, HouseId, Arc<SceneContext>)> {
    let mut draw = HouseDraw::of_spec(spec).ok_or(EnvError::MissingScene {
        id: spec.id.clone(),
    })?;
    let id = draw.next(Some(spec.seed))?;
    // No episode begun in it yet: the first reset without a seed is its first.
    draw.episodes = 0;
    let ctx = draw.cache.get_or_build(id, spec)?;
    Ok((draw, id, ctx))
}

/// Built house worlds, least recently used dropped first beyond `capacity` (shared by the
/// envs of a vector env; a house two envs build at once is kept once).
pub struct HouseCache {
    capacity: usize,
    /// Most recently used last.
    entries: Mutex<Vec<(HouseId, Arc<SceneContext>)>>,
    /// Houses built so far (cache misses).
    built: Mutex<usize>,
}

impl std::fmt::Debug for HouseCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HouseCache")
            .field("capacity", &self.capacity)
            .field("houses", &self.ids())
            .finish()
    }
}

impl HouseCache {
    /// An empty cache of at most `capacity` houses (at least 1).
    pub fn new(capacity: usize) -> Self {
        Self {
            capacity: capacity.max(1),
            entries: Mutex::new(Vec::new()),
            built: Mutex::new(0),
        }
    }

    /// The bound on cached houses.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The cached houses, least recently used first.
    pub fn ids(&self) -> Vec<HouseId> {
        let entries = self.entries.lock().unwrap_or_else(PoisonError::into_inner);
        entries.iter().map(|e| e.0).collect()
    }

    /// Houses built so far (each miss builds one).
    pub fn built(&self) -> usize {
        *self.built.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// House `id`'s world: the cached one, else built for `spec` ([`SceneContext::from_house`], outside
    /// the lock) and cached.
    ///
    /// # Errors
    /// As [`SceneContext::from_house`].
    pub fn get_or_build(&self, id: HouseId, spec: &EnvSpec) -> Result<Arc<SceneContext>> {
        if let Some(ctx) = self.touch(id) {
            return Ok(ctx);
        }
        let ctx = SceneContext::from_house(id, spec)?;
        *self.built.lock().unwrap_or_else(PoisonError::into_inner) += 1;
        let mut entries = self.entries.lock().unwrap_or_else(PoisonError::into_inner);
        // Built meanwhile by another env: keep that one (the same world, bit for bit).
        if let Some(i) = entries.iter().position(|e| e.0 == id) {
            let e = entries.remove(i);
            let ctx = e.1.clone();
            entries.push(e);
            return Ok(ctx);
        }
        entries.push((id, ctx.clone()));
        while entries.len() > self.capacity {
            entries.remove(0);
        }
        Ok(ctx)
    }

    /// The cached world of `id`, marked most recently used.
    fn touch(&self, id: HouseId) -> Option<Arc<SceneContext>> {
        let mut entries = self.entries.lock().unwrap_or_else(PoisonError::into_inner);
        let i = entries.iter().position(|e| e.0 == id)?;
        let e = entries.remove(i);
        let ctx = e.1.clone();
        entries.push(e);
        Some(ctx)
    }
}

/// An env's house draws: which house each reset plays in.
#[derive(Debug)]
pub(crate) struct HouseDraw {
    spec: HousesSpec,
    /// The env's id (named in errors).
    id: String,
    cache: Arc<HouseCache>,
    rng: ChaCha8Rng,
    /// The house of the last draw.
    current: Option<HouseId>,
    /// Episodes begun in it.
    episodes: u32,
}

impl HouseDraw {
    /// Draws for an env of `spec` (none without `[scene.houses]`), first seeded by the
    /// spec's seed, with a cache of its own.
    pub(crate) fn of_spec(spec: &EnvSpec) -> Option<Self> {
        let houses = spec.scene.houses.as_ref()?;
        Some(Self {
            spec: houses.clone(),
            id: spec.id.clone(),
            cache: Arc::new(HouseCache::new(houses.cache_houses)),
            rng: house_rng(spec.seed),
            current: None,
            episodes: 0,
        })
    }

    /// The cache.
    pub(crate) fn cache(&self) -> &Arc<HouseCache> {
        &self.cache
    }

    /// Shares `cache` (a vector env's).
    pub(crate) fn set_cache(&mut self, cache: Arc<HouseCache>) {
        self.cache = cache;
    }

    /// The house of the reset about to start: a fresh draw for a reset with `seed` (from
    /// `seed` alone), the first reset, or every [`HousesSpec::switch_every_episodes`]
    /// episodes; else the current one.
    ///
    /// # Errors
    /// As [`HousesSpec::house`].
    pub(crate) fn next(&mut self, seed: Option<u64>) -> Result<HouseId, EnvError> {
        if let Some(s) = seed {
            self.rng = house_rng(s);
            self.current = None;
        }
        if let Some(id) = self.current
            && self.episodes < self.spec.switch_every_episodes
        {
            self.episodes += 1;
            return Ok(id);
        }
        let id = draw_house(&self.spec, &mut self.rng, &self.id)?;
        self.current = Some(id);
        self.episodes = 1;
        Ok(id)
    }
}
