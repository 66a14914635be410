//! Per-controller figures over every scene: quantiles and the plain-text table.

use std::fmt::Write as _;

use serde::Serialize;

use super::CompareReport;
use crate::sim::SimSummary;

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

/// The `p`-quantile (0..=1) of sorted values by nearest rank; NaN if empty.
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

/// Whether a run reached the goal without touching an obstacle.
pub fn succeeded(s: &SimSummary) -> bool {
    s.converged && s.min_clearance >= 0.0
}

pub(super) fn stats<'a>(
    name: &str,
    runs: impl Iterator<Item = &'a SimSummary> + Clone,
) -> ControllerStats {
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
    }
}
