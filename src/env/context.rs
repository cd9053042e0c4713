//! [`SceneContext`]: everything about a scene that episodes share (scene, renderer, physics,
//! navigation grid, goal classes); built once, shared by `Arc` between the envs of a
//! [`super::VecEnv`].

use std::sync::{Arc, Mutex, OnceLock};

use parry3d::shape::CompositeShapeRef;

use super::error::Result;
use crate::embed::Embedder;
use crate::grid::{Cell, Grid2, OccupancyGrid, distance_field};
use crate::language::{
    GoalCandidate, GoalResolver, LanguageError, MatchKind, exact_spans, parse_relation, words,
};
use crate::map::TrainedMap;
use crate::math::{Vec2, Vec3};
use crate::physics::PhysicsScene;
use crate::plan::{GridPlanner, GridPlannerConfig, GroundTruthField, SceneField};
use crate::scene::{GroundTruth, Scene, SceneRoom, is_structural, load_scene};
use crate::sensor::Renderer;

use super::classes::ClassTable;
use super::error::EnvError;
use super::expert_planner::ExpertPlanner;
use super::goal::GoalClass;
use super::house_split::{
    GoalSplit, HOUSES_DATASET, HouseId, HouseSplit, draw_house, goal_split_of, house_rng,
};
use super::map_expert::{ExpertSource, MapCacheEntry, cached_map};
use super::spec::EnvSpec;

/// Heights above the floor at which the distance to a goal object is measured, metres: the
/// robot's distance to an object is the smallest over these points above its centre.
const PROBE_HEIGHTS_M: [f32; 5] = [0.05, 0.35, 0.65, 0.95, 1.25];

/// Label, instance ids, descriptions and goal cells of one class under construction.
type ClassParts = (String, Vec<u32>, Vec<String>, Vec<(Cell, f32)>);

/// One goal object: where it is and the free cells from which it counts as reached.
#[derive(Clone, Debug)]
struct ObjectRegion {
    instance_id: u32,
    label: String,
    /// Its bounds centre in the floor plane, metres.
    centre: Vec2,
    /// Free cells within the success distance of its surface.
    cells: Vec<Cell>,
    /// Per cell, that distance, metres.
    cells_m: Vec<f32>,
}

/// Resolves one part of a relational goal to labels (`true`: it must name them); `None` when
/// it does not resolve.
type PartResolver<'a> = dyn Fn(&str, bool) -> Result<Option<Vec<String>>, EnvError> + 'a;

/// A goal resolver with the encoder it was built with.
type ResolverFor = (Arc<dyn Embedder>, Arc<GoalResolver>);

/// Shared, immutable per-scene data.
pub struct SceneContext {
    scene: Arc<Scene>,
    renderer: Renderer,
    physics: PhysicsScene,
    field: GroundTruthField,
    grid: OccupancyGrid,
    floor_z: f32,
    object_truth: Vec<(u32, GroundTruth)>,
    /// Per goal object: where it is and its free cells within the success distance.
    object_regions: Vec<ObjectRegion>,
    classes: Vec<GoalClass>,
    class_table: ClassTable,
    success_distance_m: f32,
    /// What the expert is built from, on first use.
    spec: EnvSpec,
    /// The expert's planner, built on first use ([`SceneContext::expert_planner`]).
    expert: OnceLock<ExpertPlanner>,
    /// Held while the expert is built, so concurrent envs train one map.
    expert_build: Mutex<()>,
    map_cache: OnceLock<MapCacheEntry>,
    /// The goal resolvers over the classes, one per encoder they were built with (kept alive
    /// beside it), built on first use ([`SceneContext::goal_resolver`]).
    resolvers: Mutex<Vec<ResolverFor>>,
    /// The same for the scene's room kinds ([`SceneContext::room_kinds`]).
    room_resolvers: Mutex<Vec<ResolverFor>>,
}

impl std::fmt::Debug for SceneContext {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SceneContext")
            .field("objects", &self.scene.objects.len())
            .field("grid", &(self.grid.width, self.grid.height))
            .field("classes", &self.classes.len())
            .finish()
    }
}

impl SceneContext {
    /// Loads the spec's scene (a generated house for a house name or a `[scene.houses]` spec,
    /// see [`super::HousesSpec`]) and builds the renderer, the physics world, the navigation grid
    /// (the [`GridPlanner`]'s grid over the exact [`GroundTruthField`], robot bounding radius,
    /// no buffer) and the goal classes.
    ///
    /// # Errors
    /// [`EnvError::MissingScene`], scene loading and physics errors.
    pub fn from_spec(spec: &EnvSpec) -> Result<Arc<Self>> {
        // A generated house: the one named, else the spec's first draw.
        if let Some(path) = &spec.scene.path
            && let Some(id) = HouseId::of_scene(path, spec.scene.name.as_deref())
        {
            return Self::from_house(id, spec);
        }
        if let (None, Some(houses)) = (&spec.scene.path, &spec.scene.houses) {
            // The house `reset(Some(spec.seed))` plays in (as the env's first draw).
            let id = draw_house(houses, &mut house_rng(spec.seed), &spec.id)?;
            return Self::from_house(id, spec);
        }
        let path = spec.scene.path.as_ref().ok_or(EnvError::MissingScene {
            id: spec.id.clone(),
        })?;
        let scene = load_scene(path, spec.scene.name.as_deref())?;
        Self::from_scene(scene, spec)
    }

    /// The world of house `id` for `spec`: generated in memory and built (no disk), its class
    /// ids those of [`crate::scene::generate::semantic_classes`] in every house. In `train`
    /// houses with [`HousesSpec::hold_out_unseen`] the `unseen` categories are no goal.
    ///
    /// # Errors
    /// Generator, physics and ground-truth errors.
    pub fn from_house(id: HouseId, spec: &EnvSpec) -> Result<Arc<Self>> {
        let mut spec = spec.clone();
        let hold_out = spec.scene.houses.as_ref().is_none_or(|h| h.hold_out_unseen);
        if id.split == HouseSplit::Train && hold_out {
            spec.task.excluded_labels.extend(
                crate::scene::generate::semantic_classes()
                    .into_iter()
                    .map(|(l, _)| l)
                    .filter(|l| goal_split_of(l) == GoalSplit::Unseen),
            );
        }
        spec.scene.path = Some(HOUSES_DATASET.into());
        spec.scene.name = Some(id.name());
        let mut scene = id.generate()?.to_scene();
        // The generator's fixed class ids (as its written datasets' lexicon holds them): a
        // category has the same `class` observation id in every house.
        scene.semantic_lexicon = crate::scene::generate::semantic_classes()
            .into_iter()
            .map(|(name, id)| (id, name))
            .collect();
        Self::from_scene(scene, &spec)
    }

    /// As [`SceneContext::from_spec`] with an already loaded scene.
    ///
    /// # Errors
    /// Physics and ground-truth errors.
    pub fn from_scene(scene: Scene, spec: &EnvSpec) -> Result<Arc<Self>> {
        let scene = Arc::new(scene);
        let physics = PhysicsScene::new(&scene, spec.robot)?;
        let field = GroundTruthField::new(&scene)?;
        let floor_z = physics.floor_z();
        let (lo, hi) = physics.bounds();
        let grid = planner_grids(&field, spec, (lo, hi), floor_z, 0.0)?.coarse;
        let mut object_truth = Vec::new();
        let mut object_regions = Vec::new();
        let mut regions: Vec<ClassParts> = Vec::new();
        let success = spec.task.success_distance_m;
        for o in &scene.objects {
            if o.triangle_count() == 0 || is_structural(&o.label) || spec.task.excludes(&o.label) {
                continue;
            }
            let truth = GroundTruth::of_objects([o])?;
            let cells = region_cells(&grid, &truth, o.bounds(), floor_z, success);
            let entry = match regions.iter_mut().find(|r| r.0 == o.label) {
                Some(e) => e,
                None => {
                    regions.push((o.label.clone(), Vec::new(), Vec::new(), Vec::new()));
                    let n = regions.len() - 1;
                    &mut regions[n]
                }
            };
            entry.1.push(o.instance_id);
            if let Some(d) = &o.description {
                entry.2.push(d.clone());
            }
            entry.3.extend(cells.iter().copied());
            let centre = o
                .bounds()
                .map_or(Vec2::ZERO, |(lo, hi)| ((lo + hi) * 0.5).truncate());
            let (region_cells, cells_m): (Vec<Cell>, Vec<f32>) = cells.iter().copied().unzip();
            object_regions.push(ObjectRegion {
                instance_id: o.instance_id,
                label: o.label.clone(),
                centre,
                cells: region_cells,
                cells_m,
            });
            object_truth.push((o.instance_id, truth));
        }
        regions.sort_by(|a, b| a.0.cmp(&b.0));
        let classes = regions
            .into_iter()
            .filter(|r| !r.3.is_empty())
            .map(|(label, instance_ids, descriptions, cells)| {
                let (region, region_distance_m) = merge_region(cells);
                let field = distance_field(&grid, &region);
                GoalClass {
                    label,
                    instance_ids,
                    descriptions,
                    region,
                    region_distance_m,
                    field,
                    rooms: Vec::new(),
                }
            })
            .collect();
        let renderer = Renderer::new(scene.clone());
        let class_table = ClassTable::from_scene(&scene);
        Ok(Arc::new(Self {
            scene,
            renderer,
            physics,
            field,
            grid,
            floor_z,
            object_truth,
            object_regions,
            classes,
            class_table,
            success_distance_m: success,
            spec: spec.clone(),
            expert: OnceLock::new(),
            expert_build: Mutex::new(()),
            map_cache: OnceLock::new(),
            resolvers: Mutex::new(Vec::new()),
            room_resolvers: Mutex::new(Vec::new()),
        }))
    }

    /// As [`SceneContext::from_scene`], with the expert planning on `map` (a USA-Net map of
    /// this scene trained elsewhere, e.g. by the demo), called `name` in reports.
    ///
    /// # Errors
    /// As [`SceneContext::from_scene`], or a map that gives no occupancy grid.
    pub fn from_scene_with_map(
        scene: Scene,
        spec: &EnvSpec,
        map: &TrainedMap,
        name: &str,
    ) -> Result<Arc<Self>> {
        let ctx = Self::from_scene(scene, spec)?;
        let planner = ctx.map_expert(
            map,
            format!(
                "grid {:.0} cm over the USA-Net map {name}",
                spec.task.grid_cell_m * 100.0
            ),
        )?;
        // Freshly built, not shared yet: the cell is empty.
        let _ = ctx.expert.set(planner);
        Ok(ctx)
    }

    /// As [`SceneContext::from_scene`], with the expert following `expert` (grids of the
    /// user's own, e.g. from another mapper; planned on in world coordinates).
    ///
    /// # Errors
    /// As [`SceneContext::from_scene`].
    pub fn from_scene_with_expert(
        scene: Scene,
        spec: &EnvSpec,
        expert: ExpertPlanner,
    ) -> Result<Arc<Self>> {
        let ctx = Self::from_scene(scene, spec)?;
        let _ = ctx.expert.set(expert);
        Ok(ctx)
    }

    /// The expert on a USA-Net map: the grid of [`Self::map_occupancy`] with the planner's
    /// default buffer, the same with no buffer as its fallback, and the buffered fine grid as
    /// the grid its steps are checked on.
    fn map_expert(&self, map: &TrainedMap, name: String) -> Result<ExpertPlanner> {
        let buffered = self.map_occupancy(map, GridPlannerConfig::default().buffer_m)?;
        let tight = self.map_occupancy(map, 0.0)?;
        Ok(ExpertPlanner::new(buffered.coarse, name)
            .with_fallback(tight.coarse)
            .with_step_grid(buffered.fine))
    }

    /// The occupancy grids over a USA-Net map: the grid planner over the map (its SDF and
    /// observed space) at the spec's cell, the robot's bounding radius and `buffer_m`.
    fn map_occupancy(&self, map: &TrainedMap, buffer_m: f32) -> Result<PlannerGrids> {
        planner_grids(
            map,
            &self.spec,
            self.physics.bounds(),
            self.floor_z,
            buffer_m,
        )
    }

    /// Builds the expert's planner for the spec's source: the env grid over the exact field
    /// (`ground_truth`), or the grid over the scene's USA-Net map (`map`: made once by the
    /// spec's recipe and kept in the artefact store, see [`cached_map`]).
    fn build_expert(&self) -> Result<ExpertPlanner> {
        let spec = &self.spec;
        Ok(match spec.expert.source {
            ExpertSource::GroundTruth => {
                let buffered = planner_grids(
                    &self.field,
                    spec,
                    self.physics.bounds(),
                    self.floor_z,
                    GridPlannerConfig::default().buffer_m,
                )?;
                ExpertPlanner::new(
                    self.grid.clone(),
                    format!(
                        "grid {:.0} cm over the exact scene field (oracle)",
                        spec.task.grid_cell_m * 100.0
                    ),
                )
                .with_step_grid(buffered.fine)
            }
            ExpertSource::Map => {
                let (map, entry) = cached_map(&self.scene, &spec.expert, &spec.encoder)?;
                let name = format!(
                    "grid {:.0} cm over the USA-Net map {}",
                    spec.task.grid_cell_m * 100.0,
                    entry.key
                );
                // Recorded before the grids are built: the map exists even when they fail.
                let _ = self.map_cache.set(entry);
                self.map_expert(&map, name)?
            }
        })
    }

    /// The scene.
    pub fn scene(&self) -> &Arc<Scene> {
        &self.scene
    }

    /// The renderer.
    pub fn renderer(&self) -> &Renderer {
        &self.renderer
    }

    /// The rapier world.
    pub fn physics(&self) -> &PhysicsScene {
        &self.physics
    }

    /// The exact scene field (the env grid's and the oracle expert's source).
    pub fn field(&self) -> &GroundTruthField {
        &self.field
    }

    /// The navigation grid (free = the robot's bounding circle clears every obstacle).
    pub fn grid(&self) -> &OccupancyGrid {
        &self.grid
    }

    /// The floor height, metres.
    pub fn floor_z(&self) -> f32 {
        self.floor_z
    }

    /// The goal classes (sorted by label), only those with a non-empty goal region.
    pub fn classes(&self) -> &[GoalClass] {
        &self.classes
    }

    /// The scene's category ids (the `class` observation's table).
    pub fn class_table(&self) -> &ClassTable {
        &self.class_table
    }

    /// The free navigation cells whose centre lies within the success distance of the goal
    /// object `instance_id` (empty for objects that are no goal).
    pub fn object_region(&self, instance_id: u32) -> &[Cell] {
        self.object_regions
            .iter()
            .find(|r| r.instance_id == instance_id)
            .map_or(&[], |r| r.cells.as_slice())
    }

    /// The success distance the regions were built with, metres.
    pub fn success_distance_m(&self) -> f32 {
        self.success_distance_m
    }

    /// Distance from the robot at floor position `p` to the nearest surface of the objects
    /// `ids`, metres: the smallest over points at [`PROBE_HEIGHTS_M`] above `p`.
    ///
    /// Exact (the unsigned distance of [`GroundTruth::distance`]); each probe's search is
    /// bounded by the best distance found so far, so far objects and heights cost little.
    pub fn distance_to_objects(&self, p: Vec2, ids: &[u32]) -> f32 {
        self.object_truth
            .iter()
            .filter(|(id, _)| ids.contains(id))
            .fold(f32::INFINITY, |best, (_, t)| {
                probe_distance(t, p, self.floor_z, best)
            })
    }

    /// Distance from `p` to `goal`, metres: to its objects' surfaces
    /// ([`Self::distance_to_objects`]), or for a room goal to the nearest of its rooms (0
    /// inside).
    pub fn distance_to_goal(&self, p: Vec2, goal: &GoalClass) -> f32 {
        if goal.rooms.is_empty() {
            self.distance_to_objects(p, &goal.instance_ids)
        } else {
            goal.rooms
                .iter()
                .map(|r| r.distance(p))
                .fold(f32::INFINITY, f32::min)
        }
    }

    /// The goal candidates of the scene: one per goal class (label and descriptions).
    pub fn goal_candidates(&self) -> Vec<GoalCandidate> {
        self.classes
            .iter()
            .map(|c| GoalCandidate::new(&c.label).with_descriptions(c.descriptions.clone()))
            .collect()
    }

    /// The resolver of goal texts over the goal classes ([`crate::language`], the spec's
    /// `task.resolver`) for `encoder`: built on first use with that encoder (its texts
    /// embedded once) and kept for the envs that share this context and encoder.
    ///
    /// # Errors
    /// [`EnvError::Resolver`]: no goal class, a bad `task.resolver`, the encoder failing.
    pub fn goal_resolver(
        &self,
        encoder: &Arc<dyn Embedder>,
    ) -> Result<Arc<GoalResolver>, EnvError> {
        cached_resolver(&self.resolvers, encoder, || {
            GoalResolver::new(
                &self.goal_candidates(),
                encoder.as_ref(),
                self.spec.task.resolver.clone(),
            )
            .map_err(|source| EnvError::Resolver {
                id: self.spec.id.clone(),
                source,
            })
        })
    }

    /// The goal class for a goal text, resolved by meaning ([`Self::goal_resolver`]): one
    /// object for an instance goal ("the lamp next to the bed": the lamp nearest a bed), else
    /// the class of the label it means, or the union of several when it means more than one
    /// ("a place to wash my hands": sink and washbasin).
    ///
    /// # Errors
    /// [`EnvError::UnresolvedGoal`] when nothing matches well enough (naming the nearest
    /// labels and their scores) or the text is empty; [`EnvError::Resolver`].
    pub fn class_for_text(
        &self,
        text: &str,
        encoder: &Arc<dyn Embedder>,
    ) -> Result<GoalClass, EnvError> {
        let resolver = self.goal_resolver(encoder)?;
        if let Some(instance) = self.instance_for_text(text, &resolver, encoder)? {
            return Ok(instance);
        }
        if let Some(room) = self.room_for_text(text, &resolver, encoder)? {
            return Ok(room);
        }
        let resolution = resolver.resolve(text, encoder.as_ref()).map_err(|source| {
            EnvError::UnresolvedGoal {
                goal: text.to_string(),
                source,
            }
        })?;
        let matching: Vec<&GoalClass> = self
            .classes
            .iter()
            .filter(|c| resolution.labels.contains(&c.label))
            .collect();
        self.union_of(&matching)
            .ok_or_else(|| EnvError::UnknownGoal {
                goal: text.into(),
                labels: self.labels().join(", "),
            })
    }

    /// The distinct room kinds of the scene ([`crate::scene::SceneRoom::kind`]), sorted.
    pub fn room_kinds(&self) -> Vec<String> {
        let mut kinds: Vec<String> = self.scene.rooms.iter().map(|r| r.kind()).collect();
        kinds.sort();
        kinds.dedup();
        kinds
    }

    /// The resolver of room kinds for `encoder` (names only, no lexicon), built on first use;
    /// `None` for a scene without rooms.
    fn room_resolver(
        &self,
        encoder: &Arc<dyn Embedder>,
    ) -> Result<Option<Arc<GoalResolver>>, EnvError> {
        let kinds = self.room_kinds();
        if kinds.is_empty() {
            return Ok(None);
        }
        let candidates: Vec<GoalCandidate> = kinds.iter().map(GoalCandidate::new).collect();
        let config = self.spec.task.resolver.clone().with_lexicon(false);
        cached_resolver(&self.room_resolvers, encoder, || {
            GoalResolver::new(&candidates, encoder.as_ref(), config).map_err(|source| {
                EnvError::Resolver {
                    id: self.spec.id.clone(),
                    source,
                }
            })
        })
        .map(Some)
    }

    /// The room kind `text` asks for by name ("go to the kitchen"), when the scene knows rooms
    /// and the text does not ask for an object by name.
    fn named_room(
        &self,
        text: &str,
        objects: &GoalResolver,
        encoder: &Arc<dyn Embedder>,
    ) -> Result<Option<String>, EnvError> {
        let Some(rooms) = self.room_resolver(encoder)? else {
            return Ok(None);
        };
        let named = |r: &GoalResolver| -> Result<Option<String>, EnvError> {
            let ranking =
                r.rank(text, encoder.as_ref())
                    .map_err(|source| EnvError::UnresolvedGoal {
                        goal: text.to_string(),
                        source,
                    })?;
            Ok(ranking
                .first()
                .filter(|s| matches!(s.kind, MatchKind::Name | MatchKind::Typo))
                .map(|s| s.label.clone()))
        };
        // The room must end the request ("go to the kitchen, please"), not describe what
        // follows it ("the bathroom basin under the mirror").
        let text_words = words(text);
        let tail_ok = |kind: &str| {
            let name = words(kind);
            exact_spans(&text_words, &name).iter().any(|&i| {
                text_words[i + name.len()..].iter().all(|w| {
                    ["please", "now", "thanks", "quickly", "for", "me"].contains(&w.as_str())
                })
            })
        };
        match named(&rooms)? {
            Some(kind) if tail_ok(&kind) && named(objects)?.is_none() => Ok(Some(kind)),
            _ => Ok(None),
        }
    }

    /// A room goal ("go to the kitchen", [`Self::named_room`]): the free cells inside every
    /// room of that kind; success is stopping inside one.
    ///
    /// # Errors
    /// The encoder's, as [`EnvError::UnresolvedGoal`].
    fn room_for_text(
        &self,
        text: &str,
        objects: &GoalResolver,
        encoder: &Arc<dyn Embedder>,
    ) -> Result<Option<GoalClass>, EnvError> {
        let Some(kind) = self.named_room(text, objects, encoder)? else {
            return Ok(None);
        };
        Ok(self.room_goal(&kind))
    }

    /// The room goal of room kind `kind` ([`crate::scene::SceneRoom::kind`]): the free cells
    /// inside every room of that kind; success is stopping inside one. `None` when the scene
    /// has no such room or it has no free cell.
    pub fn room_goal(&self, kind: &str) -> Option<GoalClass> {
        let rooms: Vec<SceneRoom> = self
            .scene
            .rooms
            .iter()
            .filter(|r| r.kind() == kind)
            .cloned()
            .collect();
        let region: Vec<Cell> = (0..self.grid.data.len())
            .map(|i| self.grid.cell_of_index(i))
            .filter(|&c| {
                let centre = self.grid.cell_center(c);
                self.grid.is_free(c) && rooms.iter().any(|r| r.contains(centre))
            })
            .collect();
        if region.is_empty() {
            return None;
        }
        Some(GoalClass {
            label: kind.to_string(),
            instance_ids: Vec::new(),
            descriptions: Vec::new(),
            field: distance_field(&self.grid, &region),
            region_distance_m: vec![0.0; region.len()],
            region,
            rooms,
        })
    }

    /// The instance goal of the one object `instance_id` (success: within the success
    /// distance of it alone); `None` when it is no goal object (no free cell near it).
    pub fn instance_goal(&self, instance_id: u32) -> Option<GoalClass> {
        let region = self
            .object_regions
            .iter()
            .find(|r| r.instance_id == instance_id && !r.cells.is_empty())?;
        Some(self.objects_goal(&[region]))
    }

    /// The goal of the objects labelled one of `labels` whose bounds centre lies inside a
    /// room of kind `kind` ("the plant in the bedroom"); `None` when there is none.
    pub fn in_room_goal(&self, labels: &[String], kind: &str) -> Option<GoalClass> {
        let inside: Vec<&ObjectRegion> = self
            .object_regions
            .iter()
            .filter(|r| labels.contains(&r.label) && !r.cells.is_empty())
            .filter(|r| {
                self.scene
                    .rooms
                    .iter()
                    .any(|room| room.kind() == kind && room.contains(r.centre))
            })
            .collect();
        (!inside.is_empty()).then(|| self.objects_goal(&inside))
    }

    /// How an episode file names `goal` beyond its category (see
    /// [`crate::env::NavEpisode::goal_object_id`] and [`crate::env::NavEpisode::goal_room`]):
    /// a room goal by its room kind; an instance goal (fewer objects than its label's class)
    /// by its one object's id, or, for several, by the room kind they all stand in; a
    /// category goal by neither.
    pub fn goal_reference(&self, goal: &GoalClass) -> (Option<u32>, Option<String>) {
        if !goal.rooms.is_empty() {
            return (None, Some(goal.label.clone()));
        }
        let whole = self.classes.iter().find(|c| c.label == goal.label);
        if whole.is_none_or(|c| c.instance_ids == goal.instance_ids) {
            return (None, None);
        }
        if let [id] = goal.instance_ids.as_slice() {
            return (Some(*id), None);
        }
        let kinds: Vec<Option<String>> = goal
            .instance_ids
            .iter()
            .map(|id| {
                let centre = self
                    .object_regions
                    .iter()
                    .find(|r| r.instance_id == *id)?
                    .centre;
                self.scene
                    .rooms
                    .iter()
                    .find(|r| r.contains(centre))
                    .map(SceneRoom::kind)
            })
            .collect();
        match kinds.first() {
            Some(Some(k)) if kinds.iter().all(|x| x.as_deref() == Some(k.as_str())) => {
                (None, Some(k.clone()))
            }
            _ => (None, None),
        }
    }

    /// An instance goal ("the lamp next to the bed", [`parse_relation`]): when the target part
    /// names its label (a [`MatchKind::Name`] or typo of one) and the anchor part resolves to
    /// another label, the goal object of the target's label whose bounds centre
    /// is nearest (in the floor plane) to an object of the anchor's; `None` otherwise (the
    /// text is then resolved as a whole).
    ///
    /// # Errors
    /// The encoder's, as [`EnvError::UnresolvedGoal`].
    fn instance_for_text(
        &self,
        text: &str,
        resolver: &GoalResolver,
        encoder: &Arc<dyn Embedder>,
    ) -> Result<Option<GoalClass>, EnvError> {
        let Some(relation) = parse_relation(text) else {
            return Ok(None);
        };
        // The target must name its category ("the lamp"); "the place by the door" is a
        // description of one thing, read as a whole.
        let part = |t: &str, named: bool| match resolver.resolve(t, encoder.as_ref()) {
            Ok(r) if named && !matches!(r.ranking[0].kind, MatchKind::Name | MatchKind::Typo) => {
                Ok(None)
            }
            Ok(r) => Ok(Some(r.labels)),
            Err(LanguageError::NoMatch { .. } | LanguageError::EmptyGoal) => Ok(None),
            Err(source) => Err(EnvError::UnresolvedGoal {
                goal: text.to_string(),
                source,
            }),
        };
        if relation.relation == "in" || relation.relation == "inside" {
            return self.instances_in_room(&relation, resolver, encoder, &part);
        }
        let (Some(targets), Some(anchors)) = (
            part(&relation.target, true)?,
            part(&relation.anchor, false)?,
        ) else {
            return Ok(None);
        };
        if targets.iter().any(|t| anchors.contains(t)) {
            return Ok(None);
        }
        let anchor_centres: Vec<Vec2> = self
            .object_regions
            .iter()
            .filter(|r| anchors.contains(&r.label))
            .map(|r| r.centre)
            .collect();
        let nearest = self
            .object_regions
            .iter()
            .filter(|r| targets.contains(&r.label) && !r.cells.is_empty())
            .map(|r| {
                let d = anchor_centres
                    .iter()
                    .map(|a| a.distance(r.centre))
                    .fold(f32::INFINITY, f32::min);
                (d, r)
            })
            .min_by(|a, b| {
                a.0.total_cmp(&b.0)
                    .then(a.1.instance_id.cmp(&b.1.instance_id))
            });
        Ok(nearest.map(|(_, r)| self.objects_goal(&[r])))
    }

    /// "The plant in the bedroom": the objects of the named target label whose bounds centre
    /// lies inside a room of the named kind (their union); `None` when the anchor names no
    /// room kind or no such object is inside one.
    fn instances_in_room(
        &self,
        relation: &crate::language::RelationalGoal,
        objects: &GoalResolver,
        encoder: &Arc<dyn Embedder>,
        part: &PartResolver<'_>,
    ) -> Result<Option<GoalClass>, EnvError> {
        let Some(targets) = part(&relation.target, true)? else {
            return Ok(None);
        };
        let Some(kind) = self.named_room(&relation.anchor, objects, encoder)? else {
            return Ok(None);
        };
        Ok(self.in_room_goal(&targets, &kind))
    }

    /// The goal made of these objects (one label, that of the first): their regions merged
    /// (one object's kept as it is), their descriptions.
    fn objects_goal(&self, objects: &[&ObjectRegion]) -> GoalClass {
        let (region, region_distance_m) = match objects {
            [one] => (one.cells.clone(), one.cells_m.clone()),
            _ => merge_region(
                objects
                    .iter()
                    .flat_map(|r| r.cells.iter().copied().zip(r.cells_m.iter().copied()))
                    .collect(),
            ),
        };
        let ids: Vec<u32> = objects.iter().map(|r| r.instance_id).collect();
        GoalClass {
            label: objects.first().map(|r| r.label.clone()).unwrap_or_default(),
            descriptions: self
                .scene
                .objects
                .iter()
                .filter(|o| ids.contains(&o.instance_id))
                .filter_map(|o| o.description.clone())
                .collect(),
            instance_ids: ids,
            field: distance_field(&self.grid, &region),
            region,
            region_distance_m,
            rooms: Vec::new(),
        }
    }

    /// One goal class made of `classes` (their regions merged, labels joined by `|`); `None`
    /// for none.
    fn union_of(&self, matching: &[&GoalClass]) -> Option<GoalClass> {
        match matching {
            [] => return None,
            [one] => return Some((*one).clone()),
            _ => {}
        }
        let (region, region_distance_m) = merge_region(
            matching
                .iter()
                .flat_map(|c| {
                    c.region
                        .iter()
                        .copied()
                        .zip(c.region_distance_m.iter().copied())
                })
                .collect(),
        );
        Some(GoalClass {
            label: matching
                .iter()
                .map(|c| c.label.as_str())
                .collect::<Vec<_>>()
                .join("|"),
            instance_ids: matching
                .iter()
                .flat_map(|c| c.instance_ids.clone())
                .collect(),
            descriptions: matching
                .iter()
                .flat_map(|c| c.descriptions.clone())
                .collect(),
            field: distance_field(&self.grid, &region),
            region,
            region_distance_m,
            rooms: Vec::new(),
        })
    }

    /// A [`GridPlanner`] over the exact scene field (robot bounding radius, no buffer: the env grid,
    /// the spec's grid cell): the oracle's planner.
    ///
    /// # Errors
    /// [`crate::plan::PlanError`] for an invalid config.
    pub fn grid_planner(&self, spec: &EnvSpec) -> Result<GridPlanner<'_, GroundTruthField>> {
        let (lo, hi) = self.physics.bounds();
        Ok(GridPlanner::new(
            &self.field,
            Vec2::new(lo.x, lo.y),
            Vec2::new(hi.x, hi.y),
            self.floor_z,
            GridPlannerConfig {
                cell_m: spec.task.grid_cell_m,
                robot_radius_m: spec.robot.bounding_radius_m(),
                buffer_m: 0.0,
                ..GridPlannerConfig::default()
            },
        )?)
    }

    /// The planner the expert follows ([`super::NavEnv::expert_plan`]), built on first use:
    /// for a `map` source this captures and trains the scene's USA-Net map unless it is cached.
    ///
    /// # Errors
    /// Map capture, training, cache and planner errors (the next call tries again).
    pub fn expert_planner(&self) -> Result<&ExpertPlanner> {
        if let Some(e) = self.expert.get() {
            return Ok(e);
        }
        let _guard = self
            .expert_build
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(e) = self.expert.get() {
            return Ok(e);
        }
        let built = self.build_expert()?;
        Ok(self.expert.get_or_init(|| built))
    }

    /// The expert's planner name without building it.
    pub fn expert_planner_name(&self) -> String {
        match (self.expert.get(), self.spec.expert.source) {
            (Some(e), _) => crate::plan::Planner::name(e),
            (None, ExpertSource::GroundTruth) => format!(
                "grid {:.0} cm over the exact scene field (oracle)",
                self.spec.task.grid_cell_m * 100.0
            ),
            (None, ExpertSource::Map) => format!(
                "grid {:.0} cm over the USA-Net map (built on first use)",
                self.spec.task.grid_cell_m * 100.0
            ),
        }
    }

    /// The map cache entry of a map-based expert once built (`None` for the ground-truth
    /// expert, or before the expert's first use): its key, folder and whether it was reused.
    pub fn map_cache(&self) -> Option<&MapCacheEntry> {
        self.map_cache.get()
    }

    /// The goal labels.
    pub fn labels(&self) -> Vec<String> {
        self.classes.iter().map(|c| c.label.clone()).collect()
    }

    /// Geodesic distance from floor position `p` to a class's region, metres: the smallest
    /// `field + |p - cell centre|` over the cells within 2 cells of `p` (so poses just off the
    /// free grid still get a distance); `None` when none is reachable.
    pub fn geodesic_m(&self, field: &Grid2<f32>, p: Vec2) -> Option<f32> {
        self.nearest_geodesic_cell(field, p).map(|(_, d)| d)
    }

    /// The cell within 2 cells of `p` with the smallest `field + |p - cell centre|`, and that
    /// sum (see [`Self::geodesic_m`]); `None` when none is reachable.
    pub fn nearest_geodesic_cell(&self, field: &Grid2<f32>, p: Vec2) -> Option<(Cell, f32)> {
        let g = &self.grid;
        let fx = ((p.x - g.origin.x) / g.cell_m).floor() as i64;
        let fy = ((p.y - g.origin.y) / g.cell_m).floor() as i64;
        let mut best: Option<(Cell, f32)> = None;
        for dy in -2..=2i64 {
            for dx in -2..=2i64 {
                let (x, y) = (fx + dx, fy + dy);
                if x < 0 || y < 0 || x >= g.width as i64 || y >= g.height as i64 {
                    continue;
                }
                let c = (x as usize, y as usize);
                let d = field.data[g.index(c)];
                let total = d + (g.cell_center(c) - p).length();
                if d.is_finite() && best.is_none_or(|b| total < b.1) {
                    best = Some((c, total));
                }
            }
        }
        best
    }
}

/// The resolver of `cache` built with `encoder`, or a new one from `build`, kept there.
fn cached_resolver(
    cache: &Mutex<Vec<ResolverFor>>,
    encoder: &Arc<dyn Embedder>,
    build: impl FnOnce() -> Result<GoalResolver, EnvError>,
) -> Result<Arc<GoalResolver>, EnvError> {
    let mut resolvers = cache
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some((_, r)) = resolvers.iter().find(|(e, _)| Arc::ptr_eq(e, encoder)) {
        return Ok(r.clone());
    }
    let resolver = Arc::new(build()?);
    resolvers.push((encoder.clone(), resolver.clone()));
    Ok(resolver)
}

/// The smaller of `best` and the unsigned distance from the points at [`PROBE_HEIGHTS_M`] above
/// `p` to `truth`'s surfaces.
fn probe_distance(truth: &GroundTruth, p: Vec2, floor_z: f32, mut best: f32) -> f32 {
    let mesh = CompositeShapeRef(truth.trimesh());
    for h in PROBE_HEIGHTS_M {
        let q = Vec3::new(p.x, p.y, floor_z + h);
        // Only surfaces nearer than `best` can lower it (the search prunes the rest).
        if let Some((_, proj)) = mesh.project_local_point(q, best.min(f32::MAX), false) {
            best = best.min((proj.point - q).length());
        }
    }
    best
}

/// The cells of `cells` in order, each once with its smallest distance.
fn merge_region(mut cells: Vec<(Cell, f32)>) -> (Vec<Cell>, Vec<f32>) {
    cells.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    cells.dedup_by_key(|c| c.0);
    cells.into_iter().unzip()
}

/// The free cells of `grid` whose centre lies within `success_m` of `truth`'s surface, each
/// with that distance.
fn region_cells(
    grid: &OccupancyGrid,
    truth: &GroundTruth,
    bounds: Option<(Vec3, Vec3)>,
    floor_z: f32,
    success_m: f32,
) -> Vec<(Cell, f32)> {
    let Some((lo, hi)) = bounds else {
        return Vec::new();
    };
    let pad = success_m + grid.cell_m;
    let mut cells = Vec::new();
    for i in 0..grid.data.len() {
        if grid.data[i] {
            continue;
        }
        let c = grid.cell_of_index(i);
        let p = grid.cell_center(c);
        if p.x < lo.x - pad || p.x > hi.x + pad || p.y < lo.y - pad || p.y > hi.y + pad {
            continue;
        }
        let d = probe_distance(truth, p, floor_z, f32::INFINITY);
        if d <= success_m {
            cells.push((c, d));
        }
    }
    cells
}

/// The grids of a [`GridPlanner`] over a field.
struct PlannerGrids {
    /// The planner's grid at the spec's cell size.
    coarse: OccupancyGrid,
    /// Its fine [`crate::plan::Traversability`] grid.
    fine: OccupancyGrid,
}

/// The grids of the [`GridPlanner`] over `field` on the floor rectangle of `bounds` with the
/// spec's cell size and robot (bounding radius) and `buffer_m` of clearance.
fn planner_grids<F: SceneField>(
    field: &F,
    spec: &EnvSpec,
    (lo, hi): (Vec3, Vec3),
    floor_z: f32,
    buffer_m: f32,
) -> Result<PlannerGrids> {
    let planner = GridPlanner::new(
        field,
        Vec2::new(lo.x, lo.y),
        Vec2::new(hi.x, hi.y),
        floor_z,
        GridPlannerConfig {
            cell_m: spec.task.grid_cell_m,
            robot_radius_m: spec.robot.bounding_radius_m(),
            buffer_m,
            ..GridPlannerConfig::default()
        },
    )?;
    Ok(PlannerGrids {
        coarse: planner.grid().clone(),
        fine: planner.traversability().grid().clone(),
    })
}
