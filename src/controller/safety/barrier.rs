//! The barrier rows: one per (obstacle, link) pair, made a row of the QP only when the
//! current answer violates it.

use nalgebra::Vector2;

use super::{Pair, SafetyConfig, SafetyStage, TOLERANCE};
use crate::controller::diag_qp::{DiagQpProblem, DiagQpStart};
use crate::controller::motion::stopping_speed;
use crate::controller::stages::Limits;
use crate::controller::ControlInput;
use crate::geometry::segment_closest_point;
use crate::kinematics::ArmPose;

/// Solve-and-add rounds of one projection, at most (each adds every violated pair).
const LAZY_ROUNDS: usize = 8;
/// A row value this far above its right-hand side (relative to 1 + |rhs|) is violated;
/// looser than the solver's own 1e-12 so its answers are never re-added.
const VIOLATION_TOL: f64 = 1e-9;

/// The share of the joints' full braking a pair counts on (the rest is left to the other
/// pairs, the task and the linearisation's error).
const BRAKING_SHARE: f64 = 0.5;

/// How fast the joints can brake the closing speed of `point` on `link` along `normal`
/// [m/s²]: [`BRAKING_SHARE`] of Σ_j |(p − p_j) × n̂|·a_j, the most they could give it at
/// once.
fn braking_rate(
    pose: &ArmPose,
    link: usize,
    point: Vector2<f64>,
    normal: Vector2<f64>,
    accel: &[f64],
) -> f64 {
    let total: f64 = (0..=link)
        .map(|j| cross(point - pose.points[j], normal).abs() * accel[j])
        .sum();
    BRAKING_SHARE * total
}

/// 2-D cross product a × b.
fn cross(a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

impl SafetyStage {
    /// Every pair's closest point, normal, clearance, barrier right-hand side and floor at
    /// the sensed pose. The barrier: −n̂ᵀJ_p·q̇ ≤ min(γ'·h, v_stop(h)) − max(0, n̂ᵀv) with
    /// h = c − d_s, where with acceleration limits v_stop is the speed the point can still
    /// brake from within h ([`stopping_speed`] at the deceleration its joints can give
    /// it, see [`braking_rate`]); without, v_stop = ∞.
    pub(super) fn sense_pairs(
        &mut self,
        pose: &ArmPose,
        input: &ControlInput<'_>,
        config: SafetyConfig,
        limits: &Limits,
    ) {
        let gamma = config.gain.min(config.step_fraction / input.dt);
        let ds = config.safety_distance;
        self.pairs.clear();
        self.rows.clear();
        self.rhs.clear();
        self.solved_once = false;
        for o in input.obstacles {
            for link in 0..self.n {
                let (a, b) = pose.link(link);
                let sp = segment_closest_point(a, b, o.center);
                let clearance = sp.distance() - o.radius;
                let normal = sp.direction();
                let approach = normal.dot(&o.velocity).max(0.0);
                let h = clearance - ds;
                let mut allowed = gamma * h;
                if let Some(accel) = &limits.acceleration {
                    let dv = braking_rate(pose, link, sp.point, normal, accel) * input.dt;
                    allowed = allowed.min(stopping_speed(h, dv, input.dt));
                }
                self.pairs.push(Pair {
                    link,
                    point: sp.point,
                    normal,
                    rhs: allowed - approach,
                    keep: ds.min(clearance),
                    floor: ds.min(clearance) - TOLERANCE,
                    short: 0.0,
                    row: None,
                });
            }
        }
        self.joints.copy_from_slice(&pose.points[..self.n]);
    }

    /// Prefix sums of the step in `self.x` (also after a change of `self.x` by the caller): W_l = Σ_{j≤l} q̇_j, P_l = Σ_{j≤l} q̇_j·p_j, so
    /// the velocity of a point p of link l is ẑ × (W_l·p − P_l).
    pub(super) fn prefix_sums(&mut self) {
        let (mut w, mut p) = (0.0, Vector2::zeros());
        for j in 0..self.n {
            w += self.x[j];
            p += self.joints[j] * self.x[j];
            self.prefix_w[j] = w;
            self.prefix_p[j] = p;
        }
    }

    /// −n̂ᵀJ_p·q̇ of pair `k` at the prefix sums: how fast its point closes in [m/s].
    pub(super) fn closing_speed(&self, k: usize) -> f64 {
        let p = &self.pairs[k];
        let r = p.point * self.prefix_w[p.link] - self.prefix_p[p.link];
        // ẑ × r · n̂ = r × n̂.
        -cross(r, p.normal)
    }

    /// Appends pair `k` as a row (its coefficients −(p − p_j) × n̂ for j ≤ link, then −1
    /// for the slack).
    pub(super) fn add_row(&mut self, k: usize) {
        let p = self.pairs[k];
        let r = self.rhs.len();
        for j in 0..self.n {
            self.rows.push(if j <= p.link {
                -cross(p.point - self.joints[j], p.normal)
            } else {
                0.0
            });
        }
        self.rows.push(-1.0);
        self.rhs.push(p.rhs);
        self.pairs[k].row = Some(r);
    }

    /// Makes `self.x` the QP's optimum over every pair: solves with the rows so far (or,
    /// with none, keeps the clamped nominal, which is that QP's optimum), adds every pair
    /// the answer violates and solves again. `soft` lets the slack take up violations.
    /// False if the solver found the problem infeasible or failed, or rounds ran out.
    pub(super) fn project(&mut self, soft: bool, solve_first: bool) -> bool {
        let n = self.n;
        self.hi[n] = if soft { f64::INFINITY } else { 0.0 };
        let mut solve = solve_first || soft;
        for round in 0..LAZY_ROUNDS {
            // Within a step the rows only grow or tighten: the last multipliers fit.
            if solve && !self.solve(round > 0 || self.solved_once) {
                return false;
            }
            self.prefix_sums();
            let slack = self.x[n];
            let mut added = 0;
            for k in 0..self.pairs.len() {
                let p = &self.pairs[k];
                if p.row.is_none()
                    && self.closing_speed(k) - slack > p.rhs + VIOLATION_TOL * (1.0 + p.rhs.abs())
                {
                    self.add_row(k);
                    added += 1;
                }
            }
            if added == 0 {
                return true;
            }
            solve = true;
        }
        false
    }

    /// One QP solve into `self.x`; false on failure or a non-finite answer.
    fn solve(&mut self, warm: bool) -> bool {
        let problem = DiagQpProblem::new(&self.d, &self.g, &self.lo, &self.hi)
            .with_ineq(&self.rows, &self.rhs);
        let start = if warm {
            DiagQpStart::Warm
        } else {
            DiagQpStart::Cold
        };
        let ok = self.solver.solve(&problem, start, &mut self.x).is_ok();
        self.solved_once |= ok;
        if !ok || !self.x.iter().all(|v| v.is_finite()) {
            return false;
        }
        // Within rounding of the box, put exactly inside it.
        for i in 0..self.x.len() {
            self.x[i] = self.x[i].clamp(self.lo[i], self.hi[i]);
        }
        true
    }
}
