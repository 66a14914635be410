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
//! # Termination
//!
//! Every step is an ascent direction with a positive exact step, so θ strictly increases.
//! The value reached when P's residuals vanish is the maximum of θ over the multipliers of
//! P (θ is concave), which increases strictly from one such point to the next: no working
//! set recurs, and there are finitely many. Between them, each Newton step either drops a
//! row, crosses into another piece, or lands on the piece's optimum; near the optimum every
//! piece touching it has the optimum as its own maximiser (θ is C¹), so a Newton step lands
//! on it exactly. Degenerate pieces (singular S) are covered by the dual-only steps. What
//! rounding can still do is guarded: a budget of 50 + 5·(n + rows) steps, and a stop when
//! two steps in a row change no multiplier.
//!
//! # Exactness
//!
//! At the answer the bounds hold exactly, the bound multipliers (−(d·x + g + Cᵀy) at a
//! bound) have the right sign by construction and λ ≥ 0 exactly. Each row's residual is
//! within its tolerance: 1e-12 of its natural scale |cⱼ| + Σᵢ|Cⱼᵢ|·(|xᵢ| + |gᵢ|/dᵢ), plus
//! 1e-14 of the terms its free variables cancel, Σᵢ|Cⱼᵢ|·(|gᵢ| + Σₖ|Cₖᵢyₖ|)/dᵢ (x(y) cannot
//! be computed more accurately than that). Two checks keep that allowance honest: the
//! complementarity gap Σ|λⱼ·residualⱼ| must be within 1e-9 of the Lagrangian's terms, and
//! the multipliers' terms within 1e10 of the cost's (at an optimum they are of one size
//! unless rows nearly cancel). Where large multipliers cancel (D spanning many decades,
//! rows nearly opposite), x is polished: the Newton correction of the working rows'
//! residuals is applied to x itself, not through y (`polish.rs`). An answer that still
//! misses by more than 1e-9 of the rows' scale is [`DiagQpError::Inaccurate`], never
//! returned as a solution. [`DiagQpInfo`] reports the residual and the gap reached.
//!
//! # Infeasibility
//!
//! A primal-infeasible problem has an unbounded dual. The solver finds out when a line
//! search meets a ray along which θ grows without limit, or when the multipliers
//! themselves have run off along one: then for that ray r (r_λ ≥ 0),
//! min over the box of rᵀ(C·x − c) > 0, a Farkas certificate that no x in the box
//! satisfies the rows (`infeasible.rs`). [`DiagQp::solve`] returns
//! [`DiagQpError::Infeasible`] and [`DiagQp::certificate`] gives r. An empty box (lo > hi)
//! is [`DiagQpError::EmptyBox`]. With every variable bounded the verdict is reliable (a ray
//! is linear beyond its last breakpoint). With unbounded variables in the inequality
//! rows, the certificate needs Cᵀr to vanish exactly on them, which the iterates may only
//! approach: about one infeasible problem in 200 of the random ones in the tests then ends
//! in [`DiagQpError::Inaccurate`] or [`DiagQpError::MaxIterations`] instead. (In this
//! project's QPs every variable that a row touches is bounded; only the `qp` controller's
//! slack is free, and it appears only in its equality rows.)
//!
//! # Cost
//!
//! Per step O(|F|·|P|²) to form S over the free variables, O(|P|³) to factor it, O(n·|P|)
//! for x(y) and the ray, and a scan O(n·rows) each time P's subproblem is solved (one
//! product per entry for a satisfied row). Every buffer is allocated in [`DiagQp::new`]; a
//! solve allocates nothing. Consecutive control steps are similar, so a warm start
//! ([`DiagQpStart::Warm`]) from the last multipliers usually needs one Newton step and one
//! scan; a warm start that fails (other than infeasible) is retried cold, since
//! multipliers carried over from a degenerate problem (whose dual optimum is not unique)
//! can be absurd for the next one.

mod direction;
mod infeasible;
mod line_search;
mod polish;
mod primal;
mod run;
mod setup;
#[cfg(test)]
mod tests;
mod types;

pub use types::{DiagQpError, DiagQpInfo, DiagQpProblem, DiagQpStart};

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
/// Steps without halving the residual before a subproblem counts as stalled.
const STALL_STEPS: usize = 3;
/// Working-set capacity beyond the number of variables (rows that are dependent but all
/// carry a multiplier; more than that is rounding-level degeneracy).
const EXTRA_ACTIVE: usize = 4;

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
    ///
    /// # Examples
    /// ```
    /// use arm8r::{DiagQp, DiagQpProblem, DiagQpStart};
    /// let (d, g, lo, hi) = ([1.0; 2], [-1.0; 2], [-5.0; 2], [5.0; 2]);
    /// let p = DiagQpProblem::new(&d, &g, &lo, &hi).with_ineq(&[1.0, 1.0], &[1.0]);
    /// let mut qp = DiagQp::new(2, 1);
    /// let mut x = [0.0; 2];
    /// // Started from the optimal multiplier, the solve only confirms it.
    /// qp.set_dual(&[], &[0.5]).unwrap();
    /// let info = qp.solve(&p, DiagQpStart::Warm, &mut x).unwrap();
    /// assert_eq!(info.iterations, 0);
    /// assert!((x[0] - 0.5).abs() < 1e-12);
    /// ```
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
    ///
    /// # Examples
    /// ```
    /// use arm8r::{DiagQp, DiagQpError, DiagQpProblem, DiagQpStart};
    /// // x₀ + x₁ = 3 with both in [0, 1]: no point of the box meets the row.
    /// let (d, g, lo, hi) = ([1.0; 2], [0.0; 2], [0.0; 2], [1.0; 2]);
    /// let p = DiagQpProblem::new(&d, &g, &lo, &hi).with_eq(&[1.0, 1.0], &[3.0]);
    /// let mut qp = DiagQp::new(2, 1);
    /// let mut x = [0.0; 2];
    /// assert_eq!(qp.solve(&p, DiagQpStart::Cold, &mut x), Err(DiagQpError::Infeasible));
    /// // r = (−1): min over the box of −(x₀ + x₁ − 3) = 1 > 0.
    /// let (r_eq, r_ineq) = qp.certificate().unwrap();
    /// assert!(r_eq[0] < 0.0 && r_ineq.is_empty());
    /// ```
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
}
