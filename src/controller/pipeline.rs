//! The pipeline around a controller: sense, solve, guard, as a sequence of named stages
//! (see `stages.rs`).

use super::stages::{
    check_input, classify, guard_non_finite, limit_positions, limit_velocities, sense, solve,
    Facts, Limits,
};
use super::{
    Apf, ControlInput, Controller, ControllerConfig, ControllerKind, PipelineConfig, Qp, Sensed,
    StatusCode, StepReport, Tprr, VelocityLimits,
};
use crate::arm::{ArmModel, ReachAnnulus};
use crate::error::Error;
use crate::geometry::{ClosestPoint, ClosestPointMethod};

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
    /// None today: every configuration fits every arm. The `Result` is kept for stages
    /// that check the arm against their options.
    pub fn new(arm: &ArmModel, config: &PipelineConfig) -> Result<Self, Error> {
        Ok(Self {
            kind: config.controller.kind(),
            controller: build_controller(arm, config),
            sensed: Sensed::new(arm.dof()),
            method: config.closest_point,
            limits: Limits {
                velocity: velocity_limits(arm, config),
                position: position_limits(arm, config),
            },
            eps: config.eps,
            singular_threshold: config.singular_threshold,
            reach: arm.reach_annulus(),
            hold_at_goal: config.hold_at_goal,
            arm: arm.clone(),
        })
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

    /// One control step: q̇ for `input` into `qdot`. The output is always finite, inside
    /// the velocity limits and (if enabled) keeps every joint inside its position limits.
    pub fn step(&mut self, input: &ControlInput<'_>, qdot: &mut [f64]) -> StepReport {
        let mut report = StepReport::unknown();
        if let Err(status) = check_input(input, self.arm.dof(), qdot) {
            return halt(qdot, report, status);
        }
        let sight = sense(&mut self.sensed, &self.arm, input, self.method);
        report.goal_error = sight.goal_error;
        report.min_clearance = sight.min_clearance;
        report.nearest_obstacle = sight.nearest;
        let at_goal = sight.goal_error <= self.eps;
        let hold = self.hold_at_goal && at_goal && !sight.any_active;
        let ctrl = self.controller.as_mut();
        let out = solve(ctrl, &mut self.sensed, input, hold, &self.limits, qdot);
        report.avoidance_active = out.avoidance_active;
        report.sigma_min = out.sigma_min;
        if let Err(status) = guard_non_finite(&out, qdot) {
            return halt(qdot, report, status);
        }
        let position = limit_positions(qdot, input, self.limits.position.as_deref());
        let velocity = limit_velocities(qdot, self.limits.velocity.as_deref());
        report.velocity_scale = velocity.scale;
        report.status = classify(&Facts {
            clearance_at_risk: out.clearance_at_risk,
            joint_limit: self.sensed.locked.iter().any(|l| *l) || position.status.is_some(),
            sigma_min: out.sigma_min,
            singular_threshold: self.singular_threshold,
            at_goal,
            reachable: self.reach.contains(input.goal),
            avoiding: out.avoidance_active,
            velocity_limited: velocity.status.is_some(),
        });
        report
    }
}

/// Zero velocity, and the report says why.
fn halt(qdot: &mut [f64], mut report: StepReport, status: StatusCode) -> StepReport {
    qdot.iter_mut().for_each(|v| *v = 0.0);
    report.status = status;
    report
}
