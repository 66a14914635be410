//! Number formatting and drawing primitives of the SVG: trimmed decimals, XML escaping,
//! grid spacing and tick labels, the tool's star.

use nalgebra::Vector2;

/// Formats numbers with a fixed number of decimals, trailing zeros trimmed.
pub(super) struct Num {
    pub(super) decimals: usize,
}

impl Num {
    /// Enough decimals to resolve a tenth of a pixel at `units_per_px`.
    pub(super) fn for_resolution(units_per_px: f64) -> Self {
        let d = (-(units_per_px * 0.1).log10()).ceil();
        Self {
            decimals: if d.is_finite() {
                d.clamp(0.0, 9.0) as usize
            } else {
                3
            },
        }
    }

    /// `v` as text; never `NaN` or `inf` (non-finite values are written as 0).
    pub(super) fn f(&self, v: f64) -> String {
        let v = if v.is_finite() { v } else { 0.0 };
        let s = format!("{:.*}", self.decimals, v);
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        if s == "-0" {
            "0".into()
        } else {
            s
        }
    }

    /// A point as `x,y`.
    pub(super) fn pt(&self, p: Vector2<f64>) -> String {
        format!("{},{}", self.f(p.x), self.f(p.y))
    }
}

/// A round grid spacing (1, 2 or 5 × 10^k) giving about `target` cells over `extent`.
pub(crate) fn nice_step(extent: f64, target: f64) -> f64 {
    let raw = (extent / target).max(1e-9);
    let pow = 10f64.powf(raw.log10().floor());
    let m = raw / pow;
    let m = if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    };
    m * pow
}

/// Tick label of `v` on a grid of spacing `step`.
pub(super) fn tick_label(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10()).ceil() as usize
    };
    let t = format!("{:.*}", decimals, v);
    if t.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0".into()
    } else {
        t.replace('-', "\u{2212}")
    }
}

/// The ten corners of a five-pointed star of outer radius `r` around `c` (y up).
pub(super) fn star(c: Vector2<f64>, r: f64) -> impl Iterator<Item = Vector2<f64>> {
    (0..10).map(move |k| {
        let a = std::f64::consts::FRAC_PI_2 + k as f64 * std::f64::consts::PI / 5.0;
        let rr = if k % 2 == 0 { r } else { 0.45 * r };
        c + rr * Vector2::new(a.cos(), a.sin())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_and_ticks_are_formatted_plainly() {
        let n = Num::for_resolution(0.0125);
        assert_eq!(n.decimals, 3);
        assert_eq!(n.f(-0.0001), "0");
        assert_eq!(n.f(1.5), "1.5");
        assert_eq!(n.f(f64::NAN), "0");
        assert_eq!(tick_label(-2.0, 1.0), "\u{2212}2");
        assert_eq!(tick_label(-0.0, 0.5), "0");
        assert_eq!(tick_label(0.5, 0.5), "0.5");
        assert_eq!(nice_step(8.0, 8.0), 1.0);
        assert_eq!(nice_step(3.0, 8.0), 0.5);
        assert_eq!(nice_step(130.0, 8.0), 20.0);
    }
}
