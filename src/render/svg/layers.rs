//! The layers of the SVG, each drawn by one function in painting order: document head,
//! frame and grid, base, obstacles, tool path, goal, arm poses, then the text.

use std::fmt::Write as _;

use nalgebra::Vector2;

use super::legend::legend;
use super::parts::{nice_step, star, tick_label, Num};
use super::{
    View, ARM, FRAME, GOAL, GOAL_EDGE, INK, MUTED, OBSTACLE, OBSTACLE_EDGE, PAD_LEFT, PAD_TOP,
    PATH, PX, TOOL,
};
use crate::geometry::min_clearance;
use crate::kinematics::ArmPose;
use crate::render::{even_steps, sane, sane_obstacle, RunPicture};
use crate::xml::escape;

/// The document's head, background and the opening of the world group.
pub(super) fn open_document(s: &mut String, pic: &RunPicture, v: &View) {
    let (total_w, total_h) = (v.total_w, v.total_h);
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
        Num { decimals: 6 }.f(v.scale),
        Num { decimals: 6 }.f(-v.scale),
        PX.f(v.tx),
        PX.f(v.ty)
    );
}

/// Plot frame, grid and the axes through the base; returns the tick labels, which are
/// drawn later with the text.
pub(super) fn frame_and_grid(s: &mut String, v: &View) -> String {
    let (b, w) = (&v.b, &v.w);
    let _ = writeln!(
        s,
        r##"<rect class="frame" x="{}" y="{}" width="{}" height="{}" fill="#fbfbfd" stroke="{FRAME}" stroke-width="{}"/>"##,
        w.f(b.min.x),
        w.f(b.min.y),
        w.f(b.width()),
        w.f(b.height()),
        v.px(1.0)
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
        let at = v.to_px(Vector2::new(x, b.min.y));
        let _ = writeln!(
            labels,
            r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
            PX.f(at.x),
            PX.f(at.y + 15.0),
            tick_label(x, step)
        );
    }
    for y in ticks(b.min.y, b.max.y) {
        let _ = write!(grid, "M{} {}H{}", w.f(b.min.x), w.f(y), w.f(b.max.x));
        let at = v.to_px(Vector2::new(b.min.x, y));
        let _ = writeln!(
            labels,
            r#"<text x="{}" y="{}" text-anchor="end">{}</text>"#,
            PX.f(at.x - 6.0),
            PX.f(at.y + 4.0),
            tick_label(y, step)
        );
    }
    let _ = writeln!(
        s,
        r##"<path class="grid" d="{grid}" fill="none" stroke="#e6e6ee" stroke-width="{}"/>"##,
        v.px(1.0)
    );
    let _ = writeln!(
        s,
        r##"<path class="axis" d="M{} 0H{}M0 {}V{}" fill="none" stroke="#9d9db0" stroke-width="{}"/>"##,
        w.f(b.min.x),
        w.f(b.max.x),
        w.f(b.min.y),
        w.f(b.max.y),
        v.px(1.3)
    );
    labels
}

/// The base: a pedestal under joint 1 on a hatched ground line.
pub(super) fn base(s: &mut String, v: &View) {
    let px = |x: f64| v.px(x);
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
}

/// Obstacles: influence circle (dashed) and body (disc, or a dot for a point).
pub(super) fn obstacles(s: &mut String, pic: &RunPicture, v: &View) {
    let w = &v.w;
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
                v.px(1.4),
                v.px(6.0),
                v.px(4.0)
            );
        }
        let _ = writeln!(
            s,
            r#"<circle class="obstacle" cx="{}" cy="{}" r="{}" fill="{OBSTACLE}" stroke="{OBSTACLE_EDGE}" stroke-width="{}"/>"#,
            w.f(o.center.x),
            w.f(o.center.y),
            w.f(body.max(4.5 * v.u)),
            v.px(1.0)
        );
    }
}

/// The end-effector path through the drawable tool positions (points closer than half a
/// pixel to the previous one dropped).
pub(super) fn tool_path(s: &mut String, drawable: &[Vector2<f64>], v: &View) {
    let mut pts: Vec<Vector2<f64>> = Vec::new();
    for (i, q) in drawable.iter().enumerate() {
        let last = i + 1 == drawable.len();
        if pts
            .last()
            .is_none_or(|r| last || (q - r).norm() >= 0.5 * v.u)
        {
            pts.push(*q);
        }
    }
    if pts.len() >= 2 {
        let list: Vec<String> = pts.iter().map(|q| v.w.pt(*q)).collect();
        let _ = writeln!(
            s,
            r#"<polyline class="path" points="{}" fill="none" stroke="{PATH}" stroke-width="{}" stroke-linejoin="round" stroke-linecap="round"/>"#,
            list.join(" "),
            v.px(2.2)
        );
    }
}

/// The goal marker.
pub(super) fn goal(s: &mut String, pic: &RunPicture, v: &View) {
    if sane(&pic.goal) {
        let _ = writeln!(
            s,
            r#"<circle class="goal" cx="{}" cy="{}" r="{}" fill="{GOAL}" stroke="{GOAL_EDGE}" stroke-width="{}"/>"#,
            v.w.f(pic.goal.x),
            v.w.f(pic.goal.y),
            v.px(8.0),
            v.px(1.5)
        );
    }
}

/// Arm poses, oldest first (faintest), the last one on top at full strength; returns how
/// many were drawn.
pub(super) fn arm_poses(s: &mut String, pic: &RunPicture, v: &View, poses: usize) -> usize {
    let (w, u) = (&v.w, v.u);
    let dof = pic.arm.dof();
    let chosen = even_steps(pic.trajectory.len(), poses);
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
                v.px(if is_last { 6.5 } else { 4.5 })
            );
        }
        for q in &pose.points[..dof] {
            let _ = writeln!(
                s,
                r#"<circle class="joint" cx="{}" cy="{}" r="{}" fill="white" stroke="{INK}" stroke-width="{}"/>"#,
                w.f(q.x),
                w.f(q.y),
                v.px(if is_last { 3.6 } else { 2.8 }),
                v.px(1.3)
            );
        }
        let corners: Vec<String> = star(pose.tool(), if is_last { 8.5 } else { 6.0 } * u)
            .map(|q| w.pt(q))
            .collect();
        let _ = writeln!(
            s,
            r#"<polygon class="tool" points="{}" fill="{TOOL}" stroke="{INK}" stroke-width="{}" stroke-linejoin="round"/>"#,
            corners.join(" "),
            v.px(1.0)
        );
        s.push_str("</g>\n");
    }
    shown
}

/// Text, in document pixels: tick labels, axis names, title, summary, legend.
pub(super) fn text(
    s: &mut String,
    pic: &RunPicture,
    v: &View,
    labels: &str,
    shown: usize,
    last_tool: Option<&Vector2<f64>>,
) {
    let _ = writeln!(
        s,
        r#"<g class="labels" font-size="11" fill="{MUTED}">{labels}<text x="{}" y="{}" text-anchor="end" font-style="italic">x [m]</text><text x="{}" y="{}" font-style="italic">y [m]</text></g>"#,
        PX.f(PAD_LEFT + v.plot_w),
        PX.f(PAD_TOP + v.plot_h + 29.0),
        PX.f(6.0),
        PX.f(PAD_TOP - 5.0),
    );
    let (summary, any_obstacle) = summary(pic, shown, last_tool);
    let _ = writeln!(
        s,
        r#"<text class="title" x="{}" y="24" font-size="17" font-weight="bold" fill="{INK}">{}</text>"#,
        PX.f(PAD_LEFT),
        escape(&pic.title)
    );
    let _ = writeln!(
        s,
        r#"<text class="summary" x="{}" y="44" font-size="12" fill="{MUTED}">{}</text>"#,
        PX.f(PAD_LEFT),
        escape(&summary)
    );
    legend(
        s,
        PAD_LEFT + v.plot_w + 14.0,
        PAD_TOP,
        pic,
        shown,
        any_obstacle,
    );
}

/// The summary line (steps, poses shown, final tool error, smallest clearance over the
/// run) and whether any obstacle is drawn.
pub(super) fn summary(
    pic: &RunPicture,
    shown: usize,
    last_tool: Option<&Vector2<f64>>,
) -> (String, bool) {
    let steps = pic.trajectory.len();
    let mut summary = format!("{steps} steps, {shown} poses shown");
    if let Some(last) = last_tool {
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
        let mut pose = ArmPose::new(pic.arm.dof());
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
    (summary, !obs.is_empty())
}
