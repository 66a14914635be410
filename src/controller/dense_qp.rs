//! A small dense QP solver: the dual active-set method of Goldfarb & Idnani (1983).
//!
//! ```text
//! minimise   ½·xᵀHx + gᵀx
//! subject to lo ≤ x ≤ hi          (box; infinite entries are no bound)
//!            e_kᵀx = c_k          (equality rows, [`DenseQp::solve_eq`])
//!            a_kᵀx ≤ b_k          (general rows)
//! ```
//!
//! H must be symmetric positive definite. The method starts from the unconstrained
//! optimum −H⁻¹g (dual feasible), makes the equality rows active first (a full step each,
//! either sign; they are never dropped, as in Goldfarb & Idnani's own treatment), then
//! adds the most violated constraint at a time, dropping active inequalities whose
//! multiplier would turn negative, until the primal iterate is feasible:
//! every iterate is the optimum over its active set, so the answer is the QP's optimum up
//! to rounding. It keeps J with JJᵀ = H⁻¹ and an upper-triangular R with JᵀN = [R; 0]
//! (N: the active normals), updated by Givens rotations on every change of the active set.
//!
//! Cost: one Cholesky factorisation and inverse (n³/3), then O(n²) per active-set change.
//! Every buffer is allocated in [`DenseQp::new`] for n variables and grows only if more
//! rows than planned are given.

/// Why [`DenseQp::solve`] gave no answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DenseQpError {
    /// H is not (numerically) positive definite.
    NotPositiveDefinite,
    /// No step in primal or dual space: the constraints are infeasible.
    Infeasible,
    /// A constraint to add is linearly dependent on the active ones (numerically).
    Degenerate,
    /// The iteration budget ran out.
    MaxIterations,
    /// A non-finite number appeared.
    NotFinite,
}

/// Workspace of the solver for `n` variables.
#[derive(Debug, Clone)]
pub struct DenseQp {
    n: usize,
    /// Cholesky factor L of H (row-major, lower).
    l: Vec<f64>,
    /// J (row-major n×n).
    j: Vec<f64>,
    /// R (row-major n×n, upper; the leading iq×iq block is used).
    r: Vec<f64>,
    d: Vec<f64>,
    z: Vec<f64>,
    np: Vec<f64>,
    /// R⁻¹d over the active set.
    rv: Vec<f64>,
    /// Multipliers of the active set, then of the constraint being added.
    u: Vec<f64>,
    /// Active constraints (indices: 0..n upper bounds, n..2n lower bounds, then rows).
    active: Vec<usize>,
    is_active: Vec<bool>,
    /// Active-set changes of the last solve.
    iterations: usize,
}

/// Relative tolerance of a constraint's violation.
const FEASIBILITY_TOL: f64 = 1e-12;

impl DenseQp {
    /// A solver for `n` variables and up to `rows` general rows without reallocation.
    pub fn new(n: usize, rows: usize) -> Self {
        Self {
            n,
            l: vec![0.0; n * n],
            j: vec![0.0; n * n],
            r: vec![0.0; n * n],
            d: vec![0.0; n],
            z: vec![0.0; n],
            np: vec![0.0; n],
            rv: vec![0.0; n + 1],
            u: vec![0.0; n + 1],
            active: Vec::with_capacity(n + 1),
            is_active: vec![false; 2 * n + rows],
            iterations: 0,
        }
    }

    /// Active-set changes (additions and drops) of the last solve.
    #[cfg(test)]
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// The constraints active at the last solution (0..n upper bounds, n..2n lower bounds,
    /// 2n + k row k).
    #[cfg(test)]
    pub fn active(&self) -> &[usize] {
        &self.active
    }

    /// Solves the QP; `h` is n×n row-major (only its lower triangle is read), `rows` holds
    /// the general rows a_k one after another (k rows of n), `b` their right-hand sides.
    /// The optimum goes into `x`. (The project solves through `solve_eq`; this is the
    /// tests' inequality-only form.)
    #[cfg(test)]
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        h: &[f64],
        g: &[f64],
        lo: &[f64],
        hi: &[f64],
        rows: &[f64],
        b: &[f64],
        x: &mut [f64],
    ) -> Result<(), DenseQpError> {
        self.solve_eq(h, g, lo, hi, &[], &[], rows, b, x)
    }

    /// [`Self::solve`] with equality rows too: `eq` holds e_k one after another, `eq_rhs`
    /// their right-hand sides. Equality rows that depend on each other (numerically) are
    /// [`DenseQpError::Degenerate`], not a verdict.
    #[allow(clippy::too_many_arguments)]
    pub fn solve_eq(
        &mut self,
        h: &[f64],
        g: &[f64],
        lo: &[f64],
        hi: &[f64],
        eq: &[f64],
        eq_rhs: &[f64],
        rows: &[f64],
        b: &[f64],
        x: &mut [f64],
    ) -> Result<(), DenseQpError> {
        let n = self.n;
        let nr = b.len();
        debug_assert!(h.len() == n * n && g.len() == n && x.len() == n);
        debug_assert!(lo.len() == n && hi.len() == n && rows.len() == nr * n);
        debug_assert!(eq.len() == eq_rhs.len() * n);
        let m = 2 * n + nr;
        self.is_active.clear();
        self.is_active.resize(m, false);
        self.active.clear();
        self.iterations = 0;
        self.factor(h)?;
        // x = −JJᵀg.
        for c in 0..n {
            self.d[c] = (0..n).map(|k| self.j[k * n + c] * g[k]).sum();
        }
        for (k, xk) in x.iter_mut().enumerate() {
            *xk = -(0..n).map(|c| self.j[k * n + c] * self.d[c]).sum::<f64>();
        }
        let budget = 4 * (m + n) + 20;
        let mut iq = 0usize;
        let mut r_norm = 1.0f64;
        // The equality rows, each in the rows' form (n⁺ = −e, slack c − eᵀx): a full step
        // onto it whatever its sign. Nothing else is active yet, so no step is partial.
        for (k, c) in eq_rhs.iter().enumerate() {
            if iq >= n {
                return Err(DenseQpError::Degenerate);
            }
            let row = &eq[k * n..(k + 1) * n];
            for (v, a) in self.np.iter_mut().zip(row) {
                *v = -a;
            }
            let s = c - row.iter().zip(x.iter()).map(|(a, v)| a * v).sum::<f64>();
            self.directions(iq);
            let zz: f64 = self.z.iter().map(|v| v * v).sum();
            let zn: f64 = self.z.iter().zip(&self.np).map(|(a, b)| a * b).sum();
            if !(zz > f64::EPSILON * f64::EPSILON && zn > 0.0) {
                // In the span of the equalities before it (or a zero row).
                return Err(DenseQpError::Degenerate);
            }
            let t = -s / zn;
            for (xk, zk) in x.iter_mut().zip(&self.z) {
                *xk += t * zk;
            }
            for k in 0..iq {
                self.u[k] -= t * self.rv[k];
            }
            self.u[iq] = t;
            if !self.add(&mut iq, &mut r_norm) {
                return Err(DenseQpError::Degenerate);
            }
            self.active.push(m + k);
        }
        // The equalities hold the first `meq` places of the active set for good.
        let meq = iq;
        loop {
            // Step 1: the most violated inactive constraint (scaled by its size).
            let mut p = usize::MAX;
            let mut worst = 0.0;
            for c in 0..m {
                if self.is_active[c] {
                    continue;
                }
                let (s, scale) = slack(c, n, lo, hi, rows, b, x);
                if s < -FEASIBILITY_TOL * scale {
                    let v = s / scale;
                    if v < worst {
                        worst = v;
                        p = c;
                    }
                }
            }
            if p == usize::MAX {
                return if x.iter().all(|v| v.is_finite()) {
                    Ok(())
                } else {
                    Err(DenseQpError::NotFinite)
                };
            }
            self.normal(p, rows);
            let mut sp = slack(p, n, lo, hi, rows, b, x).0;
            self.u[iq] = 0.0;
            loop {
                self.iterations += 1;
                if self.iterations > budget {
                    return Err(DenseQpError::MaxIterations);
                }
                self.directions(iq);
                // Step 2b: partial (dual) step t1 (an equality is never dropped), full
                // (primal) step t2.
                let mut t1 = f64::INFINITY;
                let mut drop = usize::MAX;
                for k in meq..iq {
                    if self.rv[k] > 0.0 {
                        let t = self.u[k] / self.rv[k];
                        if t < t1 {
                            t1 = t;
                            drop = k;
                        }
                    }
                }
                let zz: f64 = self.z.iter().map(|v| v * v).sum();
                let mut t2 = f64::INFINITY;
                if zz > f64::EPSILON * f64::EPSILON {
                    let zn: f64 = self.z.iter().zip(&self.np).map(|(a, b)| a * b).sum();
                    // zᵀn⁺ = ‖J₂ᵀn⁺‖² > 0; a non-positive value is rounding.
                    if zn > 0.0 {
                        t2 = -sp / zn;
                        if t2 < 0.0 {
                            t2 = 0.0;
                        }
                    }
                }
                let t = t1.min(t2);
                if !t.is_finite() {
                    return Err(if t.is_nan() {
                        DenseQpError::NotFinite
                    } else {
                        DenseQpError::Infeasible
                    });
                }
                for k in 0..iq {
                    self.u[k] -= t * self.rv[k];
                }
                self.u[iq] += t;
                if t2.is_infinite() {
                    // Step in dual space only.
                    self.delete(drop, &mut iq);
                    continue;
                }
                for (xk, zk) in x.iter_mut().zip(&self.z) {
                    *xk += t * zk;
                }
                if t2 <= t1 {
                    // Full step: p becomes active.
                    if !self.add(&mut iq, &mut r_norm) {
                        return Err(DenseQpError::Degenerate);
                    }
                    self.active.push(p);
                    self.is_active[p] = true;
                    break;
                }
                // Partial step: drop the blocking constraint, then try p again.
                self.delete(drop, &mut iq);
                sp = slack(p, n, lo, hi, rows, b, x).0;
            }
        }
    }

    /// Step 2a for the normal in `np` with `iq` constraints active: the primal direction
    /// z = J₂J₂ᵀn⁺, the dual direction r = R⁻¹J₁ᵀn⁺ (into `rv`), d = Jᵀn⁺.
    fn directions(&mut self, iq: usize) {
        let n = self.n;
        for c in 0..n {
            self.d[c] = (0..n).map(|k| self.j[k * n + c] * self.np[k]).sum();
        }
        for k in 0..n {
            self.z[k] = (iq..n).map(|c| self.j[k * n + c] * self.d[c]).sum();
        }
        for i in (0..iq).rev() {
            let s: f64 = (i + 1..iq).map(|c| self.r[i * n + c] * self.rv[c]).sum();
            self.rv[i] = (self.d[i] - s) / self.r[i * n + i];
        }
    }

    /// H = LLᵀ, then J = L⁻ᵀ (upper triangular). A diagonal H (the safety filter's) is
    /// factored in O(n) past the check, instead of n³/3.
    fn factor(&mut self, h: &[f64]) -> Result<(), DenseQpError> {
        let n = self.n;
        let diagonal = (0..n).all(|i| h[i * n..i * n + i].iter().all(|v| *v == 0.0));
        if diagonal {
            self.j.iter_mut().for_each(|v| *v = 0.0);
            self.r.iter_mut().for_each(|v| *v = 0.0);
            for i in 0..n {
                let d = h[i * n + i];
                if !(d > 0.0 && d.is_finite()) {
                    return Err(DenseQpError::NotPositiveDefinite);
                }
                self.l[i * n + i] = d.sqrt();
                self.j[i * n + i] = 1.0 / d.sqrt();
            }
            return Ok(());
        }
        for i in 0..n {
            for c in 0..=i {
                let s = h[i * n + c]
                    - (0..c)
                        .map(|k| self.l[i * n + k] * self.l[c * n + k])
                        .sum::<f64>();
                if i == c {
                    if !(s > 0.0 && s.is_finite()) {
                        return Err(DenseQpError::NotPositiveDefinite);
                    }
                    self.l[i * n + i] = s.sqrt();
                } else {
                    self.l[i * n + c] = s / self.l[c * n + c];
                }
            }
        }
        self.j.iter_mut().for_each(|v| *v = 0.0);
        self.r.iter_mut().for_each(|v| *v = 0.0);
        // Column i of L⁻¹ (rows k ≥ i) is row i of J.
        for i in 0..n {
            for k in i..n {
                let e = if k == i { 1.0 } else { 0.0 };
                let s: f64 = (i..k).map(|p| self.l[k * n + p] * self.j[i * n + p]).sum();
                self.j[i * n + k] = (e - s) / self.l[k * n + k];
            }
        }
        Ok(())
    }

    /// n⁺ = the normal of constraint `c` in the form n⁺ᵀx + c₀ ≥ 0.
    fn normal(&mut self, c: usize, rows: &[f64]) {
        let n = self.n;
        self.np.iter_mut().for_each(|v| *v = 0.0);
        if c < n {
            self.np[c] = -1.0;
        } else if c < 2 * n {
            self.np[c - n] = 1.0;
        } else {
            let k = c - 2 * n;
            for (v, a) in self.np.iter_mut().zip(&rows[k * n..(k + 1) * n]) {
                *v = -a;
            }
        }
    }

    /// Rotates d (= Jᵀn⁺) into its first iq + 1 entries and appends them to R.
    fn add(&mut self, iq: &mut usize, r_norm: &mut f64) -> bool {
        let n = self.n;
        for c in (*iq + 1..n).rev() {
            let (a, b) = (self.d[c - 1], self.d[c]);
            if b == 0.0 {
                continue;
            }
            let h = a.hypot(b);
            let (cs, sn) = (a / h, b / h);
            self.d[c - 1] = h;
            self.d[c] = 0.0;
            for k in 0..n {
                let (p, q) = (self.j[k * n + c - 1], self.j[k * n + c]);
                self.j[k * n + c - 1] = cs * p + sn * q;
                self.j[k * n + c] = -sn * p + cs * q;
            }
        }
        for i in 0..=*iq {
            self.r[i * n + *iq] = self.d[i];
        }
        *iq += 1;
        let diag = self.d[*iq - 1].abs();
        if diag <= f64::EPSILON * *r_norm || *iq > n {
            *iq -= 1;
            return false;
        }
        *r_norm = r_norm.max(diag);
        true
    }

    /// Removes the active constraint at position `k` and restores R's triangle.
    fn delete(&mut self, k: usize, iq: &mut usize) {
        let n = self.n;
        let c = self.active.remove(k);
        self.is_active[c] = false;
        for i in k..*iq - 1 {
            self.u[i] = self.u[i + 1];
            for row in 0..n {
                self.r[row * n + i] = self.r[row * n + i + 1];
            }
        }
        self.u[*iq - 1] = self.u[*iq];
        self.u[*iq] = 0.0;
        for row in 0..n {
            self.r[row * n + *iq - 1] = 0.0;
        }
        *iq -= 1;
        for c in k..*iq {
            let (a, b) = (self.r[c * n + c], self.r[(c + 1) * n + c]);
            if b == 0.0 {
                continue;
            }
            let h = a.hypot(b);
            let (cs, sn) = (a / h, b / h);
            self.r[c * n + c] = h;
            self.r[(c + 1) * n + c] = 0.0;
            for col in c + 1..*iq {
                let (p, q) = (self.r[c * n + col], self.r[(c + 1) * n + col]);
                self.r[c * n + col] = cs * p + sn * q;
                self.r[(c + 1) * n + col] = -sn * p + cs * q;
            }
            for row in 0..n {
                let (p, q) = (self.j[row * n + c], self.j[row * n + c + 1]);
                self.j[row * n + c] = cs * p + sn * q;
                self.j[row * n + c + 1] = -sn * p + cs * q;
            }
        }
    }
}

/// Slack of constraint `c` (≥ 0: satisfied) and the scale its tolerance is relative to.
fn slack(
    c: usize,
    n: usize,
    lo: &[f64],
    hi: &[f64],
    rows: &[f64],
    b: &[f64],
    x: &[f64],
) -> (f64, f64) {
    if c < n {
        if hi[c].is_finite() {
            (hi[c] - x[c], 1.0 + hi[c].abs())
        } else {
            (f64::INFINITY, 1.0)
        }
    } else if c < 2 * n {
        let i = c - n;
        if lo[i].is_finite() {
            (x[i] - lo[i], 1.0 + lo[i].abs())
        } else {
            (f64::INFINITY, 1.0)
        }
    } else {
        let k = c - 2 * n;
        let row = &rows[k * n..(k + 1) * n];
        let ax: f64 = row.iter().zip(x).map(|(a, v)| a * v).sum();
        let norm: f64 = row.iter().map(|a| a * a).sum::<f64>().sqrt();
        (b[k] - ax, 1.0 + b[k].abs() + norm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_only_is_a_clamp_for_a_diagonal_cost() {
        let n = 3;
        let mut qp = DenseQp::new(n, 0);
        let h = [2.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 4.0];
        let g = [-4.0, 3.0, -1.0]; // unconstrained optimum (2, −3, 0.25)
        let lo = [-1.0, -1.0, f64::NEG_INFINITY];
        let hi = [1.0, 1.0, f64::INFINITY];
        let mut x = [0.0; 3];
        qp.solve(&h, &g, &lo, &hi, &[], &[], &mut x).unwrap();
        assert!((x[0] - 1.0).abs() < 1e-12 && (x[1] + 1.0).abs() < 1e-12);
        assert!((x[2] - 0.25).abs() < 1e-12);
        assert_eq!(qp.active().len(), 2);
        assert_eq!(qp.iterations(), 2);
    }

    #[test]
    fn infeasible_rows_are_reported() {
        let mut qp = DenseQp::new(1, 2);
        let inf = f64::INFINITY;
        let mut x = [0.0];
        // x ≤ −1 and −x ≤ −1 (x ≥ 1).
        let r = qp.solve(
            &[1.0],
            &[0.0],
            &[-inf],
            &[inf],
            &[1.0, -1.0],
            &[-1.0, -1.0],
            &mut x,
        );
        assert_eq!(r, Err(DenseQpError::Infeasible));
    }
}
