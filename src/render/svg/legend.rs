//! The SVG's legend box.

use std::fmt::Write as _;

use nalgebra::Vector2;

use super::parts::{star, Num};
use super::{ARM, FRAME, GOAL, GOAL_EDGE, INK, LEGEND_W, OBSTACLE, OBSTACLE_EDGE, PATH, TOOL};
use crate::render::{sane, RunPicture};
use crate::xml::escape;

/// The legend box with its top-left corner at document pixel (`x`, `y`).
pub(super) fn legend(
    s: &mut String,
    x: f64,
    y: f64,
    pic: &RunPicture,
    shown: usize,
    obstacles: bool,
) {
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
    // A disc sample with these attributes (radius, colours) in row `i`.
    let circle = |i: usize, attributes: String| {
        format!(
            r#"<circle cx="{}" cy="{}" {attributes}/>"#,
            p.f(mid),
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
        entries.push((
            circle(
                entries.len(),
                format!(r#"r="7" fill="{GOAL}" stroke="{GOAL_EDGE}" stroke-width="1.5""#),
            ),
            format!("goal ({:.2}, {:.2})", pic.goal.x, pic.goal.y),
        ));
    }
    if obstacles {
        entries.push((
            circle(
                entries.len(),
                format!(r#"r="4.5" fill="{OBSTACLE}" stroke="{OBSTACLE_EDGE}" stroke-width="1""#),
            ),
            "obstacle".into(),
        ));
        entries.push((
            circle(
                entries.len(),
                format!(
                    r#"r="9" fill="{OBSTACLE}" fill-opacity="0.07" stroke="{OBSTACLE}" stroke-width="1.4" stroke-dasharray="4 3""#
                ),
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
