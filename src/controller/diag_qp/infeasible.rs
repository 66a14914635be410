//! Infeasibility: Farkas certificates.
//!
//! r = (r_E, r_A ≥ 0) proves that no x in the box satisfies the rows if
//! min over the box of rᵀ(C·x − c) = Σᵢ min(wᵢ·loᵢ, wᵢ·hiᵢ) − rᵀc > 0, w = Cᵀr (a variable
//! with wᵢ ≠ 0 and no bound on the side wᵢ pushes to makes the minimum −∞). Two sources:
//! the ray of a line search along which the dual grows without bound, and the multipliers
//! themselves, which run off along such a ray when the Newton steps never meet a piece
//! where the dual is linear: tested at every step (O(n + rows)), this catches them while
//! the rounding allowance of the residuals (which grows with the multipliers) is still far
//! too small to pass a wrong x.

use super::{DiagQp, DiagQpProblem, Dims};

/// wᵢ this small relative to its terms counts as 0.
const CERT_ZERO: f64 = 1e-12;
/// The certificate's value must exceed this fraction of its terms (a clear margin, so a
/// feasible problem is never called infeasible by rounding).
const CERT_MARGIN: f64 = 1e-9;

/// min over the box of Σᵢ wᵢxᵢ added to `value` (and its terms to `scale`); false if it is
/// −∞.
fn box_minimum(
    w: &[f64],
    w_abs: &[f64],
    lo: &[f64],
    hi: &[f64],
    value: &mut f64,
    scale: &mut f64,
) -> bool {
    for i in 0..w.len() {
        if w[i].abs() <= CERT_ZERO * w_abs[i] {
            continue;
        }
        let b = if w[i] > 0.0 { lo[i] } else { hi[i] };
        if !b.is_finite() {
            return false;
        }
        *value += w[i] * b;
        *scale += (w[i] * b).abs();
    }
    true
}

impl DiagQp {
    /// Whether the current multipliers y prove infeasibility (uses Cᵀy from `primal`); if
    /// so, they become the certificate.
    pub(super) fn multipliers_certify(&mut self, p: &DiagQpProblem<'_>, dims: Dims) -> bool {
        let Dims { n, r, .. } = dims;
        let (mut value, mut scale) = (0.0, 0.0);
        for j in 0..r {
            let yj = self.y[j];
            if yj != 0.0 {
                let c = p.row(j).1;
                value -= yj * c;
                scale += (yj * c).abs();
            }
        }
        let bounded = box_minimum(
            &self.cty[..n],
            &self.cty_abs[..n],
            p.lo,
            p.hi,
            &mut value,
            &mut scale,
        );
        if !(bounded && value > CERT_MARGIN * scale) {
            return false;
        }
        let big = self.y[..r].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for j in 0..r {
            self.cert[j] = self.y[j] / big;
        }
        self.has_cert = true;
        true
    }

    /// The last line search's ray (over the working set) as the certificate.
    pub(super) fn ray_certifies(&mut self, r: usize) {
        self.cert[..r].iter_mut().for_each(|v| *v = 0.0);
        let big = self.dw[..self.ws.len()]
            .iter()
            .fold(0.0f64, |a, v| a.max(v.abs()));
        for (k, &j) in self.ws.iter().enumerate() {
            self.cert[j] = self.dw[k] / big;
        }
        self.has_cert = true;
    }
}
