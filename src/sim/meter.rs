//! What a run did, measured step by step: the certified swept clearance of every step
//! taken, the tool's path and speed, the joints' speed, acceleration and jerk, and the
//! run's one outcome (docs/compare.md, "Outcomes", states the definitions and thresholds).

use nalgebra::Vector2;
use serde::Serialize;

use crate::arm::ArmModel;
use crate::geometry::{min_clearance, Obstacle};
use crate::kinematics::{forward_kinematics, ArmPose};
use crate::swept::{Contact, SweptClearance, SweptOptions, SweptReport};

/// The no-progress window of [`Outcome::Stuck`]: the last 5 s of a run...
pub const STUCK_WINDOW_S: f64 = 5.0;
/// ...and never fewer than this many steps (the study's dt = 1 s would leave 5).
pub const STUCK_WINDOW_MIN_STEPS: usize = 20;
/// Goal errors this far from the goal count toward the cruise speed: beyond it every
/// controller of the comparison is tuned to move the tool at its task speed [m].
pub const CRUISE_DISTANCE: f64 = 0.5;

/// How a run ended: exactly one of these, decided in this order.
///
/// # Examples
/// ```
/// use arm8r::Outcome;
/// assert_eq!(Outcome::Collided.name(), "collided");
/// assert!(Outcome::Reached.is_success() && !Outcome::Stuck.is_success());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// A link touched an obstacle at some step (swept clearance ≤ 0, or a touch that could
    /// not be excluded), whatever happened after: a run that collided and then reached the
    /// goal is collided.
    Collided,
    /// The tool came within ε of the goal without a collision: the one success.
    Reached,
    /// The last step was a safe stop: zero command with an ERROR status (solver failure,
    /// invalid input, no safe motion, ...).
    Halted,
    /// No progress over the final window ([`STUCK_WINDOW_S`], at least
    /// [`STUCK_WINDOW_MIN_STEPS`] steps): the best goal error within it is not ε better
    /// than the best before it. Usually the joints still move (chattering, a limit cycle, a
    /// local minimum the arm circles in); an arm resting without an ERROR status is stuck
    /// too.
    Stuck,
    /// The step budget ran out while the arm was still getting closer.
    TimedOut,
}

impl Outcome {
    /// Every outcome, in the order of precedence.
    pub const ALL: [Outcome; 5] = [
        Outcome::Collided,
        Outcome::Reached,
        Outcome::Halted,
        Outcome::Stuck,
        Outcome::TimedOut,
    ];

    /// The name used in tables, JSON and CSV.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Collided => "collided",
            Outcome::Reached => "reached",
            Outcome::Halted => "halted",
            Outcome::Stuck => "stuck",
            Outcome::TimedOut => "timed_out",
        }
    }

    /// Whether the run is a success: reached, never touching.
    pub fn is_success(self) -> bool {
        self == Outcome::Reached
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The first step whose swept check could not exclude a touch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FirstCollision {
    /// Step index (the step from configuration `step` to `step + 1`).
    pub step: usize,
    /// Obstacle index in the scenario.
    pub obstacle: usize,
    /// Link, from 0 at the base.
    pub link: usize,
    /// When within the step [s].
    pub t: f64,
    /// Certain (`touching`) or not excluded (`grazing`).
    pub certain: bool,
}

/// A run's measured figures (see [`RunMeter`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunFigures {
    /// How the run ended.
    pub outcome: Outcome,
    /// Certified lower bound on the smallest link-surface clearance over every step taken
    /// (within 1 mm of the true minimum) [m]; null without obstacles.
    pub min_swept_clearance: f64,
    /// The first step that touched, if any.
    pub first_collision: Option<FirstCollision>,
    /// Length of the tool's path, summed over the steps' chords [m].
    pub path_length: f64,
    /// Mean tool speed over the steps that start farther than [`CRUISE_DISTANCE`] from the
    /// goal [m/s]; null if none does.
    pub cruise_tool_speed: Option<f64>,
    /// Largest tool chord of one step over dt [m/s].
    pub peak_tool_speed: f64,
    /// Largest |q̇_i| of a step taken [rad/s].
    pub peak_joint_speed: f64,
    /// Largest |Δq̇_i|/dt between consecutive steps, from rest at the start [rad/s²].
    pub peak_joint_acceleration: f64,
    /// Largest |Δ²q̇_i|/dt² over consecutive steps, from rest at the start [rad/s³].
    pub peak_jerk: f64,
}

/// Measures a run step by step; [`finish`](Self::finish) names its outcome.
///
/// Each step is the arm moving linearly in joint space from `q` to `q_next` over `dt`
/// (q̇ = (q_next − q)/dt, the step actually taken) while each obstacle moves by
/// velocity·dt. The swept check runs with a cutoff at the smallest clearance seen so far
/// (and at 0), so pairs that cannot lower the run's minimum or touch are settled by one
/// distance; the minimum is still certified and within the check's 1 mm tolerance.
///
/// # Examples
/// A 2-joint arm sweeping its outer link across a point obstacle between two samples:
/// both poses are clear, the step is not.
/// ```
/// use arm8r::{ArmModel, Obstacle, Outcome, RunMeter};
/// let arm = ArmModel::uniform(2, 1.0, 1.5).unwrap();
/// let mut meter = RunMeter::new(&arm, 0.1, 0.01, 0.0);
/// let obstacles = [Obstacle::point(1.5, 0.0, 0.3)];
/// let r = meter.step(&arm, &[0.0, -0.4], &[0.0, 0.4], &obstacles, 1.0, false);
/// assert!(r.contact.is_collision());
/// assert_eq!(meter.finish(0.0, true).outcome, Outcome::Collided);
/// ```
#[derive(Debug, Clone)]
pub struct RunMeter {
    swept: SweptClearance,
    options: SweptOptions,
    dt: f64,
    eps: f64,
    window: usize,
    qdot: Vec<f64>,
    prev_qdot: Vec<f64>,
    prev_accel: Vec<f64>,
    /// The pose of the last step's end (`pose_q`), the next step's start: the meter's
    /// own forward kinematics, handed to its swept check and to the caller.
    pose: ArmPose,
    pose_q: Vec<f64>,
    tool: Option<Vector2<f64>>,
    errors: Vec<f64>,
    last_halted: bool,
    far_length: f64,
    far_time: f64,
    figures: RunFigures,
}

impl RunMeter {
    /// A meter for runs of `arm` at time step `dt`, goal tolerance `eps` (the progress
    /// [`Outcome::Stuck`] asks for), with links `link_radius` thick.
    pub fn new(arm: &ArmModel, dt: f64, eps: f64, link_radius: f64) -> Self {
        let n = arm.dof();
        Self {
            swept: SweptClearance::new(n),
            options: SweptOptions {
                link_radius,
                ..SweptOptions::default()
            },
            dt,
            eps,
            window: ((STUCK_WINDOW_S / dt).ceil() as usize).max(STUCK_WINDOW_MIN_STEPS),
            qdot: vec![0.0; n],
            prev_qdot: vec![0.0; n],
            prev_accel: vec![0.0; n],
            pose: ArmPose::new(n),
            pose_q: vec![0.0; n],
            tool: None,
            errors: Vec::new(),
            last_halted: false,
            far_length: 0.0,
            far_time: 0.0,
            figures: RunFigures {
                outcome: Outcome::TimedOut,
                min_swept_clearance: f64::INFINITY,
                first_collision: None,
                path_length: 0.0,
                cruise_tool_speed: None,
                peak_tool_speed: 0.0,
                peak_joint_speed: 0.0,
                peak_joint_acceleration: 0.0,
                peak_jerk: 0.0,
            },
        }
    }

    /// Steps in the no-progress window of [`Outcome::Stuck`].
    pub fn stuck_window(&self) -> usize {
        self.window
    }

    /// One step from `q` to `q_next` among `obstacles` (positions at the step's start),
    /// the goal error at `q` being `goal_error`; `halted` when the step was a safe stop
    /// (zero command with an ERROR status). Returns the step's swept report.
    pub fn step(
        &mut self,
        arm: &ArmModel,
        q: &[f64],
        q_next: &[f64],
        obstacles: &[Obstacle],
        goal_error: f64,
        halted: bool,
    ) -> SweptReport {
        let dt = self.dt;
        let step = self.errors.len();
        let f = &mut self.figures;
        for i in 0..q.len() {
            let v = (q_next[i] - q[i]) / dt;
            let a = (v - self.prev_qdot[i]) / dt;
            let jerk = (a - self.prev_accel[i]) / dt;
            f.peak_joint_speed = f.peak_joint_speed.max(v.abs());
            f.peak_joint_acceleration = f.peak_joint_acceleration.max(a.abs());
            f.peak_jerk = f.peak_jerk.max(jerk.abs());
            self.qdot[i] = v;
            self.prev_qdot[i] = v;
            self.prev_accel[i] = a;
        }
        let tool = match self.tool {
            Some(t) => {
                if same_bits(q, &self.pose_q) {
                    // This step starts where the last one ended: the meter's own pose.
                    self.swept.seed_start(arm, q, &self.pose);
                }
                t
            }
            None => {
                forward_kinematics(arm, q, &mut self.pose);
                self.swept.seed_start(arm, q, &self.pose);
                self.pose.tool()
            }
        };
        forward_kinematics(arm, q_next, &mut self.pose);
        self.pose_q.copy_from_slice(q_next);
        let next = self.pose.tool();
        let chord = (next - tool).norm();
        f.path_length += chord;
        f.peak_tool_speed = f.peak_tool_speed.max(chord / dt);
        if goal_error > CRUISE_DISTANCE {
            self.far_length += chord;
            self.far_time += dt;
        }
        self.tool = Some(next);
        self.errors.push(goal_error);
        self.last_halted = halted;
        // Pairs that cannot come below the smallest clearance so far, nor touch, need no
        // refining: the run's minimum stays certified and within the tolerance.
        let opts = SweptOptions {
            cutoff: f.min_swept_clearance.max(0.0),
            ..self.options
        };
        let report = match self.swept.check(arm, q, &self.qdot, dt, obstacles, &opts) {
            Ok(r) => r,
            // Unreachable for a simulated step (every input is finite and checked); were it
            // reached, the step could not be certified clear, so it counts as a touch.
            Err(_) => SweptReport {
                lower: f64::NEG_INFINITY,
                sampled: f64::NEG_INFINITY,
                worst: None,
                contact: Contact::Grazing,
                converged: false,
                samples: 0,
            },
        };
        f.min_swept_clearance = f.min_swept_clearance.min(report.lower);
        if report.contact.is_collision() && f.first_collision.is_none() {
            f.first_collision = Some(match report.worst {
                Some(w) => FirstCollision {
                    step,
                    obstacle: w.obstacle,
                    link: w.link,
                    t: w.t,
                    certain: w.contact == Contact::Touching,
                },
                None => FirstCollision {
                    step,
                    obstacle: 0,
                    link: 0,
                    t: 0.0,
                    certain: false,
                },
            });
        }
        report
    }

    /// The pose of the last step's end (the configuration `q_next` of the last
    /// [`step`](Self::step)), as the meter computed it; `None` before the first step.
    pub fn end_pose(&self) -> Option<&ArmPose> {
        self.tool.map(|_| &self.pose)
    }

    /// The figures of the run so far, ending with the tool `final_error` from the goal;
    /// `reached` when the run stopped because the goal error fell within ε.
    pub fn finish(&self, final_error: f64, reached: bool) -> RunFigures {
        let mut f = self.figures.clone();
        f.cruise_tool_speed = (self.far_time > 0.0).then(|| self.far_length / self.far_time);
        f.outcome = if f.first_collision.is_some() {
            Outcome::Collided
        } else if reached {
            Outcome::Reached
        } else if self.last_halted {
            Outcome::Halted
        } else if self.stuck(final_error) {
            Outcome::Stuck
        } else {
            Outcome::TimedOut
        };
        f
    }

    /// No goal error of the final window is ε better than the best before it.
    fn stuck(&self, final_error: f64) -> bool {
        let mut errors = self.errors.clone();
        errors.push(final_error);
        if errors.len() <= self.window {
            return false;
        }
        let best = |v: &[f64]| {
            v.iter()
                .copied()
                .filter(|e| !e.is_nan())
                .fold(f64::INFINITY, f64::min)
        };
        let split = errors.len() - self.window;
        let (before, within) = (best(&errors[..split]), best(&errors[split..]));
        within >= before - self.eps
    }
}

/// Whether `a` and `b` hold the same numbers, bit for bit.
pub(crate) fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// The clearance of `pose` to `obstacles` measured to the links' surface.
pub(crate) fn surface_clearance(pose: &ArmPose, obstacles: &[Obstacle], link_radius: f64) -> f64 {
    min_clearance(pose, obstacles) - link_radius
}
