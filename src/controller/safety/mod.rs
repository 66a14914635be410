//! The safety stage under every controller: the certified swept clearance of every
//! commanded step, and the safety filter.
//!
//! The controller's q̇ (after the limit stages) is the nominal command. The filter returns
//! the closest q̇ that keeps every link's clearance above the safety distance d_s, a
//! control-barrier-function QP:
//!
//! ```text
//! minimise   ½‖q̇ − q̇_nom‖²
//! subject to ḣ_kl(q̇) ≥ −γ'·h_kl − max(0, n̂_klᵀv_k)   for every (obstacle k, link l)
//!            lo ≤ q̇ ≤ hi                             (velocity limits, position limits over dt)
//! ```
//!
//! with h = clearance − d_s (to the link's surface), ḣ = n̂ᵀJ_p·q̇ the rate at which the
//! link's closest point p moves away along n̂ (from the obstacle to p), v_k the obstacle's
//! velocity (its approach fed forward, a retreat not counted on) and γ' = min(γ, κ/dt), so
//! that one step closes at most the fraction κ of h. Only rows that bind matter: the
//! nominal is checked against every pair's barrier in O(1) each (prefix sums of q̇), and a
//! pair becomes a row of the QP only when the current answer violates it; the answer that
//! violates none is the QP's optimum over all of them.
//!
//! A barrier row is a linearisation, so the answer is then certified: the swept clearance
//! of the whole step ([`crate::SweptClearance`], a lower bound that is never optimistic)
//! must keep every pair at or above min(d_s, clearance now) − 0.1 mm. A pair that falls
//! short has its row tightened by the shortfall and the QP is solved again; if that does
//! not certify a step, the step is shortened by halves. If the rows and bounds leave no
//! q̇ at all (an obstacle approaching faster than the arm can retreat), the least violating
//! q̇ is sought instead (one slack on every row, weighted far above the deviation). A step
//! nothing certifies is replaced by standing still if that is certified ("halted: no safe
//! motion"), else the best step found is sent ("clearance at risk").
//!
//! Off or on, the certified swept clearance of the commanded step is reported, and a step
//! that may touch is "in collision". Derivation, the status rule and costs:
//! `docs/safety-filter.md`.

mod backup;
mod barrier;
mod certify;
mod planner;
#[cfg(test)]
mod tests;

use nalgebra::Vector2;

use super::stages::{Action, Limits};
use super::ControlInput;
use crate::arm::ArmModel;
use crate::controller::qp_solver::{FallbackQp, QpSolver};
use crate::geometry::{Obstacle, MAX_OBSTACLES};
use crate::kinematics::ArmPose;
use crate::swept::{Contact, SweptClearance, SweptOptions, SweptReport};
use backup::{Gate, Gatekeeper, Prediction};

pub use planner::{plan_motion, Forecast, PlanLimits, PlannedMotion, Rest, PLAN_STREAM};

/// The safety filter's gains.
///
/// # Examples
/// ```
/// let c = arm8r::SafetyConfig::default();
/// assert_eq!((c.safety_distance, c.gain, c.step_fraction), (0.05, 1.0, 0.5));
/// assert_eq!(c.horizon, 0.0); // the predictive gatekeeper is off unless asked for
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyConfig {
    /// Clearance every link keeps from every obstacle [m].
    pub safety_distance: f64,
    /// Barrier gain γ [1/s]: a link may approach an obstacle at γ·(clearance − d_s).
    pub gain: f64,
    /// κ in (0, 1]: γ·dt is capped at it, so one step closes at most this share of the
    /// clearance above d_s.
    pub step_fraction: f64,
    /// The predictive gatekeeper's longest backup [s]; 0 turns the gatekeeper off (see
    /// `backup/` and docs/safety-filter.md).
    pub horizon: f64,
    /// Growth of every predicted obstacle's radius with the time ahead and with the age of
    /// its estimate [m/s].
    pub prediction_growth: f64,
    /// Added to every predicted radius for the difference between the commanded motion
    /// and the arm's (external mode) [m].
    pub tracking_margin: f64,
    /// Where the gatekeeper's short list of retreats has no certified backup, it plans one
    /// with the search at most once per this interval [s] (the search allocates); 0: never.
    pub plan_interval: f64,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        Self {
            safety_distance: 0.05,
            gain: 1.0,
            step_fraction: 0.5,
            horizon: 0.0,
            prediction_growth: 0.0,
            tracking_margin: 0.0,
            plan_interval: 1.0,
        }
    }
}

/// How far the certified swept bound may lie below the true minimum, and how far below
/// the clearance it keeps a certified pair may come within the step [m].
pub(super) const TOLERANCE: f64 = 1e-4;
/// How far below the clearance it keeps a certified pair may end the step [m]: rounding
/// only, so a pair inside the safety distance cannot creep closer step after step.
pub(super) const END_TOLERANCE: f64 = 1e-9;
/// Rows the buffers hold before they grow: every link against 8 obstacles at 8 joints.
const ROW_RESERVE: usize = 8 * MAX_OBSTACLES;
/// Weight of the one slack of the least-violating fallback, against the deviation's 1.
const SLACK_WEIGHT: f64 = 1e6;
/// A command this close to the nominal (relative to 1 + ‖q̇_nom‖) counts as unchanged.
const UNCHANGED: f64 = 1e-12;

/// The report of a step the swept check refused: nothing is known, so a touch is not
/// excluded.
const UNCHECKED: SweptReport = SweptReport {
    lower: f64::NEG_INFINITY,
    sampled: f64::NAN,
    worst: None,
    contact: Contact::Grazing,
    converged: false,
    samples: 0,
};

/// The report of a step with no obstacle at all: the swept check's of no pairs.
const NOTHING_NEAR: SweptReport = SweptReport::empty();

/// The safety stage's effect on one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Outcome {
    pub action: Action,
    /// Certified lower bound of the commanded step's clearance [m].
    pub lower: f64,
    /// Whether the commanded step may touch.
    pub contact: Contact,
    /// ‖q̇ − q̇_nom‖ [rad/s].
    pub correction: f64,
}

impl Outcome {
    fn passed(report: &SweptReport) -> Self {
        Self {
            action: Action::Passed,
            lower: report.lower,
            contact: report.contact,
            correction: 0.0,
        }
    }
}

/// One (obstacle, link) pair at the start of the step.
#[derive(Debug, Clone, Copy)]
struct Pair {
    link: usize,
    /// The link's point closest to the obstacle's centre.
    point: Vector2<f64>,
    /// Unit vector from the centre to it: moving the point along it increases clearance.
    normal: Vector2<f64>,
    /// The barrier row's right-hand side: −n̂ᵀJ_p·q̇ ≤ rhs [m/s].
    rhs: f64,
    /// The clearance the step must keep: min(safety distance, clearance now) [m].
    keep: f64,
    /// The least swept clearance the step may have (keep − [`TOLERANCE`]) [m].
    floor: f64,
    /// How far the last candidate fell short of keeping it (≤ 0: it kept it) [m].
    short: f64,
    /// Its row in the QP, if it is one.
    row: Option<usize>,
}

/// The best uncertified candidate so far.
#[derive(Debug, Clone, Copy)]
struct Best {
    /// The smallest margin over the pairs (−shortfall).
    margin: f64,
    report: SweptReport,
}

/// The stage: buffers for an arm of fixed size, the filter's gains if it is on.
pub(super) struct SafetyStage {
    n: usize,
    config: Option<SafetyConfig>,
    swept: SweptClearance,
    /// The controller's command.
    nominal: Vec<f64>,
    /// The QP's variables (q̇, slack).
    x: Vec<f64>,
    /// A candidate step, and the best uncertified one.
    candidate: Vec<f64>,
    best_step: Vec<f64>,
    best: Option<Best>,
    /// Whether an uncertified candidate may become the best one.
    keep_best: bool,
    d: Vec<f64>,
    g: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    pairs: Vec<Pair>,
    /// Joint positions at the sensed pose.
    joints: Vec<Vector2<f64>>,
    /// The pose at the end of a candidate step.
    end: ArmPose,
    rows: Vec<f64>,
    rhs: Vec<f64>,
    /// Prefix sums over the joints of q̇_j and q̇_j·p_j (the row values in O(1)).
    prefix_w: Vec<f64>,
    prefix_p: Vec<Vector2<f64>>,
    solver: Box<dyn QpSolver>,
    /// A solve of this step succeeded: the next may start from its multipliers.
    solved_once: bool,
    /// The predictive gatekeeper, if on.
    gate: Option<Gatekeeper>,
}

impl std::fmt::Debug for SafetyStage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SafetyStage")
            .field("config", &self.config)
            .finish_non_exhaustive()
    }
}

impl SafetyStage {
    /// For an arm of `n` joints; `config` turns the filter on.
    pub fn new(n: usize, config: Option<SafetyConfig>) -> Self {
        let m = n + 1;
        let (pairs, rows) = if config.is_some() {
            (MAX_OBSTACLES * n, ROW_RESERVE)
        } else {
            (0, 0)
        };
        // The solver takes a row for every pair the node can have; the row buffers grow
        // past ROW_RESERVE rows only with that many barriers binding at once.
        let mut d = vec![1.0; m];
        d[n] = SLACK_WEIGHT;
        Self {
            n,
            config,
            swept: SweptClearance::with_obstacles(n, MAX_OBSTACLES),
            nominal: vec![0.0; n],
            x: vec![0.0; m],
            candidate: vec![0.0; n],
            best_step: vec![0.0; n],
            best: None,
            keep_best: true,
            d,
            g: vec![0.0; m],
            lo: vec![0.0; m],
            hi: vec![0.0; m],
            pairs: Vec::with_capacity(pairs),
            joints: vec![Vector2::zeros(); n],
            end: ArmPose::new(n),
            rows: Vec::with_capacity(rows * m),
            rhs: Vec::with_capacity(rows),
            prefix_w: vec![0.0; n],
            prefix_p: vec![Vector2::zeros(); n],
            solver: Box::new(FallbackQp::new(m, pairs.max(1))),
            solved_once: false,
            gate: None,
        }
    }

    /// The same stage with the predictive gatekeeper of its config, if its horizon is > 0.
    pub fn with_prediction(mut self, arm: &ArmModel) -> Self {
        self.gate = self.config.filter(|c| c.horizon > 0.0).map(|c| {
            let prediction = Prediction {
                horizon: c.horizon,
                growth: c.prediction_growth,
                margin: c.tracking_margin,
                plan_interval: c.plan_interval,
            };
            Gatekeeper::new(arm, prediction, MAX_OBSTACLES)
        });
        self
    }

    /// Forgets the committed backup (after a halt for bad input).
    pub fn reset_prediction(&mut self) {
        if let Some(g) = &mut self.gate {
            g.reset();
        }
    }

    /// Sets the age of the obstacle estimates the next steps predict from [s].
    pub fn set_obstacle_age(&mut self, age: f64) {
        if let Some(g) = &mut self.gate {
            g.age = if age.is_finite() { age.max(0.0) } else { 0.0 };
        }
    }

    /// Whether the gatekeeper holds a certified backup.
    pub fn backup_certified(&self) -> bool {
        self.gate.as_ref().is_some_and(|g| g.committed())
    }

    /// The predictive gatekeeper on the stage's answer `qdot` (see `backup/`): kept if a
    /// certified backup follows it, else replaced by the committed backup's next step.
    /// `prev` is the last command; `outcome` is what [`run`](Self::run) returned.
    #[allow(clippy::too_many_arguments)]
    pub fn predict(
        &mut self,
        arm: &ArmModel,
        input: &ControlInput<'_>,
        limits: &Limits,
        step: Option<(&[f64], &[f64])>,
        prev: &[f64],
        qdot: &mut [f64],
        outcome: Outcome,
    ) -> Outcome {
        let n = self.n;
        let Some(gate) = self.gate.as_mut() else {
            return outcome;
        };
        if input.obstacles.is_empty() {
            gate.reset();
            return outcome;
        }
        let bounds = match step {
            Some(b) => b,
            None => (&self.lo[..n], &self.hi[..n]),
        };
        let decision = gate.gate(
            arm,
            input.q,
            prev,
            input.obstacles,
            limits,
            bounds,
            input.dt,
            qdot,
        );
        let action = match decision {
            Gate::Accepted => return outcome,
            Gate::Backup => Action::Backup,
            Gate::Unprotected => Action::Unprotected,
        };
        let opts = swept_options(input.obstacles, self.config);
        let report = self.check(arm, input, qdot, &opts);
        let correction = qdot
            .iter()
            .zip(&self.nominal)
            .map(|(v, w)| (v - w) * (v - w))
            .sum::<f64>()
            .sqrt();
        Outcome {
            action,
            lower: report.lower,
            contact: report.contact,
            correction,
        }
    }

    /// The same stage with another QP solver (the tests compare solvers through it).
    #[cfg(test)]
    fn with_solver(mut self, solver: Box<dyn QpSolver>) -> Self {
        self.solver = solver;
        self
    }

    /// The swept check of `qdot` (or the filter, if on), which may change `qdot`. The
    /// obstacles of `input` are already grown by the link radius.
    pub fn run(
        &mut self,
        arm: &ArmModel,
        pose: &ArmPose,
        input: &ControlInput<'_>,
        limits: &Limits,
        step: Option<(&[f64], &[f64])>,
        qdot: &mut [f64],
    ) -> Outcome {
        // Every check of this step starts at the sensed pose.
        self.swept.seed_start(arm, input.q, pose);
        if input.obstacles.is_empty() {
            if self.config.is_none() {
                return Outcome::passed(&NOTHING_NEAR);
            }
            // Nothing to keep clear of: the bounds are all the filter keeps.
            self.nominal.copy_from_slice(qdot);
            self.bounds(input, limits, step);
            for (i, v) in self.candidate.iter_mut().enumerate() {
                *v = self.nominal[i].clamp(self.lo[i], self.hi[i]);
            }
            return self.accept(&self.candidate, &NOTHING_NEAR, qdot);
        }
        let opts = swept_options(input.obstacles, self.config);
        match self.config {
            None => {
                let report = self.check(arm, input, qdot, &opts);
                Outcome::passed(&report)
            }
            Some(config) => self.filter(config, arm, pose, input, limits, step, qdot, &opts),
        }
    }

    /// The swept clearance of the step `qdot`; a check that cannot run (it validates what
    /// the pipeline already checked) cannot exclude a touch.
    fn check(
        &mut self,
        arm: &ArmModel,
        input: &ControlInput<'_>,
        qdot: &[f64],
        opts: &SweptOptions,
    ) -> SweptReport {
        self.swept
            .check(arm, input.q, qdot, input.dt, input.obstacles, opts)
            .unwrap_or(UNCHECKED)
    }

    /// The bounds of q̇ for this step: the pipeline's step bounds if the acceleration
    /// stage is on (velocity limits, braking position rates and the window around the
    /// last command), else the velocity limits and the position limits over dt (both
    /// contain 0); the slack fixed at 0.
    fn bounds(
        &mut self,
        input: &ControlInput<'_>,
        limits: &Limits,
        step: Option<(&[f64], &[f64])>,
    ) {
        let n = self.n;
        if let Some((lo, hi)) = step {
            self.lo[..n].copy_from_slice(lo);
            self.hi[..n].copy_from_slice(hi);
        }
        for i in (0..n).filter(|_| step.is_none()) {
            (self.lo[i], self.hi[i]) = limits.velocity_and_braking(i, input.q[i], input.dt);
        }
        self.lo[n] = 0.0;
        self.hi[n] = 0.0;
    }

    /// The filter: the barrier QP, certified by the swept check (see the module docs).
    #[allow(clippy::too_many_arguments)]
    fn filter(
        &mut self,
        config: SafetyConfig,
        arm: &ArmModel,
        pose: &ArmPose,
        input: &ControlInput<'_>,
        limits: &Limits,
        step: Option<(&[f64], &[f64])>,
        qdot: &mut [f64],
        opts: &SweptOptions,
    ) -> Outcome {
        let n = self.n;
        self.nominal.copy_from_slice(qdot);
        self.bounds(input, limits, step);
        self.sense_pairs(pose, input, config, limits);
        self.best = None;
        for i in 0..n {
            self.g[i] = -self.nominal[i];
            self.x[i] = self.nominal[i].clamp(self.lo[i], self.hi[i]);
        }
        self.x[n] = 0.0;
        let mut soft = false;
        let mut solved = self.project(false, false);
        if !solved {
            soft = true;
            solved = self.project(true, true);
        }
        if solved {
            if let Some(outcome) = self.refine(arm, pose, input, opts, soft, qdot) {
                return outcome;
            }
        }
        self.fall_back(arm, pose, input, opts, qdot)
    }

    /// Commands `step`, certified with `report`.
    fn accept(&self, step: &[f64], report: &SweptReport, qdot: &mut [f64]) -> Outcome {
        qdot.copy_from_slice(step);
        let (mut diff2, mut nom2, mut dot) = (0.0, 0.0, 0.0);
        for (v, w) in qdot.iter().zip(&self.nominal) {
            diff2 += (v - w) * (v - w);
            nom2 += w * w;
            dot += v * w;
        }
        let correction = diff2.sqrt();
        let action = if correction <= UNCHANGED * (1.0 + nom2.sqrt()) {
            Action::Passed
        } else {
            // Kept along the nominal's direction: q̇·q̇_nom/‖q̇_nom‖² (a nominal at rest
            // that the filter moves out of the way keeps all of nothing: not a cut).
            Action::Modified {
                cut: nom2 > 0.0 && dot < 0.5 * nom2,
            }
        };
        Outcome {
            action,
            lower: report.lower,
            contact: report.contact,
            correction,
        }
    }
}

/// The swept check's options: the obstacles are grown by the link radius already, so the
/// links are segments; refined to [`TOLERANCE`] within the largest influence distance (and
/// the safety distance) of any obstacle.
fn swept_options(obstacles: &[Obstacle], config: Option<SafetyConfig>) -> SweptOptions {
    let influence = obstacles.iter().map(|o| o.influence).fold(0.0, f64::max);
    let ds = config.map_or(0.0, |c| c.safety_distance);
    SweptOptions {
        link_radius: 0.0,
        tolerance: TOLERANCE,
        cutoff: influence.max(ds),
        ..SweptOptions::default()
    }
}
