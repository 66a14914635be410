//! Polishing the answer in x rather than through y.
//!
//! x(y) = −(g + Cᵀy)/d carries an error of about ε·Σⱼ|Cⱼᵢyⱼ|/dᵢ: where large multipliers
//! cancel (dᵢ small against the other variables', rows nearly opposite) that can exceed
//! 1e-12 of the rows' scale however exact y is. Where the answer's complementarity gap
//! shows it, the Newton correction δy = S⁻¹r of the working set's residuals r is applied
//! to x directly, x_F ← x_F − D_F⁻¹·C_Fᵀ·δy (the D-closest point satisfying the working
//! rows), and to y: both changes are of the size of the residuals, so their own rounding
//! is too, and stationarity holds to the rounding of its terms.

use super::{DiagQp, DiagQpError, DiagQpProblem, Dims, TOL};

/// The rows' terms in the Lagrangian may exceed the cost's by this factor, at most: beyond
/// it the multipliers are a dual running off on a (nearly) infeasible problem, and x(y) is
/// no answer even where its residuals look small.
const MULTIPLIER_RATIO: f64 = 1e10;
/// Corrections, at most (each halves the digits lost at worst; one is the rule).
const POLISH_STEPS: usize = 2;

impl DiagQp {
    /// Polishes x on the current working set while the strict residual exceeds 1e-12;
    /// returns the largest residual over all rows (violations only, for rows outside the
    /// set), with the rounding allowance and strict.
    pub(super) fn polish(
        &mut self,
        p: &DiagQpProblem<'_>,
        dims: Dims,
    ) -> Result<(f64, f64), DiagQpError> {
        let Dims { n, pe, .. } = dims;
        let mut worst = self.all_residuals(p, dims)?;
        for _ in 0..POLISH_STEPS {
            if worst.1 <= TOL || !self.direction(p, self.ws.len()) {
                break;
            }
            // The correction must keep every free variable inside its box, every variable at
            // a bound pushed there and every λ ≥ 0 (else it is no longer the same active
            // set): a correction that does not is not rounding, and is not taken.
            let w = &mut self.w[..n];
            w.iter_mut().for_each(|v| *v = 0.0);
            for k in 0..self.ws.len() {
                let (j, dk) = (self.ws[k], self.dw[k]);
                if j >= pe && self.y[j] + dk < 0.0 {
                    return Ok(worst);
                }
                for (w, a) in w.iter_mut().zip(p.row(j).0) {
                    *w += a * dk;
                }
            }
            for i in 0..n {
                let holds = if self.dinv[i] > 0.0 {
                    let v = self.x[i] - self.dinv[i] * self.w[i];
                    v >= p.lo[i] && v <= p.hi[i]
                } else {
                    // (A variable with lo = hi takes a bound multiplier of either sign.)
                    let u = -(p.g[i] + self.cty[i] + self.w[i]) / p.d[i];
                    p.lo[i] == p.hi[i]
                        || if self.x[i] == p.hi[i] {
                            u >= p.hi[i]
                        } else {
                            u <= p.lo[i]
                        }
                };
                if !holds {
                    return Ok(worst);
                }
            }
            for i in 0..n {
                self.x[i] -= self.dinv[i] * self.w[i];
                self.cty[i] += self.w[i];
            }
            for k in 0..self.ws.len() {
                self.y[self.ws[k]] += self.dw[k];
            }
            worst = self.all_residuals(p, dims)?;
        }
        Ok(worst)
    }

    /// Every row's residual at the current x; the largest relative to its scale, with the
    /// rounding allowance and strict.
    fn all_residuals(
        &mut self,
        p: &DiagQpProblem<'_>,
        dims: Dims,
    ) -> Result<(f64, f64), DiagQpError> {
        let (mut aware, mut strict) = (0.0f64, 0.0f64);
        for j in 0..dims.r {
            self.residual_of(p, dims, j)?;
            let active = j < dims.pe || self.y[j] > 0.0;
            if active || self.grad[j] > 0.0 {
                let (ra, rs) = self.relative(p, dims, j);
                aware = aware.max(ra);
                strict = strict.max(rs);
            }
        }
        Ok((aware, strict))
    }

    /// The complementarity gap Σ|yⱼ·residualⱼ| relative to the Lagrangian's terms
    /// (Σ ½dᵢxᵢ² + |gᵢxᵢ| and Σ|yⱼ|·(|cⱼ| + Σᵢ|Cⱼᵢxᵢ|)), and whether the multipliers are of
    /// a sane size: the rows' terms Σ|yⱼ|·scaleⱼ within [`MULTIPLIER_RATIO`] of the cost's
    /// (Σ ½dᵢxᵢ² + |gᵢxᵢ| + gᵢ²/dᵢ) — by duality they are of one size at an optimum, unless
    /// rows nearly cancel. Uses the residuals of the last scan.
    pub(super) fn gap(&self, p: &DiagQpProblem<'_>, dims: Dims) -> (f64, bool) {
        let n = dims.n;
        let (mut gap, mut cost, mut unforced, mut terms, mut rows) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..n {
            let (x, d, g) = (self.x[i], p.d[i], p.g[i]);
            cost += 0.5 * d * x * x + (g * x).abs();
            unforced += g * g * self.inv_d[i];
        }
        for &j in &self.ws {
            let y = self.y[j];
            if y == 0.0 {
                continue;
            }
            let (row, c) = p.row(j);
            let (mut ax, mut scale) = (0.0, 0.0);
            for ((a, x), xn) in row.iter().zip(&self.x[..n]).zip(&self.xn[..n]) {
                ax += (a * x).abs();
                scale += a.abs() * xn;
            }
            gap += (y * self.grad[j]).abs();
            terms += y.abs() * (c.abs() + ax);
            rows += y.abs() * (c.abs() + scale);
        }
        let sane = rows <= MULTIPLIER_RATIO * (cost + unforced);
        let gap = if gap == 0.0 {
            0.0
        } else {
            gap / (cost + terms)
        };
        (gap, sane)
    }
}
