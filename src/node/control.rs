//! One control tick, free of DDS: read the shared inputs, run the pipeline, integrate (sim)
//! or check the state's age (external), and say what to publish.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use nalgebra::Vector2;

use super::inputs::ObstacleSet;
use super::shared::Shared;
use crate::{
    forward_kinematics, ArmModel, ArmPose, ControlInput, Error, Mode, Obstacle, Params, Pipeline,
    Settings, StatusCode, StepReport,
};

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
    params_generation: u64,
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
        let mut pipeline = Pipeline::new(&arm, &settings.pipeline)?;
        pipeline.set_hold_at_goal(true);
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
            params_generation: 0,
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
    pub fn closest_points(&self) -> &[crate::ClosestPoint] {
        self.pipeline.closest_points()
    }

    /// Copies the inputs in force, rebuilding the pipeline if parameters changed.
    /// Returns the external state's positions and age, if any.
    fn sync(&mut self, shared: &Mutex<Shared>, now: Instant) -> Option<Duration> {
        let mut s = shared.lock().expect("shared state");
        self.rate_changed = false;
        if s.params_generation != self.params_generation {
            self.params_generation = s.params_generation;
            let new = s.params.settings().clone();
            match Pipeline::new(&self.arm, &new.pipeline) {
                Ok(mut p) => {
                    p.set_hold_at_goal(true);
                    if new.goal != self.settings.goal {
                        s.goal = new.goal;
                        s.goal_generation += 1;
                    }
                    if new.obstacles != self.settings.obstacles {
                        s.obstacles.set_config(&new.obstacles);
                    }
                    self.rate_changed = new.node.rate_hz != self.settings.node.rate_hz;
                    if p.controller_name() != self.pipeline.controller_name() {
                        tracing::info!(
                            "controller switched from {} to {} at the current pose",
                            self.pipeline.controller_name(),
                            p.controller_name()
                        );
                    }
                    self.pipeline = p;
                    self.settings = new;
                }
                Err(e) => tracing::warn!("parameters not applied: {e}"),
            }
        }
        if s.goal_generation != self.goal_generation {
            self.goal_generation = s.goal_generation;
            self.goal = s.goal;
        }
        if s.obstacles.generation != self.obstacles_generation
            || self.influence != self.settings.influence_radius
        {
            self.obstacles_generation = s.obstacles.generation;
            self.influence = self.settings.influence_radius;
            materialize(
                &s.obstacles,
                self.influence,
                &mut self.obstacles,
                &mut self.obstacle_list,
            );
        }
        self.rejected_inputs = s.rejected_inputs;
        match &s.joint_state {
            Some((q, at)) if self.settings.node.mode == Mode::External => {
                self.q.copy_from_slice(q);
                Some(now.saturating_duration_since(*at))
            }
            _ => None,
        }
    }

    /// One tick at `now`.
    pub fn tick(&mut self, shared: &Mutex<Shared>, now: Instant) {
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
            for ((q, v), lim) in self.q.iter_mut().zip(&self.qdot).zip(&self.arm.limits) {
                *q = (*q + v * dt).clamp(lim.lower, lim.upper);
            }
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
