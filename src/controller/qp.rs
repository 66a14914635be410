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
//! The problem is solved by clarabel (interior point; ZeroCone for the task equality,
//! NonnegativeCone for every inequality). When the QP's unconstrained optimum — the damped
//! least-squares step q̇ = J1ᵀ(J1J1ᵀ + λ_q/w·I)⁻¹ẋ1* — already satisfies every inequality,
//! it is the QP's optimum (the problem is convex), and clarabel is not called: most steps
//! far from obstacles and limits cost a 2×2 solve. clarabel allocates its workspace on every
//! call it is given; this controller's own buffers are allocated once in [`Qp::new`].
//!
//! A solver failure or a non-finite result returns zero velocity with `failed: true` (the
//! pipeline turns it into a safe stop, status SolverFailure) — never NaN.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus,
    SupportedConeT::{NonnegativeConeT, ZeroConeT},
};
use nalgebra::{Matrix2xX, Vector2};

use super::{ControlInput, Controller, ControllerReport, Sensed};
use crate::kinematics::point_jacobian;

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
    // Problem data, reused between steps.
    p: CscMatrix<f64>,
    q: Vec<f64>,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    nzval: Vec<f64>,
    b: Vec<f64>,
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
            p: CscMatrix::identity(n + 2),
            q: vec![0.0; n + 2],
            colptr: Vec::with_capacity(n + 3),
            rowval: Vec::with_capacity((n + 2) * 24),
            nzval: Vec::with_capacity((n + 2) * 24),
            b: Vec::with_capacity(2 + 16 + 2 * n),
            solver_calls: 0,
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

    /// How many steps needed clarabel so far.
    pub fn solver_calls(&self) -> u64 {
        self.solver_calls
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

    fn build_dampers(&mut self, input: &ControlInput<'_>, sensed: &Sensed) {
        let n = self.lo.len();
        self.damper_a.clear();
        self.damper_b.clear();
        let gain = self.config.damper_gain.min(0.5 / input.dt);
        let pose = &sensed.pose;
        for o in input.obstacles {
            // One damper per link in range (as NEO does), not only at the arm's closest
            // point: otherwise a second link may close in unconstrained while the first
            // holds the closest point.
            for link in 0..n {
                let (a, b) = pose.link(link);
                let ab = b - a;
                let len2 = ab.norm_squared();
                let t = if len2 > 0.0 {
                    ((o.center - a).dot(&ab) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let p = a + ab * t;
                let d = p - o.center;
                let dist = d.norm();
                let clearance = dist - o.radius;
                if clearance > o.influence {
                    continue;
                }
                let nh = if dist > 1e-12 {
                    d / dist
                } else if len2 > 0.0 {
                    Vector2::new(-ab.y, ab.x) / len2.sqrt()
                } else {
                    Vector2::new(1.0, 0.0)
                };
                point_jacobian(pose, link, t * len2.sqrt(), &mut self.j2);
                for c in 0..n {
                    self.damper_a
                        .push(-(nh.x * self.j2[(0, c)] + nh.y * self.j2[(1, c)]));
                }
                let approach = o.velocity.dot(&nh).max(0.0);
                self.damper_b
                    .push(gain * (clearance - self.config.safety_distance) - approach);
            }
        }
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
        self.solver_calls += 1;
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
            ok = self.solve(&sensed.j1, xdot, qdot);
            if ok {
                // Interior-point solutions sit within the solver's tolerance of the box:
                // put them inside it exactly.
                for ((v, lo), hi) in qdot.iter_mut().zip(&self.lo).zip(&self.hi) {
                    *v = v.clamp(*lo, *hi);
                }
            }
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
            } else {
                prop_assert!(qdot.iter().all(|v| *v == 0.0));
            }
            // With static obstacles no closer than the safety distance q̇ = 0 is feasible.
            prop_assert!(!report.failed || !all_clear, "solver failed on a feasible problem");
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
