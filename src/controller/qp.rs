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
//! ẋ1* = gain·(goal − tool), its norm capped at `max_speed`; λ_q = 1, w = `slack_weight`.
//! For every obstacle and every link whose clearance to it is within the obstacle's
//! influence (the arm's closest point is always one of them), J2 is the Jacobian of the
//! link's point closest to the obstacle,
//! n̂ is the unit vector from the obstacle to that point, c its clearance, ξ the
//! damper gain and d_s the safety distance: the closest point may approach at a speed
//! proportional to the clearance left above d_s, less the speed at which the obstacle
//! itself approaches. The bounds are lo = max(−v, min(0, (lower − q)/dt)),
//! hi = min(v, max(0, (upper − q)/dt)) with the margin-reduced position limits, so a joint
//! never steps past its limit, one already outside may only move back in, and q̇ = 0 is
//! always inside the box. With static obstacles at clearance ≥ d_s, q̇ = 0 is therefore
//! feasible and the QP always has a solution.
//!
//! Discrete time: a damper with ξ·dt ≥ 1 would let one step close the whole distance to
//! d_s (and overshoot through the linearisation error), so the gain used is
//! min(ξ, 1/(2·dt)): one step closes at most half of what is left.
//!
//! When the QP's unconstrained optimum — the damped least-squares step
//! q̇ = J1ᵀ(J1J1ᵀ + λ_q/w·I)⁻¹ẋ1* — already satisfies every inequality, it is the QP's
//! optimum (the problem is convex) and costs a 2×2 solve. Otherwise δ = ẋ1* − J1q̇ is
//! eliminated, leaving min ½q̇ᵀ(λ_q·I + w·J1ᵀJ1)q̇ − w·ẋ1*ᵀJ1q̇ over the box and the dampers,
//! which a dense Goldfarb–Idnani dual active-set solver ([`super::dense_qp`]) solves exactly
//! in a few active-set changes (about 1 µs for 8 joints). Only when it runs out of its
//! iteration budget or meets a degenerate or non-finite step is clarabel (interior point;
//! ZeroCone for the task equality, NonnegativeCone for every inequality) asked instead;
//! an infeasibility found by the dense solver is final. Every buffer of the dense path is
//! allocated in [`Qp::new`]; clarabel allocates its workspace on every call it is given.
//!
//! One step, exactly: the dampers are a linearisation, and over a period of 0.05 s at
//! 1.5 rad/s per joint the second-order motion of a link (and a link out of range, which has
//! no damper) can carry it well past what the damper allows. After solving, every link's
//! clearance after the step is therefore predicted exactly (forward kinematics of
//! q + q̇·dt, each obstacle moved by its velocity) and compared with what one damper step
//! allows, d_s + (1 − ξ·dt)·(c − d_s) (c capped at the influence distance for links out of
//! range). A link falling short has its damper tightened by the shortfall (plus 10 %) —
//! one is added for a link out of range — and the QP is solved again, up to 3 rounds; if
//! that does not do it, the step is halved (up to 8 times) while every damper's right-hand
//! side is ≥ 0, so scaling keeps the dampers. A step whose every obstacle is farther than
//! any point can move skips the check. With static obstacles and a start at clearance ≥ d_s
//! the arm then never comes closer than d_s (compare: 0 collisions at dt = 0.05 and 0.01).
//!
//! A solver failure or a non-finite result returns zero velocity with `failed: true` (the
//! pipeline turns it into a safe stop, status SolverFailure) — never NaN.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus,
    SupportedConeT::{NonnegativeConeT, ZeroConeT},
};
use nalgebra::{Matrix2xX, Vector2};

use super::dense_qp::{DenseQp, DenseQpError};
use super::{ControlInput, Controller, ControllerReport, Sensed};
use crate::kinematics::{point_jacobian, ArmPose};

/// QP gains.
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
/// A predicted clearance this far below the damper's allowance counts as short [m].
const SHORTFALL_TOL: f64 = 1e-9;
/// Re-solves with tightened dampers per step, at most.
const REFINE_ROUNDS: usize = 3;
/// Tighten by this fraction more than the shortfall (the shortfall shrinks with the step).
const REFINE_MARGIN: f64 = 0.1;
/// Halvings of the step, at most, when re-solving did not make it safe.
const BACKTRACK_HALVINGS: usize = 8;

/// The QP controller (`qp`).
pub struct Qp {
    /// Gains (public so a caller can retune between steps).
    pub config: QpConfig,
    /// Velocity limit of each joint [rad/s] (∞: none).
    velocity: Vec<f64>,
    /// Margin-reduced position limits, if enforced.
    position: Option<Vec<(f64, f64)>>,
    /// Always call the solver, even when the unconstrained optimum is feasible (tests).
    always_solve: bool,
    settings: DefaultSettings<f64>,
    j2: Matrix2xX<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// Damper rows −n̂ᵀJ2, N per active obstacle.
    damper_a: Vec<f64>,
    damper_b: Vec<f64>,
    /// (obstacle, link) of each damper row.
    damper_of: Vec<(usize, usize)>,
    /// The pose after the step, the per (obstacle, link) shortfall, the step before a change.
    next: ArmPose,
    shortfall: Vec<f64>,
    saved: Vec<f64>,
    refinements: u64,
    // Problem data, reused between steps.
    p: CscMatrix<f64>,
    q: Vec<f64>,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    nzval: Vec<f64>,
    b: Vec<f64>,
    /// The dense solver and its problem: H = λ_q·I + w·J1ᵀJ1 (row-major), g = −w·J1ᵀẋ1*.
    dense: DenseQp,
    h: Vec<f64>,
    g: Vec<f64>,
    /// Use clarabel only (no dense solver; tests and benches).
    clarabel_only: bool,
    solver_calls: u64,
    clarabel_calls: u64,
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
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(100)
            .presolve_enable(false)
            .build()
            .expect("valid clarabel settings");
        let mut qp = Self {
            config,
            velocity,
            position,
            always_solve: false,
            settings,
            j2: Matrix2xX::zeros(n),
            lo: vec![0.0; n],
            hi: vec![0.0; n],
            damper_a: Vec::with_capacity(16 * n),
            damper_b: Vec::with_capacity(16),
            damper_of: Vec::with_capacity(16),
            next: ArmPose::new(n),
            shortfall: Vec::with_capacity(16 * n),
            saved: vec![0.0; n],
            refinements: 0,
            p: CscMatrix::identity(n + 2),
            q: vec![0.0; n + 2],
            colptr: Vec::with_capacity(n + 3),
            rowval: Vec::with_capacity((n + 2) * 24),
            nzval: Vec::with_capacity((n + 2) * 24),
            b: Vec::with_capacity(2 + 16 + 2 * n),
            dense: DenseQp::new(n, 16),
            h: vec![0.0; n * n],
            g: vec![0.0; n],
            clarabel_only: false,
            solver_calls: 0,
            clarabel_calls: 0,
        };
        qp.set_weights();
        qp
    }

    /// Re-derives the cost matrix from the gains (call after changing `slack_weight`).
    pub fn set_weights(&mut self) {
        let n = self.q.len() - 2;
        for (i, v) in self.p.nzval.iter_mut().enumerate() {
            *v = REGULARISATION
                + if i < n {
                    JOINT_WEIGHT
                } else {
                    self.config.slack_weight
                };
        }
    }

    /// Call clarabel on every step, even where the unconstrained optimum is feasible.
    pub fn set_always_solve(&mut self, on: bool) {
        self.always_solve = on;
    }

    /// Solve every constrained step with clarabel instead of the dense solver.
    pub fn set_clarabel_only(&mut self, on: bool) {
        self.clarabel_only = on;
    }

    /// How many steps needed a QP solver (the dense one or clarabel) so far.
    pub fn solver_calls(&self) -> u64 {
        self.solver_calls
    }

    /// How many steps were solved by clarabel (the dense solver failed, or clarabel only).
    pub fn clarabel_calls(&self) -> u64 {
        self.clarabel_calls
    }

    /// How many re-solves with tightened dampers the one-step check asked for so far.
    pub fn refinements(&self) -> u64 {
        self.refinements
    }

    /// The bounds of q̇ used at the last step.
    pub fn bounds(&self) -> (&[f64], &[f64]) {
        (&self.lo, &self.hi)
    }

    /// The damper constraints of the last step, as (row −n̂ᵀJ2, right-hand side).
    pub fn dampers(&self) -> impl Iterator<Item = (&[f64], f64)> {
        let n = self.lo.len();
        self.damper_a.chunks(n).zip(self.damper_b.iter().copied())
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

    fn build_bounds(&mut self, q: &[f64], dt: f64) {
        for i in 0..self.lo.len() {
            let v = self.velocity[i];
            let (mut lo, mut hi) = (-v, v);
            if let Some(p) = &self.position {
                let (lower, upper) = p[i];
                lo = lo.max(((lower - q[i]) / dt).min(0.0));
                hi = hi.min(((upper - q[i]) / dt).max(0.0));
            }
            self.lo[i] = lo;
            self.hi[i] = hi;
        }
    }

    /// The damper gain used at period `dt`: min(ξ, 1/(2·dt)).
    fn gain(&self, dt: f64) -> f64 {
        self.config.damper_gain.min(0.5 / dt)
    }

    fn build_dampers(&mut self, input: &ControlInput<'_>, sensed: &Sensed) {
        let n = self.lo.len();
        self.damper_a.clear();
        self.damper_b.clear();
        self.damper_of.clear();
        for (k, o) in input.obstacles.iter().enumerate() {
            // One damper per link in range (as NEO does), not only at the arm's closest
            // point: otherwise a second link may close in unconstrained while the first
            // holds the closest point.
            for link in 0..n {
                let (_, _, clearance) = segment_clearance(sensed.pose.link(link), o);
                if clearance <= o.influence {
                    self.push_damper(input, sensed, k, link);
                }
            }
        }
    }

    /// Appends the damper of `link` against obstacle `k` at the sensed pose.
    fn push_damper(&mut self, input: &ControlInput<'_>, sensed: &Sensed, k: usize, link: usize) {
        let n = self.lo.len();
        let o = &input.obstacles[k];
        let pose = &sensed.pose;
        let (a, b) = pose.link(link);
        let (s, nh, clearance) = segment_clearance((a, b), o);
        point_jacobian(pose, link, s, &mut self.j2);
        for c in 0..n {
            self.damper_a
                .push(-(nh.x * self.j2[(0, c)] + nh.y * self.j2[(1, c)]));
        }
        let approach = o.velocity.dot(&nh).max(0.0);
        self.damper_b
            .push(self.gain(input.dt) * (clearance - self.config.safety_distance) - approach);
        self.damper_of.push((k, link));
    }

    /// The clearance every link may keep after one step of `qdot` against every obstacle
    /// (moved by its velocity): what a damper step would leave, d_s + (1 − ξ·dt)·(c − d_s)
    /// with c the clearance now (capped at the influence distance for links out of range).
    /// Writes the worst shortfall of each (obstacle, link) pair into `shortfall` and says
    /// whether any is positive.
    fn step_shortfalls(&mut self, input: &ControlInput<'_>, sensed: &Sensed, qdot: &[f64]) -> bool {
        let n = self.lo.len();
        let dt = input.dt;
        advance(&sensed.pose, qdot, dt, &mut self.next);
        let keep = 1.0 - self.gain(dt) * dt;
        let ds = self.config.safety_distance;
        self.shortfall.clear();
        let mut any = false;
        for o in input.obstacles {
            let moved = crate::geometry::Obstacle {
                center: o.center + o.velocity * dt,
                ..*o
            };
            for link in 0..n {
                let now = segment_clearance(sensed.pose.link(link), o).2;
                let next = segment_clearance(self.next.link(link), &moved).2;
                let target = ds + keep * (now.min(o.influence) - ds);
                let e = target - next;
                any |= e > SHORTFALL_TOL;
                self.shortfall.push(e);
            }
        }
        any
    }

    /// Whether no link can fall short whatever the step's shape: every obstacle out of
    /// range, and farther than the most any point can move in the step (each joint's step
    /// times the length of the chain beyond it, plus the obstacle's own motion) above the
    /// clearance an out-of-range link may keep.
    fn step_is_clearly_safe(
        &self,
        input: &ControlInput<'_>,
        sensed: &Sensed,
        qdot: &[f64],
    ) -> bool {
        let pose = &sensed.pose;
        let n = qdot.len();
        let mut beyond = 0.0;
        let mut reach = 0.0;
        for i in (0..n).rev() {
            beyond += (pose.points[i + 1] - pose.points[i]).norm();
            reach += qdot[i].abs() * beyond;
        }
        let dt = input.dt;
        let keep = 1.0 - self.gain(dt) * dt;
        let ds = self.config.safety_distance;
        input.obstacles.iter().zip(&sensed.closest).all(|(o, cp)| {
            cp.clearance > o.influence
                && cp.clearance - (reach + o.velocity.norm()) * dt
                    >= ds + keep * (o.influence - ds) + SHORTFALL_TOL
        })
    }

    /// Makes the step safe beyond the dampers' linearisation: predicts every link's
    /// clearance after the step exactly (forward kinematics, the obstacle moved), and where
    /// one falls short of what the damper allows, tightens that link's damper (adding one
    /// for a link out of range) by the shortfall and solves again; if rounds run out or
    /// the tightened problem is infeasible, scales the step down (by halves; only if that
    /// keeps every damper) until none falls short, or keeps the last answer if even that
    /// fails.
    fn make_step_safe(
        &mut self,
        input: &ControlInput<'_>,
        sensed: &Sensed,
        xdot: Vector2<f64>,
        qdot: &mut [f64],
    ) {
        let n = self.lo.len();
        let dt = input.dt;
        if self.step_is_clearly_safe(input, sensed, qdot) {
            return;
        }
        // Scaling the step down keeps a damper only if its right-hand side is ≥ 0 (no
        // link inside the safety distance, no obstacle approaching).
        let scalable = self.damper_b.iter().all(|b| *b >= 0.0);
        for _ in 0..REFINE_ROUNDS {
            if !self.step_shortfalls(input, sensed, qdot) {
                return;
            }
            self.saved.copy_from_slice(qdot);
            for idx in 0..self.shortfall.len() {
                let e = self.shortfall[idx];
                if e <= SHORTFALL_TOL {
                    continue;
                }
                let key = (idx / n, idx % n);
                let row = match self.damper_of.iter().position(|&p| p == key) {
                    Some(r) => r,
                    None => {
                        self.push_damper(input, sensed, key.0, key.1);
                        self.damper_of.len() - 1
                    }
                };
                let a = &self.damper_a[row * n..(row + 1) * n];
                let approach: f64 = a.iter().zip(qdot.iter()).map(|(a, v)| a * v).sum();
                let tightened = approach - (1.0 + REFINE_MARGIN) * e / dt;
                self.damper_b[row] = self.damper_b[row].min(tightened);
            }
            self.refinements += 1;
            if self.solve_dense(&sensed.j1, xdot, qdot).is_err() {
                qdot.copy_from_slice(&self.saved);
                break;
            }
            for ((v, lo), hi) in qdot.iter_mut().zip(&self.lo).zip(&self.hi) {
                *v = v.clamp(*lo, *hi);
            }
        }
        if !scalable || !self.step_shortfalls(input, sensed, qdot) {
            return;
        }
        self.saved.copy_from_slice(qdot);
        let mut scale = 1.0;
        for _ in 0..BACKTRACK_HALVINGS {
            scale *= 0.5;
            for (v, s) in qdot.iter_mut().zip(&self.saved) {
                *v = s * scale;
            }
            if !self.step_shortfalls(input, sensed, qdot) {
                return;
            }
        }
        qdot.copy_from_slice(&self.saved);
    }

    /// Whether `qdot` satisfies every inequality (exactly).
    fn feasible(&self, qdot: &[f64]) -> bool {
        let in_box = qdot
            .iter()
            .zip(self.lo.iter().zip(&self.hi))
            .all(|(v, (lo, hi))| *v >= *lo && *v <= *hi);
        in_box
            && self
                .dampers()
                .all(|(row, rhs)| row.iter().zip(qdot).map(|(a, v)| a * v).sum::<f64>() <= rhs)
    }

    /// The unconstrained optimum: q̇ = J1ᵀ(J1J1ᵀ + λ_q/w·I)⁻¹ẋ / λ_q.
    fn unconstrained(&self, j1: &Matrix2xX<f64>, xdot: Vector2<f64>, qdot: &mut [f64]) -> bool {
        let wq = JOINT_WEIGHT + REGULARISATION;
        let ws = self.config.slack_weight + REGULARISATION;
        let (mut a, mut b, mut d) = (0.0, 0.0, 0.0);
        for c in 0..qdot.len() {
            let (x, y) = (j1[(0, c)], j1[(1, c)]);
            a += x * x;
            b += x * y;
            d += y * y;
        }
        let r = wq / ws;
        let (a, d) = (a + r, d + r);
        let det = a * d - b * b;
        if !(det.is_finite() && det > 0.0) {
            return false;
        }
        let mu = Vector2::new(d * xdot.x - b * xdot.y, a * xdot.y - b * xdot.x) / det;
        for (c, out) in qdot.iter_mut().enumerate() {
            *out = (j1[(0, c)] * mu.x + j1[(1, c)] * mu.y) / wq;
        }
        qdot.iter().all(|v| v.is_finite())
    }

    /// The QP with δ eliminated (δ = ẋ1* − J1q̇): min ½q̇ᵀHq̇ + gᵀq̇ over the box and the
    /// dampers, by the dense dual active-set solver.
    fn solve_dense(
        &mut self,
        j1: &Matrix2xX<f64>,
        xdot: Vector2<f64>,
        qdot: &mut [f64],
    ) -> Result<(), DenseQpError> {
        let n = self.lo.len();
        let wq = JOINT_WEIGHT + REGULARISATION;
        let ws = self.config.slack_weight + REGULARISATION;
        for r in 0..n {
            for c in 0..=r {
                let v = ws * (j1[(0, r)] * j1[(0, c)] + j1[(1, r)] * j1[(1, c)]);
                self.h[r * n + c] = v + if r == c { wq } else { 0.0 };
            }
            self.g[r] = -ws * (j1[(0, r)] * xdot.x + j1[(1, r)] * xdot.y);
        }
        self.dense.solve(
            &self.h,
            &self.g,
            &self.lo,
            &self.hi,
            &self.damper_a,
            &self.damper_b,
            qdot,
        )
    }

    /// Assembles A and b (CSC, column by column) and calls clarabel; the q̇ part into `qdot`.
    fn solve(&mut self, j1: &Matrix2xX<f64>, xdot: Vector2<f64>, qdot: &mut [f64]) -> bool {
        let n = self.lo.len();
        let nd = self.damper_b.len();
        self.colptr.clear();
        self.rowval.clear();
        self.nzval.clear();
        self.b.clear();
        self.b.push(xdot.x);
        self.b.push(xdot.y);
        self.b.extend_from_slice(&self.damper_b);
        // Bound rows after the dampers: per joint, its finite upper then lower bound.
        let mut row = 2 + nd;
        for j in 0..n {
            self.colptr.push(self.nzval.len());
            self.rowval.extend([0, 1]);
            self.nzval.extend([j1[(0, j)], j1[(1, j)]]);
            for k in 0..nd {
                self.rowval.push(2 + k);
                self.nzval.push(self.damper_a[k * n + j]);
            }
            if self.hi[j].is_finite() {
                self.rowval.push(row);
                self.nzval.push(1.0);
                self.b.push(self.hi[j]);
                row += 1;
            }
            if self.lo[j].is_finite() {
                self.rowval.push(row);
                self.nzval.push(-1.0);
                self.b.push(-self.lo[j]);
                row += 1;
            }
        }
        for k in 0..2 {
            self.colptr.push(self.nzval.len());
            self.rowval.push(k);
            self.nzval.push(1.0);
        }
        self.colptr.push(self.nzval.len());
        let m = row;
        let cones = [ZeroConeT(2), NonnegativeConeT(m - 2)];
        let a = CscMatrix::new(
            m,
            n + 2,
            std::mem::take(&mut self.colptr),
            std::mem::take(&mut self.rowval),
            std::mem::take(&mut self.nzval),
        );
        self.clarabel_calls += 1;
        let ok = match DefaultSolver::new(
            &self.p,
            &self.q,
            &a,
            &self.b,
            &cones,
            self.settings.clone(),
        ) {
            Ok(mut solver) => {
                solver.solve();
                let status = solver.solution.status;
                let x = &solver.solution.x;
                if matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved)
                    && x.len() == n + 2
                    && x.iter().all(|v| v.is_finite())
                {
                    qdot.copy_from_slice(&x[..n]);
                    true
                } else {
                    false
                }
            }
            Err(_) => false,
        };
        // Hand the buffers back for the next step.
        self.colptr = a.colptr;
        self.rowval = a.rowval;
        self.nzval = a.nzval;
        ok
    }
}

/// Closest point of segment (a, b) to obstacle `o`: its distance from a, the unit normal
/// from the obstacle to it, and the clearance.
fn segment_clearance(
    (a, b): (Vector2<f64>, Vector2<f64>),
    o: &crate::geometry::Obstacle,
) -> (f64, Vector2<f64>, f64) {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((o.center - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let d = a + ab * t - o.center;
    let dist = d.norm();
    let nh = if dist > 1e-12 {
        d / dist
    } else if len2 > 0.0 {
        Vector2::new(-ab.y, ab.x) / len2.sqrt()
    } else {
        Vector2::new(1.0, 0.0)
    };
    (t * len2.sqrt(), nh, dist - o.radius)
}

/// `out` = the pose after joint velocities `qdot` for `dt`, exactly (every link keeps its
/// length and turns by the sum of the joint steps up to it).
fn advance(pose: &ArmPose, qdot: &[f64], dt: f64, out: &mut ArmPose) {
    let mut turn = 0.0;
    out.points[0] = pose.points[0];
    for (i, v) in qdot.iter().enumerate() {
        turn += v * dt;
        let len = (pose.points[i + 1] - pose.points[i]).norm();
        let a = pose.angles[i] + turn;
        out.angles[i] = a;
        out.points[i + 1] = out.points[i] + len * Vector2::new(a.cos(), a.sin());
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
        self.build_bounds(input.q, input.dt);
        self.build_dampers(input, sensed);
        let avoidance_active = !self.damper_b.is_empty();
        let mut ok =
            !self.always_solve && self.unconstrained(&sensed.j1, xdot, qdot) && self.feasible(qdot);
        if !ok {
            self.solver_calls += 1;
            let dense = if self.clarabel_only {
                Err(DenseQpError::MaxIterations)
            } else {
                self.solve_dense(&sensed.j1, xdot, qdot)
            };
            ok = match dense {
                Ok(()) => true,
                // A certificate (no primal or dual step left): no point asking clarabel.
                Err(DenseQpError::Infeasible) => false,
                // Out of budget, degenerate or numerically troubled: clarabel decides.
                Err(_) => self.solve(&sensed.j1, xdot, qdot),
            };
            if ok {
                // Interior-point solutions sit within the solver's tolerance of the box
                // (the active-set one within rounding): put them inside it exactly.
                for ((v, lo), hi) in qdot.iter_mut().zip(&self.lo).zip(&self.hi) {
                    *v = v.clamp(*lo, *hi);
                }
            }
        }
        if ok && !input.obstacles.is_empty() {
            self.make_step_safe(input, sensed, xdot, qdot);
        }
        if !ok {
            qdot.iter_mut().for_each(|v| *v = 0.0);
        }
        ControllerReport {
            avoidance_active,
            sigma_min,
            failed: !ok,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::ArmModel;
    use crate::config::{ParamValue, Params};
    use crate::controller::Pipeline;
    use crate::geometry::{closest_point, ClosestPointMethod, Obstacle};
    use crate::kinematics::point_jacobian;
    use crate::kinematics::{forward_kinematics, tool_jacobian};
    use crate::sim::{simulate, Scenario, SimOptions};
    use proptest::prelude::*;

    const N: usize = 8;

    fn sense(arm: &ArmModel, q: &[f64], goal: Vector2<f64>, obstacles: &[Obstacle]) -> Sensed {
        let mut s = Sensed::new(arm.dof());
        forward_kinematics(arm, q, &mut s.pose);
        tool_jacobian(&s.pose, &mut s.j1);
        s.j1_svd.factor(&s.j1);
        s.goal_offset = goal - s.pose.tool();
        for o in obstacles {
            s.closest
                .push(closest_point(&s.pose, o, ClosestPointMethod::Exact));
        }
        s
    }

    fn qp(arm: &ArmModel, config: QpConfig) -> Qp {
        let vel = arm.velocity_limits().collect();
        let pos = arm
            .limits
            .iter()
            .map(|l| (l.lower + 0.05, l.upper - 0.05))
            .collect();
        Qp::new(arm.dof(), config, Some(vel), Some(pos))
    }

    /// −n̂ᵀJ2q̇ and the damper's right-hand side, computed independently of the controller.
    fn damper_check(
        sensed: &Sensed,
        o: &Obstacle,
        k: usize,
        c: &QpConfig,
        dt: f64,
        qdot: &[f64],
    ) -> (f64, f64) {
        let cp = &sensed.closest[k];
        let mut j2 = Matrix2xX::zeros(qdot.len());
        point_jacobian(&sensed.pose, cp.link, cp.s, &mut j2);
        let v = Vector2::new(
            (0..qdot.len()).map(|i| j2[(0, i)] * qdot[i]).sum(),
            (0..qdot.len()).map(|i| j2[(1, i)] * qdot[i]).sum(),
        );
        let gain = c.damper_gain.min(0.5 / dt);
        let rhs =
            gain * (cp.clearance - c.safety_distance) - o.velocity.dot(&cp.direction).max(0.0);
        (-cp.direction.dot(&v), rhs)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        #[test]
        fn damper_and_limits_hold_near_obstacles(
            q in prop::collection::vec(-2.5f64..2.5, N),
            link in 0usize..N,
            s_frac in 0.1f64..1.0,
            angle in -3.2f64..3.2,
            clear_frac in 0.0f64..1.0,
            radius in prop::sample::select(vec![0.0, 0.1, 0.3]),
            goal in (-6.0f64..6.0, -6.0f64..6.0),
            second in any::<bool>(),
            always_solve in any::<bool>(),
            dt in prop::sample::select(vec![0.01, 0.05, 1.0]),
        ) {
            let arm = ArmModel::uniform(N, 1.0, 1.5).unwrap();
            let config = QpConfig::default();
            let influence = 0.3;
            let mut pose = crate::kinematics::ArmPose::new(N);
            forward_kinematics(&arm, &q, &mut pose);
            // An obstacle whose surface is between the safety distance and the influence
            // distance from a point of the arm (another part of the arm may be closer).
            let p = pose.point_on_link(link, s_frac);
            let clearance = config.safety_distance + clear_frac * (influence - config.safety_distance);
            let d = Vector2::new(angle.cos(), angle.sin());
            let c = p + d * (radius + clearance);
            let mut obstacles = vec![Obstacle::disc(c.x, c.y, radius, influence)];
            if second {
                let p2 = pose.point_on_link((link + 3) % N, 0.5);
                let c2 = p2 - d * (0.2 + clearance);
                obstacles.push(Obstacle::disc(c2.x, c2.y, 0.2, influence));
            }
            let goal = Vector2::new(goal.0, goal.1);
            let sensed = sense(&arm, &q, goal, &obstacles);
            let mut ctrl = qp(&arm, config);
            ctrl.set_always_solve(always_solve);
            let input = ControlInput { q: &q, goal, obstacles: &obstacles, dt };
            let mut qdot = vec![f64::NAN; N];
            let report = ctrl.compute(&input, &sensed, &mut qdot);
            prop_assert!(qdot.iter().all(|v| v.is_finite()));
            let all_clear = sensed.closest.iter().all(|cp| cp.clearance >= config.safety_distance);
            if !report.failed {
                for (k, o) in obstacles.iter().enumerate() {
                    if sensed.closest[k].clearance <= o.influence {
                        let (lhs, rhs) = damper_check(&sensed, o, k, &config, dt, &qdot);
                        prop_assert!(lhs <= rhs + 1e-6, "damper {k}: {lhs} > {rhs}");
                    }
                }
                for (v, l) in qdot.iter().zip(arm.velocity_limits()) {
                    prop_assert!(v.abs() <= l + 1e-12);
                }
                for ((v, qi), lim) in qdot.iter().zip(&q).zip(&arm.limits) {
                    let next = qi + v * dt;
                    prop_assert!(next <= lim.upper - 0.05 + 1e-9 && next >= lim.lower + 0.05 - 1e-9);
                }
                // One step, taken exactly, keeps every link at the safety distance.
                let next: Vec<f64> = q.iter().zip(&qdot).map(|(qi, v)| qi + v * dt).collect();
                let mut after = crate::kinematics::ArmPose::new(N);
                forward_kinematics(&arm, &next, &mut after);
                if all_clear {
                    let c = crate::geometry::min_clearance(&after, &obstacles);
                    prop_assert!(c >= config.safety_distance - 1e-9, "clearance after the step {c}");
                }
            } else {
                prop_assert!(qdot.iter().all(|v| *v == 0.0));
            }
            // With static obstacles no closer than the safety distance q̇ = 0 is feasible.
            prop_assert!(!report.failed || !all_clear, "solver failed on a feasible problem");
        }
    }

    /// ½q̇ᵀHq̇ + gᵀq̇ of the controller's last dense problem.
    fn objective(ctrl: &Qp, x: &[f64]) -> f64 {
        let n = x.len();
        let mut f = 0.0;
        for r in 0..n {
            f += ctrl.g[r] * x[r];
            for c in 0..n {
                let h = if c <= r {
                    ctrl.h[r * n + c]
                } else {
                    ctrl.h[c * n + r]
                };
                f += 0.5 * x[r] * h * x[c];
            }
        }
        f
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(500))]
        /// The dense active-set solver returns clarabel's optimum on random problems of the
        /// controller's shape (random J1 and task, box containing 0, up to 6 damper rows),
        /// feasible or not.
        #[test]
        fn dense_solver_matches_clarabel(
            j1 in prop::collection::vec(-2.0f64..2.0, 2 * N),
            xdot in (-3.0f64..3.0, -3.0f64..3.0),
            lo in prop::collection::vec(prop_oneof![Just(f64::NEG_INFINITY), -1.0f64..0.0], N),
            hi in prop::collection::vec(prop_oneof![Just(f64::INFINITY), 0.0f64..1.0], N),
            rows in prop::collection::vec((prop::collection::vec(-3.0f64..3.0, N), -1.0f64..1.0), 0..7),
            weight in prop::sample::select(vec![1.0, 100.0, 1000.0]),
        ) {
            let config = QpConfig { slack_weight: weight, ..QpConfig::default() };
            let mut ctrl = Qp::new(N, config, None, None);
            ctrl.set_weights();
            let j1 = Matrix2xX::from_fn(N, |r, c| j1[r * N + c]);
            let xdot = Vector2::new(xdot.0, xdot.1);
            ctrl.lo.copy_from_slice(&lo);
            ctrl.hi.copy_from_slice(&hi);
            let feasible_by_construction = rows.iter().all(|(_, b)| *b >= 0.0);
            for (a, b) in &rows {
                ctrl.damper_a.extend_from_slice(a);
                ctrl.damper_b.push(*b);
            }
            let mut xd = vec![0.0; N];
            let mut xc = vec![0.0; N];
            let dense_ok = ctrl.solve_dense(&j1, xdot, &mut xd).is_ok();
            let clarabel_ok = ctrl.solve(&j1, xdot, &mut xc);
            if feasible_by_construction {
                prop_assert!(dense_ok, "dense solver failed on a feasible problem: {:?}", ctrl.dense);
                prop_assert!(clarabel_ok);
            }
            if dense_ok {
                prop_assert!(xd.iter().all(|v| v.is_finite()));
                for ((v, l), h) in xd.iter().zip(&lo).zip(&hi) {
                    prop_assert!(*v >= l - 1e-9 && *v <= h + 1e-9);
                }
                for (row, rhs) in ctrl.dampers() {
                    let ax: f64 = row.iter().zip(&xd).map(|(a, v)| a * v).sum();
                    prop_assert!(ax <= rhs + 1e-9, "row {ax} > {rhs}");
                }
            }
            if dense_ok && clarabel_ok {
                let (fd, fc) = (objective(&ctrl, &xd), objective(&ctrl, &xc));
                prop_assert!(fd <= fc + 1e-6 * (1.0 + fc.abs()), "dense {fd} > clarabel {fc}");
                for (a, b) in xd.iter().zip(&xc) {
                    prop_assert!((a - b).abs() <= 1e-4 * (1.0 + b.abs()), "{xd:?} vs {xc:?}");
                }
            }
        }
    }

    #[test]
    fn fast_path_matches_the_solver() {
        let arm = ArmModel::uniform(N, 1.0, 1.5).unwrap();
        let q = crate::config::study_start_pose();
        let goal = Vector2::new(3.0, 1.0);
        let sensed = sense(&arm, &q, goal, &[]);
        let input = ControlInput {
            q: &q,
            goal,
            obstacles: &[],
            dt: 0.05,
        };
        let mut fast = qp(&arm, QpConfig::default());
        let mut slow = qp(&arm, QpConfig::default());
        slow.set_always_solve(true);
        let (mut a, mut b) = (vec![0.0; N], vec![0.0; N]);
        assert!(!fast.compute(&input, &sensed, &mut a).failed);
        assert!(!slow.compute(&input, &sensed, &mut b).failed);
        assert_eq!(fast.solver_calls(), 0);
        assert_eq!(slow.solver_calls(), 1);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-6, "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn infeasible_problem_is_a_zero_velocity_failure() {
        // An obstacle rushing at the arm faster than the joints can escape.
        let arm = ArmModel::uniform(N, 1.0, 0.01).unwrap();
        let q = crate::config::study_start_pose();
        let mut o = Obstacle::disc(0.3, 1.0, 0.1, 0.3);
        let goal = Vector2::new(3.0, 1.0);
        let sensed = sense(&arm, &q, goal, &[o]);
        o.velocity = sensed.closest[0].direction * 10.0;
        let obstacles = [o];
        let input = ControlInput {
            q: &q,
            goal,
            obstacles: &obstacles,
            dt: 0.05,
        };
        let mut qdot = vec![1.0; N];
        let mut ctrl = qp(&arm, QpConfig::default());
        let report = ctrl.compute(&input, &sensed, &mut qdot);
        assert!(report.failed);
        assert!(qdot.iter().all(|v| *v == 0.0));
    }

    #[test]
    fn reaches_the_appendix_goal_without_collision() {
        let mut p = Params::from_yaml_str(include_str!("../../config/seed_tprr.yaml"), "seed_tprr")
            .unwrap();
        p.set_many([
            ("controller".to_string(), ParamValue::String("qp".into())),
            ("velocity_limits".to_string(), ParamValue::Bool(true)),
        ])
        .unwrap();
        let arm = ArmModel::uniform(N, 1.0, 1.5).unwrap();
        let s = p.settings();
        let mut pipeline = Pipeline::new(&arm, s).unwrap();
        let scenario = Scenario::from_settings(&arm, s).unwrap();
        let run = simulate(
            &arm,
            &mut pipeline,
            &scenario,
            SimOptions::from_settings(s, false),
        );
        let r = &run.summary;
        assert_eq!(r.controller, "qp");
        assert!(r.converged, "{r:?}");
        assert!(r.min_clearance >= 0.0, "{r:?}");
        assert!(r.final_error <= s.eps);
    }
}
