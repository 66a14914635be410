//! The one boundary between the safety filter and a QP solver, so the solver can be
//! swapped: the filter states its problem in the shape every step has (a diagonal Hessian,
//! bounds, a few inequality rows) and any solver of that shape answers it.

use crate::controller::dense_qp::{DenseQp, DenseQpError};
use crate::controller::diag_qp::{DiagQp, DiagQpError, DiagQpProblem, DiagQpStart};

/// One QP of the filter:
///
/// ```text
/// minimise   ½·Σ dᵢxᵢ² + gᵀx        (every dᵢ > 0)
/// subject to lo ≤ x ≤ hi            (lo = hi fixes a variable)
///            rows·x ≤ rhs           (row-major, x.len() entries each)
/// ```
#[derive(Debug, Clone, Copy)]
pub(super) struct BarrierProblem<'a> {
    pub d: &'a [f64],
    pub g: &'a [f64],
    pub lo: &'a [f64],
    pub hi: &'a [f64],
    pub rows: &'a [f64],
    pub rhs: &'a [f64],
}

/// Why a solve gave no answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum BarrierError {
    /// The rows and bounds leave no x (a certificate, not a guess).
    Infeasible,
    /// The solver gave up (budget, degeneracy, rounding): no verdict.
    Failed,
}

/// A solver of [`BarrierProblem`]s for a fixed number of variables. Must not allocate in
/// `solve` for up to the rows it was built for.
pub(super) trait BarrierSolver: Send {
    /// The optimum into `x` (entries as `d`). `warm`: the problem is the last one with
    /// rows appended or right-hand sides changed, so its multipliers are a good start.
    fn solve(
        &mut self,
        p: &BarrierProblem<'_>,
        warm: bool,
        x: &mut [f64],
    ) -> Result<(), BarrierError>;
}

/// The exact structured solver for diagonal Hessians ([`DiagQp`]): only the rows are
/// dualised, so nothing n×n is formed (O(n·rows) per step). Where it gives no verdict
/// (residuals stalling on nearly dependent rows: the least-violating fallback's slack row
/// with rows the refinement tightened shows it), the dense Goldfarb–Idnani solver answers
/// the same problem: a primal active-set method that does not stall there.
#[derive(Debug, Clone)]
pub(super) struct DiagBarrier {
    qp: DiagQp,
    dense: DenseBarrier,
}

impl DiagBarrier {
    /// For `n` variables and up to `rows` rows (it refuses more).
    pub fn new(n: usize, rows: usize) -> Self {
        Self {
            qp: DiagQp::new(n, rows),
            dense: DenseBarrier::new(n, rows),
        }
    }
}

impl BarrierSolver for DiagBarrier {
    fn solve(
        &mut self,
        p: &BarrierProblem<'_>,
        warm: bool,
        x: &mut [f64],
    ) -> Result<(), BarrierError> {
        let problem = DiagQpProblem::new(p.d, p.g, p.lo, p.hi).with_ineq(p.rows, p.rhs);
        let start = if warm {
            DiagQpStart::Warm
        } else {
            DiagQpStart::Cold
        };
        match self.qp.solve(&problem, start, x) {
            Ok(_) => Ok(()),
            Err(DiagQpError::Infeasible) => Err(BarrierError::Infeasible),
            Err(_) => self.dense.solve(p, warm, x),
        }
    }
}

/// The dense Goldfarb–Idnani solver with H = diag(d) (the filter's first solver: the
/// structured one's fallback, and the independent reference the tests compare it with) (its diagonal fast path factors that
/// in O(n); each active-set change is O(n²)).
#[derive(Debug, Clone)]
pub(super) struct DenseBarrier {
    qp: DenseQp,
    h: Vec<f64>,
    d: Vec<f64>,
}

impl DenseBarrier {
    /// For `n` variables and up to `rows` rows without allocating.
    pub fn new(n: usize, rows: usize) -> Self {
        Self {
            qp: DenseQp::new(n, rows),
            h: vec![0.0; n * n],
            d: vec![0.0; n],
        }
    }
}

impl BarrierSolver for DenseBarrier {
    fn solve(
        &mut self,
        p: &BarrierProblem<'_>,
        _warm: bool,
        x: &mut [f64],
    ) -> Result<(), BarrierError> {
        let n = self.d.len();
        if p.d != self.d.as_slice() {
            self.d.copy_from_slice(p.d);
            for (i, v) in p.d.iter().enumerate() {
                self.h[i * n + i] = *v;
            }
        }
        self.qp
            .solve(&self.h, p.g, p.lo, p.hi, p.rows, p.rhs, x)
            .map_err(|e| match e {
                DenseQpError::Infeasible => BarrierError::Infeasible,
                _ => BarrierError::Failed,
            })
    }
}
