//! An exact QP solver for a diagonal Hessian, box bounds and a few general rows:
//!
//! ```text
//! minimise   ½·Σ dᵢxᵢ² + gᵀx          (every dᵢ > 0)
//! subject to lo ≤ x ≤ hi              (infinite entries are no bound)
//!            E·x = e                  (equality rows, maybe none)
//!            A·x ≤ b                  (inequality rows)
//! ```
//!
//! This is the shape of every QP a control step solves: the safety filter
//! (min ½‖q̇ − q̇_nom‖² under barrier rows and joint bounds: D = I, g = −q̇_nom) and the `qp`
//! controller with the task slack as variables (x = (q̇, δ), D = diag(1, …, 1, w, w),
//! E = [J1 I], dampers as rows, δ unbounded).
//!
//! # Method
//!
//! Only the general rows are dualised (multipliers y = (μ for E, λ ≥ 0 for A)); the bounds
//! stay inside, where a diagonal D gives the minimiser in closed form:
//! x(y) = clamp(−(g + Cᵀy)/d, lo, hi) with C = [E; A], c = [e; b]. The dual function
//! θ(y) = min over the box of the Lagrangian is concave, piecewise quadratic and C¹, with
//! ∇θ(y) = C·x(y) − c (the rows' residuals) and, on the piece where the variables F are
//! strictly inside their bounds, the Hessian −S, S = C_F·D_F⁻¹·C_Fᵀ. The solver maximises
//! θ over λ ≥ 0 with a dual active-set method in the manner of Goldfarb–Idnani, whose
//! subproblems are solved by Newton steps on θ:
//!
//! - The working set P holds the equality rows and every row with λ > 0. While some row of
//!   P has a residual above tolerance, a Newton step on P (all other multipliers fixed at
//!   0) is taken: Δ = S_P⁻¹·∇θ_P. S_P is factored by a Cholesky that detects rows
//!   dependent on earlier ones over F (duplicates, zero rows, rows whose every variable is
//!   at a bound); if the residuals are inconsistent with such a dependency, θ is linear
//!   along the dependency's null vector and that is the direction instead (Goldfarb–Idnani's
//!   "step in dual space only").
//! - Every step is followed by an exact line search on θ along the ray: θ′ along it is
//!   monotone and piecewise linear with a breakpoint wherever a variable meets or leaves a
//!   bound, so its root is found exactly (the first piece in O(n); past breakpoints, by
//!   sorting them). The step stops early where a multiplier reaches 0; that row leaves P.
//! - When P's residuals are all within tolerance, the rows outside P are scanned. None
//!   violated: optimal. Otherwise the most violated joins P, and the next step raises its
//!   multiplier, as Goldfarb–Idnani adds one constraint at a time. (Adding every violated
//!   row at once was tried: most are not active at the optimum, and the larger Newton
//!   systems and the retries cost more than the scans they save.)
//!
//! # Termination and exactness
//!
//! Every step is an ascent direction with a positive exact step, so θ strictly increases.
//! The value reached when P's residuals vanish is the maximum of θ over the multipliers of
//! P (θ is concave), which increases strictly from one such point to the next: no working
//! set recurs, and there are finitely many. Between them, each Newton step either drops a
//! row, crosses into another piece, or lands on the piece's optimum; near the optimum every
//! piece touching it has the optimum as its own maximiser (θ is C¹), so a Newton step lands
//! on it exactly. Degenerate pieces (singular S) are covered by the dual-only steps; an
//! iteration budget of 50 + 5·(n + rows) guards against rounding-level cycling.
//!
//! At the answer the bounds hold exactly, the bound multipliers (d·x + g + Cᵀy at a bound)
//! have the right sign by construction, λ ≥ 0 exactly, and every row's residual is within
//! 1e-12 of its scale |cⱼ| + Σᵢ|Cⱼᵢ|·|xᵢ|, with |xᵢ| replaced by (|gᵢ| + Σⱼ|Cⱼᵢyⱼ|)/dᵢ for a
//! free variable (the size of the terms its value cancels). [`DiagQpInfo::residual`] says
//! what was reached.
//!
//! # Infeasibility
//!
//! A primal-infeasible problem has an unbounded dual. The solver finds out when a line
//! search meets a ray along which θ grows without limit: then for that ray r (r_λ ≥ 0),
//! min over the box of rᵀ(C·x − c) > 0, a Farkas certificate that no x in the box
//! satisfies the rows. [`DiagQp::solve`] returns [`DiagQpError::Infeasible`] and
//! [`DiagQp::certificate`] gives r. An empty box (lo > hi) is [`DiagQpError::EmptyBox`].
//!
//! # Cost
//!
//! Per step O(n·|P|²) to form S, O(|P|³) to factor it, O(n·|P|) for x(y) and the ray, and
//! a scan O(n·rows) each time P's subproblem is solved. Every buffer is allocated in
//! [`DiagQp::new`]; a solve allocates nothing. Consecutive control steps are similar, so a
//! warm start ([`DiagQpStart::Warm`]) from the last multipliers usually needs one Newton
//! step and one scan.

mod direction;
mod infeasible;
mod line_search;
mod polish;
mod primal;
#[cfg(test)]
mod tests;

/// Relative tolerance of a row's residual (see the module docs for the scale).
const TOL: f64 = 1e-12;
/// Rounding allowance: the error of a free xᵢ computed from the terms it cancels,
/// relative to their size (about 45 ulps).
const ROUNDING: f64 = 1e-14;
/// Accepted, relative to the rows' scale, when Newton stalls at rounding level
/// (ill-conditioned rows).
const LOOSE_TOL: f64 = 1e-9;
/// The complementarity gap Σ|λⱼ·residualⱼ| an answer may leave, relative to the size of
/// the Lagrangian's terms. The rows' tolerances allow for the rounding of x(y), which grows
/// with the multipliers; this bound keeps an x computed from absurdly large multipliers
/// (a dual running off on an infeasible problem) from passing.
const GAP_TOL: f64 = 1e-9;
/// A gap above this has the answer polished (see `polish.rs`).
const POLISH_GAP: f64 = 1e-10;
/// Residuals (relative to the rows' scale) below which a lack of progress is rounding.
const STALL_TOL: f64 = 1e-6;
/// Steps without halving the residual before [`LOOSE_TOL`] is accepted.
const STALL_STEPS: usize = 3;
/// Working-set capacity beyond the number of variables (rows that are dependent but all
/// carry a multiplier; more than that is rounding-level degeneracy).
const EXTRA_ACTIVE: usize = 4;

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

    fn n(&self) -> usize {
        self.d.len()
    }

    /// Row `j` of C = [E; A] and its right-hand side.
    fn row(&self, j: usize) -> (&'a [f64], f64) {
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
    /// From the multipliers of the last successful solve (or of [`DiagQp::set_dual`]);
    /// row j of this problem takes the multiplier of row j of that one, rows beyond it 0.
    Warm,
}

/// Why [`DiagQp::solve`] gave no answer.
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
        /// The capacity given to [`DiagQp::new`].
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
    /// No x in the box satisfies the rows ([`DiagQp::certificate`] proves it).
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

/// The solver's workspace for up to `n_max` variables and `rows_max` rows (E and A
/// together).
///
/// # Examples
/// ```
/// use arm8r::{DiagQp, DiagQpProblem, DiagQpStart};
/// // min ½‖x − (1, 1)‖² subject to x₀ + x₁ ≤ 1 and 0 ≤ x ≤ 2: x = (0.5, 0.5).
/// let mut qp = DiagQp::new(2, 1);
/// let (d, g) = ([1.0, 1.0], [-1.0, -1.0]);
/// let (lo, hi) = ([0.0, 0.0], [2.0, 2.0]);
/// let p = DiagQpProblem::new(&d, &g, &lo, &hi).with_ineq(&[1.0, 1.0], &[1.0]);
/// let mut x = [0.0; 2];
/// let info = qp.solve(&p, DiagQpStart::Cold, &mut x).unwrap();
/// assert!((x[0] - 0.5).abs() < 1e-12 && (x[1] - 0.5).abs() < 1e-12);
/// assert!((qp.dual_ineq()[0] - 0.5).abs() < 1e-12);
/// assert_eq!(info.active_rows, 1);
/// ```
#[derive(Debug, Clone)]
pub struct DiagQp {
    n_max: usize,
    rows_max: usize,
    /// Working-set capacity (stride of `s` and `l`).
    w_max: usize,
    /// −(g + Cᵀy)/d before clamping.
    u: Vec<f64>,
    x: Vec<f64>,
    /// 1/dᵢ.
    inv_d: Vec<f64>,
    /// The variables strictly inside their bounds.
    free: Vec<usize>,
    /// The natural size of each xᵢ (|xᵢ| + |gᵢ|/dᵢ), the size of the terms it is computed
    /// from (0 at a bound), and TOL·xn + ROUNDING·xs (a row's tolerance is Σ|Cⱼᵢ|·xzᵢ).
    xn: Vec<f64>,
    xs: Vec<f64>,
    xz: Vec<f64>,
    /// 1/dᵢ for the free variables, 0 for those at a bound.
    dinv: Vec<f64>,
    /// Cᵀy and the size of its terms.
    cty: Vec<f64>,
    cty_abs: Vec<f64>,
    /// The ray Cᵀ·Δ of the line search, and the size of its terms.
    w: Vec<f64>,
    w_abs: Vec<f64>,
    /// Multipliers of [E; A], residuals C·x − c and their tolerances.
    y: Vec<f64>,
    grad: Vec<f64>,
    tol: Vec<f64>,
    /// Farkas ray of the last infeasible solve.
    cert: Vec<f64>,
    /// Working set (rows) and, per position, the step and the Cholesky workspace.
    ws: Vec<usize>,
    dw: Vec<f64>,
    s: Vec<f64>,
    l: Vec<f64>,
    dep: Vec<bool>,
    f: Vec<f64>,
    resid: Vec<f64>,
    z: Vec<f64>,
    /// Breakpoints of the line search (t, change of slope).
    events: Vec<(f64, f64)>,
    /// Shape of the last solve (for warm starts and the dual accessors).
    last_eq: usize,
    last_ineq: usize,
    has_dual: bool,
    has_cert: bool,
}

/// The dimensions of one solve.
#[derive(Debug, Clone, Copy)]
struct Dims {
    n: usize,
    pe: usize,
    r: usize,
}

impl DiagQp {
    /// A solver for up to `n_max` variables and `rows_max` rows (equality and inequality
    /// together). It allocates here and never in [`Self::solve`].
    pub fn new(n_max: usize, rows_max: usize) -> Self {
        let w_max = rows_max.min(n_max + EXTRA_ACTIVE);
        Self {
            n_max,
            rows_max,
            w_max,
            u: vec![0.0; n_max],
            x: vec![0.0; n_max],
            inv_d: vec![0.0; n_max],
            free: Vec::with_capacity(n_max),
            xn: vec![0.0; n_max],
            xs: vec![0.0; n_max],
            xz: vec![0.0; n_max],
            dinv: vec![0.0; n_max],
            w: vec![0.0; n_max],
            w_abs: vec![0.0; n_max],
            cty: vec![0.0; n_max],
            cty_abs: vec![0.0; n_max],
            y: vec![0.0; rows_max],
            grad: vec![0.0; rows_max],
            tol: vec![0.0; rows_max],
            cert: vec![0.0; rows_max],
            ws: Vec::with_capacity(w_max),
            dw: vec![0.0; w_max],
            s: vec![0.0; w_max * w_max],
            l: vec![0.0; w_max * w_max],
            dep: vec![false; w_max],
            f: vec![0.0; w_max],
            resid: vec![0.0; w_max],
            z: vec![0.0; w_max],
            events: Vec::with_capacity(2 * n_max),
            last_eq: 0,
            last_ineq: 0,
            has_dual: false,
            has_cert: false,
        }
    }

    /// Multipliers μ of the equality rows at the last solution (stationarity:
    /// D·x + g + Eᵀμ + Aᵀλ + ν = 0 with ν the bound multipliers).
    pub fn dual_eq(&self) -> &[f64] {
        if self.has_dual {
            &self.y[..self.last_eq]
        } else {
            &[]
        }
    }

    /// Multipliers λ ≥ 0 of the inequality rows at the last solution.
    pub fn dual_ineq(&self) -> &[f64] {
        if self.has_dual {
            &self.y[self.last_eq..self.last_eq + self.last_ineq]
        } else {
            &[]
        }
    }

    /// Sets the multipliers a [`DiagQpStart::Warm`] solve starts from (e.g. remapped from
    /// the last step's rows by the caller); negative λ are taken as 0.
    pub fn set_dual(&mut self, eq: &[f64], ineq: &[f64]) -> Result<(), DiagQpError> {
        if eq.len() + ineq.len() > self.rows_max {
            return Err(DiagQpError::Capacity {
                what: "rows",
                len: eq.len() + ineq.len(),
                max: self.rows_max,
            });
        }
        for (field, v) in [("eq", eq), ("ineq", ineq)] {
            if let Some(i) = v.iter().position(|a| !a.is_finite()) {
                return Err(DiagQpError::Value {
                    field,
                    index: i,
                    value: v[i],
                    reason: "a multiplier must be finite",
                });
            }
        }
        self.y[..eq.len()].copy_from_slice(eq);
        for (y, l) in self.y[eq.len()..].iter_mut().zip(ineq) {
            *y = l.max(0.0);
        }
        self.last_eq = eq.len();
        self.last_ineq = ineq.len();
        self.has_dual = true;
        Ok(())
    }

    /// After [`DiagQpError::Infeasible`]: the ray r = (r_E, r_A), r_A ≥ 0, with
    /// min over the box of rᵀ(C·x − c) > 0, which no feasible x could give.
    pub fn certificate(&self) -> Option<(&[f64], &[f64])> {
        self.has_cert.then(|| {
            (
                &self.cert[..self.last_eq],
                &self.cert[self.last_eq..self.last_eq + self.last_ineq],
            )
        })
    }

    /// Solves `problem` from `start`; the optimum goes into `x` (n entries). Allocates
    /// nothing. On an error `x` is left as it was and the stored multipliers are cleared.
    pub fn solve(
        &mut self,
        problem: &DiagQpProblem<'_>,
        start: DiagQpStart,
        x: &mut [f64],
    ) -> Result<DiagQpInfo, DiagQpError> {
        let dims = self.validate(problem, x.len())?;
        self.has_cert = false;
        self.start(dims, start);
        self.last_eq = dims.pe;
        self.last_ineq = dims.r - dims.pe;
        for (v, d) in self.inv_d.iter_mut().zip(problem.d) {
            *v = 1.0 / d;
        }
        let mut result = self.run(problem, dims);
        if start == DiagQpStart::Warm && matches!(result, Err(e) if e != DiagQpError::Infeasible) {
            // Multipliers carried over from a degenerate problem can be absurd for this one
            // (a dual optimum is not unique there): start over from zero.
            self.start(dims, DiagQpStart::Cold);
            result = self.run(problem, dims);
        }
        match result {
            Ok(_) => {
                x.copy_from_slice(&self.x[..dims.n]);
                self.has_dual = true;
            }
            Err(_) => {
                self.y[..dims.r].iter_mut().for_each(|v| *v = 0.0);
                self.has_dual = false;
            }
        }
        result
    }

    /// Checks lengths, capacities and values; the dimensions of the problem.
    fn validate(&self, p: &DiagQpProblem<'_>, x_len: usize) -> Result<Dims, DiagQpError> {
        let n = p.d.len();
        let pe = p.eq_rhs.len();
        let m = p.ineq_rhs.len();
        if n > self.n_max {
            return Err(DiagQpError::Capacity {
                what: "variables",
                len: n,
                max: self.n_max,
            });
        }
        if pe + m > self.rows_max {
            return Err(DiagQpError::Capacity {
                what: "rows",
                len: pe + m,
                max: self.rows_max,
            });
        }
        if pe > self.w_max {
            return Err(DiagQpError::TooManyActive(self.w_max));
        }
        for (field, len, expected) in [
            ("g", p.g.len(), n),
            ("lo", p.lo.len(), n),
            ("hi", p.hi.len(), n),
            ("eq", p.eq.len(), pe * n),
            ("ineq", p.ineq.len(), m * n),
            ("x", x_len, n),
        ] {
            if len != expected {
                return Err(DiagQpError::Length {
                    field,
                    len,
                    expected,
                });
            }
        }
        let finite = "must be finite";
        for i in 0..n {
            let (d, lo, hi) = (p.d[i], p.lo[i], p.hi[i]);
            if !(d > 0.0 && d.is_finite()) {
                let reason = "must be positive and finite";
                return Err(value("d", i, d, reason));
            }
            if !p.g[i].is_finite() {
                return Err(value("g", i, p.g[i], finite));
            }
            if lo.is_nan() || lo == f64::INFINITY {
                return Err(value("lo", i, lo, "must be a number below +inf"));
            }
            if hi.is_nan() || hi == f64::NEG_INFINITY {
                return Err(value("hi", i, hi, "must be a number above -inf"));
            }
            if lo > hi {
                return Err(DiagQpError::EmptyBox { index: i, lo, hi });
            }
        }
        for (field, v) in [
            ("eq", p.eq),
            ("eq_rhs", p.eq_rhs),
            ("ineq", p.ineq),
            ("ineq_rhs", p.ineq_rhs),
        ] {
            // An OR over the exponent bits, which vectorises; the culprit only on failure.
            const EXP: u64 = 0x7ff0_0000_0000_0000;
            if v.iter()
                .fold(false, |bad, a| bad | (a.to_bits() & EXP == EXP))
            {
                let i = v.iter().position(|a| !a.is_finite()).unwrap_or(0);
                return Err(value(field, i, v[i], finite));
            }
        }
        Ok(Dims { n, pe, r: pe + m })
    }

    /// The starting multipliers.
    fn start(&mut self, dims: Dims, start: DiagQpStart) {
        let Dims { pe, r, .. } = dims;
        if start == DiagQpStart::Cold || !self.has_dual {
            self.y[..r].iter_mut().for_each(|v| *v = 0.0);
            return;
        }
        // Move the last solve's inequality multipliers to this problem's layout.
        let (le, li) = (self.last_eq, self.last_ineq);
        let m = r - pe;
        let keep = li.min(m);
        if pe != le {
            self.y.copy_within(le..le + keep, pe);
        }
        self.y[pe + keep..r].iter_mut().for_each(|v| *v = 0.0);
        self.y[le.min(pe)..pe].iter_mut().for_each(|v| *v = 0.0);
    }

    /// The main loop (see the module docs).
    fn run(&mut self, p: &DiagQpProblem<'_>, dims: Dims) -> Result<DiagQpInfo, DiagQpError> {
        let Dims { n, pe, r } = dims;
        let budget = 50 + 5 * (n + r);
        let mut stall = 0usize;
        let mut frozen = 0usize;
        let mut best_inner = f64::INFINITY;
        for iteration in 0..budget {
            self.primal(p, dims)?;
            if self.multipliers_certify(p, dims) {
                return Err(DiagQpError::Infeasible);
            }
            self.ws.clear();
            // Largest residual in the working set relative to its tolerance.
            let mut inner = 0.0f64;
            for j in 0..r {
                if j < pe || self.y[j] > 0.0 {
                    if self.ws.len() == self.w_max {
                        return Err(DiagQpError::TooManyActive(self.w_max));
                    }
                    self.ws.push(j);
                    inner = inner.max(self.residual_of(p, dims, j)?.abs());
                }
            }
            // Stalled: on the same working set, the best residual has not halved for a few
            // steps (rounding).
            if inner < 0.5 * best_inner {
                best_inner = inner;
                stall = 0;
            } else {
                stall += 1;
            }
            let np = self.ws.len();
            // A stalled subproblem is as solved as it can be: the scan for violated rows
            // goes on (an infeasible problem still gets its verdict), but an answer must be
            // within LOOSE_TOL.
            let stalled = inner > 1.0
                && stall >= STALL_STEPS
                && self.working_relative(p, dims).0 <= STALL_TOL;
            let inner_done = inner <= 1.0 || stalled;
            if inner_done {
                // Stalled at rounding level: x is first computed from the working set's
                // rows directly (polished), so the scan judges the other rows by an x as
                // accurate as the rows allow, not by x(y)'s rounding.
                let polished = if stalled {
                    Some(self.polish(p, dims)?)
                } else {
                    None
                };
                let (most_violated, outside) = self.scan(p, dims)?;
                let Some(j) = most_violated else {
                    let mut residual = match polished {
                        Some((aware, _)) => aware / TOL,
                        None => inner.max(outside),
                    };
                    let (mut gap, mut sane) = self.gap(p, dims);
                    // Residuals within the rounding of x(y) can still leave a gap where
                    // large multipliers cancel: polish then.
                    if gap > POLISH_GAP && polished.is_none() {
                        residual = residual.min(self.polish(p, dims)?.0 / TOL);
                        (gap, sane) = self.gap(p, dims);
                    }
                    if residual > LOOSE_TOL / TOL || gap > GAP_TOL || !sane {
                        return Err(DiagQpError::Inaccurate((residual * TOL).max(gap)));
                    }
                    return Ok(DiagQpInfo {
                        iterations: iteration,
                        active_rows: np,
                        residual,
                        gap,
                    });
                };
                if np == self.w_max {
                    return Err(DiagQpError::TooManyActive(self.w_max));
                }
                self.add_direction(p, np, j);
            } else {
                self.inner_direction(p);
            }
            match self.line_step(p, dims)? {
                None => {
                    self.ray_certifies(r);
                    return Err(DiagQpError::Infeasible);
                }
                // Nothing moved twice running: the steps are below the multipliers' rounding
                // and the next would be the same.
                Some(step) if !step.moved => {
                    frozen += 1;
                    if frozen >= 2 {
                        return Err(DiagQpError::Inaccurate(self.working_relative(p, dims).0));
                    }
                }
                // The working set changed: a new subproblem, whose residuals start afresh.
                Some(step) if step.blocked || (inner_done && !stalled) => {
                    best_inner = f64::INFINITY;
                    stall = 0;
                    frozen = 0;
                }
                Some(_) => frozen = 0,
            }
        }
        Err(DiagQpError::MaxIterations(budget))
    }
}

fn value(field: &'static str, index: usize, value: f64, reason: &'static str) -> DiagQpError {
    DiagQpError::Value {
        field,
        index,
        value,
        reason,
    }
}
