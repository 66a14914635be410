//! The project's one QP policy, shared by the `qp` controller and the safety filter.
//!
//! Every QP a step states has one shape ([`DiagQpProblem`]: a diagonal Hessian, bounds,
//! equality and inequality rows). [`FallbackQp`] solves it with the structured dual
//! active-set solver ([`DiagQp`]: only the rows are dualised, O(n·rows), warm-started from
//! the last step). Where that ends with a certificate of infeasibility, that is the answer.
//! Where it ends short of a verdict (iteration budget, degenerate or nearly dependent rows,
//! rounding), the dense Goldfarb–Idnani solver answers the same problem: a primal-feasible
//! active-set method that does not stall where the dual one does. Both allocate nothing
//! while solving, so the policy keeps the step allocation-free. Clarabel (interior point)
//! is only a test oracle (a dev-dependency).

use super::dense_qp::{DenseQp, DenseQpError};
use super::diag_qp::{DiagQp, DiagQpError, DiagQpProblem, DiagQpStart};

/// Why a solve gave no answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum QpFailure {
    /// The rows and bounds leave no x (a certificate, not a guess).
    Infeasible,
    /// The solver gave up (budget, degeneracy, rounding, bad input): no verdict.
    NoVerdict,
}

/// A solver of [`DiagQpProblem`]s for a fixed number of variables and rows. Must not
/// allocate in `solve` for up to the rows it was built for.
pub(crate) trait QpSolver: Send {
    /// The optimum into `x` (entries as `p.d`). `start`: warm when the problem is the last
    /// one with rows appended or right-hand sides changed, so its multipliers are a good
    /// start (a solver without multipliers ignores it).
    fn solve(
        &mut self,
        p: &DiagQpProblem<'_>,
        start: DiagQpStart,
        x: &mut [f64],
    ) -> Result<(), QpFailure>;
}

impl QpSolver for DiagQp {
    fn solve(
        &mut self,
        p: &DiagQpProblem<'_>,
        start: DiagQpStart,
        x: &mut [f64],
    ) -> Result<(), QpFailure> {
        match DiagQp::solve(self, p, start, x) {
            Ok(_) => Ok(()),
            Err(DiagQpError::Infeasible) => Err(QpFailure::Infeasible),
            Err(_) => Err(QpFailure::NoVerdict),
        }
    }
}

/// The dense Goldfarb–Idnani solver on the diagonal shape (H = diag(d), factored in O(n);
/// each active-set change O(n²)).
#[derive(Debug, Clone)]
pub(crate) struct DenseDiagQp {
    qp: DenseQp,
    h: Vec<f64>,
    d: Vec<f64>,
}

impl DenseDiagQp {
    /// For `n` variables and up to `rows` inequality rows without allocating.
    pub fn new(n: usize, rows: usize) -> Self {
        Self {
            qp: DenseQp::new(n, rows),
            h: vec![0.0; n * n],
            d: vec![0.0; n],
        }
    }
}

impl QpSolver for DenseDiagQp {
    fn solve(
        &mut self,
        p: &DiagQpProblem<'_>,
        _start: DiagQpStart,
        x: &mut [f64],
    ) -> Result<(), QpFailure> {
        let n = self.d.len();
        if p.d.len() != n || x.len() != n {
            return Err(QpFailure::NoVerdict);
        }
        if p.d != self.d.as_slice() {
            self.d.copy_from_slice(p.d);
            for (i, v) in p.d.iter().enumerate() {
                self.h[i * n + i] = *v;
            }
        }
        self.qp
            .solve_eq(
                &self.h, p.g, p.lo, p.hi, p.eq, p.eq_rhs, p.ineq, p.ineq_rhs, x,
            )
            .map_err(|e| match e {
                DenseQpError::Infeasible => QpFailure::Infeasible,
                _ => QpFailure::NoVerdict,
            })
    }
}

/// The policy: the structured solver, then the dense one where it gives no verdict.
///
/// # Why not the dense solver alone
/// The structured solver is O(n·rows) and warm-started; the dense one is O(n²) per
/// active-set change (docs/qp.md has the figures). The dense one is kept for what the
/// structured one cannot settle.
#[derive(Debug, Clone)]
pub(crate) struct FallbackQp {
    structured: DiagQp,
    dense: DenseDiagQp,
    /// Send every solve to the dense solver (tests and benches).
    dense_only: bool,
    structured_calls: u64,
    dense_calls: u64,
}

impl FallbackQp {
    /// For `n` variables and up to `rows` rows (equality and inequality; more are refused
    /// by the structured solver and handed to the dense one, which then allocates).
    pub fn new(n: usize, rows: usize) -> Self {
        Self {
            structured: DiagQp::new(n, rows),
            dense: DenseDiagQp::new(n, rows),
            dense_only: false,
            structured_calls: 0,
            dense_calls: 0,
        }
    }

    /// Send every solve to the dense solver (to compare or time the two).
    pub fn set_dense_only(&mut self, on: bool) {
        self.dense_only = on;
    }

    /// Solves by the structured solver so far.
    #[cfg(test)]
    pub fn structured_calls(&self) -> u64 {
        self.structured_calls
    }

    /// Solves the dense solver answered so far (the structured one gave no verdict, or
    /// dense only).
    pub fn dense_calls(&self) -> u64 {
        self.dense_calls
    }
}

impl QpSolver for FallbackQp {
    fn solve(
        &mut self,
        p: &DiagQpProblem<'_>,
        start: DiagQpStart,
        x: &mut [f64],
    ) -> Result<(), QpFailure> {
        if !self.dense_only {
            self.structured_calls += 1;
            match QpSolver::solve(&mut self.structured, p, start, x) {
                Err(QpFailure::NoVerdict) => {}
                verdict => return verdict,
            }
        }
        self.dense_calls += 1;
        self.dense.solve(p, start, x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const INF: f64 = f64::INFINITY;

    /// min ½|x|² s.t. x0 + x1 = 2 (optimum (1, 1)), then with x0 ≤ 0.5 ((0.5, 1.5)):
    /// both solvers, either route of the policy.
    #[test]
    fn every_route_gives_the_same_optimum() {
        let (d, g) = ([1.0, 1.0], [0.0, 0.0]);
        let (eq, eq_rhs) = ([1.0, 1.0], [2.0]);
        for (hi, want) in [([INF, INF], [1.0, 1.0]), ([0.5, INF], [0.5, 1.5])] {
            let p = DiagQpProblem::new(&d, &g, &[-INF, -INF], &hi).with_eq(&eq, &eq_rhs);
            for dense_only in [false, true] {
                let mut qp = FallbackQp::new(2, 1);
                qp.set_dense_only(dense_only);
                let mut x = [0.0; 2];
                qp.solve(&p, DiagQpStart::Cold, &mut x).unwrap();
                for (a, b) in x.iter().zip(want) {
                    assert!((a - b).abs() < 1e-12, "{x:?} vs {want:?}");
                }
                assert_eq!(qp.dense_calls(), u64::from(dense_only));
                assert_eq!(qp.structured_calls(), u64::from(!dense_only));
            }
        }
    }

    /// A certificate of infeasibility is the answer: the dense solver is not asked.
    #[test]
    fn infeasibility_is_a_verdict() {
        let (d, g) = ([1.0], [0.0]);
        let (rows, rhs) = ([1.0, -1.0], [-1.0, -1.0]); // x ≤ −1 and x ≥ 1
        let p = DiagQpProblem::new(&d, &g, &[-INF], &[INF]).with_ineq(&rows, &rhs);
        let mut qp = FallbackQp::new(1, 2);
        let mut x = [0.0];
        assert_eq!(
            qp.solve(&p, DiagQpStart::Cold, &mut x),
            Err(QpFailure::Infeasible)
        );
        assert_eq!(qp.dense_calls(), 0);
        qp.set_dense_only(true);
        assert_eq!(
            qp.solve(&p, DiagQpStart::Cold, &mut x),
            Err(QpFailure::Infeasible)
        );
    }

    /// Where the structured solver refuses the problem short of a verdict (here: more rows
    /// than it was built for), the dense one answers it.
    #[test]
    fn no_verdict_goes_to_the_dense_solver() {
        let (d, g) = ([1.0, 1.0], [-2.0, -2.0]); // unconstrained optimum (2, 2)
        let rows = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let rhs = [1.0, 1.5, 2.0];
        let p = DiagQpProblem::new(&d, &g, &[-INF, -INF], &[INF, INF]).with_ineq(&rows, &rhs);
        let mut qp = FallbackQp::new(2, 1);
        let mut x = [0.0; 2];
        qp.solve(&p, DiagQpStart::Cold, &mut x).unwrap();
        assert_eq!(qp.dense_calls(), 1);
        // x0 ≤ 1 and x0 + x1 ≤ 2 bind: (1, 1); x1 ≤ 1.5 does not.
        assert!(
            (x[0] - 1.0).abs() < 1e-12 && (x[1] - 1.0).abs() < 1e-12,
            "{x:?}"
        );
    }
}
