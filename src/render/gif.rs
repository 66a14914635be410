//! An animated GIF of a run, drawn by a tiny software rasteriser into an 8-colour palette.
//!
//! Every primitive is a per-pixel inside test over its clipped bounding box (distance to a
//! segment for thick lines, distance to a centre for discs and rings), so the cost is
//! bounded by the image size. After the first frame only the rectangle that changed is
//! encoded (disposal "keep"), which keeps files small and encoding fast.

use std::borrow::Cow;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use ::gif::{DisposalMethod, Encoder, Frame, Repeat};
use nalgebra::Vector2;

use super::svg::nice_step;
use super::{even_steps, file_error, sane, sane_obstacle, Bounds, RunPicture};
use crate::error::Error;
use crate::kinematics::ArmPose;

/// Most frames [`write_gif`] accepts.
const MAX_FRAMES: usize = 300;
/// Largest image side [`write_gif`] accepts [px].
const MAX_SIZE: u16 = 800;
/// Smallest image side [`write_gif`] accepts [px].
const MIN_SIZE: u16 = 32;
/// Frame delay (1/100 s): 10 fps like the study's videos.
const DELAY: u16 = 10;
/// The last frame is held this long (1/100 s).
const LAST_DELAY: u16 = 100;

pub(crate) const WHITE: u8 = 0;
pub(crate) const LIGHT_GREY: u8 = 1;
pub(crate) const GREY: u8 = 2;
pub(crate) const BLACK: u8 = 3;
pub(crate) const BLUE: u8 = 4;
pub(crate) const RED: u8 = 5;
pub(crate) const GREEN: u8 = 6;
pub(crate) const YELLOW: u8 = 7;

/// RGB of the palette indices above.
pub(crate) const PALETTE: [u8; 24] = [
    255, 255, 255, // white
    226, 226, 234, // light grey (grid)
    140, 140, 156, // grey (axes, base)
    25, 25, 35, // black
    31, 95, 168, // blue (arm)
    214, 39, 40, // red (obstacles)
    44, 160, 44, // green (goal)
    245, 180, 0, // yellow (path, tool)
];

/// The world-to-pixel map of a square image fitted to the run's bounds (y up).
#[derive(Debug, Clone, Copy)]
pub(crate) struct View {
    center: Vector2<f64>,
    scale: f64,
    size: f64,
}

impl View {
    pub(crate) fn new(bounds: &Bounds, size: u16) -> Self {
        let size = f64::from(size);
        Self {
            center: bounds.center(),
            scale: size / bounds.width().max(bounds.height()),
            size,
        }
    }

    /// Pixel coordinates (x right, y down; pixel (i, j) spans [i, i+1) × [j, j+1)).
    pub(crate) fn px(&self, p: Vector2<f64>) -> Vector2<f64> {
        let d = (p - self.center) * self.scale;
        Vector2::new(0.5 * self.size + d.x, 0.5 * self.size - d.y)
    }
}

/// An indexed-colour image.
struct Canvas {
    w: usize,
    h: usize,
    pixels: Vec<u8>,
}

impl Canvas {
    fn new(w: usize, h: usize) -> Self {
        Self {
            w,
            h,
            pixels: vec![WHITE; w * h],
        }
    }

    /// Sets every pixel whose centre lies in the box `lo..hi` and passes `inside`.
    fn fill(
        &mut self,
        lo: Vector2<f64>,
        hi: Vector2<f64>,
        colour: u8,
        inside: impl Fn(Vector2<f64>) -> bool,
    ) {
        let clip = |v: f64, n: usize| v.clamp(0.0, n as f64) as usize;
        if !(lo.iter().chain(hi.iter()).all(|v| v.is_finite())) {
            return;
        }
        let (x0, x1) = (clip(lo.x.floor(), self.w), clip(hi.x.ceil(), self.w));
        let (y0, y1) = (clip(lo.y.floor(), self.h), clip(hi.y.ceil(), self.h));
        for y in y0..y1 {
            let row = &mut self.pixels[y * self.w..(y + 1) * self.w];
            for (x, px) in row.iter_mut().enumerate().take(x1).skip(x0) {
                if inside(Vector2::new(x as f64 + 0.5, y as f64 + 0.5)) {
                    *px = colour;
                }
            }
        }
    }

    /// A line segment of width `w` with round caps.
    fn segment(&mut self, a: Vector2<f64>, b: Vector2<f64>, w: f64, colour: u8) {
        let r = 0.5 * w.max(1.0);
        let pad = Vector2::repeat(r);
        let ab = b - a;
        let len2 = ab.norm_squared();
        self.fill(a.inf(&b) - pad, a.sup(&b) + pad, colour, |p| {
            let t = if len2 > 0.0 {
                ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (a + t * ab - p).norm_squared() <= r * r
        });
    }

    fn disc(&mut self, c: Vector2<f64>, r: f64, colour: u8) {
        let pad = Vector2::repeat(r);
        self.fill(c - pad, c + pad, colour, |p| {
            (p - c).norm_squared() <= r * r
        });
    }

    /// A circle outline of radius `r` and width `w`, dashed with `dash`-pixel dashes.
    fn dashed_ring(&mut self, c: Vector2<f64>, r: f64, w: f64, dash: f64, colour: u8) {
        let h = 0.5 * w.max(1.0);
        let pad = Vector2::repeat(r + h);
        self.fill(c - pad, c + pad, colour, |p| {
            let d = p - c;
            let dist = d.norm();
            let arc = (d.y.atan2(d.x) + std::f64::consts::PI) * r;
            (dist - r).abs() <= h && (arc / dash).floor() as i64 % 2 == 0
        });
    }
}

/// Renders the run as an animated GIF of `size_px` × `size_px` pixels: the arm at `frames`
/// evenly spaced steps (the first and the last always included; fewer if the run has
/// fewer steps) over the end-effector path so far, the goal and the obstacles, with a
/// progress bar at the bottom. Plays at 10 fps in an infinite loop and holds the last frame
/// for 1 s.
///
/// Errors on an empty or ragged trajectory, `frames` outside 1..=300, `size_px` outside
/// 32..=800, and on I/O or encoding failures.
///
/// # Examples
/// ```
/// use arm8r::{ArmModel, Obstacle, RunPicture};
/// let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
/// let trajectory = vec![vec![0.0, 0.0], vec![0.3, 0.4], vec![0.6, 0.8]];
/// let obstacles = [Obstacle::point(1.0, 1.2, 0.3)];
/// let pic = RunPicture { arm: &arm, trajectory: &trajectory, goal: nalgebra::Vector2::new(1.0, 1.5),
///                        obstacles: &obstacles, title: "a short run".into() };
/// let path = std::env::temp_dir().join(format!("arm8r-doc-{}.gif", std::process::id()));
/// arm8r::write_gif(&path, &pic, 3, 64).unwrap();
/// assert!(std::fs::read(&path).unwrap().starts_with(b"GIF89a"));
/// assert!(arm8r::write_gif(&path, &pic, 0, 64).is_err()); // no frames
/// # std::fs::remove_file(&path).unwrap();
/// ```
pub fn write_gif(path: &Path, pic: &RunPicture, frames: usize, size_px: u16) -> Result<(), Error> {
    pic.validate()?;
    if frames == 0 || frames > MAX_FRAMES {
        return Err(Error::input(
            "frames",
            format!("must be between 1 and {MAX_FRAMES}, got {frames}"),
        ));
    }
    if !(MIN_SIZE..=MAX_SIZE).contains(&size_px) {
        return Err(Error::input(
            "size_px",
            format!("must be between {MIN_SIZE} and {MAX_SIZE} pixels, got {size_px}"),
        ));
    }
    let file = File::create(path).map_err(|e| file_error(path, e))?;
    let mut enc = Encoder::new(BufWriter::new(file), size_px, size_px, &PALETTE)
        .map_err(|e| file_error(path, e))?;
    enc.set_repeat(Repeat::Infinite)
        .map_err(|e| file_error(path, e))?;

    let steps = pic.trajectory.len();
    let chosen = if frames == 1 {
        vec![steps - 1]
    } else {
        even_steps(steps, frames)
    };
    let bounds = pic.bounds();
    let view = View::new(&bounds, size_px);
    let n = usize::from(size_px);
    let k = f64::from(size_px) / 400.0; // marker scale
    let mut layer = background(pic, &bounds, &view, n, k);
    let tool_px: Vec<Option<Vector2<f64>>> = pic
        .tool_path()
        .into_iter()
        .map(|p| p.map(|p| view.px(p)))
        .collect();
    let mut pose = ArmPose::new(pic.arm.dof());
    let mut prev: Option<Vec<u8>> = None;
    let mut path_done = 0; // steps whose path segment is already in `layer`
    let mut last_px: Option<Vector2<f64>> = None;
    for (f, &step) in chosen.iter().enumerate() {
        // Extend the path (kept in the background layer) up to this step.
        for p in tool_px[path_done..=step].iter().flatten() {
            if let Some(q) = last_px {
                layer.segment(q, *p, (2.5 * k).max(1.0), YELLOW);
            }
            last_px = Some(*p);
        }
        path_done = step + 1;

        let mut c = Canvas {
            w: n,
            h: n,
            pixels: layer.pixels.clone(),
        };
        if sane(&pic.goal) {
            c.disc(view.px(pic.goal), (7.5 * k).max(3.0), GREEN);
        }
        if pic.pose_at(step, &mut pose) {
            let pts: Vec<_> = pose.points.iter().map(|p| view.px(*p)).collect();
            for l in pts.windows(2) {
                c.segment(l[0], l[1], (5.5 * k).max(2.0), BLUE);
            }
            for p in &pts[..pts.len() - 1] {
                c.disc(*p, (3.2 * k).max(1.5), BLACK);
                c.disc(*p, (1.8 * k).max(0.6), WHITE);
            }
            let tool = pts[pts.len() - 1];
            c.disc(tool, (5.0 * k).max(2.0), BLACK);
            c.disc(tool, (3.6 * k).max(1.2), YELLOW);
        }
        // Progress bar.
        let bar = (4.0 * k).max(2.0).round() as usize;
        let done = if steps > 1 {
            step as f64 / (steps - 1) as f64
        } else {
            1.0
        };
        let filled = (done * n as f64).round() as usize;
        for y in n - bar..n {
            let row = &mut c.pixels[y * n..(y + 1) * n];
            row[..filled].fill(BLUE);
            row[filled..].fill(LIGHT_GREY);
        }

        let delay = if f + 1 == chosen.len() {
            LAST_DELAY
        } else {
            DELAY
        };
        let frame = changed_part(prev.as_deref(), &c.pixels, n, delay);
        enc.write_frame(&frame).map_err(|e| file_error(path, e))?;
        prev = Some(c.pixels);
    }
    enc.into_inner()
        .and_then(|mut w| std::io::Write::flush(&mut w))
        .map_err(|e| file_error(path, e))
}

/// The static part of every frame: grid, axes, base, obstacles.
fn background(pic: &RunPicture, b: &Bounds, view: &View, n: usize, k: f64) -> Canvas {
    let mut c = Canvas::new(n, n);
    let step = nice_step(b.width().max(b.height()), 8.0);
    let (wlo, whi) = (
        b.center() - Vector2::repeat(0.5 * b.width().max(b.height())),
        b.center() + Vector2::repeat(0.5 * b.width().max(b.height())),
    );
    for kx in (wlo.x / step).ceil() as i64..=(whi.x / step).floor() as i64 {
        let x = view.px(Vector2::new(kx as f64 * step, 0.0)).x;
        c.segment(
            Vector2::new(x, 0.0),
            Vector2::new(x, n as f64),
            1.0,
            LIGHT_GREY,
        );
    }
    for ky in (wlo.y / step).ceil() as i64..=(whi.y / step).floor() as i64 {
        let y = view.px(Vector2::new(0.0, ky as f64 * step)).y;
        c.segment(
            Vector2::new(0.0, y),
            Vector2::new(n as f64, y),
            1.0,
            LIGHT_GREY,
        );
    }
    let o = view.px(Vector2::zeros());
    c.segment(
        Vector2::new(0.0, o.y),
        Vector2::new(n as f64, o.y),
        1.0,
        GREY,
    );
    c.segment(
        Vector2::new(o.x, 0.0),
        Vector2::new(o.x, n as f64),
        1.0,
        GREY,
    );
    // Base: a grey pedestal under joint 1.
    let w = (9.0 * k).max(4.0);
    c.segment(
        o + Vector2::new(-w, w),
        o + Vector2::new(w, w),
        (3.0 * k).max(2.0),
        GREY,
    );
    c.fill(
        o - Vector2::new(w, 0.0),
        o + Vector2::new(w, w),
        GREY,
        |p| p.y >= o.y && (p.x - o.x).abs() <= (p.y - o.y),
    );
    for ob in pic.obstacles.iter().filter(|o| sane_obstacle(o)) {
        let centre = view.px(ob.center);
        let body = ob.radius.max(0.0) * view.scale;
        let reach = body + ob.influence.max(0.0) * view.scale;
        if reach > body {
            c.dashed_ring(centre, reach, (1.5 * k).max(1.0), (6.0 * k).max(3.0), RED);
        }
        c.disc(centre, body.max((3.5 * k).max(2.0)), RED);
    }
    c
}

/// The frame to encode: the whole image first, then only the bounding box of the pixels
/// that differ from the previous frame (at least one pixel), drawn over it.
fn changed_part<'a>(prev: Option<&[u8]>, cur: &'a [u8], n: usize, delay: u16) -> Frame<'a> {
    let full = |buf: Cow<'a, [u8]>, left: usize, top: usize, w: usize, h: usize| Frame {
        delay,
        dispose: DisposalMethod::Keep,
        left: left as u16,
        top: top as u16,
        width: w as u16,
        height: h as u16,
        buffer: buf,
        ..Frame::default()
    };
    let Some(prev) = prev else {
        return full(Cow::Borrowed(cur), 0, 0, n, n);
    };
    let (mut x0, mut y0, mut x1, mut y1) = (n, n, 0, 0);
    for y in 0..n {
        let (a, b) = (&prev[y * n..(y + 1) * n], &cur[y * n..(y + 1) * n]);
        if a == b {
            continue;
        }
        y0 = y0.min(y);
        y1 = y + 1;
        let first = a.iter().zip(b).position(|(p, q)| p != q).unwrap_or(0);
        let last = a.iter().zip(b).rposition(|(p, q)| p != q).unwrap_or(0);
        x0 = x0.min(first);
        x1 = x1.max(last + 1);
    }
    if y1 == 0 {
        (x0, y0, x1, y1) = (0, 0, 1, 1);
    }
    let mut buf = Vec::with_capacity((x1 - x0) * (y1 - y0));
    for y in y0..y1 {
        buf.extend_from_slice(&cur[y * n + x0..y * n + x1]);
    }
    full(Cow::Owned(buf), x0, y0, x1 - x0, y1 - y0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::tests::{demo_run, picture};
    use ::gif::{ColorOutput, DecodeOptions};

    struct Decoded {
        size: (u16, u16),
        repeat: Repeat,
        palette: Vec<u8>,
        delays: Vec<u16>,
        /// Every frame composited onto the previous ones (disposal "keep").
        frames: Vec<Vec<u8>>,
    }

    fn decode(path: &Path) -> Decoded {
        let mut opts = DecodeOptions::new();
        opts.set_color_output(ColorOutput::Indexed);
        let mut d = opts.read_info(File::open(path).unwrap()).unwrap();
        let (w, h) = (d.width(), d.height());
        let palette = d.global_palette().unwrap().to_vec();
        let mut canvas = vec![WHITE; usize::from(w) * usize::from(h)];
        let (mut delays, mut frames) = (Vec::new(), Vec::new());
        while let Some(f) = d.read_next_frame().unwrap() {
            assert_eq!(f.dispose, DisposalMethod::Keep);
            let (fw, fl, ft) = (
                usize::from(f.width),
                usize::from(f.left),
                usize::from(f.top),
            );
            assert!(fl + fw <= usize::from(w) && ft + usize::from(f.height) <= usize::from(h));
            for (r, row) in f.buffer.chunks(fw).enumerate() {
                let at = (ft + r) * usize::from(w) + fl;
                canvas[at..at + fw].copy_from_slice(row);
            }
            delays.push(f.delay);
            frames.push(canvas.clone());
        }
        Decoded {
            size: (w, h),
            repeat: d.repeat(),
            palette,
            delays,
            frames,
        }
    }

    fn temp(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("arm8r-render-{}-{name}.gif", std::process::id()))
    }

    fn colour_near(frame: &[u8], n: usize, c: Vector2<f64>, r: f64, colour: u8) -> usize {
        let mut hits = 0;
        for y in 0..n {
            for x in 0..n {
                let p = Vector2::new(x as f64 + 0.5, y as f64 + 0.5);
                if (p - c).norm() <= r && frame[y * n + x] == colour {
                    hits += 1;
                }
            }
        }
        hits
    }

    #[test]
    fn gif_decodes_with_the_requested_frames_size_timing_and_goal() {
        let (arm, traj, obs) = demo_run(120);
        let pic = picture(&arm, &traj, &obs);
        let path = temp("decode");
        write_gif(&path, &pic, 25, 240).unwrap();
        let g = decode(&path);
        std::fs::remove_file(&path).unwrap();

        assert_eq!(g.size, (240, 240));
        assert_eq!(g.repeat, Repeat::Infinite);
        assert_eq!(g.frames.len(), 25);
        assert!(g.delays[..24].iter().all(|&d| d == 10));
        assert_eq!(g.delays[24], 100);
        assert_eq!(&g.palette[..24], &PALETTE[..]);

        let view = View::new(&pic.bounds(), 240);
        let goal = view.px(pic.goal);
        let (gx, gy) = (goal.x as usize, goal.y as usize);
        for (i, f) in g.frames.iter().enumerate() {
            assert!(
                colour_near(f, 240, goal, 5.0, GREEN) > 0,
                "no goal in frame {i}"
            );
        }
        // In the first frame the arm is far away: the goal pixel itself is green.
        assert_eq!(g.frames[0][gy * 240 + gx], GREEN);
        // The arm is blue, the obstacle red, the path yellow by the end.
        let ob = view.px(obs[0].center);
        assert_eq!(g.frames[0][ob.y as usize * 240 + ob.x as usize], RED);
        assert!(g.frames[0].contains(&BLUE));
        let last = &g.frames[24];
        let tool = {
            let mut pose = ArmPose::new(8);
            assert!(pic.pose_at(119, &mut pose));
            view.px(pose.tool())
        };
        assert!(colour_near(last, 240, tool, 3.0, YELLOW) > 0, "tool marker");
    }

    #[test]
    fn short_runs_give_one_frame_per_step() {
        let (arm, traj, obs) = demo_run(5);
        let path = temp("short");
        write_gif(&path, &picture(&arm, &traj, &obs), 50, 64).unwrap();
        let g = decode(&path);
        assert_eq!(g.frames.len(), 5);
        write_gif(&path, &picture(&arm, &traj[..1], &obs), 1, 64).unwrap();
        let g = decode(&path);
        std::fs::remove_file(&path).unwrap();
        assert_eq!((g.frames.len(), g.delays[0]), (1, 100));
    }

    #[test]
    fn huge_joint_values_still_render() {
        let (arm, mut traj, obs) = demo_run(60);
        for (k, q) in traj.iter_mut().enumerate().skip(20) {
            q[k % 8] += if k % 2 == 0 { 1e13 } else { -3.7e13 };
        }
        traj[40][0] = f64::NAN;
        let path = temp("huge");
        write_gif(&path, &picture(&arm, &traj, &obs), 60, 120).unwrap();
        let g = decode(&path);
        std::fs::remove_file(&path).unwrap();
        assert_eq!((g.frames.len(), g.size), (60, (120, 120)));
    }

    #[test]
    fn bad_requests_are_clear_errors() {
        let (arm, traj, obs) = demo_run(10);
        let pic = picture(&arm, &traj, &obs);
        let path = temp("bad");
        for (frames, size, subject) in [
            (0, 200, "frames"),
            (301, 200, "frames"),
            (10, 801, "size_px"),
            (10, 16, "size_px"),
        ] {
            let err = write_gif(&path, &pic, frames, size).unwrap_err();
            assert_eq!(err.subject(), Some(subject), "{err}");
        }
        let err = write_gif(&path, &picture(&arm, &[], &obs), 10, 200).unwrap_err();
        assert_eq!(err.subject(), Some("trajectory"));
        assert!(err.to_string().contains("empty"));
        assert!(!path.exists());
        // The limits themselves are fine.
        write_gif(&path, &pic, MAX_FRAMES, MAX_SIZE).unwrap();
        assert_eq!(decode(&path).frames.len(), 10);
        std::fs::remove_file(&path).unwrap();
    }
}
