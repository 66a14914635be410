//! The main loop: Newton steps on the working set, scans for violated rows, acceptance.

use super::{
    DiagQp, DiagQpError, DiagQpInfo, DiagQpProblem, Dims, GAP_TOL, LOOSE_TOL, POLISH_GAP,
    STALL_STEPS, STALL_TOL, TOL,
};

impl DiagQp {
    /// The main loop (see the module docs).
    pub(super) fn run(
        &mut self,
        p: &DiagQpProblem<'_>,
        dims: Dims,
    ) -> Result<DiagQpInfo, DiagQpError> {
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
