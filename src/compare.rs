//! Comparison at scale: every controller on many random, feasible scenes.
//!
//! Scene `i` of seed `s` is drawn from a ChaCha8 generator seeded with `s` on stream `i`, so
//! a scene depends only on (seed, index) — not on how many scenes run, in which order, or
//! on how many threads. Every controller runs on the same scenes with the gains of
//! [`COMPARE_YAML`] (physical units: dt = 0.05 s, velocity and position limits on).

use std::f64::consts::PI;
use std::fmt::Write as _;

use nalgebra::Vector2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;

use crate::arm::ArmModel;
use crate::config::{ParamValue, Params, Settings, CONTROLLERS};
use crate::controller::Pipeline;
use crate::error::Error;
use crate::geometry::{min_clearance, Obstacle};
use crate::kinematics::{forward_kinematics, ArmPose};
use crate::sim::{simulate, Scenario, SimOptions, SimSummary};

/// The comparison's gains, on top of the defaults. Every controller gets the same task
/// speed: 0.5 m/s far from the goal, then an exponential approach at 1/s below 0.5 m
/// (TPRR's profile with eps_p = vmin = 0.01 and vmax = 0.5 is exactly the QP's
/// gain·error capped at max_speed). Each controller's remaining gains were picked by the
/// success rate on 1000 scenes of seed 1 (one static obstacle) from a small sweep:
///
/// - TPRR and tprr_sr: α1 = 5, α2 = 1 (α1 = 1: 68 % / 74 % success, 14 % / 10 % collisions;
///   α1 = 5: 72 % / 75 %, 12 % / 9 %); tprr_sr damps below σ = 0.05 up to λ = 0.05.
/// - APF: ‖q̇‖ = 0.3 rad/s (the tool then moves at roughly the others' 0.5 m/s), a conic
///   well beyond 1 m so the balance with the repulsion does not depend on the goal's
///   distance, η = 0.01 (the repulsion equals a 1 m attraction near 0.1 m clearance) and
///   the linear settle within 0.5 m that lets it converge. η = 0.001 or α = 0.5 converge
///   a little more often (65–70 %) but collide (3–8 %); η = 0.01, α = 0.3 never did.
/// - QP: its defaults, slack weight 1000, damper gain 1/s, safety distance 0.05 m
///   (weight 1000: 85.5 % success; 300: 85.5 %; 100: 85.1 %; 10: 83.9 %; no collision
///   at any weight since each step's clearance is checked exactly — before that check,
///   weight 1000 gave 88 % success with 3.3 % collisions, 10 gave 84 % with none).
///
/// Every obstacle repels within 0.3 m of its surface; dt = 0.05 s, ε = 0.01 m, 600 steps
/// (30 s), the URDF's 1.5 rad/s velocity limits and ±π position limits less 0.05 rad.
pub const COMPARE_YAML: &str = "arm8r:
  ros__parameters:
    dt: 0.05
    eps: 0.01
    max_steps: 600
    influence_radius: 0.3
    closest_point: exact
    velocity_limits: true
    velocity_limit: 0.0
    position_limits: true
    position_limit_margin: 0.05
    tprr:
      alpha1_mode: constant
      alpha1: 5.0
      alpha2: 1.0
      eps_p: 0.01
      vmin: 0.01
      vmax: 0.5
      lambda_p: 50.0
    tprr_sr:
      sigma_threshold: 0.05
      lambda_max: 0.05
    apf:
      zeta: 1.0
      eta: 0.01
      alpha: 0.3
      conic_distance: 1.0
      settle_distance: 0.5
    qp:
      gain: 1.0
      max_speed: 0.5
      slack_weight: 1000.0
      damper_gain: 1.0
      safety_distance: 0.05
";

/// What to compare.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareOptions {
    /// Number of scenes.
    pub scenes: usize,
    /// Seed of the scene generator.
    pub seed: u64,
    /// Controller names.
    pub controllers: Vec<String>,
    /// Obstacles per scene.
    pub obstacles: usize,
    /// Obstacles move at a constant velocity.
    pub moving: bool,
    /// A ROS 2 parameter file's text applied on top of [`COMPARE_YAML`] for every
    /// controller (e.g. another dt or gains), with the name to report errors under.
    pub overrides: Option<(String, String)>,
}

impl Default for CompareOptions {
    fn default() -> Self {
        Self {
            scenes: 1000,
            seed: 1,
            controllers: CONTROLLERS.iter().map(|s| s.to_string()).collect(),
            obstacles: 1,
            moving: false,
            overrides: None,
        }
    }
}

/// Scene generator limits.
const GOAL_RADIUS: (f64, f64) = (1.0, 7.0);
/// Goal kept this far outside every obstacle's body [m].
const GOAL_MARGIN: f64 = 0.15;
/// Start clearance above the influence distance [m].
const START_MARGIN: f64 = 0.05;
/// Speed range of a moving obstacle [m/s].
const OBSTACLE_SPEED: (f64, f64) = (0.05, 0.25);

/// The arm of the comparison: 8 joints, 1 m links, 1.5 rad/s, ±π.
pub fn compare_arm() -> ArmModel {
    ArmModel::uniform(8, 1.0, 1.5).expect("valid arm")
}

/// The comparison's parameter table for `controller`.
pub fn compare_params(controller: &str) -> Result<Params, Error> {
    compare_params_with(controller, None)
}

/// The comparison's parameter table for `controller` with a parameter file's
/// `(source, text)` on top.
pub fn compare_params_with(
    controller: &str,
    overrides: Option<&(String, String)>,
) -> Result<Params, Error> {
    let mut p = Params::from_yaml_str(COMPARE_YAML, "compare tuning")?;
    if let Some((source, text)) = overrides {
        p.merge_yaml_str(text, source)?;
    }
    p.set("controller", ParamValue::String(controller.to_string()))?;
    Ok(p)
}

/// Scene `index` of `seed`: a collision-free random start, a goal in reach and `obstacles`
/// obstacles (points or discs) clear of the start pose by more than their influence, the
/// goal outside every body by [`GOAL_MARGIN`]. With `moving`, each obstacle drifts toward
/// the arm at a constant speed.
pub fn generate_scene(
    arm: &ArmModel,
    seed: u64,
    index: u64,
    obstacles: usize,
    moving: bool,
    influence: f64,
) -> Scenario {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    let n = arm.dof();
    let mut pose = ArmPose::new(n);
    loop {
        // A loosely curled start: the base joint anywhere, the others within ±70°.
        let q0: Vec<f64> = (0..n)
            .map(|i| {
                let r = if i == 0 { PI } else { 1.2 };
                let lim = &arm.limits[i];
                rng.gen_range(-r..r).clamp(lim.lower + 0.1, lim.upper - 0.1)
            })
            .collect();
        forward_kinematics(arm, &q0, &mut pose);
        let r = rng.gen_range(GOAL_RADIUS.0..GOAL_RADIUS.1);
        let a = rng.gen_range(-PI..PI);
        let goal = Vector2::new(r * a.cos(), r * a.sin());
        let tool = pose.tool();
        let mut placed = Vec::with_capacity(obstacles);
        for _ in 0..200 {
            if placed.len() == obstacles {
                break;
            }
            let radius = if rng.gen_bool(0.5) {
                0.0
            } else {
                rng.gen_range(0.1..0.5)
            };
            // Mostly in the way (near the segment from tool to goal), sometimes anywhere.
            let center = if rng.gen_bool(0.8) {
                let t = rng.gen_range(0.2..0.8);
                let along = tool + (goal - tool) * t;
                along
                    + Vector2::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0))
                        * (1.0 + radius)
            } else {
                let rr = rng.gen_range(1.0..7.5);
                let aa = rng.gen_range(-PI..PI);
                Vector2::new(rr * aa.cos(), rr * aa.sin())
            };
            let mut o = Obstacle::disc(center.x, center.y, radius, influence);
            if moving {
                let mid = pose.points[n / 2];
                let to = mid - center;
                let heading = to.y.atan2(to.x) + rng.gen_range(-0.8..0.8);
                let speed = rng.gen_range(OBSTACLE_SPEED.0..OBSTACLE_SPEED.1);
                o.velocity = Vector2::new(heading.cos(), heading.sin()) * speed;
            }
            let clear_start =
                min_clearance(&pose, std::slice::from_ref(&o)) > influence + START_MARGIN;
            let goal_free = (goal - center).norm() > radius + GOAL_MARGIN;
            if clear_start && goal_free {
                placed.push(o);
            }
        }
        if placed.len() == obstacles {
            return Scenario {
                q0,
                goal,
                obstacles: placed,
            };
        }
    }
}

/// The figures of one controller over every scene.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerStats {
    /// Controller name.
    pub controller: String,
    /// Runs.
    pub runs: usize,
    /// Converged without collision, fraction of runs.
    pub success_rate: f64,
    /// Minimum clearance < 0 at some step, fraction of runs.
    pub collision_rate: f64,
    /// Converged (with or without collision), fraction of runs.
    pub converged_rate: f64,
    /// Minimum clearance over the run: smallest over runs [m].
    pub min_clearance_min: f64,
    /// 5th percentile [m].
    pub min_clearance_p5: f64,
    /// Median [m].
    pub min_clearance_median: f64,
    /// Time to goal of the successful runs: median [s].
    pub time_to_goal_median: f64,
    /// 90th percentile [s].
    pub time_to_goal_p90: f64,
    /// Largest |Δq_i| of a step: largest over runs [rad].
    pub joint_step_max: f64,
    /// 99th percentile over runs [rad].
    pub joint_step_p99: f64,
    /// Mean control-step cost over every step of every run [µs].
    pub step_cost_mean_us: f64,
}

/// The outcome of a comparison.
#[derive(Debug, Clone, Serialize)]
pub struct CompareReport {
    /// What was compared.
    pub options: CompareOptions,
    /// The tuning (ROS 2 parameter-file text).
    pub tuning: String,
    /// Per controller, in the order asked.
    pub controllers: Vec<ControllerStats>,
    /// Wall-clock time of the runs [s].
    pub wall_time_s: f64,
    /// Per run, `runs[scene][controller]`.
    #[serde(skip)]
    pub runs: Vec<Vec<SimSummary>>,
}

/// Runs every controller of `opts` on every scene, in parallel over the scenes;
/// `on_scene` is called once per finished scene (for a progress bar).
pub fn compare(
    opts: &CompareOptions,
    on_scene: &(dyn Fn() + Sync),
) -> Result<CompareReport, Error> {
    if opts.controllers.is_empty() {
        return Err(Error::input("--controllers", "no controller given"));
    }
    let arm = compare_arm();
    let settings: Vec<Settings> = opts
        .controllers
        .iter()
        .map(|c| compare_params_with(c, opts.overrides.as_ref()).map(|p| p.settings().clone()))
        .collect::<Result<_, _>>()?;
    // Fail early on a bad name rather than inside a worker.
    for s in &settings {
        Pipeline::new(&arm, s)?;
    }
    let influence = settings[0].influence_radius;
    let started = std::time::Instant::now();
    let runs: Vec<Vec<SimSummary>> = (0..opts.scenes)
        .into_par_iter()
        .map_init(
            || {
                settings
                    .iter()
                    .map(|s| Pipeline::new(&arm, s).expect("checked above"))
                    .collect::<Vec<_>>()
            },
            |pipelines, i| {
                let scene = generate_scene(
                    &arm,
                    opts.seed,
                    i as u64,
                    opts.obstacles,
                    opts.moving,
                    influence,
                );
                let out = pipelines
                    .iter_mut()
                    .zip(&settings)
                    .map(|(p, s)| {
                        simulate(&arm, p, &scene, SimOptions::from_settings(s, false)).summary
                    })
                    .collect();
                on_scene();
                out
            },
        )
        .collect();
    let wall_time_s = started.elapsed().as_secs_f64();
    let controllers = (0..opts.controllers.len())
        .map(|c| stats(&opts.controllers[c], runs.iter().map(|r| &r[c])))
        .collect();
    Ok(CompareReport {
        options: opts.clone(),
        tuning: match &opts.overrides {
            Some((source, text)) => format!("{COMPARE_YAML}# overrides from {source}:\n{text}"),
            None => COMPARE_YAML.to_string(),
        },
        controllers,
        wall_time_s,
        runs,
    })
}

/// The `p`-quantile (0..=1) of sorted values by nearest rank; NaN if empty.
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let k = ((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[k - 1]
}

fn sorted(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v
}

/// Whether a run reached the goal without touching an obstacle.
pub fn succeeded(s: &SimSummary) -> bool {
    s.converged && s.min_clearance >= 0.0
}

fn stats<'a>(name: &str, runs: impl Iterator<Item = &'a SimSummary> + Clone) -> ControllerStats {
    let n = runs.clone().count();
    let frac = |k: usize| if n > 0 { k as f64 / n as f64 } else { f64::NAN };
    let clear = sorted(runs.clone().map(|r| r.min_clearance).collect());
    let time = sorted(
        runs.clone()
            .filter(|r| succeeded(r))
            .map(|r| r.sim_time)
            .collect(),
    );
    let step = sorted(runs.clone().map(|r| r.max_joint_step).collect());
    let (cost, steps) = runs.clone().fold((0.0, 0usize), |(c, s), r| {
        (c + r.mean_step_us * r.steps as f64, s + r.steps)
    });
    ControllerStats {
        controller: name.to_string(),
        runs: n,
        success_rate: frac(runs.clone().filter(|r| succeeded(r)).count()),
        collision_rate: frac(runs.clone().filter(|r| r.min_clearance < 0.0).count()),
        converged_rate: frac(runs.clone().filter(|r| r.converged).count()),
        min_clearance_min: quantile(&clear, 0.0),
        min_clearance_p5: quantile(&clear, 0.05),
        min_clearance_median: quantile(&clear, 0.5),
        time_to_goal_median: quantile(&time, 0.5),
        time_to_goal_p90: quantile(&time, 0.9),
        joint_step_max: quantile(&step, 1.0),
        joint_step_p99: quantile(&step, 0.99),
        step_cost_mean_us: if steps > 0 {
            cost / steps as f64
        } else {
            f64::NAN
        },
    }
}

impl CompareReport {
    /// The figures as a plain-text table.
    pub fn table(&self) -> String {
        let f = |v: f64, d: usize| {
            if v.is_finite() {
                format!("{v:.d$}")
            } else {
                "-".to_string()
            }
        };
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{:<8} {:>7} {:>7} {:>8} {:>8} {:>8} {:>7} {:>7} {:>8} {:>8} {:>8}",
            "",
            "success",
            "collide",
            "clr min",
            "clr p5",
            "clr med",
            "t med",
            "t p90",
            "dq max",
            "dq p99",
            "step µs"
        );
        for c in &self.controllers {
            let _ = writeln!(
                out,
                "{:<8} {:>6.1}% {:>6.1}% {:>8} {:>8} {:>8} {:>7} {:>7} {:>8} {:>8} {:>8}",
                c.controller,
                100.0 * c.success_rate,
                100.0 * c.collision_rate,
                f(c.min_clearance_min, 3),
                f(c.min_clearance_p5, 3),
                f(c.min_clearance_median, 3),
                f(c.time_to_goal_median, 2),
                f(c.time_to_goal_p90, 2),
                f(c.joint_step_max, 3),
                f(c.joint_step_p99, 3),
                f(c.step_cost_mean_us, 2),
            );
        }
        let _ = writeln!(
            out,
            "{} scenes × {} controllers, {} obstacle(s){}, seed {}: {:.2} s wall",
            self.options.scenes,
            self.options.controllers.len(),
            self.options.obstacles,
            if self.options.moving { ", moving" } else { "" },
            self.options.seed,
            self.wall_time_s
        );
        out
    }

    /// SVG box plots (file name, document): minimum clearance, time to goal of the
    /// successful runs, largest joint step, and control-step cost per run.
    pub fn svg_plots(&self) -> Vec<(&'static str, String)> {
        let series = |f: &dyn Fn(&SimSummary) -> Option<f64>| -> Vec<(String, Vec<f64>)> {
            self.options
                .controllers
                .iter()
                .enumerate()
                .map(|(c, name)| {
                    let v = self
                        .runs
                        .iter()
                        .filter_map(|r| f(&r[c]))
                        .filter(|v| v.is_finite());
                    (name.clone(), sorted(v.collect()))
                })
                .collect()
        };
        vec![
            (
                "min_clearance.svg",
                box_plot_svg(
                    "Minimum clearance over a run",
                    "m",
                    &series(&|r| Some(r.min_clearance)),
                    Some(0.0),
                ),
            ),
            (
                "time_to_goal.svg",
                box_plot_svg(
                    "Time to goal (successful runs)",
                    "s",
                    &series(&|r| succeeded(r).then_some(r.sim_time)),
                    None,
                ),
            ),
            (
                "joint_step.svg",
                box_plot_svg(
                    "Largest joint step |Δq_i| of a run",
                    "rad",
                    &series(&|r| Some(r.max_joint_step)),
                    None,
                ),
            ),
            (
                "step_cost.svg",
                box_plot_svg(
                    "Mean control-step cost of a run",
                    "µs",
                    &series(&|r| Some(r.mean_step_us)),
                    None,
                ),
            ),
        ]
    }
}

const COLORS: [&str; 6] = [
    "#1f5fa8", "#f28e00", "#2ca02c", "#d62728", "#7b4fa8", "#8c564b",
];

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// A hand-written SVG box plot: per series a box from p25 to p75, the median, whiskers to
/// p5 and p95, and the minimum and maximum as dots; `reference` draws a dashed line.
pub fn box_plot_svg(
    title: &str,
    unit: &str,
    series: &[(String, Vec<f64>)],
    reference: Option<f64>,
) -> String {
    let (w, h) = (640.0, 360.0);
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
        xml_escape(title)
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
        xml_escape(unit)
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
            xml_escape(name),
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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn scenes_are_reproducible_and_feasible() {
        let arm = compare_arm();
        for moving in [false, true] {
            for i in 0..200 {
                let a = generate_scene(&arm, 7, i, 3, moving, 0.3);
                let b = generate_scene(&arm, 7, i, 3, moving, 0.3);
                assert_eq!(a, b);
                a.validate(&arm).unwrap();
                assert!(!a.goal_out_of_reach(&arm));
                let r = a.goal.norm();
                assert!((GOAL_RADIUS.0..=GOAL_RADIUS.1).contains(&r));
                let mut pose = ArmPose::new(arm.dof());
                forward_kinematics(&arm, &a.q0, &mut pose);
                assert_eq!(a.obstacles.len(), 3);
                for o in &a.obstacles {
                    assert!(min_clearance(&pose, std::slice::from_ref(o)) > o.influence);
                    assert!((a.goal - o.center).norm() > o.radius + GOAL_MARGIN);
                    assert_eq!(o.velocity != Vector2::zeros(), moving);
                }
                for (q, l) in a.q0.iter().zip(&arm.limits) {
                    assert!(*q > l.lower && *q < l.upper);
                }
            }
        }
        // Different indices and seeds give different scenes.
        let a = generate_scene(&arm, 7, 0, 1, false, 0.3);
        assert_ne!(a, generate_scene(&arm, 7, 1, 1, false, 0.3));
        assert_ne!(a, generate_scene(&arm, 8, 0, 1, false, 0.3));
    }

    #[test]
    fn small_compare_reports_every_figure() {
        let opts = CompareOptions {
            scenes: 20,
            seed: 3,
            moving: true,
            overrides: None,
            ..Default::default()
        };
        let report = compare(&opts, &|| {}).unwrap();
        assert_eq!(report.runs.len(), 20);
        let json = serde_json::to_value(&report).unwrap();
        let cs = json["controllers"].as_array().unwrap();
        assert_eq!(cs.len(), 4);
        for key in [
            "controller",
            "runs",
            "success_rate",
            "collision_rate",
            "min_clearance_min",
            "min_clearance_p5",
            "min_clearance_median",
            "time_to_goal_median",
            "time_to_goal_p90",
            "joint_step_max",
            "joint_step_p99",
            "step_cost_mean_us",
        ] {
            assert!(cs[0].get(key).is_some(), "missing {key}");
        }
        assert!(json["wall_time_s"].is_number());
        assert_eq!(json["options"]["scenes"], 20);
        let names: Vec<_> = cs
            .iter()
            .map(|c| c["controller"].as_str().unwrap())
            .collect();
        assert_eq!(names, ["tprr", "tprr_sr", "apf", "qp"]);
        // Same seed, same figures (timing aside).
        let again = compare(&opts, &|| {}).unwrap();
        for (a, b) in report
            .runs
            .iter()
            .flatten()
            .zip(again.runs.iter().flatten())
        {
            assert_eq!(
                (a.converged, a.steps, a.min_clearance),
                (b.converged, b.steps, b.min_clearance)
            );
        }
        for (name, svg) in report.svg_plots() {
            assert!(
                svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
                "{name}"
            );
            assert!(!svg.contains("NaN") && !svg.contains("inf"), "{name}");
        }
        assert!(report.table().contains("qp"));
    }

    #[test]
    fn unknown_controller_is_an_error() {
        let opts = CompareOptions {
            scenes: 1,
            controllers: vec!["pid".into()],
            ..Default::default()
        };
        assert!(compare(&opts, &|| {}).is_err());
    }

    #[test]
    fn quantiles_by_nearest_rank() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 0.5), 2.0);
        assert_eq!(quantile(&v, 0.9), 4.0);
        assert_eq!(quantile(&v, 1.0), 4.0);
        assert!(quantile(&[], 0.5).is_nan());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        #[test]
        fn no_nan_on_random_scenes(
            seed in any::<u64>(),
            index in 0u64..1_000_000,
            k in 0usize..4,
            moving in any::<bool>(),
        ) {
            let arm = compare_arm();
            let scene = generate_scene(&arm, seed, index, k, moving, 0.3);
            for c in CONTROLLERS {
                let p = compare_params(c).unwrap();
                let s = p.settings();
                let mut pipeline = Pipeline::new(&arm, s).unwrap();
                let mut opts = SimOptions::from_settings(s, true);
                opts.max_steps = 150;
                let run = simulate(&arm, &mut pipeline, &scene, opts);
                for q in &run.trajectory {
                    prop_assert!(q.iter().all(|v| v.is_finite()), "{c}: non-finite q");
                }
                // q̇ = Δq/dt along the trajectory.
                for w in run.trajectory.windows(2) {
                    for (a, b) in w[0].iter().zip(&w[1]) {
                        let qdot = (b - a) / s.dt;
                        prop_assert!(qdot.is_finite() && qdot.abs() <= 1.5 + 1e-9, "{c}: q̇ = {qdot}");
                    }
                }
                let r = &run.summary;
                for v in [r.sim_time, r.final_error, r.max_dq_norm, r.max_joint_step, r.mean_step_us] {
                    prop_assert!(v.is_finite(), "{c}: {r:?}");
                }
                prop_assert!(!r.min_clearance.is_nan() && !r.final_clearance.is_nan(), "{c}: {r:?}");
                if k > 0 {
                    prop_assert!(r.min_clearance.is_finite());
                }
            }
        }
    }
}
