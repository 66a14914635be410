//! Kinematic simulation: q ← q + q̇·dt, as the study's driver.m runs it. [`integrate`] is
//! the one joint integrator, used by [`simulate`] and by the node's sim mode; [`RunMeter`]
//! measures every step taken (swept clearance, speeds) and names the run's [`Outcome`].

mod meter;

use std::time::Instant;

use nalgebra::Vector2;
use serde::Serialize;

use crate::arm::ArmModel;
use crate::config::Settings;
use crate::controller::{ControlInput, Pipeline, StatusCode, StepReport};
use crate::error::Error;
use crate::geometry::Obstacle;
use crate::kinematics::{forward_kinematics, ArmPose};
use crate::swept::{SweptClearance, SweptOptions};
use meter::surface_clearance;

pub use crate::kinematics::integrate;

pub use meter::{
    FirstCollision, Outcome, RunFigures, RunMeter, CRUISE_DISTANCE, STUCK_WINDOW_MIN_STEPS,
    STUCK_WINDOW_S,
};

/// Where a run starts and what it aims for.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Start configuration [rad].
    pub q0: Vec<f64>,
    /// End-effector goal [m].
    pub goal: Vector2<f64>,
    /// Obstacles.
    pub obstacles: Vec<Obstacle>,
}

impl Scenario {
    /// The scenario of a settings table, checked against the arm: NaN or infinity anywhere
    /// is an error naming the field.
    pub fn from_settings(arm: &ArmModel, s: &Settings) -> Result<Self, Error> {
        let sc = Self {
            q0: s.initial_positions.clone(),
            goal: s.goal,
            obstacles: s.obstacles.clone(),
        };
        sc.validate(arm)?;
        Ok(sc)
    }

    /// Checks sizes and that every number is finite.
    pub fn validate(&self, arm: &ArmModel) -> Result<(), Error> {
        if self.q0.len() != arm.dof() {
            return Err(Error::input(
                "initial_positions",
                format!(
                    "the arm has {} joints, got {} positions",
                    arm.dof(),
                    self.q0.len()
                ),
            ));
        }
        if let Some((i, v)) = self.q0.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(Error::input(
                "initial_positions",
                format!("element {i} is {v}"),
            ));
        }
        if !(self.goal.x.is_finite() && self.goal.y.is_finite()) {
            return Err(Error::input(
                "goal",
                format!("must be finite, got [{}, {}]", self.goal.x, self.goal.y),
            ));
        }
        if let Some(i) = self.obstacles.iter().position(|o| !o.is_valid()) {
            return Err(Error::input(
                "obstacles",
                format!(
                    "obstacle {i} has a non-finite or negative number: {:?}",
                    self.obstacles[i]
                ),
            ));
        }
        Ok(())
    }

    /// Whether the goal lies outside the annulus the arm can reach.
    pub fn goal_out_of_reach(&self, arm: &ArmModel) -> bool {
        !arm.can_reach(self.goal)
    }
}

/// When a run stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOptions {
    /// Time step [s].
    pub dt: f64,
    /// Goal tolerance [m].
    pub eps: f64,
    /// Step budget.
    pub max_steps: usize,
    /// Keep every configuration and a row per step.
    pub record: bool,
    /// Clamp q to the URDF position limits after each step (see [`integrate`]): set when
    /// the pipeline's position-limit stage is on.
    pub clamp_to_limits: bool,
}

impl SimOptions {
    /// The options of a settings table.
    pub fn from_settings(s: &Settings, record: bool) -> Self {
        Self {
            dt: s.dt,
            eps: s.pipeline.eps,
            max_steps: s.max_steps,
            record,
            clamp_to_limits: s.pipeline.position_limit_margin.is_some(),
        }
    }
}

/// One row of a recorded run: the state a step starts from, or (the last row) the final
/// configuration, which starts no step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRecord {
    /// Step index, from 0.
    pub step: usize,
    /// Time [s].
    pub t: f64,
    /// Joint positions [rad].
    pub q: Vec<f64>,
    /// End-effector position.
    pub ee: Vector2<f64>,
    /// The arm's closest point to the nearest obstacle (NaN without obstacles).
    pub cp: Vector2<f64>,
    /// Its clearance (∞ without obstacles).
    pub clearance: f64,
    /// End-effector distance from the goal.
    pub error: f64,
    /// Certified lower bound on the clearance over the step from this row to the next
    /// (every pair refined, links' surface) [m]; NaN on the final row, ∞ without obstacles.
    pub swept_clearance: f64,
    /// The pipeline's status for this step (None on the final row).
    pub status: Option<StatusCode>,
}

/// The figures of one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimSummary {
    /// Controller name.
    pub controller: String,
    /// The goal error fell below ε within the step budget.
    pub converged: bool,
    /// Steps taken: loop iterations, the step after the ε test passed included (the
    /// count of the study's Table 3).
    pub steps: usize,
    /// Index of the first configuration within ε, `steps − 1` (the count of the study's
    /// Table 2); null if the run did not converge.
    pub goal_index: Option<usize>,
    /// Simulated time [s].
    pub sim_time: f64,
    /// When the tool first was within ε, `goal_index · dt` [s]; null if never.
    pub time_to_goal: Option<f64>,
    /// End-effector distance from the goal at the end [m].
    pub final_error: f64,
    /// Smallest clearance over every configuration visited (exact, to the links' surface)
    /// [m]; null without obstacles.
    pub min_clearance: f64,
    /// Clearance at the end (exact, to the links' surface) [m].
    pub final_clearance: f64,
    /// The clearance the pipeline sensed (as configured: exact or sampled) at the
    /// configuration the last step started from: the distance the study's driver prints
    /// [m]; null without obstacles.
    pub last_step_clearance: f64,
    /// The link half-thickness the clearances were measured with [m].
    pub link_radius: f64,
    /// Largest ‖Δq‖ of one step [rad].
    pub max_dq_norm: f64,
    /// Largest |Δq_i| of one joint in one step [rad].
    pub max_joint_step: f64,
    /// What every step taken did: outcome, swept clearance, path, speeds.
    #[serde(flatten)]
    pub measured: RunFigures,
    /// The goal was outside the arm's reach.
    pub goal_out_of_reach: bool,
    /// Mean wall-clock cost of one control step [µs].
    pub mean_step_us: f64,
    /// Steps whose status was "stuck" (left out of the JSON when none, as without the
    /// stuck watch).
    #[serde(skip_serializing_if = "is_zero")]
    pub stuck_steps: usize,
    /// Steps the predictive filter sent without a certified backup (status 20, "no
    /// certified backup within the acceleration limits"; left out of the JSON when none).
    #[serde(skip_serializing_if = "is_zero")]
    pub unprotected_steps: usize,
    /// Steps the safety filter halted the arm at (status 14, "halted: no safe motion":
    /// no step it could certify but standing still, commanded at once whatever the
    /// acceleration limits; left out of the JSON when none).
    #[serde(skip_serializing_if = "is_zero")]
    pub halted_steps: usize,
    /// How far the goal error rose above its value at the start, at its largest over the
    /// run [m] (0: never above it): ground lost (`compare` counts runs above
    /// [`crate::compare::LOST_GROUND`]). Not in the JSON, which stays the study's.
    #[serde(skip)]
    pub lost_ground: f64,
    /// The largest rise of the goal error above the smallest it had been before [m]: a
    /// detour (around an obstacle) or ground lost after coming closer. Not in the JSON.
    #[serde(skip)]
    pub largest_rise: f64,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// A run: its summary and, if recorded, its trajectory.
#[derive(Debug, Clone)]
pub struct SimRun {
    /// The figures.
    pub summary: SimSummary,
    /// q at every step, the final configuration included (empty unless recorded).
    pub trajectory: Vec<Vec<f64>>,
    /// One row per step and a last one for the final configuration (empty unless
    /// recorded).
    pub records: Vec<StepRecord>,
}

/// Runs `pipeline` on `scenario` until the goal error is below ε or the budget is spent.
///
/// As in the study's driver, each step tests the error of the configuration it starts
/// from and still applies its q̇; the run stops after the first step that started within ε.
///
/// Obstacles with a non-zero `velocity` move: each step advances every centre by
/// velocity·dt after the arm has moved, so step k sees (and clearances are measured against)
/// the obstacles at time k·dt. Static obstacles stay where the scenario puts them.
///
/// # Examples
/// ```
/// use arm8r::{simulate, ArmModel, Params, Pipeline, Scenario, SimOptions};
/// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
/// let p = Params::new();
/// let mut pipeline = Pipeline::new(&arm, &p.settings().pipeline).unwrap();
/// let scenario = Scenario::from_settings(&arm, p.settings()).unwrap();
/// let run = simulate(&arm, &mut pipeline, &scenario, SimOptions::from_settings(p.settings(), false));
/// assert!(run.summary.converged);
/// assert!(run.summary.final_error < 0.01);
/// ```
pub fn simulate(
    arm: &ArmModel,
    pipeline: &mut Pipeline,
    scenario: &Scenario,
    opts: SimOptions,
) -> SimRun {
    let n = arm.dof();
    // To the links' surface, as the pipeline measures it.
    let lr = pipeline.link_radius();
    let mut q = scenario.q0.clone();
    let mut q_next = q.clone();
    let mut qdot = vec![0.0; n];
    let mut pose = ArmPose::new(n);
    let mut recording = Recording {
        dt: opts.dt,
        trajectory: Vec::new(),
        records: Vec::new(),
    };
    let mut meter = RunMeter::new(arm, opts.dt, opts.eps, lr);
    // The CSV's per-step swept clearance refines every pair (no cutoff); it is a second,
    // separate check so that recording never changes the summary.
    let mut recorder = opts.record.then(|| (SweptClearance::new(n), vec![0.0; n]));
    let mut min_clear = f64::INFINITY;
    let mut last_step_clearance = f64::INFINITY;
    let mut max_dq_norm: f64 = 0.0;
    let mut max_joint_step: f64 = 0.0;
    let mut converged = false;
    let mut steps = 0;
    let mut step_time = 0.0;
    let mut stuck_steps = 0;
    let mut unprotected_steps = 0;
    let mut halted_steps = 0;
    let (mut best_error, mut largest_rise) = (f64::INFINITY, 0.0f64);
    let (mut start_error, mut lost_ground) = (f64::NAN, 0.0f64);
    let mut obstacles = scenario.obstacles.clone();
    let moving = obstacles.iter().any(|o| o.velocity != Vector2::zeros());
    let limits = opts.clamp_to_limits.then_some(&arm.limits[..]);
    while steps < opts.max_steps {
        let input = ControlInput {
            q: &q,
            goal: scenario.goal,
            obstacles: &obstacles,
            dt: opts.dt,
        };
        let started = Instant::now();
        let report = pipeline.step(&input, &mut qdot);
        step_time += started.elapsed().as_secs_f64();
        last_step_clearance = report.min_clearance;
        stuck_steps += usize::from(report.status == StatusCode::Stuck);
        unprotected_steps += usize::from(report.conditions.contains(StatusCode::NoCertifiedBackup));
        halted_steps += usize::from(report.conditions.contains(StatusCode::NoSafeMotion));
        if report.goal_error.is_finite() {
            if start_error.is_nan() {
                start_error = report.goal_error;
            }
            best_error = best_error.min(report.goal_error);
            largest_rise = largest_rise.max(report.goal_error - best_error);
            lost_ground = lost_ground.max(report.goal_error - start_error);
        }
        // The pose of q: the meter's end pose of the last step (q is its q_next), or,
        // at the first step, computed here.
        let now = match meter.end_pose() {
            Some(p) => p,
            None => {
                forward_kinematics(arm, &q, &mut pose);
                &pose
            }
        };
        min_clear = min_clear.min(surface_clearance(now, &obstacles, lr));
        let ee = now.tool();
        q_next.copy_from_slice(&q);
        integrate(&mut q_next, &qdot, opts.dt, limits);
        let halted = report.status.level() == 2 && qdot.iter().all(|v| *v == 0.0);
        meter.step(arm, &q, &q_next, &obstacles, report.goal_error, halted);
        // The next step's sensing starts from the meter's pose of q_next.
        if let Some(p) = meter.end_pose() {
            pipeline.seed_pose(arm, &q_next, p);
        }
        if let Some((swept, taken)) = &mut recorder {
            for ((v, a), b) in taken.iter_mut().zip(&q).zip(&q_next) {
                *v = (b - a) / opts.dt;
            }
            let check = SweptOptions {
                link_radius: lr,
                ..SweptOptions::default()
            };
            let swept_clearance = swept
                .check(arm, &q, taken, opts.dt, &obstacles, &check)
                .map_or(f64::NAN, |r| r.lower);
            recording.push(pipeline, &report, steps, &q, ee, Some(swept_clearance));
        }
        let mut norm2 = 0.0;
        for v in &qdot {
            let dq = v * opts.dt;
            norm2 += dq * dq;
            max_joint_step = max_joint_step.max(dq.abs());
        }
        max_dq_norm = max_dq_norm.max(norm2.sqrt());
        q.copy_from_slice(&q_next);
        if moving {
            for o in &mut obstacles {
                o.center += o.velocity * opts.dt;
            }
        }
        steps += 1;
        if report.goal_error <= opts.eps {
            converged = true;
            break;
        }
    }
    if let Some(p) = meter.end_pose() {
        pose.copy_from(p);
    } else {
        forward_kinematics(arm, &q, &mut pose);
    }
    let final_clearance = surface_clearance(&pose, &obstacles, lr);
    min_clear = min_clear.min(final_clearance);
    let final_error = (scenario.goal - pose.tool()).norm();
    let measured = meter.finish(final_error, converged);
    if opts.record {
        // What the pipeline senses at the final configuration; its command is not applied.
        let input = ControlInput {
            q: &q,
            goal: scenario.goal,
            obstacles: &obstacles,
            dt: opts.dt,
        };
        let report = pipeline.step(&input, &mut qdot);
        recording.push(pipeline, &report, steps, &q, pose.tool(), None);
    }
    let goal_index = converged.then(|| steps - 1);
    SimRun {
        summary: SimSummary {
            controller: pipeline.controller_name().to_string(),
            converged,
            steps,
            goal_index,
            sim_time: steps as f64 * opts.dt,
            time_to_goal: goal_index.map(|k| k as f64 * opts.dt),
            final_error,
            min_clearance: min_clear,
            final_clearance,
            last_step_clearance,
            link_radius: lr,
            max_dq_norm,
            max_joint_step,
            measured,
            goal_out_of_reach: scenario.goal_out_of_reach(arm),
            mean_step_us: if steps > 0 {
                1e6 * step_time / steps as f64
            } else {
                0.0
            },
            stuck_steps,
            unprotected_steps,
            halted_steps,
            lost_ground: lost_ground.max(final_error - start_error),
            largest_rise: largest_rise.max(final_error - best_error),
        },
        trajectory: recording.trajectory,
        records: recording.records,
    }
}

/// What a recorded run keeps: every configuration, and a row per configuration with what
/// the pipeline sensed there.
struct Recording {
    dt: f64,
    trajectory: Vec<Vec<f64>>,
    records: Vec<StepRecord>,
}

impl Recording {
    /// Keeps configuration `q` of step `step` (tool at `ee`) with the pipeline's `report`
    /// of it. `swept` is the swept clearance of the step it starts; None for the final
    /// configuration, which starts no step and so has neither that nor a status.
    fn push(
        &mut self,
        pipeline: &Pipeline,
        report: &StepReport,
        step: usize,
        q: &[f64],
        ee: Vector2<f64>,
        swept: Option<f64>,
    ) {
        let (cp, clearance) = nearest(pipeline, report.nearest_obstacle);
        self.trajectory.push(q.to_vec());
        self.records.push(StepRecord {
            step,
            t: step as f64 * self.dt,
            q: q.to_vec(),
            ee,
            cp,
            clearance,
            error: report.goal_error,
            swept_clearance: swept.unwrap_or(f64::NAN),
            status: swept.map(|_| report.status),
        });
    }
}

/// The arm's closest point to obstacle `k` and its clearance, as the pipeline sensed them
/// (NaN and ∞ without obstacles).
fn nearest(pipeline: &Pipeline, k: Option<usize>) -> (Vector2<f64>, f64) {
    match k {
        Some(k) => {
            let c = pipeline.closest_points()[k];
            (c.point, c.clearance)
        }
        None => (Vector2::new(f64::NAN, f64::NAN), f64::INFINITY),
    }
}

#[cfg(test)]
mod tests;
