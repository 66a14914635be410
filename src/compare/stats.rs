//! Per-controller figures over every scene: outcome rates, quantiles, the plain-text tables.

use std::fmt::Write as _;

use serde::Serialize;

use super::{Avoidability, CompareReport, RunRecord};
use crate::sim::{Outcome, SimSummary};

/// Quantiles of one figure over runs (nearest rank); NaN (null in JSON) over no run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    /// Runs the figure is taken over.
    pub n: usize,
    /// Smallest.
    pub min: f64,
    /// 5th percentile.
    pub p5: f64,
    /// Median.
    pub median: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest.
    pub max: f64,
}

impl Spread {
    /// The spread of `values` (non-finite ones left out).
    ///
    /// # Examples
    /// ```
    /// let s = arm8r::compare::Spread::of([3.0, 1.0, 2.0, f64::INFINITY]);
    /// assert_eq!((s.n, s.min, s.median, s.max), (3, 1.0, 2.0, 3.0));
    /// ```
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let v = sorted(values.into_iter().filter(|v| v.is_finite()).collect());
        Self {
            n: v.len(),
            min: quantile(&v, 0.0),
            p5: quantile(&v, 0.05),
            median: quantile(&v, 0.5),
            p90: quantile(&v, 0.9),
            p95: quantile(&v, 0.95),
            max: quantile(&v, 1.0),
        }
    }
}

/// The figures of one controller (and safety-filter setting) over every scene.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerStats {
    /// Controller name, with `/on` or `/off` when the filter was set for the comparison.
    pub controller: String,
    /// The `safety_filter` parameter of its runs (null where the build has none).
    pub safety_filter: Option<bool>,
    /// Runs.
    pub runs: usize,
    /// Reached the goal without a collision (outcome `reached`), fraction of runs.
    pub success_rate: f64,
    /// Touched an obstacle at some step (outcome `collided`), fraction of runs.
    pub collision_rate: f64,
    /// Outcome `halted`, fraction of runs.
    pub halted_rate: f64,
    /// Outcome `stuck`, fraction of runs.
    pub stuck_rate: f64,
    /// Runs that lost ground: the goal error rose more than [`super::LOST_GROUND`] above
    /// its value at the start.
    pub lost_ground_runs: usize,
    /// Runs whose goal error rose more than [`super::LOST_GROUND`] above the smallest it
    /// had been before (detours included).
    pub rise_runs: usize,
    /// Runs with at least one step the predictive filter sent without a certified backup
    /// (status 20): where it could not keep the arm safe, counted.
    pub unprotected_runs: usize,
    /// Runs with at least one step the safety filter halted the arm at (status 14): the
    /// acceleration limits broken to stand still, counted.
    pub halted_step_runs: usize,
    /// Outcome `timed_out`, fraction of runs.
    pub timed_out_rate: f64,
    /// Came within ε of the goal, with or without a collision, fraction of runs.
    pub converged_rate: f64,
    /// Runs on avoidable scenes (not proven unavoidable: no obstacle crosses the fixed
    /// base).
    pub avoidable_runs: usize,
    /// Collisions among the runs on avoidable scenes, fraction of them.
    pub avoidable_collision_rate: f64,
    /// Collisions among the runs on unavoidable scenes, fraction of them.
    pub unavoidable_collision_rate: f64,
    /// Runs on witnessed scenes (a collision-free motion within the limits exists).
    pub witnessed_runs: usize,
    /// Collisions among them: each one a collision that could have been avoided.
    pub witnessed_collisions: usize,
    /// Certified minimum swept clearance of a run [m].
    pub min_swept_clearance: Spread,
    /// Time to goal of the successful runs [s].
    pub time_to_goal: Spread,
    /// Tool path length of the successful runs [m].
    pub path_length: Spread,
    /// Mean tool speed while farther than 0.5 m from the goal [m/s].
    pub cruise_tool_speed: Spread,
    /// Largest tool speed of a run [m/s].
    pub peak_tool_speed: Spread,
    /// Largest joint speed of a run [rad/s].
    pub peak_joint_speed: Spread,
    /// Largest joint acceleration of a run [rad/s²].
    pub peak_joint_acceleration: Spread,
    /// Largest joint jerk of a run [rad/s³].
    pub peak_jerk: Spread,
    /// Mean control-step cost over every step of every run [µs].
    pub step_cost_mean_us: f64,
}

/// The `p`-quantile (0..=1) of sorted values by nearest rank; NaN if empty.
///
/// # Examples
/// ```
/// use arm8r::compare::quantile;
/// assert_eq!(quantile(&[1.0, 2.0, 3.0, 4.0], 0.5), 2.0);
/// assert!(quantile(&[], 0.5).is_nan());
/// ```
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let k = ((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[k - 1]
}

pub(super) fn sorted(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v
}

pub(super) fn stats<'a>(
    name: String,
    safety_filter: Option<bool>,
    records: impl Iterator<Item = &'a RunRecord> + Clone,
    runs: impl Iterator<Item = &'a SimSummary>,
) -> ControllerStats {
    let frac = |k: usize, n: usize| if n > 0 { k as f64 / n as f64 } else { f64::NAN };
    let n = records.clone().count();
    let count = |o: Outcome| records.clone().filter(|r| r.measured.outcome == o).count();
    let avoidable = records
        .clone()
        .filter(|r| r.avoidable.is_avoidable())
        .count();
    let collided_where = |a: bool| {
        records
            .clone()
            .filter(|r| r.avoidable.is_avoidable() == a && r.measured.outcome == Outcome::Collided)
            .count()
    };
    let witnessed = records
        .clone()
        .filter(|r| r.avoidable == Avoidability::Witnessed);
    let success = || records.clone().filter(|r| r.measured.outcome.is_success());
    let spread = |f: fn(&RunRecord) -> f64| Spread::of(records.clone().map(f));
    let (cost, steps, lost, rise) = runs.fold((0.0, 0, 0, 0), |(c, s, l, d), r| {
        let lost = usize::from(r.lost_ground > super::LOST_GROUND);
        let rise = usize::from(r.largest_rise > super::LOST_GROUND);
        (
            c + r.mean_step_us * r.steps as f64,
            s + r.steps,
            l + lost,
            d + rise,
        )
    });
    ControllerStats {
        controller: name,
        safety_filter,
        runs: n,
        success_rate: frac(count(Outcome::Reached), n),
        collision_rate: frac(count(Outcome::Collided), n),
        halted_rate: frac(count(Outcome::Halted), n),
        stuck_rate: frac(count(Outcome::Stuck), n),
        lost_ground_runs: lost,
        rise_runs: rise,
        unprotected_runs: records.clone().filter(|r| r.unprotected_steps > 0).count(),
        halted_step_runs: records.clone().filter(|r| r.halted_steps > 0).count(),
        timed_out_rate: frac(count(Outcome::TimedOut), n),
        converged_rate: frac(
            records.clone().filter(|r| r.time_to_goal.is_some()).count(),
            n,
        ),
        avoidable_runs: avoidable,
        avoidable_collision_rate: frac(collided_where(true), avoidable),
        unavoidable_collision_rate: frac(collided_where(false), n - avoidable),
        witnessed_runs: witnessed.clone().count(),
        witnessed_collisions: witnessed
            .filter(|r| r.measured.outcome == Outcome::Collided)
            .count(),
        min_swept_clearance: spread(|r| r.measured.min_swept_clearance),
        time_to_goal: Spread::of(success().filter_map(|r| r.time_to_goal)),
        path_length: Spread::of(success().map(|r| r.measured.path_length)),
        cruise_tool_speed: Spread::of(records.clone().filter_map(|r| r.measured.cruise_tool_speed)),
        peak_tool_speed: spread(|r| r.measured.peak_tool_speed),
        peak_joint_speed: spread(|r| r.measured.peak_joint_speed),
        peak_joint_acceleration: spread(|r| r.measured.peak_joint_acceleration),
        peak_jerk: spread(|r| r.measured.peak_jerk),
        step_cost_mean_us: if steps > 0 {
            cost / steps as f64
        } else {
            f64::NAN
        },
    }
}

fn fixed(v: f64, d: usize) -> String {
    if v.is_finite() {
        format!("{v:.d$}")
    } else {
        "-".to_string()
    }
}

fn pct(v: f64) -> String {
    if v.is_finite() {
        format!("{:.1}%", 100.0 * v)
    } else {
        "-".to_string()
    }
}

/// What the second table's columns are.
const LEGEND: &str = "\
clr: certified minimum swept clearance [m]; t: time to goal of the successes [s];
v: cruise tool speed, the mean beyond 0.5 m from the goal [m/s]; vpk: peak tool speed [m/s];
q̈: peak joint acceleration [rad/s²]; jerk: peak joint jerk [rad/s³]; quantiles over runs;
witnessed: runs on scenes where a certified collision-free motion within the limits exists;
w. coll: collisions among them (each one avoidable)
";

/// The safety filter's settings over the rows: "on", "off", "off and on" or "unknown".
fn filter_words(rows: &[ControllerStats]) -> &'static str {
    let on = rows.iter().any(|c| c.safety_filter == Some(true));
    let off = rows.iter().any(|c| c.safety_filter == Some(false));
    match (off, on) {
        (true, true) => "off and on (/off, /on)",
        (false, true) => "on",
        (true, false) => "off",
        (false, false) => "unknown",
    }
}

impl CompareReport {
    /// A footer line naming, per controller, the runs `count` gives, if any has one.
    fn runs_footer(
        &self,
        out: &mut String,
        label: &str,
        count: impl Fn(&ControllerStats) -> usize,
    ) {
        if self.controllers.iter().all(|c| count(c) == 0) {
            return;
        }
        let runs: Vec<String> = self
            .controllers
            .iter()
            .map(|c| format!("{} {}", c.controller, count(c)))
            .collect();
        let _ = writeln!(out, "{label}: {}", runs.join(", "));
    }

    /// The figures as two plain-text tables: how the runs ended, then how they moved.
    pub fn table(&self) -> String {
        let w = self
            .controllers
            .iter()
            .map(|c| c.controller.len())
            .max()
            .unwrap_or(0)
            .max(8);
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{:<w$} {:>7} {:>8} {:>7} {:>7} {:>7} {:>8} | {:>9} {:>8} {:>10} | {:>9} {:>7}",
            "",
            "success",
            "collided",
            "stuck",
            "halted",
            "timeout",
            "converged",
            "avoidable",
            "collided",
            "unavoid. c",
            "witnessed",
            "w. coll"
        );
        for c in &self.controllers {
            let _ = writeln!(
                out,
                "{:<w$} {:>7} {:>8} {:>7} {:>7} {:>7} {:>8} | {:>9} {:>8} {:>10} | {:>9} {:>7}",
                c.controller,
                pct(c.success_rate),
                pct(c.collision_rate),
                pct(c.stuck_rate),
                pct(c.halted_rate),
                pct(c.timed_out_rate),
                pct(c.converged_rate),
                c.avoidable_runs,
                pct(c.avoidable_collision_rate),
                pct(c.unavoidable_collision_rate),
                c.witnessed_runs,
                c.witnessed_collisions,
            );
        }
        out.push('\n');
        let _ = writeln!(
            out,
            "{:<w$} {:>7} {:>7} {:>7} {:>6} {:>6} | {:>5} {:>5} {:>5} {:>6} {:>6} | {:>6} {:>6} {:>7} {:>7} | {:>7}",
            "",
            "clr min",
            "clr p5",
            "clr med",
            "t med",
            "t p90",
            "v med",
            "v p95",
            "v max",
            "vpk 95",
            "vpk mx",
            "q̈ p95",
            "q̈ max",
            "jerk 95",
            "jerk mx",
            "step µs"
        );
        for c in &self.controllers {
            let (s, t, v, p) = (
                &c.min_swept_clearance,
                &c.time_to_goal,
                &c.cruise_tool_speed,
                &c.peak_tool_speed,
            );
            let (a, j) = (&c.peak_joint_acceleration, &c.peak_jerk);
            let _ = writeln!(
                out,
                "{:<w$} {:>7} {:>7} {:>7} {:>6} {:>6} | {:>5} {:>5} {:>5} {:>6} {:>6} | {:>6} {:>6} {:>7} {:>7} | {:>7}",
                c.controller,
                fixed(s.min, 3),
                fixed(s.p5, 3),
                fixed(s.median, 3),
                fixed(t.median, 2),
                fixed(t.p90, 2),
                fixed(v.median, 2),
                fixed(v.p95, 2),
                fixed(v.max, 2),
                fixed(p.p95, 2),
                fixed(p.max, 2),
                fixed(a.p95, 1),
                fixed(a.max, 1),
                fixed(j.p95, 0),
                fixed(j.max, 0),
                fixed(c.step_cost_mean_us, 2),
            );
        }
        out.push_str(LEGEND);
        let lost: Vec<String> = self
            .controllers
            .iter()
            .map(|c| format!("{} {}/{}", c.controller, c.lost_ground_runs, c.rise_runs))
            .collect();
        let _ = writeln!(
            out,
            "lost ground/rises (runs whose goal error rose > {} m above its start/above its \
             smallest before): {}",
            super::LOST_GROUND,
            lost.join(", ")
        );
        self.runs_footer(
            &mut out,
            "runs with steps halted at once, past the acceleration limits (status 14)",
            |c| c.halted_step_runs,
        );
        self.runs_footer(
            &mut out,
            "runs with steps sent without a certified backup (status 20)",
            |c| c.unprotected_runs,
        );
        let o = &self.options;
        let sc = &self.scenes;
        let _ = writeln!(
            out,
            "scenes: {} witnessed ({}), {} unknown, {} unavoidable",
            sc.witnessed,
            pct(sc.witnessed as f64 / o.scenes.max(1) as f64),
            sc.unknown,
            sc.unavoidable
        );
        let _ = writeln!(
            out,
            "{} scenes{} × {} runs each, {} obstacle(s){}{}, seed {}, link radius {} m, safety filter {}, {}: {:.2} s wall",
            o.scenes,
            match (o.first_scene, o.scenes) {
                (0, _) | (_, 0) => String::new(),
                (first, n) => format!(" (indices {first}–{})", first + n as u64 - 1),
            },
            self.controllers.len(),
            o.obstacles,
            if o.moving { ", moving" } else { "" },
            if o.start_at_limits {
                ", starts at joint limits"
            } else {
                ""
            },
            o.seed,
            self.scene_options.link_radius,
            filter_words(&self.controllers),
            self.motion_limits,
            self.wall_time_s
        );
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_by_nearest_rank() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 0.5), 2.0);
        assert_eq!(quantile(&v, 0.9), 4.0);
        assert_eq!(quantile(&v, 1.0), 4.0);
        assert!(quantile(&[], 0.5).is_nan());
        let s = Spread::of([]);
        assert_eq!(s.n, 0);
        assert!(s.median.is_nan());
    }
}
