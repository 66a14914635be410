//! Solving the QP: the unconstrained optimum, the dense active-set solver and clarabel.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSolver, IPSolver, SolverStatus,
    SupportedConeT::{NonnegativeConeT, ZeroConeT},
};
use nalgebra::{Matrix2xX, Vector2};

use super::{Qp, JOINT_WEIGHT, REGULARISATION};
use crate::controller::diag_qp::{DiagQpError, DiagQpProblem, DiagQpStart};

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

    /// Solves the constrained QP into `qdot`: by the structured solver (unless clarabel
    /// only), by clarabel where that gives up short of a verdict; the answer put inside
    /// the box exactly. False if neither found one.
    pub(super) fn solve_constrained(
        &mut self,
        j1: &Matrix2xX<f64>,
        xdot: Vector2<f64>,
        qdot: &mut [f64],
    ) -> bool {
        let structured = if self.clarabel_only {
            Err(DiagQpError::MaxIterations(0))
        } else {
            self.solve_diag(j1, xdot, qdot)
        };
        let ok = match structured {
            Ok(()) => true,
            // A certificate (a Farkas ray): no point asking clarabel.
            Err(DiagQpError::Infeasible) => false,
            // Out of budget, degenerate or numerically troubled: clarabel decides.
            Err(_) => self.solve(j1, xdot, qdot),
        };
        if ok {
            // Interior-point solutions sit within the solver's tolerance of the box (the
            // active-set one on it exactly): put them inside it exactly.
            for ((v, lo), hi) in qdot.iter_mut().zip(&self.lo).zip(&self.hi) {
                *v = v.clamp(*lo, *hi);
            }
        }
        ok
    }

    /// The QP as it is stated, x = (q̇, δ): D = diag(λ_q, …, λ_q, w, w), the task as two
    /// equality rows [J1 I]·x = ẋ1*, the dampers (zero in the δ columns) and the box of q̇
    /// (δ free), by the structured dual active-set solver, warm from the last step's
    /// multipliers (consecutive steps' rows are in the same (obstacle, link) order).
    /// O(N·rows) per iteration: no N×N matrix is formed.
    pub(super) fn solve_diag(
        &mut self,
        j1: &Matrix2xX<f64>,
        xdot: Vector2<f64>,
        qdot: &mut [f64],
    ) -> Result<(), DiagQpError> {
        self.diag_calls += 1;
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
        self.diag.solve(&problem, DiagQpStart::Warm, &mut self.x)?;
        qdot.copy_from_slice(&self.x[..n]);
        Ok(())
    }

    /// Assembles A and b (CSC, column by column) and calls clarabel; the q̇ part into `qdot`.
    pub(super) fn solve(
        &mut self,
        j1: &Matrix2xX<f64>,
        xdot: Vector2<f64>,
        qdot: &mut [f64],
    ) -> bool {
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
                self.nzval.push(self.damper_a[k * (n + 2) + j]);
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
