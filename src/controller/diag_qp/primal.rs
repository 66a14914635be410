//! The primal side of the dual iterate: x(y), the rows' residuals and tolerances, and the
//! scan for violated rows.

use super::{DiagQp, DiagQpError, DiagQpProblem, Dims, ROUNDING, TOL};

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
        self.free.clear();
        for i in 0..n {
            let inv = self.inv_d[i];
            let v = -(p.g[i] + self.cty[i]) * inv;
            if !v.is_finite() {
                return Err(DiagQpError::NotFinite);
            }
            self.u[i] = v;
            let natural = p.g[i].abs() * inv;
            if v > p.lo[i] && v < p.hi[i] {
                self.x[i] = v;
                self.dinv[i] = inv;
                self.free.push(i);
                self.xs[i] = (p.g[i].abs() + self.cty_abs[i]) * inv;
                self.xn[i] = v.abs() + natural;
            } else {
                let c = v.clamp(p.lo[i], p.hi[i]);
                self.x[i] = c;
                self.dinv[i] = 0.0;
                // A bound is exact: no rounding to allow for.
                self.xs[i] = 0.0;
                self.xn[i] = c.abs() + natural;
            }
            self.xz[i] = TOL * self.xn[i] + ROUNDING * self.xs[i];
        }
        Ok(())
    }

    /// Row j's residual (C·x − c)ⱼ into `grad`, its tolerance TOL·(natural scale) +
    /// ROUNDING·(rounding scale) into `tol`; returns the residual relative to the tolerance
    /// (∞ if the tolerance is 0 and the residual not).
    pub(super) fn residual_of(
        &mut self,
        p: &DiagQpProblem<'_>,
        dims: Dims,
        j: usize,
    ) -> Result<f64, DiagQpError> {
        let n = dims.n;
        let (row, c) = p.row(j);
        let (ax, tz) = dot_and_abs(row, &self.x[..n], &self.xz[..n]);
        let tol = TOL * c.abs() + tz;
        let g = ax - c;
        if !(g.is_finite() && tol.is_finite()) {
            return Err(DiagQpError::NotFinite);
        }
        self.grad[j] = g;
        self.tol[j] = tol;
        Ok(if g == 0.0 { 0.0 } else { g / tol })
    }

    /// Row j's natural scale |cⱼ| + Σᵢ|Cⱼᵢ|·(|xᵢ| + |gᵢ|/dᵢ) and rounding scale
    /// Σᵢ|Cⱼᵢ|·(|gᵢ| + Σₖ|Cₖᵢyₖ|)/dᵢ (free variables only).
    pub(super) fn scales(&self, p: &DiagQpProblem<'_>, dims: Dims, j: usize) -> (f64, f64) {
        let n = dims.n;
        let (row, c) = p.row(j);
        let (mut scale, mut round) = (c.abs(), 0.0);
        for ((a, xn), xs) in row.iter().zip(&self.xn[..n]).zip(&self.xs[..n]) {
            scale += a.abs() * xn;
            round += a.abs() * xs;
        }
        (scale, round)
    }

    /// Row j's |residual| (from the last `residual_of`) relative to its scale, with the
    /// rounding allowance (natural + rounding scale) and strict (natural scale only); ∞ for
    /// a nonzero residual of a row whose scale is 0.
    pub(super) fn relative(&self, p: &DiagQpProblem<'_>, dims: Dims, j: usize) -> (f64, f64) {
        let g = self.grad[j].abs();
        if g == 0.0 {
            return (0.0, 0.0);
        }
        let (scale, round) = self.scales(p, dims, j);
        (g / (scale + round), g / scale)
    }

    /// The largest `relative` over the working set.
    pub(super) fn working_relative(&self, p: &DiagQpProblem<'_>, dims: Dims) -> (f64, f64) {
        self.ws.iter().fold((0.0f64, 0.0f64), |(a, s), &j| {
            let (ra, rs) = self.relative(p, dims, j);
            (a.max(ra), s.max(rs))
        })
    }

    /// Scans the inequality rows outside the working set for the most violated one
    /// (relative to its tolerance; None if every one is within its tolerance), and the
    /// largest violation relative to the tolerance (0 if none).
    pub(super) fn scan(
        &mut self,
        p: &DiagQpProblem<'_>,
        dims: Dims,
    ) -> Result<(Option<usize>, f64), DiagQpError> {
        let n = dims.n;
        let (mut best, mut worst, mut largest) = (None, 1.0, 0.0f64);
        for j in dims.pe..dims.r {
            if self.y[j] > 0.0 {
                continue;
            }
            let (row, c) = p.row(j);
            let g = dot(row, &self.x[..n]) - c;
            self.grad[j] = g;
            // A satisfied row needs no tolerance (the common case: one product per entry).
            if g > 0.0 || g.is_nan() {
                let v = self.residual_of(p, dims, j)?;
                largest = largest.max(v);
                if v > worst {
                    worst = v;
                    best = Some(j);
                }
            }
        }
        Ok((best, largest))
    }
}

/// Σ aᵢ·bᵢ with four partial sums, so the additions pipeline instead of waiting on each
/// other (the scans over every row are the solver's main cost at 128 joints).
#[inline]
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let (mut s, n) = ([0.0f64; 4], a.len().min(b.len()));
    let (a4, b4) = (a[..n].chunks_exact(4), b[..n].chunks_exact(4));
    let (ra, rb) = (a4.remainder(), b4.remainder());
    for (x, y) in a4.zip(b4) {
        for k in 0..4 {
            s[k] += x[k] * y[k];
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    (s[0] + s[1]) + (s[2] + s[3]) + tail
}

/// (Σ aᵢ·xᵢ, Σ |aᵢ|·zᵢ) in one pass, four partial sums each.
#[inline]
pub(super) fn dot_and_abs(a: &[f64], x: &[f64], z: &[f64]) -> (f64, f64) {
    let n = a.len().min(x.len()).min(z.len());
    let (mut s, mut t) = ([0.0f64; 4], [0.0f64; 4]);
    let (a4, x4, z4) = (
        a[..n].chunks_exact(4),
        x[..n].chunks_exact(4),
        z[..n].chunks_exact(4),
    );
    let (ra, rx, rz) = (a4.remainder(), x4.remainder(), z4.remainder());
    for ((p, q), r) in a4.zip(x4).zip(z4) {
        for k in 0..4 {
            s[k] += p[k] * q[k];
            t[k] += p[k].abs() * r[k];
        }
    }
    let (mut s0, mut t0) = ((s[0] + s[1]) + (s[2] + s[3]), (t[0] + t[1]) + (t[2] + t[3]));
    for ((p, q), r) in ra.iter().zip(rx).zip(rz) {
        s0 += p * q;
        t0 += p.abs() * r;
    }
    (s0, t0)
}
