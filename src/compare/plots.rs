//! The comparison's SVG box plots.

use std::fmt::Write as _;

use super::stats::{quantile, sorted};
use super::{CompareReport, RunRecord};
use crate::xml::escape;

impl CompareReport {
    /// SVG box plots (file name, document), one series per controller (and filter
    /// setting): certified minimum swept clearance, time to goal of the successful runs,
    /// cruise and peak tool speed, peak joint acceleration, and control-step cost per run.
    pub fn svg_plots(&self) -> Vec<(&'static str, String)> {
        let k = self.controllers.len();
        let series = |f: &dyn Fn(&RunRecord) -> Option<f64>| -> Vec<(String, Vec<f64>)> {
            self.controllers
                .iter()
                .enumerate()
                .map(|(c, stats)| {
                    let v = self
                        .records
                        .iter()
                        .skip(c)
                        .step_by(k)
                        .filter_map(f)
                        .filter(|v| v.is_finite());
                    (stats.controller.clone(), sorted(v.collect()))
                })
                .collect()
        };
        let cost: Vec<(String, Vec<f64>)> = self
            .controllers
            .iter()
            .enumerate()
            .map(|(c, stats)| {
                let v = self.runs.iter().skip(c).step_by(k).map(|r| r.mean_step_us);
                (stats.controller.clone(), sorted(v.collect()))
            })
            .collect();
        vec![
            (
                "min_swept_clearance.svg",
                box_plot_svg(
                    "Minimum swept clearance of a run (certified)",
                    "m",
                    &series(&|r| Some(r.measured.min_swept_clearance)),
                    Some(0.0),
                ),
            ),
            (
                "time_to_goal.svg",
                box_plot_svg(
                    "Time to goal (successful runs)",
                    "s",
                    &series(&|r| {
                        r.measured
                            .outcome
                            .is_success()
                            .then_some(r.time_to_goal)
                            .flatten()
                    }),
                    None,
                ),
            ),
            (
                "cruise_tool_speed.svg",
                box_plot_svg(
                    "Tool speed farther than 0.5 m from the goal (mean of a run)",
                    "m/s",
                    &series(&|r| r.measured.cruise_tool_speed),
                    Some(0.5),
                ),
            ),
            (
                "peak_tool_speed.svg",
                box_plot_svg(
                    "Peak tool speed of a run",
                    "m/s",
                    &series(&|r| Some(r.measured.peak_tool_speed)),
                    Some(0.5),
                ),
            ),
            (
                "peak_joint_acceleration.svg",
                box_plot_svg(
                    "Peak joint acceleration of a run",
                    "rad/s²",
                    &series(&|r| Some(r.measured.peak_joint_acceleration)),
                    None,
                ),
            ),
            (
                "step_cost.svg",
                box_plot_svg("Mean control-step cost of a run", "µs", &cost, None),
            ),
        ]
    }
}

const COLORS: [&str; 8] = [
    "#1f5fa8", "#f28e00", "#2ca02c", "#d62728", "#7b4fa8", "#8c564b", "#e377c2", "#17becf",
];

/// A hand-written SVG box plot: per series a box from p25 to p75, the median, whiskers to
/// p5 and p95, and the minimum and maximum as dots; `reference` draws a dashed line.
pub fn box_plot_svg(
    title: &str,
    unit: &str,
    series: &[(String, Vec<f64>)],
    reference: Option<f64>,
) -> String {
    // Wide enough for each series' label ("tprr_sr/off (n=10000)") to fit its slot.
    let w = (90.0 + 140.0 * series.len() as f64).max(640.0);
    let h = 360.0;
    let (left, right, top, bottom) = (70.0, 20.0, 40.0, 50.0);
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for (_, v) in series {
        if let (Some(a), Some(b)) = (v.first(), v.last()) {
            lo = lo.min(*a);
            hi = hi.max(*b);
        }
    }
    if let Some(r) = reference {
        lo = lo.min(r);
        hi = hi.max(r);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        lo = 0.0;
        hi = 1.0;
    }
    if hi - lo < 1e-12 {
        hi = lo + 1.0;
    }
    let pad = 0.05 * (hi - lo);
    let (lo, hi) = (lo - pad, hi + pad);
    let y = |v: f64| top + (h - top - bottom) * (hi - v) / (hi - lo);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r##"<rect width="{w}" height="{h}" fill="#ffffff"/>"##);
    let _ = writeln!(
        s,
        r##"<text x="{}" y="22" text-anchor="middle" font-size="15" fill="#222233">{}</text>"##,
        w / 2.0,
        escape(title)
    );
    // Axis with 5 ticks.
    let _ = writeln!(
        s,
        r##"<line x1="{left}" y1="{top}" x2="{left}" y2="{}" stroke="#c9c9d3"/>"##,
        h - bottom
    );
    for k in 0..=4 {
        let v = lo + (hi - lo) * k as f64 / 4.0;
        let yy = y(v);
        let _ = writeln!(
            s,
            r##"<line x1="{left}" y1="{yy:.1}" x2="{}" y2="{yy:.1}" stroke="#eeeef2"/><text x="{}" y="{:.1}" text-anchor="end" fill="#6b6b80">{}</text>"##,
            w - right,
            left - 6.0,
            yy + 4.0,
            format_tick(v)
        );
    }
    let _ = writeln!(
        s,
        r##"<text x="16" y="{:.1}" transform="rotate(-90 16 {:.1})" text-anchor="middle" fill="#6b6b80">{}</text>"##,
        h / 2.0,
        h / 2.0,
        escape(unit)
    );
    if let Some(r) = reference {
        let yy = y(r);
        let _ = writeln!(
            s,
            r##"<line x1="{left}" y1="{yy:.1}" x2="{}" y2="{yy:.1}" stroke="#d62728" stroke-dasharray="5,4"/>"##,
            w - right
        );
    }
    let slot = (w - left - right) / series.len().max(1) as f64;
    for (i, (name, v)) in series.iter().enumerate() {
        let cx = left + slot * (i as f64 + 0.5);
        let color = COLORS[i % COLORS.len()];
        let bw = (slot * 0.4).min(60.0);
        let _ = writeln!(
            s,
            r##"<text x="{cx:.1}" y="{:.1}" text-anchor="middle" fill="#222233">{} (n={})</text>"##,
            h - bottom + 20.0,
            escape(name),
            v.len()
        );
        if v.is_empty() {
            continue;
        }
        let q = |p| y(quantile(v, p));
        let (p5, p25, p50, p75, p95) = (q(0.05), q(0.25), q(0.5), q(0.75), q(0.95));
        let _ = writeln!(
            s,
            r##"<line x1="{cx:.1}" y1="{p95:.1}" x2="{cx:.1}" y2="{p75:.1}" stroke="{color}"/><line x1="{cx:.1}" y1="{p25:.1}" x2="{cx:.1}" y2="{p5:.1}" stroke="{color}"/>"##
        );
        let _ = writeln!(
            s,
            r##"<line x1="{:.1}" y1="{p95:.1}" x2="{:.1}" y2="{p95:.1}" stroke="{color}"/><line x1="{:.1}" y1="{p5:.1}" x2="{:.1}" y2="{p5:.1}" stroke="{color}"/>"##,
            cx - bw / 4.0,
            cx + bw / 4.0,
            cx - bw / 4.0,
            cx + bw / 4.0
        );
        let _ = writeln!(
            s,
            r##"<rect x="{:.1}" y="{p75:.1}" width="{bw:.1}" height="{:.1}" fill="{color}" fill-opacity="0.25" stroke="{color}"/>"##,
            cx - bw / 2.0,
            (p25 - p75).max(0.5)
        );
        let _ = writeln!(
            s,
            r##"<line x1="{:.1}" y1="{p50:.1}" x2="{:.1}" y2="{p50:.1}" stroke="{color}" stroke-width="2.5"/>"##,
            cx - bw / 2.0,
            cx + bw / 2.0
        );
        for p in [0.0, 1.0] {
            let _ = writeln!(
                s,
                r##"<circle cx="{cx:.1}" cy="{:.1}" r="2.5" fill="{color}"/>"##,
                q(p)
            );
        }
    }
    let _ = writeln!(
        s,
        r##"<text x="{}" y="{}" text-anchor="end" font-size="10" fill="#6b6b80">box p25–p75, line median, whiskers p5–p95, dots min/max</text>"##,
        w - right,
        h - 8.0
    );
    s.push_str("</svg>\n");
    s
}

fn format_tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || (1e-3..1e4).contains(&a) {
        let s = format!("{v:.3}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" {
            "0".into()
        } else {
            s.to_string()
        }
    } else {
        format!("{v:.1e}")
    }
}
