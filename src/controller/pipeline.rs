//! The pipeline around a controller: sense, compute, guard.

use nalgebra::Vector2;

use super::{
    Apf, ControlInput, Controller, ControllerReport, Qp, Sensed, StatusCode, StepReport, Tprr,
};
use crate::arm::ArmModel;
use crate::config::Settings;
use crate::error::Error;
use crate::geometry::{ClosestPoint, ClosestPointMethod};

/// The selected controller between the shared sensing and the safety stages.
///
/// # Examples
/// ```
/// use arm8r::{ArmModel, ControlInput, Params, Pipeline};
/// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
/// let settings = Params::new().settings().clone();
/// let mut pipeline = Pipeline::new(&arm, &settings).unwrap();
/// let mut qdot = vec![0.0; 8];
/// let input = ControlInput { q: &settings.initial_positions, goal: settings.goal,
///                            obstacles: &settings.obstacles, dt: 1.0 };
/// let report = pipeline.step(&input, &mut qdot);
/// assert!(qdot.iter().all(|v| v.is_finite()));
/// assert!(report.goal_error > 0.0);
/// ```
pub struct Pipeline {
    arm: ArmModel,
    controller: Box<dyn Controller>,
    sensed: Sensed,
    method: ClosestPointMethod,
    velocity_limits: Option<Vec<f64>>,
    position_limits: Option<Vec<(f64, f64)>>,
    eps: f64,
    singular_threshold: f64,
    reach: (f64, f64),
    hold_at_goal: bool,
}

impl std::fmt::Debug for Pipeline {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pipeline")
            .field("controller", &self.controller.name())
            .finish_non_exhaustive()
    }
}

/// Builds the controller named in `settings` for `arm`.
pub(crate) fn build_controller(
    arm: &ArmModel,
    settings: &Settings,
) -> Result<Box<dyn Controller>, Error> {
    let n = arm.dof();
    Ok(match settings.controller.as_str() {
        "tprr" => Box::new(Tprr::new(n, settings.tprr)),
        "tprr_sr" => Box::new(Tprr::singularity_robust(n, settings.tprr, settings.sr)),
        "apf" => Box::new(Apf::new(n, settings.apf)),
        "qp" => Box::new(Qp::new(
            n,
            settings.qp,
            velocity_limits(arm, settings),
            position_limits(arm, settings),
        )),
        other => {
            return Err(Error::config(
                "controller",
                format!("'{other}' is not available in this build"),
            ))
        }
    })
}

/// Each joint's velocity limit if the velocity-limit stage is on.
fn velocity_limits(arm: &ArmModel, settings: &Settings) -> Option<Vec<f64>> {
    settings
        .velocity_limits
        .then(|| match settings.velocity_limit {
            Some(v) => vec![v; arm.dof()],
            None => arm.velocity_limits().collect(),
        })
}

/// Each joint's position limits less the margin, if the position-limit stage is on.
fn position_limits(arm: &ArmModel, settings: &Settings) -> Option<Vec<(f64, f64)>> {
    let margin = settings.position_limit_margin;
    settings.position_limits.then(|| {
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

impl Pipeline {
    /// The pipeline for `settings` on `arm`.
    pub fn new(arm: &ArmModel, settings: &Settings) -> Result<Self, Error> {
        let n = arm.dof();
        let controller = build_controller(arm, settings)?;
        let velocity_limits = velocity_limits(arm, settings);
        let position_limits = position_limits(arm, settings);
        let longest = arm.link_lengths.iter().cloned().fold(0.0, f64::max);
        Ok(Self {
            controller,
            sensed: Sensed::new(n),
            method: settings.closest_point,
            velocity_limits,
            position_limits,
            eps: settings.eps,
            singular_threshold: settings.sr.sigma_threshold,
            reach: ((2.0 * longest - arm.reach()).max(0.0), arm.reach()),
            hold_at_goal: false,
            arm: arm.clone(),
        })
    }

    /// When on, the pipeline commands zero velocity while the goal is within ε and no
    /// obstacle is in range, instead of letting the controller keep correcting (the node
    /// holds the arm this way; the simulator stops instead).
    pub fn set_hold_at_goal(&mut self, on: bool) {
        self.hold_at_goal = on;
    }

    /// The running controller's name.
    pub fn controller_name(&self) -> &str {
        self.controller.name()
    }

    /// Closest point of the arm to each obstacle at the last step, in input order.
    pub fn closest_points(&self) -> &[ClosestPoint] {
        &self.sensed.closest
    }

    /// What was sensed at the last step.
    pub fn sensed(&self) -> &Sensed {
        &self.sensed
    }

    /// One control step: q̇ for `input` into `qdot`. The output is always finite, inside
    /// the velocity limits and (if enabled) keeps every joint inside its position limits.
    pub fn step(&mut self, input: &ControlInput<'_>, qdot: &mut [f64]) -> StepReport {
        let n = self.sensed.pose.dof();
        let mut report = StepReport::unknown();
        if !input_is_valid(input, n) || qdot.len() != n {
            qdot.iter_mut().for_each(|v| *v = 0.0);
            report.status = StatusCode::InvalidInput;
            return report;
        }
        self.sense(input);
        report.goal_error = self.sensed.goal_error();
        for (k, cp) in self.sensed.closest.iter().enumerate() {
            if cp.clearance < report.min_clearance {
                report.min_clearance = cp.clearance;
                report.nearest_obstacle = Some(k);
            }
        }
        let any_active = self.sensed.nearest_active(input.obstacles).is_some();
        let at_goal = report.goal_error <= self.eps;
        let out: ControllerReport = if self.hold_at_goal && at_goal && !any_active {
            qdot.iter_mut().for_each(|v| *v = 0.0);
            ControllerReport {
                avoidance_active: false,
                sigma_min: self.sensed.j1_svd.sigma_min(),
                failed: false,
                clearance_at_risk: false,
            }
        } else {
            self.controller.compute(input, &self.sensed, qdot)
        };
        // A joint the step would carry past its position limit is held still and the
        // controller solves again with the others (saturation in the null space, in the
        // manner of Flacco et al. 2012), so the tasks, avoidance first of all, are kept
        // by the joints that can still move instead of being bent by a clamp.
        let mut out = out;
        if let Some(limits) = &self.position_limits {
            for _ in 0..n {
                // Judge the step the velocity-limit stage will let through, not the raw
                // one: a huge q̇ that is about to be scaled down locks nothing.
                let scale = match &self.velocity_limits {
                    Some(vl) => velocity_scale(qdot, vl),
                    None => 1.0,
                };
                let mut newly = false;
                for (i, (&v, (&q, &(lo, hi)))) in
                    qdot.iter().zip(input.q.iter().zip(limits)).enumerate()
                {
                    let (lo_rate, hi_rate) = limit_rates(q, lo, hi, input.dt);
                    let v = v * scale;
                    if !self.sensed.locked[i] && (v < lo_rate || v > hi_rate) {
                        self.sensed.locked[i] = true;
                        newly = true;
                    }
                }
                if !newly || self.sensed.locked.iter().all(|l| *l) {
                    break;
                }
                let s = &mut self.sensed;
                for (c, _) in s.locked.iter().enumerate().filter(|(_, l)| **l) {
                    s.j1[(0, c)] = 0.0;
                    s.j1[(1, c)] = 0.0;
                }
                s.j1_svd.factor(&s.j1);
                out = self.controller.compute(input, &self.sensed, qdot);
                for (v, _) in qdot
                    .iter_mut()
                    .zip(&self.sensed.locked)
                    .filter(|(_, l)| **l)
                {
                    *v = 0.0;
                }
            }
        }
        report.avoidance_active = out.avoidance_active;
        report.sigma_min = out.sigma_min;
        if out.failed || qdot.iter().any(|v| !v.is_finite()) {
            qdot.iter_mut().for_each(|v| *v = 0.0);
            report.status = StatusCode::SolverFailure;
            return report;
        }
        let mut held = self.sensed.locked.iter().any(|l| *l);
        if let Some(limits) = &self.position_limits {
            // Never let a step carry a joint past its (margin-reduced) limit: a joint
            // already outside may only move back in.
            for ((v, &q), &(lo, hi)) in qdot.iter_mut().zip(input.q).zip(limits) {
                // Both bounds include 0, so the clamp is well defined and a later uniform
                // scaling for the velocity limits keeps it.
                let (lo_rate, hi_rate) = limit_rates(q, lo, hi, input.dt);
                let clamped = v.clamp(lo_rate, hi_rate);
                if clamped != *v {
                    held = true;
                    *v = clamped;
                }
            }
        }
        if let Some(limits) = &self.velocity_limits {
            report.velocity_scale = limit_velocity(qdot, limits);
        }
        let goal_norm = input.goal.norm();
        report.status = if out.clearance_at_risk {
            StatusCode::ClearanceAtRisk
        } else if held {
            StatusCode::JointLimit
        } else if report.sigma_min < self.singular_threshold && !at_goal {
            StatusCode::NearSingularity
        } else if goal_norm > self.reach.1 || goal_norm < self.reach.0 {
            StatusCode::UnreachableGoal
        } else if report.avoidance_active {
            StatusCode::AvoidingObstacle
        } else if report.velocity_scale < 1.0 {
            StatusCode::VelocityLimited
        } else if at_goal {
            StatusCode::GoalReached
        } else {
            StatusCode::Ok
        };
        report
    }

    fn sense(&mut self, input: &ControlInput<'_>) {
        self.sensed
            .update(&self.arm, input.q, input.goal, input.obstacles, self.method);
    }
}

/// Scales `qdot` uniformly so no joint exceeds its limit; returns the factor (≤ 1).
///
/// # Examples
/// ```
/// let mut qdot = [2.0, -0.5];
/// let scale = arm8r::limit_velocity(&mut qdot, &[1.0, 1.0]);
/// assert_eq!(scale, 0.5);
/// assert_eq!(qdot, [1.0, -0.25]);
/// ```
pub fn limit_velocity(qdot: &mut [f64], limits: &[f64]) -> f64 {
    let s = velocity_scale(qdot, limits);
    if s < 1.0 {
        qdot.iter_mut().for_each(|v| *v *= s);
    }
    s
}

/// The factor (≤ 1) that brings every joint of `qdot` within its limit.
fn velocity_scale(qdot: &[f64], limits: &[f64]) -> f64 {
    let worst = qdot
        .iter()
        .zip(limits)
        .map(|(v, l)| v.abs() / l)
        .fold(0.0, f64::max);
    if worst > 1.0 {
        1.0 / worst
    } else {
        1.0
    }
}

/// The joint velocities that keep `q` inside `[lo, hi]` over one step: both bounds include
/// 0, so a joint outside may only move back in.
fn limit_rates(q: f64, lo: f64, hi: f64, dt: f64) -> (f64, f64) {
    (((lo - q) / dt).min(0.0), ((hi - q) / dt).max(0.0))
}

fn input_is_valid(input: &ControlInput<'_>, n: usize) -> bool {
    input.q.len() == n
        && input.q.iter().all(|v| v.is_finite())
        && finite2(&input.goal)
        && input.dt.is_finite()
        && input.dt > 0.0
        && input.obstacles.iter().all(|o| o.is_valid())
}

fn finite2(v: &Vector2<f64>) -> bool {
    v.x.is_finite() && v.y.is_finite()
}
