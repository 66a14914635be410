//! The solver's public types: the problem, where a solve starts, what it reports.

/// One QP: the diagonal Hessian `d`, the linear term `g`, the bounds and the rows.
/// Rows are stored one after another (row-major, n entries each).
#[derive(Debug, Clone, Copy)]
pub struct DiagQpProblem<'a> {
    /// Diagonal of the Hessian (n entries, each > 0 and finite).
    pub d: &'a [f64],
    /// Linear term (n).
    pub g: &'a [f64],
    /// Lower bounds (n; −∞ for none).
    pub lo: &'a [f64],
    /// Upper bounds (n; +∞ for none).
    pub hi: &'a [f64],
    /// Equality rows E (p·n).
    pub eq: &'a [f64],
    /// Their right-hand sides e (p).
    pub eq_rhs: &'a [f64],
    /// Inequality rows A (m·n).
    pub ineq: &'a [f64],
    /// Their right-hand sides b (m).
    pub ineq_rhs: &'a [f64],
}

impl<'a> DiagQpProblem<'a> {
    /// A problem with bounds only; rows are added with [`Self::with_eq`] and
    /// [`Self::with_ineq`].
    pub fn new(d: &'a [f64], g: &'a [f64], lo: &'a [f64], hi: &'a [f64]) -> Self {
        Self {
            d,
            g,
            lo,
            hi,
            eq: &[],
            eq_rhs: &[],
            ineq: &[],
            ineq_rhs: &[],
        }
    }

    /// The same problem with equality rows E·x = e.
    pub fn with_eq(self, eq: &'a [f64], eq_rhs: &'a [f64]) -> Self {
        Self { eq, eq_rhs, ..self }
    }

    /// The same problem with inequality rows A·x ≤ b.
    pub fn with_ineq(self, ineq: &'a [f64], ineq_rhs: &'a [f64]) -> Self {
        Self {
            ineq,
            ineq_rhs,
            ..self
        }
    }

    pub(super) fn n(&self) -> usize {
        self.d.len()
    }

    /// Row `j` of C = [E; A] and its right-hand side.
    pub(super) fn row(&self, j: usize) -> (&'a [f64], f64) {
        let n = self.n();
        let pe = self.eq_rhs.len();
        if j < pe {
            (&self.eq[j * n..(j + 1) * n], self.eq_rhs[j])
        } else {
            let k = j - pe;
            (&self.ineq[k * n..(k + 1) * n], self.ineq_rhs[k])
        }
    }
}

/// Where a solve starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiagQpStart {
    /// From zero multipliers (the minimiser over the box alone).
    Cold,
    /// From the multipliers of the last successful solve (or of
    /// [`DiagQp::set_dual`](super::DiagQp::set_dual)): row j of this problem takes the
    /// multiplier of row j of that one, rows beyond it 0.
    Warm,
}

/// Why [`DiagQp::solve`](super::DiagQp::solve) gave no answer.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DiagQpError {
    /// An input slice has the wrong length.
    #[error("diag QP: `{field}` has {len} entries, expected {expected}")]
    Length {
        /// The field of [`DiagQpProblem`] (or `x`).
        field: &'static str,
        /// Its length.
        len: usize,
        /// The length it should have.
        expected: usize,
    },
    /// More variables or rows than the solver was built for.
    #[error("diag QP: {len} {what}, more than the {max} this solver was built for")]
    Capacity {
        /// "variables" or "rows".
        what: &'static str,
        /// How many were given.
        len: usize,
        /// The capacity given to [`DiagQp::new`](super::DiagQp::new).
        max: usize,
    },
    /// An input entry is not allowed (NaN, infinite where it must be finite, d ≤ 0, a lower
    /// bound of +∞ or an upper bound of −∞).
    #[error("diag QP: `{field}[{index}]` = {value} is not allowed: {reason}")]
    Value {
        /// The field of [`DiagQpProblem`].
        field: &'static str,
        /// The entry's index in that slice.
        index: usize,
        /// Its value.
        value: f64,
        /// What it must be.
        reason: &'static str,
    },
    /// A variable's bounds leave it no value.
    #[error("diag QP: bounds of x[{index}] are empty: lo = {lo} > hi = {hi}")]
    EmptyBox {
        /// The variable.
        index: usize,
        /// Its lower bound.
        lo: f64,
        /// Its upper bound.
        hi: f64,
    },
    /// No x in the box satisfies the rows
    /// ([`DiagQp::certificate`](super::DiagQp::certificate) proves it).
    #[error("diag QP: infeasible, no point of the box satisfies the rows")]
    Infeasible,
    /// More rows are active at once than the working set holds (n + 4, or the row
    /// capacity): rows dependent at rounding level.
    #[error("diag QP: more than {0} rows active at once (dependent rows)")]
    TooManyActive(usize),
    /// The multipliers cannot represent a point whose residuals are within 1e-9 of the
    /// rows' scale (the value is the best reached): D spans too many decades, or active
    /// rows nearly cancel, for double precision.
    #[error("diag QP: ill-conditioned, residuals stall at {0:e} of the rows' scale")]
    Inaccurate(f64),
    /// A number overflowed (the inputs are finite but their products are not).
    #[error("diag QP: a computed value overflowed")]
    NotFinite,
    /// The iteration budget ran out (rounding-level cycling).
    #[error("diag QP: no optimum after {0} iterations")]
    MaxIterations(usize),
}

/// What a successful solve did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiagQpInfo {
    /// Steps taken (each a direction and a line search).
    pub iterations: usize,
    /// Rows with a nonzero multiplier at the optimum (equality rows included).
    pub active_rows: usize,
    /// The largest row residual (violation, for a row with λ = 0) relative to its
    /// tolerance, 1e-12 of the row's natural scale |cⱼ| + Σᵢ|Cⱼᵢ|·(|xᵢ| + |gᵢ|/dᵢ) plus 1e-14
    /// of the terms its free variables cancel: ≤ 1, or up to 1000 where Newton stalled at
    /// rounding level on ill-conditioned rows and the answer was polished.
    pub residual: f64,
    /// The complementarity gap Σ|yⱼ·residualⱼ| relative to the Lagrangian's terms
    /// (≤ 1e-9).
    pub gap: f64,
}
