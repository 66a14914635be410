//! One control tick, free of DDS: read the shared inputs, run the pipeline, integrate (sim)
//! or check the state's age (external), and say what to publish.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use nalgebra::Vector2;

use super::limits::check_node_settings;
use super::shared::{Reconfigure, Shared};
use crate::{
    forward_kinematics, integrate, ArmModel, ArmPose, ClosestPoint, ControlInput, Error, Mode,
    Obstacle, ObstacleSet, Params, Pipeline, Settings, StatusCode, StepReport,
};

/// The node's pipeline for `settings`: the simulator's, holding the arm still at the goal
/// (the node runs on after reaching it; the simulator stops). Refused where the node's own
/// rules for `arm` are broken ([`check_node_settings`]).
pub fn build_pipeline(arm: &ArmModel, settings: &Settings) -> Result<Pipeline, Error> {
    check_node_settings(arm, settings)?;
    let mut pipeline = Pipeline::new(arm, &settings.pipeline)?;
    pipeline.set_hold_at_goal(true);
    Ok(pipeline)
}

/// The control loop's state between ticks.
pub struct ControlLoop {
    pub arm: ArmModel,
    pub settings: Settings,
    pipeline: Pipeline,
    /// Joint positions: integrated (sim) or the last valid state (external).
    pub q: Vec<f64>,
    /// Commanded joint velocities of the last tick (always finite).
    pub qdot: Vec<f64>,
    /// Pose of `q` before the last integration (what the closest points refer to).
    pub pose: ArmPose,
    pub goal: Vector2<f64>,
    /// Obstacles with their marker slots, same order as the pipeline's closest points.
    pub obstacles: Vec<(i32, Obstacle)>,
    obstacle_list: Vec<Obstacle>,
    pub report: StepReport,
    goal_generation: u64,
    obstacles_generation: u64,
    influence: f64,
    /// Set when `rate_hz` changed at the last tick.
    pub rate_changed: bool,
    pub rejected_inputs: u64,
    /// Time the pipeline's step took at the last tick.
    pub step_time: Duration,
}

impl ControlLoop {
    /// A loop at the start pose of `params` (sim) or waiting for a state (external).
    pub fn new(arm: ArmModel, params: &Params) -> Result<Self, Error> {
        let settings = params.settings().clone();
        let n = arm.dof();
        if settings.initial_positions.len() != n {
            return Err(Error::config(
                "initial_positions",
                format!(
                    "{} values for an arm of {n} joints",
                    settings.initial_positions.len()
                ),
            ));
        }
        let pipeline = build_pipeline(&arm, &settings)?;
        let mut pose = ArmPose::new(n);
        forward_kinematics(&arm, &settings.initial_positions, &mut pose);
        Ok(Self {
            q: settings.initial_positions.clone(),
            qdot: vec![0.0; n],
            pose,
            goal: settings.goal,
            obstacles: Vec::new(),
            obstacle_list: Vec::new(),
            report: StepReport::unknown(),
            goal_generation: 0,
            obstacles_generation: u64::MAX,
            influence: settings.influence_radius,
            rate_changed: false,
            rejected_inputs: 0,
            step_time: Duration::ZERO,
            arm,
            settings,
            pipeline,
        })
    }

    /// The loop period.
    pub fn period(&self) -> Duration {
        Duration::from_secs_f64(1.0 / self.settings.node.rate_hz)
    }

    /// Name of the running controller.
    pub fn controller_name(&self) -> &str {
        self.pipeline.controller_name()
    }

    /// The closest points of the last step, one per obstacle.
    pub fn closest_points(&self) -> &[ClosestPoint] {
        self.pipeline.closest_points()
    }

    /// Copies the inputs in force and takes a pending parameter change. Returns the
    /// external state's age, if any. Holds the lock only to copy and swap.
    fn sync(&mut self, shared: &Mutex<Shared>, now: Instant) -> Option<Duration> {
        let mut s = shared.lock().expect("shared state");
        let pending = s.pending.take();
        let old = pending.map(|r| self.reconfigure(*r));
        if s.goal_generation != self.goal_generation {
            self.goal_generation = s.goal_generation;
            self.goal = s.goal;
        }
        if s.obstacles.generation() != self.obstacles_generation
            || self.influence != self.settings.influence_radius
        {
            self.obstacles_generation = s.obstacles.generation();
            self.influence = self.settings.influence_radius;
            materialize(
                &s.obstacles,
                self.influence,
                &mut self.obstacles,
                &mut self.obstacle_list,
            );
        }
        self.rejected_inputs = s.rejected_inputs;
        let age = match &s.joint_state {
            Some((q, at)) if self.settings.node.mode == Mode::External => {
                self.q.copy_from_slice(q);
                Some(now.saturating_duration_since(*at))
            }
            _ => None,
        };
        drop(s);
        drop(old); // the replaced pipeline is freed outside the lock
        age
    }

    /// Swaps in a new pipeline and its settings at the current pose; returns the old pipeline.
    fn reconfigure(&mut self, r: Reconfigure) -> Pipeline {
        self.rate_changed = r.settings.node.rate_hz != self.settings.node.rate_hz;
        if r.pipeline.controller_name() != self.pipeline.controller_name() {
            tracing::info!(
                "controller switched from {} to {} at the current pose",
                self.pipeline.controller_name(),
                r.pipeline.controller_name()
            );
        }
        self.settings = r.settings;
        let old = std::mem::replace(&mut self.pipeline, r.pipeline);
        // The arm keeps moving: the new pipeline's acceleration limit starts from the
        // last command, not from rest.
        self.pipeline.set_current_velocity(&self.qdot);
        old
    }

    /// One tick at `now`.
    pub fn tick(&mut self, shared: &Mutex<Shared>, now: Instant) {
        self.rate_changed = false;
        let state_age = self.sync(shared, now);
        let dt = 1.0 / self.settings.node.rate_hz;
        let external = self.settings.node.mode == Mode::External;
        let stale = external
            && match state_age {
                Some(age) => age.as_secs_f64() > self.settings.node.state_timeout,
                None => true,
            };
        forward_kinematics(&self.arm, &self.q, &mut self.pose);
        if stale {
            self.qdot.iter_mut().for_each(|v| *v = 0.0);
            // The arm was told to stop: the acceleration limit starts from rest again.
            self.pipeline.set_current_velocity(&self.qdot);
            self.report.status = StatusCode::StaleState;
            self.report.velocity_scale = 0.0;
            self.step_time = Duration::ZERO;
            return;
        }
        let input = ControlInput {
            q: &self.q,
            goal: self.goal,
            obstacles: &self.obstacle_list,
            dt,
        };
        let t0 = Instant::now();
        self.report = self.pipeline.step(&input, &mut self.qdot);
        self.step_time = t0.elapsed();
        if self.qdot.iter().any(|v| !v.is_finite()) {
            // The pipeline promises finite output; never pass on anything else.
            self.qdot.iter_mut().for_each(|v| *v = 0.0);
            self.report.status = StatusCode::SolverFailure;
        }
        if !external {
            let limits = self
                .settings
                .pipeline
                .position_limit_margin
                .is_some()
                .then_some(&self.arm.limits[..]);
            integrate(&mut self.q, &self.qdot, dt, limits);
        }
    }
}

fn materialize(
    set: &ObstacleSet,
    influence: f64,
    with_slots: &mut Vec<(i32, Obstacle)>,
    list: &mut Vec<Obstacle>,
) {
    set.materialize(influence, with_slots);
    list.clear();
    list.extend(with_slots.iter().map(|(_, o)| *o));
}

#[cfg(test)]
mod tests;
