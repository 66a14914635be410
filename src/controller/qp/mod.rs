//! Reactive quadratic-program controller in the manner of NEO (Haviland & Corke 2021).
//!
//! Decision variables x = [q̇ (N); δ (2)]:
//!
//! ```text
//! minimise   ½·λ_q·q̇ᵀq̇ + ½·w·δᵀδ
//! subject to J1·q̇ + δ = ẋ1*                                  (task, with slack δ)
//!            −n̂ᵀ·J2·q̇ ≤ ξ·(c − d_s) − max(0, v_obsᵀn̂)       (dampers: per obstacle, per link in range)
//!            lo ≤ q̇ ≤ hi                                     (joint position and velocity limits)
//! ```
//!
//! ẋ1* = gain·(goal − tool) capped at `max_speed`; λ_q = 1, w = `slack_weight`; for each
//! link within an obstacle's influence, J2 is the Jacobian of its point closest to the
//! obstacle, n̂ the unit vector from the obstacle to it, c its clearance, ξ the damper gain
//! (at most 1/(2·dt)) and d_s the safety distance. The box keeps q̇ = 0 feasible.
//!
//! Solved by the exact unconstrained optimum where that is feasible, else by the
//! structured dual active-set solver for diagonal Hessians ([`super::diag_qp`], on x =
//! (q̇, δ) as stated, so nothing N×N is formed), with the dense Goldfarb–Idnani solver
//! where that gives no verdict: the same policy as the safety filter's
//! ([`super::qp_solver`]). The dampers are
//! the controller's own formulation of avoidance; that the step they give keeps every link
//! clear over the whole step is the pipeline's shared safety stage's business (the
//! certified swept check, and the safety filter if it is on). A failed solve is zero
//! velocity with `failed: true`, never NaN. Derivations, the measured trade-offs and the
//! costs are in `docs/qp.md`.

use nalgebra::{Matrix2xX, Vector2};

use super::qp_solver::FallbackQp;
use super::{ControlInput, Controller, ControllerReport, Sensed};
use crate::geometry::MAX_OBSTACLES;

mod constraints;
mod solve;
#[cfg(test)]
mod tests;

/// QP gains.
///
/// # Examples
/// ```
/// let c = arm8r::QpConfig { safety_distance: 0.1, ..Default::default() };
/// assert_eq!((c.gain, c.max_speed, c.damper_gain), (1.0, 0.5, 1.0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpConfig {
    /// End-effector velocity per metre of error [1/s].
    pub gain: f64,
    /// Cap of the end-effector speed [m/s].
    pub max_speed: f64,
    /// Cost of task slack relative to joint speed.
    pub slack_weight: f64,
    /// Velocity damper: approach speed per metre of clearance above the safety distance [1/s].
    pub damper_gain: f64,
    /// Clearance the damper keeps [m].
    pub safety_distance: f64,
}

impl Default for QpConfig {
    fn default() -> Self {
        Self {
            gain: 1.0,
            max_speed: 0.5,
            slack_weight: 1000.0,
            damper_gain: 1.0,
            safety_distance: 0.05,
        }
    }
}

/// Weight λ_q of the joint speed in the cost.
const JOINT_WEIGHT: f64 = 1.0;
/// Added to P's diagonal so it stays positive definite whatever the weights.
const REGULARISATION: f64 = 1e-9;

/// The QP controller (`qp`).
///
/// # Examples
/// ```
/// use arm8r::{ArmModel, ClosestPointMethod, ControlInput, Controller, Obstacle, Qp, QpConfig, Sensed};
/// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
/// let q = [0.3, 0.5, -0.4, 0.6, -0.2, 0.7, -0.5, 0.4];
/// let goal = nalgebra::Vector2::new(3.0, 1.0);
/// let obstacles = [Obstacle::point(0.0, 0.2, 0.3)];
/// let mut sensed = Sensed::new(8);
/// sensed.update(&arm, &q, goal, &obstacles, ClosestPointMethod::Exact);
/// let input = ControlInput { q: &q, goal, obstacles: &obstacles, dt: 0.05 };
/// let mut qdot = [0.0; 8];
/// let mut qp = Qp::new(8, QpConfig::default(), Some(vec![1.5; 8]), None);
/// let report = qp.compute(&input, &sensed, &mut qdot);
/// assert!(report.avoidance_active && !report.failed);
/// // Every damper holds: −n̂ᵀJ2·q̇ ≤ right-hand side.
/// for (row, rhs) in qp.dampers() {
///     assert!(row.iter().zip(&qdot).map(|(a, v)| a * v).sum::<f64>() <= rhs + 1e-12);
/// }
/// ```
pub struct Qp {
    /// Gains (public so a caller can retune between steps).
    pub config: QpConfig,
    /// Velocity limit of each joint [rad/s] (∞: none).
    velocity: Vec<f64>,
    /// Margin-reduced position limits, if enforced.
    position: Option<Vec<(f64, f64)>>,
    /// Always call the solver, even when the unconstrained optimum is feasible (tests).
    always_solve: bool,
    j2: Matrix2xX<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// Damper rows (−n̂ᵀJ2, 0, 0): N + 2 entries each (zero in the slack's columns), one
    /// per link in range of an obstacle.
    damper_a: Vec<f64>,
    damper_b: Vec<f64>,
    /// The solver (the shared policy) and its problem in x = (q̇, δ): D's diagonal, g = 0,
    /// the task rows [J1 I] and ẋ1*, the box (δ free) and the answer.
    solver: FallbackQp,
    d: Vec<f64>,
    g: Vec<f64>,
    eq: Vec<f64>,
    eq_rhs: [f64; 2],
    x_lo: Vec<f64>,
    x_hi: Vec<f64>,
    x: Vec<f64>,
    solver_calls: u64,
}

impl std::fmt::Debug for Qp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Qp")
            .field("config", &self.config)
            .field("velocity", &self.velocity)
            .field("position", &self.position)
            .finish_non_exhaustive()
    }
}

impl Qp {
    /// A QP controller for `dof` joints. `velocity` holds each joint's velocity limit
    /// (None: unbounded), `position` each joint's position limits already reduced by the
    /// margin to keep (None: not enforced).
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ArmModel, Qp, QpConfig};
    /// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    /// let vel: Vec<f64> = arm.velocity_limits().collect();
    /// let pos = arm.limits.iter().map(|l| (l.lower + 0.05, l.upper - 0.05)).collect();
    /// let qp = Qp::new(8, QpConfig::default(), Some(vel), Some(pos));
    /// assert_eq!(qp.solver_calls(), 0);
    /// ```
    pub fn new(
        dof: usize,
        config: QpConfig,
        velocity: Option<Vec<f64>>,
        position: Option<Vec<(f64, f64)>>,
    ) -> Self {
        let n = dof;
        let velocity = velocity.unwrap_or_else(|| vec![f64::INFINITY; n]);
        assert_eq!(velocity.len(), n, "one velocity limit per joint");
        if let Some(p) = &position {
            assert_eq!(p.len(), n, "one position limit pair per joint");
        }
        // At most one damper per obstacle and link.
        let rows = MAX_OBSTACLES * n;
        let mut qp = Self {
            config,
            velocity,
            position,
            always_solve: false,
            j2: Matrix2xX::zeros(n),
            lo: vec![0.0; n],
            hi: vec![0.0; n],
            damper_a: Vec::with_capacity(rows * (n + 2)),
            damper_b: Vec::with_capacity(rows),
            solver: FallbackQp::new(n + 2, rows + 2),
            d: vec![0.0; n + 2],
            g: vec![0.0; n + 2],
            eq: vec![0.0; 2 * (n + 2)],
            eq_rhs: [0.0; 2],
            x_lo: vec![f64::NEG_INFINITY; n + 2],
            x_hi: vec![f64::INFINITY; n + 2],
            x: vec![0.0; n + 2],
            solver_calls: 0,
        };
        qp.set_weights();
        qp
    }

    /// Re-derives the cost matrix from the gains (call after changing `slack_weight`).
    ///
    /// # Examples
    /// ```
    /// use arm8r::{Qp, QpConfig};
    /// let mut qp = Qp::new(8, QpConfig::default(), None, None);
    /// qp.config.slack_weight = 10.0; // let the task slip more before a joint moves faster
    /// qp.set_weights();
    /// ```
    pub fn set_weights(&mut self) {
        let n = self.d.len() - 2;
        for (i, v) in self.d.iter_mut().enumerate() {
            *v = REGULARISATION
                + if i < n {
                    JOINT_WEIGHT
                } else {
                    self.config.slack_weight
                };
        }
    }

    /// Call the solver on every step, even where the unconstrained optimum is feasible.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ArmModel, ClosestPointMethod, ControlInput, Controller, Obstacle, Qp, QpConfig, Sensed};
    /// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    /// let q = [0.3, 0.5, -0.4, 0.6, -0.2, 0.7, -0.5, 0.4];
    /// let goal = nalgebra::Vector2::new(3.0, 1.0);
    /// let obstacles = [Obstacle::point(0.0, 0.2, 0.3)];
    /// let mut sensed = Sensed::new(8);
    /// sensed.update(&arm, &q, goal, &obstacles, ClosestPointMethod::Exact);
    /// let input = ControlInput { q: &q, goal, obstacles: &obstacles, dt: 0.05 };
    /// let mut qdot = [0.0; 8];
    /// let mut qp = Qp::new(8, QpConfig::default(), Some(vec![1.5; 8]), None);
    /// qp.set_always_solve(true);
    /// qp.compute(&input, &sensed, &mut qdot);
    /// assert_eq!(qp.solver_calls(), 1);
    /// ```
    pub fn set_always_solve(&mut self, on: bool) {
        self.always_solve = on;
    }

    /// Solve every constrained step with the dense solver (the fallback) instead of the
    /// structured one: to compare or time the two.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ArmModel, ClosestPointMethod, ControlInput, Controller, Obstacle, Qp, QpConfig, Sensed};
    /// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    /// let q = [0.3, 0.5, -0.4, 0.6, -0.2, 0.7, -0.5, 0.4];
    /// let goal = nalgebra::Vector2::new(3.0, 1.0);
    /// let obstacles = [Obstacle::point(0.0, 0.2, 0.3)];
    /// let mut sensed = Sensed::new(8);
    /// sensed.update(&arm, &q, goal, &obstacles, ClosestPointMethod::Exact);
    /// let input = ControlInput { q: &q, goal, obstacles: &obstacles, dt: 0.05 };
    /// let mut qdot = [0.0; 8];
    /// let mut qp = Qp::new(8, QpConfig::default(), Some(vec![1.5; 8]), None);
    /// qp.set_always_solve(true);
    /// qp.set_dense_only(true);
    /// qp.compute(&input, &sensed, &mut qdot);
    /// assert!(qp.dense_calls() >= 1);
    /// ```
    pub fn set_dense_only(&mut self, on: bool) {
        self.solver.set_dense_only(on);
    }

    /// How many steps needed a QP solver (either of the policy's) so far.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ArmModel, ClosestPointMethod, ControlInput, Controller, Obstacle, Qp, QpConfig, Sensed};
    /// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    /// let q = [0.3, 0.5, -0.4, 0.6, -0.2, 0.7, -0.5, 0.4];
    /// let goal = nalgebra::Vector2::new(3.0, 1.0);
    /// let obstacles = [Obstacle::point(0.0, 0.2, 0.3)];
    /// let mut sensed = Sensed::new(8);
    /// sensed.update(&arm, &q, goal, &obstacles, ClosestPointMethod::Exact);
    /// let input = ControlInput { q: &q, goal, obstacles: &obstacles, dt: 0.05 };
    /// let mut qdot = [0.0; 8];
    /// let mut qp = Qp::new(8, QpConfig::default(), Some(vec![1.5; 8]), None);
    /// // Far from every limit and damper, the unconstrained optimum needs no solver.
    /// let free = ControlInput { obstacles: &[], ..input };
    /// sensed.update(&arm, &q, goal, &[], ClosestPointMethod::Exact);
    /// qp.compute(&free, &sensed, &mut qdot);
    /// assert_eq!(qp.solver_calls(), 0);
    /// ```
    pub fn solver_calls(&self) -> u64 {
        self.solver_calls
    }

    /// How many solves the dense solver answered (the structured one gave no verdict, or
    /// dense only).
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ArmModel, ClosestPointMethod, ControlInput, Controller, Obstacle, Qp, QpConfig, Sensed};
    /// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    /// let q = [0.3, 0.5, -0.4, 0.6, -0.2, 0.7, -0.5, 0.4];
    /// let goal = nalgebra::Vector2::new(3.0, 1.0);
    /// let obstacles = [Obstacle::point(0.0, 0.2, 0.3)];
    /// let mut sensed = Sensed::new(8);
    /// sensed.update(&arm, &q, goal, &obstacles, ClosestPointMethod::Exact);
    /// let input = ControlInput { q: &q, goal, obstacles: &obstacles, dt: 0.05 };
    /// let mut qdot = [0.0; 8];
    /// let mut qp = Qp::new(8, QpConfig::default(), Some(vec![1.5; 8]), None);
    /// qp.set_always_solve(true);
    /// qp.compute(&input, &sensed, &mut qdot);
    /// assert_eq!(qp.dense_calls(), 0); // the structured solver sufficed
    /// ```
    pub fn dense_calls(&self) -> u64 {
        self.solver.dense_calls()
    }

    /// The bounds of q̇ used at the last step.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ArmModel, ClosestPointMethod, ControlInput, Controller, Obstacle, Qp, QpConfig, Sensed};
    /// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    /// let q = [0.3, 0.5, -0.4, 0.6, -0.2, 0.7, -0.5, 0.4];
    /// let goal = nalgebra::Vector2::new(3.0, 1.0);
    /// let obstacles = [Obstacle::point(0.0, 0.2, 0.3)];
    /// let mut sensed = Sensed::new(8);
    /// sensed.update(&arm, &q, goal, &obstacles, ClosestPointMethod::Exact);
    /// let input = ControlInput { q: &q, goal, obstacles: &obstacles, dt: 0.05 };
    /// let mut qdot = [0.0; 8];
    /// let mut qp = Qp::new(8, QpConfig::default(), Some(vec![1.5; 8]), None);
    /// qp.compute(&input, &sensed, &mut qdot);
    /// let (lo, hi) = qp.bounds();
    /// assert!(lo.iter().zip(hi).all(|(l, h)| *l == -1.5 && *h == 1.5));
    /// ```
    pub fn bounds(&self) -> (&[f64], &[f64]) {
        (&self.lo, &self.hi)
    }

    /// The damper constraints of the last step, as (row −n̂ᵀJ2, right-hand side).
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ArmModel, ClosestPointMethod, ControlInput, Controller, Obstacle, Qp, QpConfig, Sensed};
    /// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    /// let q = [0.3, 0.5, -0.4, 0.6, -0.2, 0.7, -0.5, 0.4];
    /// let goal = nalgebra::Vector2::new(3.0, 1.0);
    /// let obstacles = [Obstacle::point(0.0, 0.2, 0.3)];
    /// let mut sensed = Sensed::new(8);
    /// sensed.update(&arm, &q, goal, &obstacles, ClosestPointMethod::Exact);
    /// let input = ControlInput { q: &q, goal, obstacles: &obstacles, dt: 0.05 };
    /// let mut qdot = [0.0; 8];
    /// let mut qp = Qp::new(8, QpConfig::default(), Some(vec![1.5; 8]), None);
    /// qp.compute(&input, &sensed, &mut qdot);
    /// // One damper per link within the obstacle's influence.
    /// assert!(qp.dampers().count() >= 1);
    /// ```
    pub fn dampers(&self) -> impl Iterator<Item = (&[f64], f64)> {
        let n = self.lo.len();
        self.damper_a
            .chunks(n + 2)
            .map(move |row| &row[..n])
            .zip(self.damper_b.iter().copied())
    }

    /// The end-effector velocity the task asks for.
    fn task_velocity(&self, sensed: &Sensed) -> Vector2<f64> {
        let e = sensed.goal_offset;
        let v = e * self.config.gain;
        let norm = v.norm();
        if norm > self.config.max_speed && norm > 0.0 {
            v * (self.config.max_speed / norm)
        } else {
            v
        }
    }
}

impl Controller for Qp {
    fn name(&self) -> &'static str {
        "qp"
    }

    fn compute(
        &mut self,
        input: &ControlInput<'_>,
        sensed: &Sensed,
        qdot: &mut [f64],
    ) -> ControllerReport {
        let sigma_min = sensed.j1_svd.sigma_min();
        let xdot = self.task_velocity(sensed);
        let step = sensed.bounds();
        let narrowed = self.build_bounds(input.q, input.dt, step);
        self.build_dampers(input, sensed);
        let avoidance_active = !self.damper_b.is_empty();
        let mut ok =
            !self.always_solve && self.unconstrained(&sensed.j1, xdot, qdot) && self.feasible(qdot);
        if !ok {
            self.solver_calls += 1;
            ok = self.solve_constrained(&sensed.j1, xdot, qdot);
        }
        if !ok && narrowed {
            // The window around the last command leaves 0 out, so the dampers may leave
            // nothing in it: solve in the joint limits alone; the pipeline's acceleration
            // stage then moves toward that answer as fast as it may.
            self.build_bounds(input.q, input.dt, None);
            self.solver_calls += 1;
            ok = self.solve_constrained(&sensed.j1, xdot, qdot);
        }
        if !ok {
            qdot.iter_mut().for_each(|v| *v = 0.0);
        }
        let (saturated, task_scale) = if ok {
            self.saturation(&sensed.j1, xdot, qdot)
        } else {
            (0, 1.0)
        };
        ControllerReport {
            avoidance_active,
            sigma_min,
            failed: !ok,
            saturated,
            task_scale,
            goal_yielded: false,
        }
    }
    // Not `keeps_ground`: the qp already solves inside the step's bounds with the goal as
    // its objective, and the goal-progress stage after it was measured to cost it (10,000
    // static scenes of seed 1 from the joint limits: runs that lost ground 0 → 13,
    // success 87.0 → 86.7 %), where it helps tprr (docs/controllers.md).
    // Its second-order drift (a step tangent to the error's level set curves off it) is
    // the solve's too: the exact half of the stage takes it out.
    fn keeps_exact_ground(&self) -> bool {
        true
    }
}
