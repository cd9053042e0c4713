//! Stepping and observing: the action check, [`NavEnv::step`] and the rendered observation.

use super::state::{NavEnv, StepResult};
use crate::env::action::Action;
use crate::env::error::{EnvError, Result};
use crate::env::metrics::{soft_spl, spl};
use crate::env::motion::apply_motion;
use crate::env::observation::Observation;
use crate::env::spaces::{ActionScale, SpaceSpec};
use crate::math::{Affine3A, Vec2};
use crate::physics::{RobotPose, wrap_angle};

impl NavEnv {
    /// The env's observation and action spaces with actions given on `scale` (the Python
    /// package's gymnasium spaces; a waypoint env's action bounds are the current scene's
    /// floor bounds).
    pub fn space_spec(&self, scale: ActionScale) -> SpaceSpec {
        let s = &self.spec;
        let (lo, hi) = self.ctx.physics().bounds();
        SpaceSpec::new(
            (s.sensor.width, s.sensor.height),
            self.embedding_dim(),
            s.sensor.max_depth_m,
            (s.sensor.semantic, s.sensor.class),
            s.action_mode,
            (s.motion.max_linear_mps, s.motion.max_angular_radps),
            ([lo.x, lo.y], [hi.x, hi.y]),
            scale,
        )
    }

    /// Checks `action` against the env's mode, velocity limits and (waypoints that are not a
    /// stop) the scene's floor bounds, without stepping.
    ///
    /// # Errors
    /// [`EnvError::InvalidAction`] naming the component and the allowed range.
    pub fn check_action(&self, action: &Action) -> Result<(), EnvError> {
        let m = self.spec.motion;
        action.validate(self.spec.action_mode, m.max_linear_mps, m.max_angular_radps)?;
        if let Action::Waypoint {
            x_m,
            y_m,
            stop: false,
        } = *action
        {
            let (lo, hi) = self.ctx.physics().bounds();
            if !(lo.x..=hi.x).contains(&x_m) || !(lo.y..=hi.y).contains(&y_m) {
                return Err(EnvError::InvalidAction(format!(
                    "waypoint ({x_m}, {y_m}): expected a point within the scene's bounds \
                     x in [{}, {}], y in [{}, {}]",
                    lo.x, hi.x, lo.y, hi.y
                )));
            }
        }
        Ok(())
    }

    /// Takes one action.
    ///
    /// # Errors
    /// [`EnvError::NeedsReset`] before a reset or after the episode ended;
    /// [`EnvError::InvalidAction`] for NaN, out-of-range or wrong-mode actions (the state is
    /// unchanged then).
    pub fn step(&mut self, action: &Action) -> Result<StepResult> {
        self.check_action(action)?;
        let m = self.spec.motion;
        let ctx = self.ctx.clone();
        let max_steps = self.spec.max_episode_steps;
        let r = self.spec.reward.clone();
        let success_m = self.spec.task.success_distance_m;
        let e = match self.episode.as_mut() {
            None => return Err(EnvError::NeedsReset("before reset")),
            Some(e) if e.done => {
                return Err(EnvError::NeedsReset("after the episode ended"));
            }
            Some(e) => e,
        };
        let mut reward = -r.time_penalty;
        let mut terminated = false;
        e.info.step_contacts = 0;
        let hold = self.spec.task.stop_hold_steps.max(1);
        let on_arrival = self.spec.task.success_on_arrival;
        if action.is_stop() {
            e.stop_streak += 1;
            // A stop short of `task.stop_hold_steps` in a row keeps the robot where it is.
            if e.stop_streak >= hold {
                terminated = true;
                e.info.success = e.info.distance_to_goal_m <= e.goal.success_radius_m(success_m);
                if e.info.success {
                    reward += r.success_bonus;
                }
            }
        } else {
            e.stop_streak = 0;
            let out = apply_motion(ctx.physics(), &m, e.pose, action);
            e.pose = out.pose;
            e.info.step_contacts = out.contacts;
            e.info.contacts += out.contacts;
            if out.contacts > 0 {
                e.info.collisions += 1;
                reward -= r.collision_penalty;
            }
            e.info.path_length_m += out.travelled_m;
            e.info.sim_time_s += out.duration_s;
            let p = Vec2::new(out.pose.x, out.pose.y);
            let before = e.info.geodesic_distance_m;
            let after = ctx.geodesic_m(&e.goal.field, p);
            if let (Some(b), Some(a)) = (before, after) {
                reward += r.progress_weight * (b - a);
            }
            if after.is_some() {
                e.info.geodesic_distance_m = after;
            }
            e.info.distance_to_goal_m = ctx.distance_to_goal(p, &e.goal);
            if on_arrival && e.info.distance_to_goal_m <= e.goal.success_radius_m(success_m) {
                terminated = true;
                e.info.success = true;
                reward += r.success_bonus;
            }
        }
        e.info.episode_step += 1;
        e.info.spl = spl(
            e.info.success,
            e.info.start_geodesic_m,
            e.info.path_length_m,
        );
        e.info.soft_spl = soft_spl(
            e.info.geodesic_distance_m,
            e.info.start_geodesic_m,
            e.info.path_length_m,
        );
        let truncated = !terminated && e.info.episode_step >= max_steps;
        e.done = terminated || truncated;
        let observation = self.observe()?;
        let info = self
            .episode
            .as_ref()
            .map(|e| e.info.clone())
            .unwrap_or_default();
        Ok(StepResult {
            observation,
            reward,
            terminated,
            truncated,
            info,
        })
    }

    pub(super) fn observe(&mut self) -> Result<Observation, EnvError> {
        let camera = self.camera().ok_or(EnvError::NeedsReset("before reset"))?;
        let renderer = self.ctx.renderer();
        let mut frame = if self.parallel_render {
            renderer.render(&camera)
        } else {
            renderer.render_serial(&camera)
        };
        let s = &self.spec.sensor;
        let e = self
            .episode
            .as_mut()
            .ok_or(EnvError::NeedsReset("before reset"))?;
        // The `none` preset changes nothing: skip its per-pixel random draws.
        let reported = if e.noise_active {
            e.noise.apply(&mut frame, &camera.world_from_camera)
        } else {
            camera.world_from_camera
        };
        let reported_pose = reported_robot_pose(e.pose, &camera.world_from_camera, &reported);
        e.info.true_pose = [e.pose.x, e.pose.y, e.pose.yaw];
        e.info.reported_pose = reported_pose;
        let (lo, hi) = (s.min_depth_m, s.max_depth_m);
        let mut depth_m = frame.depth_m;
        for d in &mut depth_m {
            *d = if !d.is_finite() || *d < lo || *d <= 0.0 {
                0.0
            } else {
                d.min(hi)
            };
        }
        let class_id = s.class.then(|| {
            let table = self.ctx.class_table();
            frame
                .instance_id
                .iter()
                .map(|&i| table.class_of_instance(i))
                .collect()
        });
        let semantic = s.semantic.then_some(frame.instance_id);
        Ok(Observation {
            width: frame.width,
            height: frame.height,
            rgb: frame.rgb.into_flattened(),
            depth_m,
            pose: reported_pose,
            goal_embedding: e.embedding.clone(),
            semantic,
            class_id,
        })
    }
}

/// The robot pose `[x, y, yaw]` that goes with the reported (noisy) camera pose: the true
/// pose moved by the camera's position error (x, y) and rotated by the yaw of its rotation
/// error (about world Z).
fn reported_robot_pose(truth: RobotPose, camera_true: &Affine3A, reported: &Affine3A) -> [f32; 3] {
    let dt = reported.translation - camera_true.translation;
    let dr = reported.matrix3 * camera_true.matrix3.transpose();
    let dyaw = dr.x_axis.y.atan2(dr.x_axis.x);
    [truth.x + dt.x, truth.y + dt.y, wrap_angle(truth.yaw + dyaw)]
}
