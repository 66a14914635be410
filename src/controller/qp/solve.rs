//! Solving the QP: the unconstrained optimum, else the project's one QP policy
//! ([`crate::controller::qp_solver`]: the structured solver, the dense one where it gives
//! no verdict).

use nalgebra::{Matrix2xX, Vector2};

use super::{Qp, JOINT_WEIGHT, REGULARISATION};
use crate::controller::diag_qp::{DiagQpProblem, DiagQpStart};
use crate::controller::qp_solver::{QpFailure, QpSolver};

impl Qp {
    /// The unconstrained optimum: q̇ = J1ᵀ(J1J1ᵀ + λ_q/w·I)⁻¹ẋ / λ_q.
    pub(super) fn unconstrained(
        &self,
        j1: &Matrix2xX<f64>,
        xdot: Vector2<f64>,
        qdot: &mut [f64],
    ) -> bool {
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

    /// Solves the constrained QP into `qdot` by the shared policy, the answer put inside
    /// the box exactly. False if it found none (infeasible, or neither solver answered).
    pub(super) fn solve_constrained(
        &mut self,
        j1: &Matrix2xX<f64>,
        xdot: Vector2<f64>,
        qdot: &mut [f64],
    ) -> bool {
        let ok = self.solve_qp(j1, xdot, qdot).is_ok();
        if ok {
            // The solvers' answers sit on the box within rounding: put them inside exactly.
            for ((v, lo), hi) in qdot.iter_mut().zip(&self.lo).zip(&self.hi) {
                *v = v.clamp(*lo, *hi);
            }
        }
        ok
    }

    /// The QP as it is stated, x = (q̇, δ): D = diag(λ_q, …, λ_q, w, w), the task as two
    /// equality rows [J1 I]·x = ẋ1*, the dampers (zero in the δ columns) and the box of q̇
    /// (δ free), warm from the last step's multipliers (consecutive steps' rows are in the
    /// same (obstacle, link) order). O(N·rows) per iteration on the structured solver: no
    /// N×N matrix is formed.
    pub(super) fn solve_qp(
        &mut self,
        j1: &Matrix2xX<f64>,
        xdot: Vector2<f64>,
        qdot: &mut [f64],
    ) -> Result<(), QpFailure> {
        let n = self.lo.len();
        let m = n + 2;
        for r in 0..2 {
            let row = &mut self.eq[r * m..(r + 1) * m];
            for c in 0..n {
                row[c] = j1[(r, c)];
            }
            row[n] = if r == 0 { 1.0 } else { 0.0 };
            row[n + 1] = if r == 1 { 1.0 } else { 0.0 };
        }
        self.eq_rhs = [xdot.x, xdot.y];
        self.x_lo[..n].copy_from_slice(&self.lo);
        self.x_hi[..n].copy_from_slice(&self.hi);
        let problem = DiagQpProblem::new(&self.d, &self.g, &self.x_lo, &self.x_hi)
            .with_eq(&self.eq, &self.eq_rhs)
            .with_ineq(&self.damper_a, &self.damper_b);
        self.solver
            .solve(&problem, DiagQpStart::Warm, &mut self.x)?;
        qdot.copy_from_slice(&self.x[..n]);
        Ok(())
    }
}
