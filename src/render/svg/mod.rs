//! A static SVG of a run: faded intermediate poses, the end-effector path, goal, obstacles.
//!
//! The document is in pixels. The drawing sits in one group in world coordinates (metres,
//! y up) under a `matrix(s 0 0 -s tx ty)` transform; sizes meant in screen pixels (line
//! widths, markers) are converted with the fitted pixels-per-metre scale `s`. Text is kept
//! outside that group in plain pixels, since renderers hint tiny font sizes badly.

use std::path::Path;

use nalgebra::Vector2;

use super::{file_error, Bounds, RunPicture};
use crate::error::Error;

mod layers;
mod legend;
mod parts;
#[cfg(test)]
mod tests;

#[cfg(feature = "cli")] // only the GIF writer (cli) uses it from here
pub(crate) use parts::nice_step;
use parts::Num;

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

/// Pixel numbers (document coordinates).
const PX: Num = Num { decimals: 1 };

/// How the world maps onto the document: the bounds shown, the fitted scale, the sizes of
/// plot and document, and the number format of world coordinates.
struct View {
    b: Bounds,
    /// Pixels per metre.
    scale: f64,
    /// Metres per pixel.
    u: f64,
    /// World numbers, resolving a tenth of a pixel.
    w: Num,
    plot_w: f64,
    plot_h: f64,
    total_w: f64,
    total_h: f64,
    tx: f64,
    ty: f64,
}

impl View {
    fn fit(pic: &RunPicture) -> Self {
        let b = pic.bounds();
        let scale = PLOT_PX / b.width().max(b.height());
        let u = 1.0 / scale;
        let plot_w = b.width() * scale;
        let plot_h = b.height() * scale;
        Self {
            b,
            scale,
            u,
            w: Num::for_resolution(u),
            plot_w,
            plot_h,
            total_w: (PAD_LEFT + plot_w + LEGEND_W).ceil(),
            total_h: (PAD_TOP + plot_h.max(MIN_PLOT_H) + PAD_BOTTOM).ceil(),
            tx: PAD_LEFT - scale * b.min.x,
            ty: PAD_TOP + scale * b.max.y,
        }
    }

    /// A size of `v` screen pixels in world units, as text.
    fn px(&self, v: f64) -> String {
        self.w.f(v * self.u)
    }

    /// World point → document pixel.
    fn to_px(&self, q: Vector2<f64>) -> Vector2<f64> {
        Vector2::new(self.tx + self.scale * q.x, self.ty - self.scale * q.y)
    }
}

/// The SVG text of a run with `poses` arm poses drawn at even intervals over the
/// trajectory (first and last always, so at least 2 for a run of 2+ steps, at most one per
/// step), older ones faded.
///
/// The document is in pixels; the drawing itself sits in one group
/// (`<g class="world" transform="matrix(s 0 0 -s tx ty)">`) in world coordinates [m] with
/// y up. Steps whose pose is not finite are skipped; a picture with an empty trajectory
/// shows only the goal and obstacles ([`write_svg`] rejects it).
///
/// # Examples
/// ```
/// use arm8r::{svg_string, ArmModel, Obstacle, RunPicture};
/// let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
/// let trajectory = vec![vec![0.0, 0.0], vec![0.5, 0.5]];
/// let obstacles = [Obstacle::point(1.0, 1.0, 0.3)];
/// let pic = RunPicture { arm: &arm, trajectory: &trajectory, goal: nalgebra::Vector2::new(1.0, 1.5),
///                        obstacles: &obstacles, title: "two steps".into() };
/// let svg = svg_string(&pic, 2);
/// assert!(svg.starts_with("<?xml") && svg.ends_with("</svg>\n"));
/// assert_eq!(svg.matches(r#"class="pose""#).count(), 2);
/// ```
pub fn svg_string(pic: &RunPicture, poses: usize) -> String {
    let v = View::fit(pic);
    let mut s = String::new();
    layers::open_document(&mut s, pic, &v);
    let labels = layers::frame_and_grid(&mut s, &v);
    layers::base(&mut s, &v);
    layers::obstacles(&mut s, pic, &v);
    let drawable: Vec<Vector2<f64>> = pic.tool_path().into_iter().flatten().collect();
    layers::tool_path(&mut s, &drawable, &v);
    layers::goal(&mut s, pic, &v);
    let shown = layers::arm_poses(&mut s, pic, &v, poses);
    s.push_str("</g>\n");
    layers::text(&mut s, pic, &v, &labels, shown, drawable.last());
    s.push_str("</svg>\n");
    s
}

/// Writes [`svg_string`] to `path`. Errors on an empty or ragged trajectory and on I/O.
///
/// # Examples
/// ```
/// use arm8r::{ArmModel, Obstacle, RunPicture};
/// let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
/// let trajectory = vec![vec![0.0, 0.0], vec![0.3, 0.4], vec![0.6, 0.8]];
/// let obstacles = [Obstacle::point(1.0, 1.2, 0.3)];
/// let pic = RunPicture { arm: &arm, trajectory: &trajectory, goal: nalgebra::Vector2::new(1.0, 1.5),
///                        obstacles: &obstacles, title: "a short run".into() };
/// let path = std::env::temp_dir().join(format!("arm8r-doc-{}.svg", std::process::id()));
/// arm8r::write_svg(&path, &pic, 3).unwrap();
/// assert!(std::fs::read_to_string(&path).unwrap().ends_with("</svg>\n"));
/// let empty = RunPicture { trajectory: &[], ..pic };
/// assert!(arm8r::write_svg(&path, &empty, 3).is_err());
/// # std::fs::remove_file(&path).unwrap();
/// ```
pub fn write_svg(path: &Path, pic: &RunPicture, poses: usize) -> Result<(), Error> {
    pic.validate()?;
    std::fs::write(path, svg_string(pic, poses)).map_err(|e| file_error(path, e))
}
