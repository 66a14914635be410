//! Before the iteration: checking the problem, and the starting multipliers.

use super::{DiagQp, DiagQpError, DiagQpProblem, DiagQpStart, Dims};

impl DiagQp {
    /// Checks lengths, capacities and values; the dimensions of the problem.
    pub(super) fn validate(
        &self,
        p: &DiagQpProblem<'_>,
        x_len: usize,
    ) -> Result<Dims, DiagQpError> {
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
    pub(super) fn start(&mut self, dims: Dims, start: DiagQpStart) {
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
}

fn value(field: &'static str, index: usize, value: f64, reason: &'static str) -> DiagQpError {
    DiagQpError::Value {
        field,
        index,
        value,
        reason,
    }
}
