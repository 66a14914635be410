//! The primal side of the dual iterate: x(y), the rows' residuals and tolerances, and the
//! scan for violated rows.

use super::{DiagQp, DiagQpError, DiagQpProblem, Dims, ADD_MAX, ROUNDING, TOL};

impl DiagQp {
    /// x(y) = clamp(−(g + Cᵀy)/d, lo, hi), which variables are free, and their scales.
    pub(super) fn primal(&mut self, p: &DiagQpProblem<'_>, dims: Dims) -> Result<(), DiagQpError> {
        let n = dims.n;
        let (cty, cty_abs) = (&mut self.cty[..n], &mut self.cty_abs[..n]);
        cty.iter_mut().for_each(|v| *v = 0.0);
        cty_abs.iter_mut().for_each(|v| *v = 0.0);
        for j in 0..dims.r {
            let yj = self.y[j];
            if yj != 0.0 {
                let (row, _) = p.row(j);
                for ((c, s), a) in cty.iter_mut().zip(cty_abs.iter_mut()).zip(row) {
                    let t = a * yj;
                    *c += t;
                    *s += t.abs();
                }
            }
        }
        for i in 0..n {
            let d = p.d[i];
            let v = -(p.g[i] + self.cty[i]) / d;
            if !v.is_finite() {
                return Err(DiagQpError::NotFinite);
            }
            self.u[i] = v;
            if v > p.lo[i] && v < p.hi[i] {
                self.x[i] = v;
                self.dinv[i] = 1.0 / d;
                self.xs[i] = (p.g[i].abs() + self.cty_abs[i]) / d;
                self.xn[i] = v.abs() + p.g[i].abs() / d;
            } else {
                let c = v.clamp(p.lo[i], p.hi[i]);
                self.x[i] = c;
                self.dinv[i] = 0.0;
                // A bound is exact: no rounding to allow for.
                self.xs[i] = 0.0;
                self.xn[i] = c.abs() + p.g[i].abs() / d;
            }
        }
        Ok(())
    }

    /// Row j's residual (C·x − c)ⱼ into `grad`, its tolerance into `tol`; returns the
    /// residual relative to the tolerance (∞ if the tolerance is 0 and the residual not).
    pub(super) fn residual_of(
        &mut self,
        p: &DiagQpProblem<'_>,
        dims: Dims,
        j: usize,
    ) -> Result<f64, DiagQpError> {
        let n = dims.n;
        let (row, c) = p.row(j);
        let (mut ax, mut scale, mut round) = (0.0, c.abs(), 0.0);
        let vars = self.x[..n].iter().zip(&self.xn[..n]).zip(&self.xs[..n]);
        for (a, ((x, xn), xs)) in row.iter().zip(vars) {
            ax += a * x;
            scale += a.abs() * xn;
            round += a.abs() * xs;
        }
        let g = ax - c;
        if !(g.is_finite() && scale.is_finite() && round.is_finite()) {
            return Err(DiagQpError::NotFinite);
        }
        self.grad[j] = g;
        self.scale[j] = scale;
        self.round[j] = round;
        self.tol[j] = TOL * scale + ROUNDING * round;
        Ok(if g == 0.0 { 0.0 } else { g / self.tol[j] })
    }

    /// Scans the inequality rows outside the working set: the most violated go into
    /// `cand`; returns the largest violation relative to the rows' scale (with the rounding
    /// allowance, and strict: natural scale only; 0 if none).
    pub(super) fn scan(
        &mut self,
        p: &DiagQpProblem<'_>,
        dims: Dims,
    ) -> Result<(f64, f64), DiagQpError> {
        self.cand.clear();
        let (mut aware, mut strict) = (0.0f64, 0.0f64);
        for j in dims.pe..dims.r {
            if self.y[j] > 0.0 {
                continue;
            }
            let v = self.residual_of(p, dims, j)?;
            if v > 1.0 {
                insert_candidate(&mut self.cand, j, v);
            }
            if self.grad[j] > 0.0 {
                aware = aware.max(self.relative(j));
                strict = strict.max(self.strict(j));
            }
        }
        Ok((aware, strict))
    }

    /// |residual| of row j relative to its natural scale alone.
    pub(super) fn strict(&self, j: usize) -> f64 {
        let g = self.grad[j].abs();
        if g == 0.0 {
            0.0
        } else {
            g / self.scale[j]
        }
    }

    /// |residual| of row j relative to its scale: the row's natural scale plus the terms
    /// its free variables cancel (∞ for a nonzero residual of a row whose scale is 0).
    pub(super) fn relative(&self, j: usize) -> f64 {
        let g = self.grad[j].abs();
        if g == 0.0 {
            0.0
        } else {
            g / (self.scale[j] + self.round[j])
        }
    }
}

/// Keeps the [`ADD_MAX`] largest violations, largest first.
fn insert_candidate(cand: &mut Vec<(usize, f64)>, j: usize, v: f64) {
    let pos = cand.iter().position(|c| c.1 < v).unwrap_or(cand.len());
    if pos >= ADD_MAX {
        return;
    }
    if cand.len() == ADD_MAX {
        cand.pop();
    }
    cand.insert(pos, (j, v));
}
