//! A static SVG of a run: faded intermediate poses, the end-effector path, goal, obstacles.
//!
//! The document is in pixels. The drawing sits in one group in world coordinates (metres,
//! y up) under a `matrix(s 0 0 -s tx ty)` transform; sizes meant in screen pixels (line
//! widths, markers) are converted with the fitted pixels-per-metre scale `s`. Text is kept
//! outside that group in plain pixels, since renderers hint tiny font sizes badly.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Vector2;

use super::{even_steps, file_error, sane, sane_obstacle, RunPicture};
use crate::error::Error;
use crate::geometry::min_clearance;
use crate::kinematics::ArmPose;

mod legend;
mod parts;
#[cfg(test)]
mod tests;

use crate::xml::escape;
use legend::legend;
pub(crate) use parts::nice_step;
use parts::{star, tick_label, Num};

/// Size of the plot's longer side [px].
const PLOT_PX: f64 = 640.0;
/// Smallest plot height [px] (room for the legend).
const MIN_PLOT_H: f64 = 230.0;
/// Room around the plot [px]: tick labels left and below, title above, legend right.
const PAD_LEFT: f64 = 48.0;
const PAD_BOTTOM: f64 = 34.0;
const PAD_TOP: f64 = 58.0;
const LEGEND_W: f64 = 215.0;

const ARM: &str = "#1f5fa8";
const PATH: &str = "#f28e00";
const TOOL: &str = "#ffc21a";
const GOAL: &str = "#2ca02c";
const GOAL_EDGE: &str = "#17661a";
const OBSTACLE: &str = "#d62728";
const OBSTACLE_EDGE: &str = "#8c1a1b";
const INK: &str = "#222233";
const MUTED: &str = "#6b6b80";
const FRAME: &str = "#c9c9d3";

/// The SVG text of a run with `poses` arm poses drawn at even intervals over the
/// trajectory (first and last always, so at least 2 for a run of 2+ steps, at most one per
/// step), older ones faded.
///
/// The document is in pixels; the drawing itself sits in one group
/// (`<g class="world" transform="matrix(s 0 0 -s tx ty)">`) in world coordinates [m] with
/// y up. Steps whose pose is not finite are skipped; a picture with an empty trajectory
/// shows only the goal and obstacles ([`write_svg`] rejects it).
pub fn svg_string(pic: &RunPicture, poses: usize) -> String {
    let b = pic.bounds();
    let scale = PLOT_PX / b.width().max(b.height()); // px per metre
    let u = 1.0 / scale; // metres per px
    let w = Num::for_resolution(u); // world numbers
    let p = Num { decimals: 1 }; // pixel numbers
    let px = |v: f64| w.f(v * u); // a pixel size in world units
    let dof = pic.arm.dof();
    let steps = pic.trajectory.len();

    let plot_w = b.width() * scale;
    let plot_h = b.height() * scale;
    let total_w = (PAD_LEFT + plot_w + LEGEND_W).ceil();
    let total_h = (PAD_TOP + plot_h.max(MIN_PLOT_H) + PAD_BOTTOM).ceil();
    let tx = PAD_LEFT - scale * b.min.x;
    let ty = PAD_TOP + scale * b.max.y;
    // World point -> document pixel.
    let to_px = |q: Vector2<f64>| Vector2::new(tx + scale * q.x, ty - scale * q.y);

    let mut s = String::new();
    let _ = writeln!(s, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{total_w}" height="{total_h}" viewBox="0 0 {total_w} {total_h}" font-family="DejaVu Sans, Helvetica, Arial, sans-serif">"#
    );
    let _ = writeln!(s, "<title>{}</title>", escape(&pic.title));
    let _ = writeln!(
        s,
        r#"<rect class="background" width="{total_w}" height="{total_h}" fill="white"/>"#
    );
    let _ = writeln!(
        s,
        r#"<g class="world" transform="matrix({} 0 0 {} {} {})">"#,
        Num { decimals: 6 }.f(scale),
        Num { decimals: 6 }.f(-scale),
        p.f(tx),
        p.f(ty)
    );

    // Plot frame, grid and the axes through the base.
    let _ = writeln!(
        s,
        r##"<rect class="frame" x="{}" y="{}" width="{}" height="{}" fill="#fbfbfd" stroke="{FRAME}" stroke-width="{}"/>"##,
        w.f(b.min.x),
        w.f(b.min.y),
        w.f(b.width()),
        w.f(b.height()),
        px(1.0)
    );
    let step = nice_step(b.width().max(b.height()), 8.0);
    let ticks = |lo: f64, hi: f64| {
        let first = (lo / step).ceil() as i64;
        let last = (hi / step).floor() as i64;
        (first..=last).map(move |k| k as f64 * step)
    };
    let mut grid = String::new();
    let mut labels = String::new();
    for x in ticks(b.min.x, b.max.x) {
        let _ = write!(grid, "M{} {}V{}", w.f(x), w.f(b.min.y), w.f(b.max.y));
        let at = to_px(Vector2::new(x, b.min.y));
        let _ = writeln!(
            labels,
            r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
            p.f(at.x),
            p.f(at.y + 15.0),
            tick_label(x, step)
        );
    }
    for y in ticks(b.min.y, b.max.y) {
        let _ = write!(grid, "M{} {}H{}", w.f(b.min.x), w.f(y), w.f(b.max.x));
        let at = to_px(Vector2::new(b.min.x, y));
        let _ = writeln!(
            labels,
            r#"<text x="{}" y="{}" text-anchor="end">{}</text>"#,
            p.f(at.x - 6.0),
            p.f(at.y + 4.0),
            tick_label(y, step)
        );
    }
    let _ = writeln!(
        s,
        r##"<path class="grid" d="{grid}" fill="none" stroke="#e6e6ee" stroke-width="{}"/>"##,
        px(1.0)
    );
    let _ = writeln!(
        s,
        r##"<path class="axis" d="M{} 0H{}M0 {}V{}" fill="none" stroke="#9d9db0" stroke-width="{}"/>"##,
        w.f(b.min.x),
        w.f(b.max.x),
        w.f(b.min.y),
        w.f(b.max.y),
        px(1.3)
    );

    // The base: a pedestal under joint 1 on a hatched ground line.
    let mut hatch = format!("M{} {}H{}", px(-14.0), px(-12.0), px(14.0));
    for k in 0..6 {
        let x0 = -12.0 + 5.0 * k as f64;
        let _ = write!(
            hatch,
            "M{} {}L{} {}",
            px(x0),
            px(-12.0),
            px(x0 - 4.0),
            px(-17.0)
        );
    }
    let _ = writeln!(
        s,
        r##"<g class="base" fill="#55556a" stroke="#55556a"><path d="M0 0L{} {}H{}Z" stroke="none"/><path d="{hatch}" fill="none" stroke-width="{}"/></g>"##,
        px(-9.0),
        px(-12.0),
        px(9.0),
        px(1.2)
    );

    // Obstacles: influence circle (dashed) and body (disc, or a dot for a point).
    for o in pic.obstacles.iter().filter(|o| sane_obstacle(o)) {
        let body = o.radius.max(0.0);
        let reach = body + o.influence.max(0.0);
        if reach > body {
            let _ = writeln!(
                s,
                r#"<circle class="influence" cx="{}" cy="{}" r="{}" fill="{OBSTACLE}" fill-opacity="0.07" stroke="{OBSTACLE}" stroke-width="{}" stroke-dasharray="{} {}"/>"#,
                w.f(o.center.x),
                w.f(o.center.y),
                w.f(reach),
                px(1.4),
                px(6.0),
                px(4.0)
            );
        }
        let _ = writeln!(
            s,
            r#"<circle class="obstacle" cx="{}" cy="{}" r="{}" fill="{OBSTACLE}" stroke="{OBSTACLE_EDGE}" stroke-width="{}"/>"#,
            w.f(o.center.x),
            w.f(o.center.y),
            w.f(body.max(4.5 * u)),
            px(1.0)
        );
    }

    // End-effector path (points closer than half a pixel to the previous one dropped).
    let path = pic.tool_path();
    let drawable: Vec<Vector2<f64>> = path.iter().flatten().copied().collect();
    let mut pts: Vec<Vector2<f64>> = Vec::new();
    for (i, q) in drawable.iter().enumerate() {
        let last = i + 1 == drawable.len();
        if pts.last().is_none_or(|r| last || (q - r).norm() >= 0.5 * u) {
            pts.push(*q);
        }
    }
    if pts.len() >= 2 {
        let list: Vec<String> = pts.iter().map(|q| w.pt(*q)).collect();
        let _ = writeln!(
            s,
            r#"<polyline class="path" points="{}" fill="none" stroke="{PATH}" stroke-width="{}" stroke-linejoin="round" stroke-linecap="round"/>"#,
            list.join(" "),
            px(2.2)
        );
    }

    // Goal.
    if sane(&pic.goal) {
        let _ = writeln!(
            s,
            r#"<circle class="goal" cx="{}" cy="{}" r="{}" fill="{GOAL}" stroke="{GOAL_EDGE}" stroke-width="{}"/>"#,
            w.f(pic.goal.x),
            w.f(pic.goal.y),
            px(8.0),
            px(1.5)
        );
    }

    // Arm poses, oldest first (faintest), the last one on top at full strength.
    let chosen = even_steps(steps, poses);
    let mut pose = ArmPose::new(dof);
    let mut shown = 0;
    for (k, &i) in chosen.iter().enumerate() {
        if !pic.pose_at(i, &mut pose) {
            continue;
        }
        shown += 1;
        let is_last = k + 1 == chosen.len();
        let t = if chosen.len() > 1 {
            k as f64 / (chosen.len() - 1) as f64
        } else {
            1.0
        };
        let opacity = if is_last {
            1.0
        } else {
            0.2 + 0.55 * t.powf(1.3)
        };
        let _ = writeln!(
            s,
            r#"<g class="pose" data-step="{i}" opacity="{opacity:.3}" stroke-linecap="round">"#
        );
        for l in 0..dof {
            let (a, c) = pose.link(l);
            let _ = writeln!(
                s,
                r#"<line class="link" x1="{}" y1="{}" x2="{}" y2="{}" stroke="{ARM}" stroke-width="{}"/>"#,
                w.f(a.x),
                w.f(a.y),
                w.f(c.x),
                w.f(c.y),
                px(if is_last { 6.5 } else { 4.5 })
            );
        }
        for q in &pose.points[..dof] {
            let _ = writeln!(
                s,
                r#"<circle class="joint" cx="{}" cy="{}" r="{}" fill="white" stroke="{INK}" stroke-width="{}"/>"#,
                w.f(q.x),
                w.f(q.y),
                px(if is_last { 3.6 } else { 2.8 }),
                px(1.3)
            );
        }
        let corners: Vec<String> = star(pose.tool(), if is_last { 8.5 } else { 6.0 } * u)
            .map(|q| w.pt(q))
            .collect();
        let _ = writeln!(
            s,
            r#"<polygon class="tool" points="{}" fill="{TOOL}" stroke="{INK}" stroke-width="{}" stroke-linejoin="round"/>"#,
            corners.join(" "),
            px(1.0)
        );
        s.push_str("</g>\n");
    }
    s.push_str("</g>\n");

    // Text, in document pixels: tick labels, axis names, title, summary, legend.
    let _ = writeln!(
        s,
        r#"<g class="labels" font-size="11" fill="{MUTED}">{labels}<text x="{}" y="{}" text-anchor="end" font-style="italic">x [m]</text><text x="{}" y="{}" font-style="italic">y [m]</text></g>"#,
        p.f(PAD_LEFT + plot_w),
        p.f(PAD_TOP + plot_h + 29.0),
        p.f(6.0),
        p.f(PAD_TOP - 5.0),
    );
    let mut summary = format!("{steps} steps, {shown} poses shown");
    if let Some(last) = drawable.last() {
        if sane(&pic.goal) {
            let _ = write!(
                summary,
                " \u{b7} final tool error {:.3} m",
                (last - pic.goal).norm()
            );
        }
    }
    let obs: Vec<_> = pic
        .obstacles
        .iter()
        .copied()
        .filter(sane_obstacle)
        .collect();
    if !obs.is_empty() {
        let mut pose = ArmPose::new(dof);
        let mut c = f64::INFINITY;
        for i in 0..steps {
            if pic.pose_at(i, &mut pose) {
                c = c.min(min_clearance(&pose, &obs));
            }
        }
        if c.is_finite() {
            let _ = write!(summary, " \u{b7} min clearance {c:.3} m");
        }
    }
    let _ = writeln!(
        s,
        r#"<text class="title" x="{}" y="24" font-size="17" font-weight="bold" fill="{INK}">{}</text>"#,
        p.f(PAD_LEFT),
        escape(&pic.title)
    );
    let _ = writeln!(
        s,
        r#"<text class="summary" x="{}" y="44" font-size="12" fill="{MUTED}">{}</text>"#,
        p.f(PAD_LEFT),
        escape(&summary)
    );
    legend(
        &mut s,
        PAD_LEFT + plot_w + 14.0,
        PAD_TOP,
        pic,
        shown,
        !obs.is_empty(),
    );
    s.push_str("</svg>\n");
    s
}

/// Writes [`svg_string`] to `path`. Errors on an empty or ragged trajectory and on I/O.
pub fn write_svg(path: &Path, pic: &RunPicture, poses: usize) -> Result<(), Error> {
    pic.validate()?;
    std::fs::write(path, svg_string(pic, poses)).map_err(|e| file_error(path, e))
}
