//! The pipeline around a controller: sense, solve, guard, as a sequence of named stages
//! (see `stages.rs`).

use super::ground::{keep_braking_room, keep_exact_ground, keep_ground, Ground};
use super::safety::SafetyStage;
use super::stages::{
    check_input, classify, conditions, grow_obstacles, guard_non_finite, limit_accelerations,
    limit_link_speed, limit_positions, limit_velocities, relimit_link_speed, sense, solve, Action,
    Facts, Limits,
};
use super::stuck::StuckWatch;
use super::{
    Apf, ControlInput, Controller, ControllerConfig, ControllerKind, PipelineConfig, Qp, Sensed,
    StatusCode, StepReport, Tprr, VelocityLimits,
};
use crate::arm::{ArmModel, ReachAnnulus};
use crate::error::Error;
use crate::geometry::{ClosestPoint, ClosestPointMethod, Obstacle, MAX_OBSTACLES};
use crate::kinematics::ArmPose;

pub use super::stages::limit_velocity;

/// The selected controller between the shared sensing and the safety stages.
///
/// # Examples
/// ```
/// use arm8r::{ArmModel, ControlInput, Params, Pipeline, StatusCode};
/// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
/// let settings = Params::new().settings().clone();
/// let mut pipeline = Pipeline::new(&arm, &settings.pipeline).unwrap();
/// assert_eq!(pipeline.controller_name(), "tprr");
/// let mut qdot = vec![0.0; 8];
/// let input = ControlInput { q: &settings.initial_positions, goal: settings.goal,
///                            obstacles: &settings.obstacles, dt: 1.0 };
/// let report = pipeline.step(&input, &mut qdot);
/// assert!(qdot.iter().all(|v| v.is_finite()));
/// assert!(report.goal_error > 0.0);
/// // NaN in, zero out, and the report says why.
/// let q = [f64::NAN; 8];
/// let report = pipeline.step(&ControlInput { q: &q, ..input }, &mut qdot);
/// assert_eq!(report.status, StatusCode::InvalidInput);
/// assert!(qdot.iter().all(|v| *v == 0.0));
/// ```
pub struct Pipeline {
    arm: ArmModel,
    kind: ControllerKind,
    controller: Box<dyn Controller>,
    sensed: Sensed,
    method: ClosestPointMethod,
    limits: Limits,
    eps: f64,
    singular_threshold: f64,
    reach: ReachAnnulus,
    hold_at_goal: bool,
    link_radius: f64,
    /// The step's obstacles grown by `link_radius` (what every later stage sees).
    grown: Vec<Obstacle>,
    safety: SafetyStage,
    /// The last command (zero at the start and after a halt): the acceleration stage
    /// bounds the change from it.
    prev: Vec<f64>,
    /// This step's bounds of q̇ with the acceleration stage on (see `Limits::step_bounds`).
    step_lo: Vec<f64>,
    step_hi: Vec<f64>,
    /// The step as it came to the goal-progress stage's exact half (restored where that
    /// half finds no step within the bounds).
    ground_came: Vec<f64>,
    stuck: Option<StuckWatch>,
    /// Joint-limit hysteresis on (see `stages::solve`), and the joints locked last step.
    hysteresis: bool,
    held: Vec<bool>,
    /// A pose handed over by [`Pipeline::seed_pose`] for the next step, and the
    /// configuration it belongs to.
    seed: ArmPose,
    seed_q: Vec<f64>,
    seeded: bool,
}

impl std::fmt::Debug for Pipeline {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pipeline")
            .field("controller", &self.kind)
            .finish_non_exhaustive()
    }
}

/// Each joint's velocity limit if the velocity-limit stage is on.
fn velocity_limits(arm: &ArmModel, config: &PipelineConfig) -> Option<Vec<f64>> {
    match config.velocity_limits {
        VelocityLimits::Off => None,
        VelocityLimits::Arm => Some(arm.velocity_limits().collect()),
        VelocityLimits::Uniform(v) => Some(vec![v; arm.dof()]),
    }
}

/// Each joint's position limits less the margin, if the position-limit stage is on.
fn position_limits(arm: &ArmModel, config: &PipelineConfig) -> Option<Vec<(f64, f64)>> {
    config.position_limit_margin.map(|margin| {
        arm.limits
            .iter()
            .map(|l| {
                // A margin wider than half the range would invert it: keep the centre.
                let m = margin.min(0.5 * (l.upper - l.lower));
                (l.lower + m, l.upper - m)
            })
            .collect()
    })
}

/// The controller of `config` for `arm`.
fn build_controller(arm: &ArmModel, config: &PipelineConfig) -> Box<dyn Controller> {
    let n = arm.dof();
    match config.controller {
        ControllerConfig::Tprr(tprr) => Box::new(Tprr::new(n, tprr)),
        ControllerConfig::TprrSr(tprr, sr) => Box::new(Tprr::singularity_robust(n, tprr, sr)),
        ControllerConfig::Apf(apf) => Box::new(Apf::new(n, apf)),
        ControllerConfig::Qp(qp) => Box::new(Qp::new(
            n,
            qp,
            velocity_limits(arm, config),
            position_limits(arm, config),
        )),
    }
}

impl Pipeline {
    /// The pipeline of `config` on `arm`.
    ///
    /// # Errors
    /// A link radius or safety-filter gain out of range, naming the field.
    pub fn new(arm: &ArmModel, config: &PipelineConfig) -> Result<Self, Error> {
        check_config(arm, config)?;
        let n = arm.dof();
        Ok(Self {
            kind: config.controller.kind(),
            controller: build_controller(arm, config),
            sensed: Sensed::new(arm.dof()),
            method: config.closest_point,
            limits: Limits {
                velocity: velocity_limits(arm, config),
                position: position_limits(arm, config),
                acceleration: config.acceleration_limits.resolve(arm)?,
                link_speed: config.max_link_speed,
            },
            eps: config.eps,
            singular_threshold: config.singular_threshold,
            reach: arm.reach_annulus(),
            hold_at_goal: config.hold_at_goal,
            link_radius: config.link_radius.resolve(arm),
            grown: Vec::with_capacity(MAX_OBSTACLES),
            safety: SafetyStage::new(arm.dof(), config.safety_filter).with_prediction(arm),
            arm: arm.clone(),
            prev: vec![0.0; n],
            step_lo: vec![0.0; n],
            step_hi: vec![0.0; n],
            ground_came: vec![0.0; n],
            stuck: config.stuck_window.map(StuckWatch::new),
            hysteresis: config.joint_limit_hysteresis,
            held: vec![false; n],
            seed: ArmPose::new(n),
            seed_q: vec![0.0; n],
            seeded: false,
        })
    }

    /// Hands over the pose of the next step's configuration: `pose` is
    /// `forward_kinematics(arm, q)` as the caller computed it (the simulator's, for the
    /// state it integrated to). If the next [`step`](Self::step) is at `q` (the same
    /// bits) on an arm of the same link lengths, it senses from this pose instead of
    /// computing it: the same numbers, one forward kinematics fewer.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{forward_kinematics, ArmModel, ArmPose, ControlInput, Params, Pipeline};
    /// let arm = ArmModel::uniform(2, 1.0, 1.5).unwrap();
    /// let config = Params::new().settings().pipeline.clone();
    /// let (mut plain, mut seeded) = (Pipeline::new(&arm, &config).unwrap(), Pipeline::new(&arm, &config).unwrap());
    /// let q = [0.4, 0.3];
    /// let mut pose = ArmPose::new(2);
    /// forward_kinematics(&arm, &q, &mut pose);
    /// seeded.seed_pose(&arm, &q, &pose);
    /// let input = ControlInput { q: &q, goal: [0.5, 1.2].into(), obstacles: &[], dt: 0.1 };
    /// let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
    /// assert_eq!(plain.step(&input, &mut a), seeded.step(&input, &mut b));
    /// assert_eq!(a, b);
    /// ```
    pub fn seed_pose(&mut self, arm: &ArmModel, q: &[f64], pose: &ArmPose) {
        let n = self.arm.dof();
        let same_arm = arm.link_lengths.len() == n
            && arm
                .link_lengths
                .iter()
                .zip(&self.arm.link_lengths)
                .all(|(a, b)| a.to_bits() == b.to_bits());
        self.seeded = same_arm && q.len() == n && pose.dof() == n;
        if self.seeded {
            self.seed.copy_from(pose);
            self.seed_q.copy_from_slice(q);
        }
    }

    /// Takes `qdot` as the arm's current velocity, which the next step's acceleration
    /// limit starts from (the pipeline otherwise assumes the arm follows its last command,
    /// from rest at the start). The node calls it with zero after commanding a stop of
    /// its own (a stale joint state).
    ///
    /// # Examples
    /// ```
    /// use arm8r::{AccelerationLimits, ArmModel, ControlInput, Params, Pipeline};
    /// let arm = ArmModel::uniform(2, 1.0, 1.5).unwrap();
    /// let mut config = Params::new().settings().pipeline.clone();
    /// config.acceleration_limits = AccelerationLimits { default: Some(1.0), joints: vec![] };
    /// let mut pipeline = Pipeline::new(&arm, &config).unwrap();
    /// let input = ControlInput { q: &[0.5, 0.5], goal: [0.0, 0.0].into(), obstacles: &[], dt: 0.1 };
    /// let mut qdot = [0.0; 2];
    /// pipeline.step(&input, &mut qdot);
    /// // From rest, no joint speeds up by more than 1 rad/s² · 0.1 s.
    /// assert!(qdot.iter().all(|v| v.abs() <= 0.1 + 1e-12));
    /// pipeline.set_current_velocity(&[1.0, 1.0]);
    /// pipeline.step(&input, &mut qdot);
    /// assert!(qdot.iter().all(|v| (v - 1.0).abs() <= 0.1 + 1e-12));
    /// ```
    pub fn set_current_velocity(&mut self, qdot: &[f64]) {
        for (p, v) in self.prev.iter_mut().zip(qdot) {
            *p = if v.is_finite() { *v } else { 0.0 };
        }
    }

    /// Sets how old the obstacle estimates of the next steps are [s]: the predictive safety
    /// filter predicts them that much further and grows their radius by
    /// `safety_prediction_growth` per second of it (a non-finite or negative age is 0).
    pub fn set_obstacle_age(&mut self, age: f64) {
        self.safety.set_obstacle_age(age);
    }

    /// Whether the predictive safety filter holds a certified backup after the last step
    /// (false when it is off).
    pub fn backup_certified(&self) -> bool {
        self.safety.backup_certified()
    }

    /// Turns holding at the goal on or off (see [`PipelineConfig::hold_at_goal`]).
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ArmModel, ControlInput, Obstacle, Params, Pipeline, StatusCode};
    /// let arm = ArmModel::uniform(2, 1.0, 1.5).unwrap();
    /// let p = Params::new();
    /// let mut pipeline = Pipeline::new(&arm, &p.settings().pipeline).unwrap();
    /// pipeline.set_hold_at_goal(true);
    /// // The tool of the stretched arm is at (2, 0), the goal too.
    /// let input = ControlInput { q: &[0.0, 0.0], goal: [2.0, 0.0].into(), obstacles: &[], dt: 0.1 };
    /// let mut qdot = [1.0, 1.0];
    /// let report = pipeline.step(&input, &mut qdot);
    /// assert_eq!(report.status, StatusCode::GoalReached);
    /// assert_eq!(qdot, [0.0, 0.0]);
    /// ```
    pub fn set_hold_at_goal(&mut self, on: bool) {
        self.hold_at_goal = on;
    }

    /// The running controller.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ArmModel, ControllerKind, ParamValue, Params, Pipeline};
    /// let mut p = Params::new();
    /// p.set("controller", ParamValue::String("apf".into())).unwrap();
    /// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    /// let pipeline = Pipeline::new(&arm, &p.settings().pipeline).unwrap();
    /// assert_eq!(pipeline.controller(), ControllerKind::Apf);
    /// assert_eq!(pipeline.controller_name(), "apf");
    /// ```
    pub fn controller(&self) -> ControllerKind {
        self.kind
    }

    /// The running controller's name.
    pub fn controller_name(&self) -> &'static str {
        self.kind.name()
    }

    /// Closest point of the arm to each obstacle at the last step, in input order.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ArmModel, ControlInput, Obstacle, Params, Pipeline};
    /// let arm = ArmModel::uniform(2, 1.0, 1.5).unwrap();
    /// let mut pipeline = Pipeline::new(&arm, &Params::new().settings().pipeline).unwrap();
    /// let obstacles = [Obstacle::point(1.0, 0.5, 0.3)];
    /// let input = ControlInput { q: &[0.0, 0.0], goal: [0.0, 2.0].into(), obstacles: &obstacles, dt: 0.1 };
    /// pipeline.step(&input, &mut [0.0; 2]);
    /// let cp = pipeline.closest_points()[0];
    /// assert!((cp.clearance - 0.5).abs() < 1e-12);
    /// ```
    pub fn closest_points(&self) -> &[ClosestPoint] {
        &self.sensed.closest
    }

    /// The links' half-thickness every clearance is measured from [m].
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ArmModel, ParamValue, Params, Pipeline};
    /// let arm = ArmModel::default_arm();
    /// let mut p = Params::new();
    /// let pipeline = Pipeline::new(&arm, &p.settings().pipeline).unwrap();
    /// assert_eq!(pipeline.link_radius(), 0.0); // the study's zero-width links
    /// p.set("link_radius", ParamValue::Double(-1.0)).unwrap(); // the URDF's
    /// let pipeline = Pipeline::new(&arm, &p.settings().pipeline).unwrap();
    /// assert_eq!(pipeline.link_radius(), 0.025); // half its 0.05 m boxes
    /// ```
    pub fn link_radius(&self) -> f64 {
        self.link_radius
    }

    /// One control step: q̇ for `input` into `qdot`. The output is always finite, inside
    /// the velocity limits and (if enabled) keeps every joint inside its position limits;
    /// with the safety filter on it is certified to keep every link's clearance (or the
    /// report says why not). Every clearance is to the links' surface. With acceleration
    /// limits it differs from the last command by at most a·dt per joint, except where a
    /// position or velocity limit, or the filter's evasion, needs more (the report's
    /// `acceleration_scale` and status say so); with `max_link_speed` no point of the arm
    /// moves faster (before the filter's evasions).
    pub fn step(&mut self, input: &ControlInput<'_>, qdot: &mut [f64]) -> StepReport {
        let mut report = StepReport::unknown();
        if let Err(status) = check_input(input, self.arm.dof(), qdot) {
            self.prev.iter_mut().for_each(|v| *v = 0.0);
            self.safety.reset_prediction();
            self.held.iter_mut().for_each(|h| *h = false);
            self.seeded = false;
            return halt(qdot, report, status);
        }
        grow_obstacles(input.obstacles, self.link_radius, &mut self.grown);
        let input = &ControlInput {
            obstacles: &self.grown,
            ..*input
        };
        let known = std::mem::take(&mut self.seeded)
            && input
                .q
                .iter()
                .zip(&self.seed_q)
                .all(|(a, b)| a.to_bits() == b.to_bits());
        let known = known.then_some(&self.seed);
        let sight = sense(&mut self.sensed, &self.arm, input, self.method, known);
        report.goal_error = sight.goal_error;
        report.min_clearance = sight.min_clearance;
        report.nearest_obstacle = sight.nearest;
        let at_goal = sight.goal_error <= self.eps;
        let hold = self.hold_at_goal && at_goal && !sight.any_active;
        let bounded = self.limits.step_bounds(
            input.q,
            &self.prev,
            input.dt,
            &mut self.step_lo,
            &mut self.step_hi,
        );
        let step_bounds = bounded.then_some((&self.step_lo[..], &self.step_hi[..]));
        let s = &mut self.sensed;
        s.qdot_prev.copy_from_slice(&self.prev);
        s.bounded = self.limits.joint_bounds(
            input.q,
            &self.prev,
            input.dt,
            &mut s.qdot_lo,
            &mut s.qdot_hi,
        );
        let ctrl = self.controller.as_mut();
        let ctrl_keeps_ground = ctrl.keeps_ground();
        let ctrl_keeps_exact_ground = ctrl.keeps_exact_ground();
        let held = self.hysteresis.then_some(&mut self.held[..]);
        let out = solve(
            ctrl,
            &mut self.sensed,
            input,
            hold,
            &self.limits,
            held,
            qdot,
        );
        report.avoidance_active = out.avoidance_active;
        report.sigma_min = out.sigma_min;
        // A failed controller commands zero, which the safety stage still checks (and, with
        // the filter on, may move out of an approaching obstacle's way).
        let failure = guard_non_finite(&out, qdot).err();
        let (mut joint_limit, mut velocity_limited) = (false, false);
        if failure.is_some() {
            qdot.iter_mut().for_each(|v| *v = 0.0);
        } else {
            let position = limit_positions(qdot, input, &self.limits);
            let velocity = limit_velocities(qdot, self.limits.velocity.as_deref());
            report.velocity_scale = velocity.scale;
            joint_limit = self.sensed.locked.iter().any(|l| *l) || position.status.is_some();
            velocity_limited = velocity.status.is_some();
        }
        // A failed controller's zero is braked toward like any command.
        let mut link = limit_link_speed(qdot, &self.sensed.pose, self.limits.link_speed);
        // The stage again, at this pose with these limits and bounds, wherever a later
        // stage moved the command.
        let relimit = |qdot: &mut [f64], link: &mut _| {
            relimit_link_speed(qdot, &self.sensed.pose, &self.limits, step_bounds, link)
        };
        if let Some((lo, hi)) = step_bounds {
            let accel = limit_accelerations(qdot, &self.prev, &self.limits, (lo, hi), input.dt);
            report.acceleration_scale = accel.scale;
            joint_limit |= accel.status.is_some();
            // The last command, part of the blend, was limited at the last pose: scale
            // again at this one, inside the step bounds (the acceleration limit kept).
            relimit(qdot, &mut link);
        }
        let guard_ground = failure.is_none() && !hold && ctrl_keeps_ground && !out.goal_yielded;
        // The goal-progress stage moves joints inside the controller's bounds: the step
        // bounds where the acceleration stage is on, else the velocity limits and braking
        // rates (without them its projection could push a joint past its velocity limit).
        let sensed = &self.sensed;
        let ground_bounds = sensed
            .bounded
            .then_some((&sensed.qdot_lo[..], &sensed.qdot_hi[..]));
        let mut ground = if guard_ground {
            keep_ground(
                qdot,
                &self.sensed.pose,
                self.sensed.goal_offset,
                ground_bounds,
                &self.sensed.locked,
            )
        } else {
            Ground::Kept
        };
        if let (true, Some(accel)) = (guard_ground, self.limits.acceleration.as_deref()) {
            let braked = keep_braking_room(
                qdot,
                &self.prev,
                &self.sensed.pose,
                self.sensed.goal_offset,
                input.q,
                self.limits.position.as_deref(),
                accel,
                step_bounds,
                input.dt,
            );
            ground = braked.unwrap_or(ground);
        }
        if ground != Ground::Kept {
            // The projection moves joints the link-speed stage had not seen at that speed.
            relimit(qdot, &mut link);
        }
        let guard_exact =
            failure.is_none() && !hold && ctrl_keeps_exact_ground && !out.goal_yielded;
        if guard_exact && ground != Ground::Forced {
            let exact = keep_exact_ground(
                qdot,
                &self.sensed.pose,
                self.sensed.goal_offset,
                ground_bounds,
                &self.sensed.locked,
                input.dt,
                &mut self.ground_came,
                |qdot| relimit(qdot, &mut link),
            );
            if exact != Ground::Kept {
                ground = exact;
            }
        }
        report.link_speed_scale = link.scale;
        let safety = self.safety.run(
            &self.arm,
            &self.sensed.pose,
            input,
            &self.limits,
            step_bounds,
            qdot,
        );
        let safety = self.safety.predict(
            &self.arm,
            input,
            &self.limits,
            step_bounds,
            &self.prev,
            qdot,
            safety,
        );
        self.prev.copy_from_slice(qdot);
        let stuck = self
            .stuck
            .as_mut()
            .is_some_and(|w| w.observe(input.goal, sight.goal_error, at_goal, qdot, input.dt));
        report.min_swept_clearance = safety.lower;
        report.safety_correction = safety.correction;
        let collision = safety.contact.is_collision() || sight.min_clearance <= 0.0;
        // A failed controller is the news unless the step may touch or the safety stage
        // could not certify one (then that is what the command is).
        let uncertified = matches!(
            safety.action,
            Action::AtRisk | Action::Halted | Action::Unprotected
        );
        report.saturated_joints = out.saturated;
        report.task_scale = out.task_scale;
        let facts = Facts {
            collision,
            safety: safety.action,
            joint_limit,
            sigma_min: out.sigma_min,
            singular_threshold: self.singular_threshold,
            at_goal,
            reachable: self.reach.contains(input.goal),
            avoiding: out.avoidance_active,
            velocity_limited,
            link_speed_limited: link.status.is_some(),
            stuck,
            saturated: out.saturated > 0 && out.task_scale >= 1.0,
            task_scaled: out.task_scale < 1.0,
            losing_ground: ground == Ground::Forced,
        };
        report.conditions = conditions(&facts);
        report.status = match failure {
            Some(status) if !collision && !uncertified => {
                report.conditions.insert(status);
                status
            }
            _ => classify(&facts),
        };
        report
    }
}

/// The options the pipeline checks against the arm: a finite link radius ≥ 0, and the
/// safety filter's gains in range.
fn check_config(arm: &ArmModel, config: &PipelineConfig) -> Result<(), Error> {
    let r = config.link_radius.resolve(arm);
    if !(r.is_finite() && r >= 0.0) {
        return Err(Error::config(
            "link_radius",
            format!("must be finite and ≥ 0, got {r}"),
        ));
    }
    if let Some(c) = config.safety_filter {
        let checks = [
            (
                "safety_distance",
                c.safety_distance,
                c.safety_distance.is_finite() && c.safety_distance >= 0.0,
                "finite and ≥ 0",
            ),
            (
                "safety_gain",
                c.gain,
                c.gain.is_finite() && c.gain > 0.0,
                "finite and > 0",
            ),
            (
                "safety_step_fraction",
                c.step_fraction,
                c.step_fraction > 0.0 && c.step_fraction <= 1.0,
                "in (0, 1]",
            ),
        ];
        if let Some((name, v, _, want)) = checks.iter().find(|c| !c.2) {
            return Err(Error::config(*name, format!("must be {want}, got {v}")));
        }
    }
    Ok(())
}

/// Zero velocity, and the report says why.
fn halt(qdot: &mut [f64], mut report: StepReport, status: StatusCode) -> StepReport {
    qdot.iter_mut().for_each(|v| *v = 0.0);
    report.status = status;
    report
}
