//! One control tick, free of DDS: read the shared inputs, run the pipeline, integrate (sim)
//! or check the state's age (external), and say what to publish. When the ticks come is
//! the runner's business (`runner.rs`); a tick is told how long it has been since the last.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use nalgebra::Vector2;

use super::limits::build_pipeline;
use super::shared::{Reconfigure, Shared};
use crate::{
    forward_kinematics, integrate, ArmModel, ArmPose, ClosestPoint, ControlInput, Error, Mode,
    Obstacle, Params, Pipeline, Settings, StatusCode, StepReport,
};

/// The longest step one tick integrates (sim mode): however late a tick or slow the rate,
/// the arm never moves in one jump by more than its velocity limits times this.
pub const MAX_STEP: Duration = Duration::from_millis(100);

/// The longest period the loop keeps (1e6 s): any slower `rate_hz` runs at this, so no rate
/// ever overflows a duration.
const MAX_PERIOD_NS: f64 = 1e15;

/// The period of `rate_hz` in nanoseconds, at least 1 ns and at most 1e6 s (a NaN rate,
/// which validation never lets through, gives the longest).
pub fn period_ns(rate_hz: f64) -> i64 {
    let p = 1e9 / rate_hz;
    if p.is_nan() {
        MAX_PERIOD_NS as i64
    } else {
        p.round().clamp(1.0, MAX_PERIOD_NS) as i64
    }
}

/// `state_timeout` [s] as a duration (one conversion, so the tick and the timer between
/// ticks agree to the nanosecond).
fn timeout_duration(timeout: f64) -> Duration {
    Duration::try_from_secs_f64(timeout).unwrap_or(Duration::MAX)
}

/// Whether a state `age` old (or none at all) is stale under `timeout` [s]: as old as the
/// timeout already is.
fn is_stale(age: Option<Duration>, timeout: f64) -> bool {
    age.is_none_or(|age| age >= timeout_duration(timeout))
}

/// What the loop learns between ticks (`ControlLoop::between_ticks`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Between {
    /// External mode: the state just went stale and the arm was commanded to stop.
    pub stopped: bool,
    /// External mode: when the state in hand goes stale (unless a newer one comes).
    pub stale_at: Option<Instant>,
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
    /// When each estimate of `obstacles` was last updated (see [`age_obstacles`]).
    obstacle_updates: Vec<Option<Instant>>,
    /// What the pipeline gets: `obstacles` carried forward to the tick's time.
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
            obstacle_updates: Vec::new(),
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

    /// The loop period [ns].
    pub fn period_ns(&self) -> i64 {
        period_ns(self.settings.node.rate_hz)
    }

    /// The loop period.
    pub fn period(&self) -> Duration {
        Duration::from_nanos(self.period_ns() as u64)
    }

    /// The longest step a tick integrates: two periods (so ordinary wake-up jitter is
    /// integrated exactly and sim time keeps pace with the clock), at most [`MAX_STEP`].
    pub fn max_step(&self) -> Duration {
        self.period().saturating_mul(2).min(MAX_STEP)
    }

    /// The time step of a tick `elapsed` after the previous one (`None`: the first) [s].
    /// Sim mode integrates the real elapsed time, bounded by [`ControlLoop::max_step`]: so
    /// a late tick never moves the arm faster than its velocity limits in wall time, and
    /// never by more than one bounded step. External mode commands a velocity the robot
    /// holds until the next tick: the limit stages look one period ahead.
    fn step_dt(&self, elapsed: Option<Duration>) -> f64 {
        if self.settings.node.mode == Mode::External {
            return self.period().as_secs_f64();
        }
        let dt = elapsed.unwrap_or(self.period()).min(self.max_step());
        dt.max(Duration::from_micros(1)).as_secs_f64()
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
            s.obstacles.materialize(self.influence, &mut self.obstacles);
            s.obstacles.update_times(&mut self.obstacle_updates);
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

    /// One tick at `now`, one period after the previous (a loop driven by hand).
    pub fn tick(&mut self, shared: &Mutex<Shared>, now: Instant) {
        self.tick_elapsed(shared, now, None);
    }

    /// One tick at `now`, `elapsed` after the previous one (`None`: one period).
    pub fn tick_elapsed(
        &mut self,
        shared: &Mutex<Shared>,
        now: Instant,
        elapsed: Option<Duration>,
    ) {
        self.rate_changed = false;
        let state_age = self.sync(shared, now);
        let dt = self.step_dt(elapsed);
        let external = self.settings.node.mode == Mode::External;
        let stale = external && is_stale(state_age, self.settings.node.state_timeout);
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
        let growth = self
            .settings
            .pipeline
            .safety_filter
            .filter(|c| c.horizon > 0.0)
            .map_or(0.0, |c| c.prediction_growth);
        age_obstacles(
            &self.obstacles,
            &self.obstacle_updates,
            now,
            growth,
            &mut self.obstacle_list,
        );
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

    /// The `rate_hz` of a parameter set waiting for the next tick, if it changes the rate
    /// (so the runner can time that tick on the new period).
    pub fn pending_rate(&self, shared: &Mutex<Shared>) -> Option<f64> {
        let s = shared.lock().expect("shared state");
        s.pending
            .as_ref()
            .map(|r| r.settings.node.rate_hz)
            .filter(|r| *r != self.settings.node.rate_hz)
    }

    /// The check that may not wait for the next tick, at `now`: in external mode, a state
    /// gone stale stops the arm at once (zero command, status stale), whatever the rate.
    /// Reads the table in force, so a new `state_timeout` counts at once too.
    pub fn between_ticks(&mut self, shared: &Mutex<Shared>, now: Instant) -> Between {
        let mut out = Between {
            stopped: false,
            stale_at: None,
        };
        if self.settings.node.mode != Mode::External {
            return out;
        }
        let s = shared.lock().expect("shared state");
        let timeout = s.params.settings().node.state_timeout;
        let arrival = s.joint_state.as_ref().map(|(_, at)| *at);
        drop(s);
        out.stale_at = arrival.and_then(|at| at.checked_add(timeout_duration(timeout)));
        let age = arrival.map(|at| now.saturating_duration_since(at));
        if is_stale(age, timeout) {
            out.stopped = self.hold();
        }
        out
    }

    /// Holds the arm between ticks (zero command, status stale) because what it is driven
    /// by went stale; whether that changed anything (it was moving or not held yet).
    pub fn hold(&mut self) -> bool {
        let moving = self.qdot.iter().any(|v| *v != 0.0);
        if !moving && self.report.status == StatusCode::StaleState {
            return false;
        }
        self.qdot.iter_mut().for_each(|v| *v = 0.0);
        self.report.status = StatusCode::StaleState;
        self.report.velocity_scale = 0.0;
        true
    }
}

/// The obstacles as the pipeline should see them at `now`: each moving one carried
/// forward at its estimated velocity for the age of its estimate (constant-velocity
/// prediction, the gatekeeper's model, applied per obstacle), its radius grown by
/// `growth`·age (the predictive filter's uncertainty; 0 when it is off). A static or
/// configured obstacle is used as it is: its age says nothing about where it is.
fn age_obstacles(
    with_slots: &[(i32, Obstacle)],
    updates: &[Option<Instant>],
    now: Instant,
    growth: f64,
    list: &mut Vec<Obstacle>,
) {
    list.clear();
    list.extend(with_slots.iter().zip(updates).map(|((_, o), at)| {
        let age = at.map_or(0.0, |t| now.saturating_duration_since(t).as_secs_f64());
        if o.velocity == Vector2::zeros() || age <= 0.0 {
            return *o;
        }
        Obstacle {
            center: o.center + o.velocity * age,
            radius: o.radius + growth * age,
            ..*o
        }
    }));
}

#[cfg(test)]
mod tests;
