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

/// Formats numbers with a fixed number of decimals, trailing zeros trimmed.
struct Num {
    decimals: usize,
}

impl Num {
    /// Enough decimals to resolve a tenth of a pixel at `units_per_px`.
    fn for_resolution(units_per_px: f64) -> Self {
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
    fn f(&self, v: f64) -> String {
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
    fn pt(&self, p: Vector2<f64>) -> String {
        format!("{},{}", self.f(p.x), self.f(p.y))
    }
}

fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if c.is_control() => out.push(' '),
            c => out.push(c),
        }
    }
    out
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
fn tick_label(v: f64, step: f64) -> String {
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
fn star(c: Vector2<f64>, r: f64) -> impl Iterator<Item = Vector2<f64>> {
    (0..10).map(move |k| {
        let a = std::f64::consts::FRAC_PI_2 + k as f64 * std::f64::consts::PI / 5.0;
        let rr = if k % 2 == 0 { r } else { 0.45 * r };
        c + rr * Vector2::new(a.cos(), a.sin())
    })
}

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

/// The legend box with its top-left corner at document pixel (`x`, `y`).
fn legend(s: &mut String, x: f64, y: f64, pic: &RunPicture, shown: usize, obstacles: bool) {
    let p = Num { decimals: 1 };
    let row = 24.0;
    let sx = x + 14.0; // sample left
    let mid = sx + 13.0; // sample centre
    let cy = |i: usize| y + 20.0 + row * i as f64;
    let line = |i: usize, colour: &str, width: f64, extra: &str| {
        format!(
            r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="{colour}" stroke-width="{width}" stroke-linecap="round"{extra}/>"#,
            p.f(sx),
            p.f(cy(i)),
            p.f(sx + 26.0),
            p.f(cy(i))
        )
    };
    let mut entries: Vec<(String, String)> = vec![
        (line(0, ARM, 6.5, ""), "arm, final pose".into()),
        (
            line(1, ARM, 4.5, r#" opacity="0.4""#),
            format!("earlier poses ({})", shown.saturating_sub(1)),
        ),
        (
            format!(
                r#"<polygon points="{}" fill="{TOOL}" stroke="{INK}" stroke-width="1" stroke-linejoin="round"/>"#,
                // Star corners are y-up; mirror them into the document's y-down frame.
                star(Vector2::zeros(), 8.0)
                    .map(|q| p.pt(Vector2::new(mid + q.x, cy(2) - q.y)))
                    .collect::<Vec<_>>()
                    .join(" ")
            ),
            "tool".into(),
        ),
        (line(3, PATH, 2.2, ""), "end-effector path".into()),
    ];
    if sane(&pic.goal) {
        let i = entries.len();
        entries.push((
            format!(
                r#"<circle cx="{}" cy="{}" r="7" fill="{GOAL}" stroke="{GOAL_EDGE}" stroke-width="1.5"/>"#,
                p.f(mid),
                p.f(cy(i))
            ),
            format!("goal ({:.2}, {:.2})", pic.goal.x, pic.goal.y),
        ));
    }
    if obstacles {
        let i = entries.len();
        entries.push((
            format!(
                r#"<circle cx="{}" cy="{}" r="4.5" fill="{OBSTACLE}" stroke="{OBSTACLE_EDGE}" stroke-width="1"/>"#,
                p.f(mid),
                p.f(cy(i))
            ),
            "obstacle".into(),
        ));
        let i = entries.len();
        entries.push((
            format!(
                r#"<circle cx="{}" cy="{}" r="9" fill="{OBSTACLE}" fill-opacity="0.07" stroke="{OBSTACLE}" stroke-width="1.4" stroke-dasharray="4 3"/>"#,
                p.f(mid),
                p.f(cy(i))
            ),
            "influence region".into(),
        ));
    }
    let _ = writeln!(
        s,
        r#"<g class="legend" font-size="12" fill="{INK}"><rect x="{}" y="{}" width="{}" height="{}" rx="4" fill="white" stroke="{FRAME}" stroke-width="1"/>"#,
        p.f(x),
        p.f(y),
        p.f(LEGEND_W - 28.0),
        p.f(4.0 + row * entries.len() as f64)
    );
    for (i, (sample, text)) in entries.iter().enumerate() {
        let _ = writeln!(
            s,
            r#"{sample}<text x="{}" y="{}">{}</text>"#,
            p.f(x + 52.0),
            p.f(cy(i) + 4.0),
            escape(text)
        );
    }
    s.push_str("</g>\n");
}

/// Writes [`svg_string`] to `path`. Errors on an empty or ragged trajectory and on I/O.
pub fn write_svg(path: &Path, pic: &RunPicture, poses: usize) -> Result<(), Error> {
    pic.validate()?;
    std::fs::write(path, svg_string(pic, poses)).map_err(|e| file_error(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Obstacle;
    use crate::render::tests::{demo_run, picture};

    /// A start or empty-element tag: its name and attributes.
    struct Tag {
        name: String,
        attrs: Vec<(String, String)>,
    }

    impl Tag {
        fn get(&self, key: &str) -> Option<&str> {
            self.attrs
                .iter()
                .find(|(k, _)| k == key)
                .map(|(_, v)| v.as_str())
        }
    }

    /// Checks well-formedness (one root, properly nested and closed tags, quoted
    /// attributes, escaped text) and returns every start/empty tag in document order.
    fn parse_xml(doc: &str) -> Vec<Tag> {
        let mut tags = Vec::new();
        let mut stack: Vec<String> = Vec::new();
        let mut roots = 0;
        let mut rest = doc;
        while let Some(open) = rest.find('<') {
            let text = &rest[..open];
            assert!(!text.contains('>'), "stray '>' in text {text:?}");
            for (i, _) in text.match_indices('&') {
                let entity = &text[i..text[i..].find(';').map_or(text.len(), |e| i + e + 1)];
                assert!(
                    ["&amp;", "&lt;", "&gt;", "&quot;", "&apos;"].contains(&entity),
                    "bad entity {entity:?}"
                );
            }
            let close = rest[open..].find('>').expect("unclosed tag") + open;
            let tag = &rest[open + 1..close];
            rest = &rest[close + 1..];
            if let Some(pi) = tag.strip_prefix('?') {
                assert!(pi.ends_with('?'), "bad processing instruction {tag:?}");
                continue;
            }
            if let Some(end) = tag.strip_prefix('/') {
                assert_eq!(
                    stack.pop().as_deref(),
                    Some(end.trim()),
                    "mismatched </{end}>"
                );
                continue;
            }
            let empty = tag.ends_with('/');
            let body = tag.trim_end_matches('/');
            let name_end = body.find(char::is_whitespace).unwrap_or(body.len());
            let name = body[..name_end].to_string();
            assert!(
                !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-'),
                "bad tag name in {tag:?}"
            );
            let mut attrs = Vec::new();
            let mut a = body[name_end..].trim_start();
            while !a.is_empty() {
                let eq = a
                    .find("=\"")
                    .unwrap_or_else(|| panic!("bad attribute in {tag:?}"));
                let key = a[..eq].to_string();
                assert!(
                    key.chars().all(|c| c.is_ascii_alphanumeric() || c == '-'),
                    "bad attribute name {key:?}"
                );
                let v = &a[eq + 2..];
                let end = v.find('"').expect("unterminated attribute value");
                assert!(!v[..end].contains('<'), "'<' in attribute value");
                attrs.push((key, v[..end].to_string()));
                a = v[end + 1..].trim_start();
            }
            if stack.is_empty() {
                roots += 1;
            }
            if !empty {
                stack.push(name.clone());
            }
            tags.push(Tag { name, attrs });
        }
        assert!(rest.trim().is_empty(), "text after the root element");
        assert!(stack.is_empty(), "unclosed elements {stack:?}");
        assert_eq!(roots, 1, "exactly one root element");
        tags
    }

    fn count(tags: &[Tag], name: &str, class: &str) -> usize {
        tags.iter()
            .filter(|t| t.name == name && t.get("class") == Some(class))
            .count()
    }

    fn numbers(v: &str) -> Vec<f64> {
        v.split([',', ' ', '(', ')'])
            .filter(|t| {
                !t.is_empty()
                    && t.chars()
                        .next()
                        .is_some_and(|c| c.is_ascii_digit() || c == '-')
            })
            .map(|t| {
                t.parse::<f64>()
                    .unwrap_or_else(|_| panic!("not a number: {t:?}"))
            })
            .collect()
    }

    /// Checks that no number in the document is NaN or infinite and that every world point
    /// (line ends, circle centres, polyline/polygon corners) lands inside the view box.
    fn check_geometry(doc: &str, tags: &[Tag]) {
        for word in doc.split(|c: char| !c.is_ascii_alphanumeric()) {
            assert!(
                !["nan", "inf", "infinity"].contains(&word.to_ascii_lowercase().as_str()),
                "non-finite number in the SVG"
            );
        }
        let root = &tags[0];
        let vb = numbers(root.get("viewBox").unwrap());
        let (w, h) = (vb[2], vb[3]);
        assert!(vb[0] == 0.0 && vb[1] == 0.0 && w > 100.0 && h > 100.0);
        let world = tags
            .iter()
            .find(|t| t.get("class") == Some("world"))
            .unwrap();
        let m = numbers(world.get("transform").unwrap().trim_start_matches("matrix"));
        assert_eq!(m.len(), 6);
        let inside = |x: f64, y: f64| {
            let (px, py) = (m[0] * x + m[2] * y + m[4], m[1] * x + m[3] * y + m[5]);
            assert!(
                px.is_finite()
                    && py.is_finite()
                    && (0.0..=w).contains(&px)
                    && (0.0..=h).contains(&py),
                "world point ({x}, {y}) -> ({px}, {py}) outside the {w}x{h} view box"
            );
        };
        let mut checked = 0;
        for t in tags {
            let num = |k: &str| t.get(k).map(|v| v.parse::<f64>().unwrap());
            match t.name.as_str() {
                "line" if t.get("class") == Some("link") => {
                    inside(num("x1").unwrap(), num("y1").unwrap());
                    inside(num("x2").unwrap(), num("y2").unwrap());
                    checked += 2;
                }
                "circle" if t.get("class").is_some() => {
                    inside(num("cx").unwrap(), num("cy").unwrap());
                    checked += 1;
                }
                "polyline" | "polygon" if t.get("class").is_some() => {
                    let v = numbers(t.get("points").unwrap());
                    for p in v.chunks(2) {
                        inside(p[0], p[1]);
                        checked += 1;
                    }
                }
                _ => {}
            }
        }
        assert!(checked > 0);
    }

    #[test]
    fn svg_is_well_formed_with_one_element_per_link_joint_and_tool() {
        let (arm, traj, obs) = demo_run(40);
        let pic = picture(&arm, &traj, &obs);
        for poses in [1, 2, 5, 40, 1000] {
            let doc = svg_string(&pic, poses);
            let tags = parse_xml(&doc);
            assert_eq!(tags[0].name, "svg");
            let shown = poses.clamp(2, 40);
            assert_eq!(count(&tags, "g", "pose"), shown);
            assert_eq!(count(&tags, "line", "link"), shown * 8);
            assert_eq!(count(&tags, "circle", "joint"), shown * 8);
            assert_eq!(count(&tags, "polygon", "tool"), shown);
            assert_eq!(count(&tags, "polyline", "path"), 1);
            assert_eq!(count(&tags, "circle", "goal"), 1);
            assert_eq!(count(&tags, "circle", "obstacle"), 1);
            assert_eq!(count(&tags, "circle", "influence"), 1);
            assert!(doc.contains("test &lt;run&gt; &amp; friends"));
            check_geometry(&doc, &tags);
            // The goal itself lies in the view.
            let goal = tags
                .iter()
                .find(|t| t.get("class") == Some("goal"))
                .unwrap();
            assert_eq!(goal.get("cx"), Some("3"));
            assert_eq!(goal.get("cy"), Some("1"));
        }
    }

    #[test]
    fn huge_and_non_finite_joint_values_give_finite_output() {
        let (arm, mut traj, _) = demo_run(30);
        for (k, q) in traj.iter_mut().enumerate().skip(10) {
            q[k % 8] += if k % 2 == 0 { 1e13 } else { -3.7e13 };
        }
        traj[20][3] = f64::NAN;
        traj[21][5] = f64::INFINITY;
        // A disc obstacle plus ones that cannot be drawn.
        let obs = [
            Obstacle::disc(-1.0, 3.0, 0.4, 0.25),
            Obstacle::point(f64::NAN, 1.0, 0.3),
            Obstacle::point(1e300, 1.0, 0.3),
        ];
        let pic = picture(&arm, &traj, &obs);
        let doc = svg_string(&pic, 30);
        let tags = parse_xml(&doc);
        check_geometry(&doc, &tags);
        assert_eq!(
            count(&tags, "g", "pose"),
            28,
            "the two non-finite steps are skipped"
        );
        assert_eq!(count(&tags, "circle", "obstacle"), 1);
        assert!(doc.contains("28 poses shown"));
    }

    #[test]
    fn single_step_and_no_obstacles() {
        let (arm, traj, _) = demo_run(2);
        let pic = picture(&arm, &traj[..1], &[]);
        let doc = svg_string(&pic, 10);
        let tags = parse_xml(&doc);
        assert_eq!(count(&tags, "line", "link"), 8);
        assert_eq!(count(&tags, "polyline", "path"), 0);
        assert_eq!(count(&tags, "circle", "influence"), 0);
        check_geometry(&doc, &tags);
    }

    #[test]
    fn write_svg_writes_the_file_and_rejects_an_empty_trajectory() {
        let (arm, traj, obs) = demo_run(20);
        let path = std::env::temp_dir().join(format!("arm8r-render-{}.svg", std::process::id()));
        write_svg(&path, &picture(&arm, &traj, &obs), 4).unwrap();
        let doc = std::fs::read_to_string(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert_eq!(count(&parse_xml(&doc), "g", "pose"), 4);

        let err = write_svg(&path, &picture(&arm, &[], &obs), 4).unwrap_err();
        assert_eq!(err.subject(), Some("trajectory"));
        assert!(!path.exists());
        let bad = Path::new("/nonexistent-dir/x.svg");
        let err = write_svg(bad, &picture(&arm, &traj, &obs), 4).unwrap_err();
        assert_eq!(err.subject(), Some("/nonexistent-dir/x.svg"));
    }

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
