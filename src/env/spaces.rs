//! [`SpaceSpec`]: the observation and action spaces an env declares, the pose bounds, and
//! the scaling between normalised and physical actions.
//!
//! The Python package builds its gymnasium spaces from this description (one source for
//! both); [`SpaceSpec::action`] turns a value of the declared action space into the physical
//! [`Action`] that [`super::NavEnv::check_action`] checks.

use serde::{Deserialize, Serialize};

use super::action::{Action, ActionMode, DiscreteAction};
use super::error::EnvError;
use super::observation::Observation;

/// Bound of the pose observation's x and y, metres: the world frame within +-1 km, the same
/// for every scene (so that a scene switched in a reset keeps the space).
pub const POSE_LIMIT_M: f32 = 1000.0;

/// The element type of an observation array.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Dtype {
    /// `uint8` (RGB bytes).
    Uint8,
    /// `float32` (depth, pose, goal embedding).
    Float32,
    /// `uint32` (instance and category ids).
    Uint32,
}

impl Dtype {
    /// The numpy name: `uint8`, `float32`, `uint32`.
    pub fn name(self) -> &'static str {
        match self {
            Dtype::Uint8 => "uint8",
            Dtype::Float32 => "float32",
            Dtype::Uint32 => "uint32",
        }
    }
}

/// One observation key's space: a box of `shape` with elements of `dtype` in `[low, high]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObservationSpace {
    /// The observation key (`rgb`, `depth`, `pose`, `goal`, `semantic`, `class`).
    pub key: String,
    /// The array's shape (`[H, W, 3]` for `rgb`, `[H, W, 1]` for `depth`, ...).
    pub shape: Vec<usize>,
    /// The element type.
    pub dtype: Dtype,
    /// Lower bounds: one value for every element, or one per element of the last axis.
    pub low: Vec<f64>,
    /// Upper bounds, as `low`.
    pub high: Vec<f64>,
}

impl ObservationSpace {
    fn new(key: &str, shape: Vec<usize>, dtype: Dtype, low: Vec<f64>, high: Vec<f64>) -> Self {
        Self {
            key: key.to_string(),
            shape,
            dtype,
            low,
            high,
        }
    }

    /// The bounds of element `i` of the flattened array.
    fn bounds_of(&self, i: usize) -> (f64, f64) {
        let last = self.shape.last().copied().unwrap_or(1).max(1);
        let pick = |b: &[f64]| match b.len() {
            1 => b[0],
            _ => b[i % last],
        };
        (pick(&self.low), pick(&self.high))
    }

    /// Checks that `values` (flattened, row-major) fit the shape and lie within the bounds.
    ///
    /// # Errors
    /// A message naming the key, the element and its bounds.
    pub fn check(&self, values: &[f64]) -> Result<(), String> {
        let count: usize = self.shape.iter().product();
        if values.len() != count {
            return Err(format!(
                "`{}` has {} elements: expected {count} (shape {:?})",
                self.key,
                values.len(),
                self.shape
            ));
        }
        for (i, &v) in values.iter().enumerate() {
            let (lo, hi) = self.bounds_of(i);
            if !(lo..=hi).contains(&v) {
                return Err(format!(
                    "`{}`[{i}] = {v}: expected a value in [{lo}, {hi}]",
                    self.key
                ));
            }
        }
        Ok(())
    }
}

/// How an env's continuous and waypoint actions are given.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionScale {
    /// Every component in `[-1, 1]` (the default of the registered ids): `[u, v, s]`, for
    /// velocity control linear = `u * max_linear_mps`, angular = `v * max_angular_radps`;
    /// for waypoints `u, v` span the scene's floor bounds (-1 the low edge, 1 the high edge);
    /// `s > 0` stops.
    #[default]
    Normalized,
    /// SI units, as [`Action`] holds them: `[linear_mps, angular_radps, stop]` or
    /// `[x_m, y_m, stop]`, stop in `[0, 1]`, `>= 0.5` stops.
    Physical,
}

impl ActionScale {
    /// Every scale, in the order of their names.
    pub const ALL: [ActionScale; 2] = [ActionScale::Normalized, ActionScale::Physical];

    /// `normalized` or `physical`.
    pub fn name(self) -> &'static str {
        match self {
            ActionScale::Normalized => "normalized",
            ActionScale::Physical => "physical",
        }
    }

    /// The scale called `name`.
    ///
    /// # Errors
    /// [`EnvError::InvalidSpec`] naming the field `action_scale` and the accepted names.
    pub fn from_name(name: &str, id: &str) -> Result<Self, EnvError> {
        Self::ALL
            .into_iter()
            .find(|s| s.name() == name)
            .ok_or_else(|| EnvError::InvalidSpec {
                id: id.to_string(),
                field: "action_scale",
                value: format!("{name:?}"),
                expected: "\"normalized\" or \"physical\"".into(),
            })
    }
}

/// An action space: the four discrete actions, or a box of three components.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ActionSpace {
    /// Indices `0..n` ([`DiscreteAction`]).
    Discrete {
        /// The number of actions (4).
        n: usize,
    },
    /// Three numbers, component `i` within `[low[i], high[i]]`.
    Box {
        /// The components' names (`linear_mps`, `angular_radps`, `stop`; `x_m`, `y_m`,
        /// `stop`; `u`, `v`, `s` when normalised).
        names: [String; 3],
        /// Lower bounds.
        low: [f32; 3],
        /// Upper bounds.
        high: [f32; 3],
    },
}

impl ActionSpace {
    /// The physical `[a, b]` of normalised `[u, v]` in this physical box (see
    /// [`ActionScale::Normalized`]): a value inside `[-1, 1]` maps inside the box (kept there
    /// against rounding), one outside maps outside it (left for
    /// [`super::NavEnv::check_action`] to reject). Unchanged for a discrete space.
    pub fn to_physical(&self, uv: [f32; 2]) -> [f32; 2] {
        let ActionSpace::Box { low, high, .. } = self else {
            return uv;
        };
        std::array::from_fn(|k| {
            let (lo, hi, u) = (f64::from(low[k]), f64::from(high[k]), f64::from(uv[k]));
            let x = (if lo == -hi {
                u * hi
            } else {
                lo + (u + 1.0) * 0.5 * (hi - lo)
            }) as f32;
            // Only rounding can leave the box from inside [-1, 1].
            if (-1.0..=1.0).contains(&uv[k]) {
                x.clamp(low[k], high[k])
            } else {
                x
            }
        })
    }

    /// The normalised `[u, v]` of physical `[a, b]` (the inverse of [`Self::to_physical`]).
    pub fn to_normalized(&self, ab: [f32; 2]) -> [f32; 2] {
        let ActionSpace::Box { low, high, .. } = self else {
            return ab;
        };
        std::array::from_fn(|k| {
            let (lo, hi, a) = (f64::from(low[k]), f64::from(high[k]), f64::from(ab[k]));
            (if lo == -hi {
                a / hi
            } else {
                2.0 * (a - lo) / (hi - lo) - 1.0
            }) as f32
        })
    }
}

/// A value of an env's action space, before it becomes an [`Action`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ActionValue {
    /// A discrete action's index.
    Index(i64),
    /// The three numbers of a continuous or waypoint action.
    Vector([f32; 3]),
}

/// The spaces an env declares ([`super::NavEnv::space_spec`]).
///
/// # Shapes
/// `rgb`: uint8 `[H, W, 3]` in [0, 255]; `depth`: float32 `[H, W, 1]` metres in
/// `[0, sensor.max_depth_m]`; `pose`: float32 `[3]` `[x_m, y_m, yaw_rad]`, x and y within
/// [`POSE_LIMIT_M`], yaw in [-pi, pi]; `goal`: float32 `[D]` in [-1, 1] (the encoder's
/// dimension); with `sensor.semantic` / `sensor.class`, `semantic` / `class`: uint32
/// `[H, W, 1]` in `[0, u32::MAX]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpaceSpec {
    /// The observation keys' spaces, in the order above.
    pub observation: Vec<ObservationSpace>,
    /// The env's action mode.
    pub action_mode: ActionMode,
    /// How actions are given ([`SpaceSpec::action`]).
    pub action_scale: ActionScale,
    /// The declared action space (normalised or physical, by `action_scale`).
    pub action: ActionSpace,
    /// The action space in physical units (what [`Action`] holds).
    pub physical_action: ActionSpace,
}

impl SpaceSpec {
    /// The spaces of an env: image `width` x `height`, `embedding_dim` goal components, depth
    /// up to `max_depth_m`, `semantic` / `class` observations on or off, actions of `mode`
    /// (velocities up to `max_linear_mps` / `max_angular_radps`; waypoints within the floor
    /// bounds `(lo, hi)` `[x, y]`) given on `scale`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        (width, height): (u32, u32),
        embedding_dim: usize,
        max_depth_m: f32,
        (semantic, class): (bool, bool),
        mode: ActionMode,
        (max_linear_mps, max_angular_radps): (f32, f32),
        (lo, hi): ([f32; 2], [f32; 2]),
        scale: ActionScale,
    ) -> Self {
        let (h, w) = (height as usize, width as usize);
        let pi = f64::from(std::f32::consts::PI);
        let lim = f64::from(POSE_LIMIT_M);
        let ids = f64::from(u32::MAX);
        let mut observation = vec![
            ObservationSpace::new("rgb", vec![h, w, 3], Dtype::Uint8, vec![0.0], vec![255.0]),
            ObservationSpace::new(
                "depth",
                vec![h, w, 1],
                Dtype::Float32,
                vec![0.0],
                vec![f64::from(max_depth_m)],
            ),
            ObservationSpace::new(
                "pose",
                vec![3],
                Dtype::Float32,
                vec![-lim, -lim, -pi],
                vec![lim, lim, pi],
            ),
            ObservationSpace::new(
                "goal",
                vec![embedding_dim],
                Dtype::Float32,
                vec![-1.0],
                vec![1.0],
            ),
        ];
        for (key, on) in [("semantic", semantic), ("class", class)] {
            if on {
                observation.push(ObservationSpace::new(
                    key,
                    vec![h, w, 1],
                    Dtype::Uint32,
                    vec![0.0],
                    vec![ids],
                ));
            }
        }
        let names = |n: [&str; 3]| n.map(str::to_string);
        let physical_action = match mode {
            ActionMode::Discrete => ActionSpace::Discrete {
                n: DiscreteAction::ALL.len(),
            },
            ActionMode::Continuous => ActionSpace::Box {
                names: names(["linear_mps", "angular_radps", "stop"]),
                low: [-max_linear_mps, -max_angular_radps, 0.0],
                high: [max_linear_mps, max_angular_radps, 1.0],
            },
            ActionMode::Waypoint => ActionSpace::Box {
                names: names(["x_m", "y_m", "stop"]),
                low: [lo[0], lo[1], 0.0],
                high: [hi[0], hi[1], 1.0],
            },
        };
        let action = match (&physical_action, scale) {
            (ActionSpace::Box { .. }, ActionScale::Normalized) => ActionSpace::Box {
                names: names(["u", "v", "s"]),
                low: [-1.0; 3],
                high: [1.0; 3],
            },
            (space, _) => space.clone(),
        };
        Self {
            observation,
            action_mode: mode,
            action_scale: scale,
            action,
            physical_action,
        }
    }

    /// The space of observation `key`, if the env has it.
    pub fn observation_space(&self, key: &str) -> Option<&ObservationSpace> {
        self.observation.iter().find(|s| s.key == key)
    }

    /// The [`Action`] of a value of the declared action space: a discrete index, or three
    /// numbers scaled to physical units (normalised: [`ActionSpace::to_physical`]; `s > 0` stops;
    /// physical: stop `>= 0.5`). Only the stop component, which the [`Action`] holds as a
    /// flag, is checked here (finite, within the space's bounds); the other components are
    /// checked once, on the physical action, by [`super::NavEnv::check_action`].
    ///
    /// # Errors
    /// [`EnvError::InvalidAction`] for a discrete index out of range, a value of the other
    /// kind than the env's, or a stop component that is NaN or out of bounds, naming the
    /// component.
    pub fn action(&self, value: ActionValue) -> Result<Action, EnvError> {
        match (self.action_mode, value) {
            (ActionMode::Discrete, ActionValue::Index(i)) => {
                DiscreteAction::from_index(i).map(Action::Discrete)
            }
            (ActionMode::Discrete, ActionValue::Vector(v)) => Err(EnvError::InvalidAction(
                format!("{v:?} in a discrete-action env: expected an integer index 0..4"),
            )),
            (mode, ActionValue::Index(i)) => Err(EnvError::InvalidAction(format!(
                "index {i} in a {}-action env: expected 3 numbers",
                mode.name()
            ))),
            (mode, ActionValue::Vector([a, b, s])) => {
                let (lo, hi, threshold) = match self.action_scale {
                    ActionScale::Normalized => (-1.0, 1.0, None),
                    ActionScale::Physical => (0.0, 1.0, Some(0.5)),
                };
                let name = match &self.action {
                    ActionSpace::Box { names, .. } => names[2].as_str(),
                    ActionSpace::Discrete { .. } => "stop",
                };
                if !(s.is_finite() && (lo..=hi).contains(&s)) {
                    return Err(EnvError::InvalidAction(format!(
                        "{name} = {s}: expected a finite stop component in [{lo}, {hi}] \
                         ({} stops)",
                        match threshold {
                            Some(t) => format!(">= {t}"),
                            None => "> 0".into(),
                        }
                    )));
                }
                let stop = match threshold {
                    Some(t) => s >= t,
                    None => s > 0.0,
                };
                let [x, y] = match self.action_scale {
                    ActionScale::Normalized => self.physical_action.to_physical([a, b]),
                    ActionScale::Physical => [a, b],
                };
                Ok(match mode {
                    ActionMode::Waypoint => Action::Waypoint {
                        x_m: x,
                        y_m: y,
                        stop,
                    },
                    _ => Action::Velocity {
                        linear_mps: x,
                        angular_radps: y,
                        stop,
                    },
                })
            }
        }
    }

    /// Checks that `obs` has every key of the space (and no other) and lies inside it.
    ///
    /// # Errors
    /// A message naming the key and the first element outside its space.
    pub fn check_observation(&self, obs: &Observation) -> Result<(), String> {
        let widen = |v: &[f32]| v.iter().map(|&x| f64::from(x)).collect::<Vec<_>>();
        let ids = |v: &Option<Vec<u32>>| -> Option<Vec<f64>> {
            v.as_ref()
                .map(|v| v.iter().map(|&x| f64::from(x)).collect())
        };
        let values: [(&str, Option<Vec<f64>>); 6] = [
            ("rgb", Some(obs.rgb.iter().map(|&x| f64::from(x)).collect())),
            ("depth", Some(widen(&obs.depth_m))),
            ("pose", Some(widen(&obs.pose))),
            ("goal", Some(widen(&obs.goal_embedding))),
            ("semantic", ids(&obs.semantic)),
            ("class", ids(&obs.class_id)),
        ];
        for (key, v) in values {
            match (self.observation_space(key), v) {
                (Some(space), Some(v)) => space.check(&v)?,
                (None, None) => {}
                (Some(_), None) => return Err(format!("the observation has no `{key}`")),
                (None, Some(_)) => {
                    return Err(format!(
                        "the observation has `{key}`, which the space has not"
                    ));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(mode: ActionMode, scale: ActionScale) -> SpaceSpec {
        SpaceSpec::new(
            (4, 2),
            8,
            5.0,
            (false, true),
            mode,
            (0.3, 1.9),
            ([-2.0, 1.0], [3.0, 4.0]),
            scale,
        )
    }

    #[test]
    fn normalised_actions_span_the_physical_box_and_come_back() {
        let s = spec(ActionMode::Waypoint, ActionScale::Normalized);
        let p = &s.physical_action;
        assert_eq!(p.to_physical([-1.0, 1.0]), [-2.0, 4.0]);
        assert_eq!(p.to_physical([0.0, 0.0]), [0.5, 2.5]);
        assert_eq!(p.to_normalized([0.5, 2.5]), [0.0, 0.0]);
        let v = spec(ActionMode::Continuous, ActionScale::Normalized);
        assert_eq!(v.physical_action.to_physical([1.0, -0.5]), [0.3, -0.95]);
        // Outside [-1, 1] maps outside the box (not clamped).
        assert!(v.physical_action.to_physical([1.5, 0.0])[0] > 0.3);
        assert_eq!(
            v.action(ActionValue::Vector([0.0, 0.0, 0.1])).unwrap(),
            Action::Velocity {
                linear_mps: 0.0,
                angular_radps: 0.0,
                stop: true
            }
        );
    }

    #[test]
    fn a_bad_stop_component_or_kind_is_an_error_naming_it() {
        let n = spec(ActionMode::Continuous, ActionScale::Normalized);
        let e = n.action(ActionValue::Vector([0.0, 0.0, 1.5])).unwrap_err();
        assert!(e.to_string().contains("s = 1.5"), "{e}");
        let p = spec(ActionMode::Waypoint, ActionScale::Physical);
        let e = p
            .action(ActionValue::Vector([0.0, 0.0, f32::NAN]))
            .unwrap_err();
        assert!(e.to_string().contains("stop = NaN"), "{e}");
        let d = spec(ActionMode::Discrete, ActionScale::Normalized);
        assert!(d.action(ActionValue::Index(4)).is_err());
        assert!(d.action(ActionValue::Vector([0.0; 3])).is_err());
        assert_eq!(d.action, ActionSpace::Discrete { n: 4 });
    }

    #[test]
    fn observations_outside_the_space_are_named() {
        let s = spec(ActionMode::Discrete, ActionScale::Normalized);
        let mut obs = Observation {
            width: 4,
            height: 2,
            rgb: vec![0; 24],
            depth_m: vec![1.0; 8],
            pose: [0.0, 0.0, 0.0],
            goal_embedding: vec![0.0; 8],
            semantic: None,
            class_id: Some(vec![0; 8]),
        };
        assert_eq!(s.check_observation(&obs), Ok(()));
        obs.depth_m[3] = 6.0;
        let e = s.check_observation(&obs).unwrap_err();
        assert!(e.contains("`depth`[3] = 6"), "{e}");
        obs.depth_m[3] = 1.0;
        obs.pose[2] = 4.0;
        assert!(s.check_observation(&obs).unwrap_err().contains("`pose`[2]"));
        obs.pose[2] = 0.0;
        obs.semantic = Some(vec![0; 8]);
        assert!(s.check_observation(&obs).unwrap_err().contains("semantic"));
    }
}
