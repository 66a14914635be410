//! Directions of the dual ascent over the working set, and the step along them.
//!
//! S = C_W·D_F⁻¹·C_Wᵀ (W: the working set's rows, F: the free variables) is factored by a
//! Cholesky that skips every row dependent on the earlier ones (its pivot vanishes). With
//! B the independent rows, the Newton step is Δ_B = S_BB⁻¹·∇θ_B, Δ = 0 elsewhere, exact if
//! ∇θ lies in S's range. A dependent row k has the null vector z (z_k = 1,
//! z_B = −S_BB⁻¹·S_Bk, C_Wᵀz = 0 over F); ∇θᵀz ≠ 0 means θ is linear along z on this
//! piece, and ±z is the direction: it changes no free variable and moves the multipliers
//! until a bound multiplier vanishes (a variable is released) or a λ reaches 0.

use super::line_search::{self, Ray, Step};
use super::{DiagQp, DiagQpError, DiagQpProblem, Dims};

/// A pivot below this fraction of its diagonal marks a dependent row (an angle of 1e-5
/// rad between the row and the span of the earlier ones, over the free variables).
const DEP_TOL: f64 = 1e-10;
/// An entry of CᵀΔ this small relative to its terms is rounding: set to 0, so exact
/// cancellations (a null direction, duplicate rows) leave no spurious breakpoints.
const ZERO_TOL: f64 = 1e-11;

/// `v`, or 0 if it is rounding relative to the terms it was summed from (`size`): an
/// exact cancellation (a row parallel to another, a null vector with no part on some row)
/// must not leave a tiny negative step that blocks the line search at a huge t.
fn rounded(v: f64, size: f64) -> f64 {
    if v.abs() <= ZERO_TOL * size {
        0.0
    } else {
        v
    }
}

/// What a line step did.
#[derive(Debug, Clone, Copy)]
pub(super) struct Stepped {
    /// A multiplier reached 0: its row left the working set.
    pub blocked: bool,
    /// Some multiplier changed at all (not so when the step is below their rounding).
    pub moved: bool,
}

impl DiagQp {
    /// The step on the working set as it is (every row has λ > 0 or is an equality).
    pub(super) fn inner_direction(&mut self, p: &DiagQpProblem<'_>) {
        self.direction(p, self.ws.len());
        self.ensure_ascent();
    }

    /// The working set's first `np` rows are solved; adds the most violated row `j` and
    /// finds a step that raises its multiplier from 0. With the others' residuals at 0 the
    /// Newton step does (Δⱼ = ∇θⱼ·(S⁻¹)ⱼⱼ > 0); should rounding say otherwise, the step is
    /// eⱼ itself.
    pub(super) fn add_direction(&mut self, p: &DiagQpProblem<'_>, np: usize, j: usize) {
        self.ws.push(j);
        self.direction(p, np);
        if self.dw[np] < 0.0 {
            self.dw[..np].iter_mut().for_each(|v| *v = 0.0);
            self.dw[np] = 1.0;
        }
        self.ensure_ascent();
    }

    /// If rounding made the step no ascent, the gradient itself (still raising every new
    /// row's multiplier: their residuals are positive).
    fn ensure_ascent(&mut self) {
        let nw = self.ws.len();
        let p0: f64 = (0..nw).map(|k| self.dw[k] * self.grad[self.ws[k]]).sum();
        if !(p0 > 0.0 && p0.is_finite()) {
            for k in 0..nw {
                self.dw[k] = self.grad[self.ws[k]];
            }
        }
    }

    /// The Newton or null direction over the working set into `dw` (true: Newton);
    /// positions `np..` hold rows whose multiplier is 0 and may only rise.
    pub(super) fn direction(&mut self, p: &DiagQpProblem<'_>, np: usize) -> bool {
        let nw = self.ws.len();
        let wm = self.w_max;
        // Over the free variables only (the others contribute nothing).
        for k in 0..nw {
            let rk = p.row(self.ws[k]).0;
            for l in 0..=k {
                let rl = p.row(self.ws[l]).0;
                let mut v = 0.0;
                for &i in &self.free {
                    v += rk[i] * rl[i] * self.dinv[i];
                }
                self.s[k * wm + l] = v;
            }
        }
        self.factor(nw);
        // Forward substitution; a dependent row's leftover is its inconsistency ∇θᵀz.
        for k in 0..nw {
            let mut v = self.grad[self.ws[k]];
            for l in 0..k {
                v -= self.l[k * wm + l] * self.f[l];
            }
            if self.dep[k] {
                self.resid[k] = v;
                self.f[k] = 0.0;
            } else {
                self.f[k] = v / self.l[k * wm + k];
            }
        }
        if self.null_direction(nw, np) {
            return false;
        }
        for k in (0..nw).rev() {
            if self.dep[k] {
                self.dw[k] = 0.0;
                continue;
            }
            let (mut v, mut size) = (self.f[k], self.f[k].abs());
            for l in k + 1..nw {
                let t = self.l[l * wm + k] * self.dw[l];
                v -= t;
                size += t.abs();
            }
            self.dw[k] = rounded(v, size) / self.l[k * wm + k];
        }
        true
    }

    /// Cholesky of S (lower triangle in `s`) into `l`, skipping dependent rows.
    fn factor(&mut self, nw: usize) {
        let wm = self.w_max;
        for k in 0..nw {
            for l in 0..k {
                if self.dep[l] {
                    self.l[k * wm + l] = 0.0;
                    continue;
                }
                let mut v = self.s[k * wm + l];
                let mut size = v.abs();
                for q in 0..l {
                    let t = self.l[k * wm + q] * self.l[l * wm + q];
                    v -= t;
                    size += t.abs();
                }
                self.l[k * wm + l] = rounded(v, size) / self.l[l * wm + l];
            }
            let skk = self.s[k * wm + k];
            let mut piv = skk;
            for l in 0..k {
                piv -= self.l[k * wm + l] * self.l[k * wm + l];
            }
            // (A zero or NaN diagonal is dependent too.)
            self.dep[k] = skk.is_nan() || skk <= 0.0 || piv <= DEP_TOL * skk;
            self.l[k * wm + k] = if self.dep[k] { 0.0 } else { piv.sqrt() };
        }
    }

    /// Picks the dependent row whose inconsistency is largest relative to its tolerance
    /// (and whose null vector lowers no multiplier at 0); writes ±z into `dw`.
    fn null_direction(&mut self, nw: usize, np: usize) -> bool {
        let wm = self.w_max;
        let mut best = 0.0;
        let mut chosen = usize::MAX;
        for k in 0..nw {
            let r = self.resid[k];
            if !self.dep[k] || r.abs() <= self.tol[self.ws[k]] || (k >= np && r < 0.0) {
                continue;
            }
            // Lᵀ·z_B = −L_k,B over the independent rows before k.
            self.z[k] = 1.0;
            for l in (0..k).rev() {
                if self.dep[l] {
                    self.z[l] = 0.0;
                    continue;
                }
                let mut v = -self.l[k * wm + l];
                let mut size = v.abs();
                for q in l + 1..k {
                    let t = self.l[q * wm + l] * self.z[q];
                    v -= t;
                    size += t.abs();
                }
                self.z[l] = rounded(v, size) / self.l[l * wm + l];
            }
            let sign = r.signum();
            let tz: f64 = (0..=k)
                .map(|l| self.z[l].abs() * self.tol[self.ws[l]])
                .sum();
            let lowers = (np..k).any(|l| sign * self.z[l] < 0.0);
            if r.abs() <= tz || lowers || r.abs() / tz <= best {
                continue;
            }
            best = r.abs() / tz;
            chosen = k;
            for l in 0..nw {
                self.dw[l] = if l <= k { sign * self.z[l] } else { 0.0 };
            }
        }
        chosen != usize::MAX
    }

    /// The exact line search along `dw` and the step taken, or None if the ray is unbounded
    /// (infeasible).
    pub(super) fn line_step(
        &mut self,
        p: &DiagQpProblem<'_>,
        dims: Dims,
    ) -> Result<Option<Stepped>, DiagQpError> {
        let Dims { n, pe, .. } = dims;
        let nw = self.ws.len();
        let (w, w_abs) = (&mut self.w[..n], &mut self.w_abs[..n]);
        w.iter_mut().for_each(|v| *v = 0.0);
        w_abs.iter_mut().for_each(|v| *v = 0.0);
        let (mut dc, mut dc_abs, mut p0) = (0.0, 0.0, 0.0);
        let mut t_max = f64::INFINITY;
        let mut block = usize::MAX;
        for k in 0..nw {
            let dk = self.dw[k];
            let j = self.ws[k];
            if dk == 0.0 {
                continue;
            }
            let (row, c) = p.row(j);
            for ((w, wa), a) in w.iter_mut().zip(w_abs.iter_mut()).zip(row) {
                let t = a * dk;
                *w += t;
                *wa += t.abs();
            }
            dc += c * dk;
            dc_abs += (c * dk).abs();
            p0 += dk * self.grad[j];
            if j >= pe && dk < 0.0 {
                let t = self.y[j] / -dk;
                if t < t_max {
                    t_max = t;
                    block = j;
                }
            }
        }
        for (w, wa) in w.iter_mut().zip(w_abs.iter()) {
            if w.abs() <= ZERO_TOL * wa {
                *w = 0.0;
            }
        }
        if !(p0.is_finite() && dc.is_finite()) {
            return Err(DiagQpError::NotFinite);
        }
        let ray = Ray {
            u: &self.u[..n],
            w: &self.w[..n],
            d: p.d,
            lo: p.lo,
            hi: p.hi,
        };
        let (t, blocked) = match line_search::exact(&ray, p0, t_max, (dc, dc_abs), &mut self.events)
        {
            Step::To { t, blocked } => (t, blocked),
            Step::Unbounded => return Ok(None),
        };
        if !t.is_finite() {
            return Err(DiagQpError::NotFinite);
        }
        let mut moved = false;
        for k in 0..nw {
            let j = self.ws[k];
            let v = self.y[j] + t * self.dw[k];
            let v = if j >= pe { v.max(0.0) } else { v };
            moved |= v != self.y[j];
            self.y[j] = v;
        }
        if blocked && block != usize::MAX {
            moved |= self.y[block] != 0.0;
            self.y[block] = 0.0;
        }
        Ok(Some(Stepped { blocked, moved }))
    }
}
