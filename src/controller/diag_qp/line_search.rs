//! The exact line search of the dual ascent.
//!
//! Along a ray y + t·Δ the dual's slope is φ′(t) = Σᵢ wᵢ·xᵢ(t) − Δᵀc with w = CᵀΔ and
//! xᵢ(t) = clamp(uᵢ − t·wᵢ/dᵢ, loᵢ, hiᵢ): continuous, non-increasing and piecewise linear,
//! its slope −Σ wᵢ²/dᵢ over the variables strictly inside their bounds. A variable's
//! breakpoints are where it enters and leaves its box. The root of φ′ on [0, t_max] is the
//! exact maximiser of the dual along the ray.

/// The ray: x's unclamped values at t = 0, w = CᵀΔ, and the problem's d and bounds.
#[derive(Debug, Clone, Copy)]
pub(super) struct Ray<'a> {
    pub u: &'a [f64],
    pub w: &'a [f64],
    pub d: &'a [f64],
    pub lo: &'a [f64],
    pub hi: &'a [f64],
}

/// Where the line search stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Step {
    /// At t; `blocked` if that is t_max (a multiplier reached 0).
    To { t: f64, blocked: bool },
    /// The dual grows without bound along the ray: the primal is infeasible.
    Unbounded,
}

/// Relative size below which the asymptotic slope counts as zero (rounding).
const SLOPE_TOL: f64 = 1e-12;

impl Ray<'_> {
    /// The open interval of t on which variable i is strictly inside its box, and wᵢ²/dᵢ.
    #[inline]
    fn interval(&self, i: usize) -> (f64, f64, f64) {
        let (w, d, u) = (self.w[i], self.d[i], self.u[i]);
        // xᵢ(t) = uᵢ − t·wᵢ/dᵢ: it meets a bound at t = (uᵢ − bound)·dᵢ/wᵢ.
        let k = d / w;
        let (a, b) = if w < 0.0 {
            ((u - self.lo[i]) * k, (u - self.hi[i]) * k)
        } else {
            ((u - self.hi[i]) * k, (u - self.lo[i]) * k)
        };
        (a, b, w * w / d)
    }
}

/// The maximiser of the dual along the ray on [0, t_max]; `p0` = φ′(0) > 0, `dc` = Δᵀc
/// and `dc_abs` = Σ|Δⱼcⱼ| (for the unbounded test). Breakpoints are stored as (t, change
/// of the slope): −wᵢ²/dᵢ where variable i enters its box, +wᵢ²/dᵢ where it leaves.
/// `events` is the caller's buffer
/// (capacity 2n; sorted in place, so nothing is allocated).
pub(super) fn exact(
    ray: &Ray<'_>,
    p0: f64,
    t_max: f64,
    (dc, dc_abs): (f64, f64),
    events: &mut Vec<(f64, f64)>,
) -> Step {
    if p0.is_nan() || p0 <= 0.0 {
        return Step::To {
            t: 0.0,
            blocked: false,
        };
    }
    // First piece: slope and the first breakpoint.
    let mut s0 = 0.0;
    let mut free = 0usize;
    let mut first = f64::INFINITY;
    for i in 0..ray.w.len() {
        if ray.w[i] == 0.0 {
            continue;
        }
        let (a, b, c) = ray.interval(i);
        if a <= 0.0 && b > 0.0 {
            s0 -= c;
            free += 1;
            first = first.min(b);
        } else if a > 0.0 && a < b {
            first = first.min(a);
        }
    }
    let root = if s0 < 0.0 { p0 / -s0 } else { f64::INFINITY };
    if root <= first && root < t_max {
        return Step::To {
            t: root,
            blocked: false,
        };
    }
    if t_max <= first && t_max.is_finite() {
        return Step::To {
            t: t_max,
            blocked: true,
        };
    }
    // Walk the breakpoints before t_max in order.
    events.clear();
    for i in 0..ray.w.len() {
        if ray.w[i] == 0.0 {
            continue;
        }
        let (a, b, c) = ray.interval(i);
        if a <= 0.0 && b > 0.0 {
            if b < t_max {
                events.push((b, c));
            }
        } else if a > 0.0 && a < b && a < t_max {
            events.push((a, -c));
            if b < t_max {
                events.push((b, c));
            }
        }
    }
    events.sort_unstable_by(|x, y| x.0.total_cmp(&y.0));
    let (mut t, mut p, mut s) = (0.0, p0, s0);
    for &(te, ds) in events.iter() {
        if s < 0.0 {
            let r = t + p / -s;
            if r <= te {
                return Step::To {
                    t: r,
                    blocked: false,
                };
            }
        }
        p += s * (te - t);
        t = te;
        // The count keeps the slope exactly 0 once no variable is free (no drift).
        if ds < 0.0 {
            free += 1;
        } else {
            free = free.saturating_sub(1);
        }
        s = if free == 0 { 0.0 } else { (s + ds).min(0.0) };
        if p <= 0.0 {
            return Step::To { t, blocked: false };
        }
    }
    if s < 0.0 {
        let r = t + p / -s;
        return if r < t_max {
            Step::To {
                t: r,
                blocked: false,
            }
        } else {
            Step::To {
                t: t_max,
                blocked: true,
            }
        };
    }
    if t_max.is_finite() {
        return Step::To {
            t: t_max,
            blocked: true,
        };
    }
    // Flat beyond the last breakpoint: every variable the ray moves sits at the bound it
    // is pushed to. The slope there, computed directly, is min over the box of Δᵀ(Cx − c).
    let (mut slope, mut scale) = (-dc, dc_abs);
    for i in 0..ray.w.len() {
        let w = ray.w[i];
        if w != 0.0 {
            let bound = if w > 0.0 { ray.lo[i] } else { ray.hi[i] };
            slope += w * bound;
            scale += (w * bound).abs();
        }
    }
    if slope > SLOPE_TOL * scale {
        Step::Unbounded
    } else {
        Step::To { t, blocked: false }
    }
}
