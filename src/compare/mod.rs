//! Comparison at scale: every controller on many random, feasible scenes.
//!
//! Scene `i` of seed `s` is drawn from a ChaCha8 generator seeded with `s` on stream `i`, so
//! a scene depends only on (seed, index) — not on how many scenes run, in which order, or
//! on how many threads. Every controller runs on the same scenes with the gains of
//! [`COMPARE_YAML`] (physical units: dt = 0.05 s, velocity and position limits on).

use rayon::prelude::*;
use serde::Serialize;

use crate::arm::ArmModel;
use crate::config::{ParamValue, Params, Settings};
use crate::controller::{ControllerKind, Pipeline};
use crate::error::Error;
use crate::sim::{simulate, SimOptions, SimSummary};
use stats::stats;

mod plots;
mod scene;
mod stats;

pub use plots::box_plot_svg;
pub use scene::generate_scene;
pub use stats::{quantile, succeeded, ControllerStats};

/// The comparison's tuning, a ROS 2 parameter file applied on top of the defaults
/// (`config/compare.yaml`; docs/compare.md tells how its gains were picked).
pub const COMPARE_YAML: &str = include_str!("../../config/compare.yaml");

/// The tuning's parameters without the file's leading comment.
fn tuning_parameters() -> &'static str {
    let mut rest = COMPARE_YAML;
    while rest.starts_with('#') {
        rest = rest.split_once('\n').map_or("", |(_, tail)| tail);
    }
    rest
}

/// What to compare.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareOptions {
    /// Number of scenes.
    pub scenes: usize,
    /// Seed of the scene generator.
    pub seed: u64,
    /// The controllers, in the order reported.
    pub controllers: Vec<ControllerKind>,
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
            controllers: ControllerKind::ALL.to_vec(),
            obstacles: 1,
            moving: false,
            overrides: None,
        }
    }
}

/// The arm of the comparison: the default arm (8 joints, 1 m links, 1.5 rad/s, ±π).
///
/// # Examples
/// ```
/// let arm = arm8r::compare::compare_arm();
/// assert_eq!((arm.dof(), arm.reach()), (8, 8.0));
/// ```
pub fn compare_arm() -> ArmModel {
    ArmModel::default_arm()
}

/// The comparison's parameter table for `controller`.
///
/// # Examples
/// ```
/// use arm8r::compare::compare_params;
/// use arm8r::ControllerKind;
/// let p = compare_params(ControllerKind::Qp).unwrap();
/// assert_eq!(p.settings().dt, 0.05);
/// assert_eq!(p.settings().pipeline.controller.kind(), ControllerKind::Qp);
/// ```
pub fn compare_params(controller: ControllerKind) -> Result<Params, Error> {
    compare_params_with(controller, None)
}

/// The comparison's parameter table for `controller` with a parameter file's
/// `(source, text)` on top.
pub fn compare_params_with(
    controller: ControllerKind,
    overrides: Option<&(String, String)>,
) -> Result<Params, Error> {
    let mut p = Params::from_yaml_str(COMPARE_YAML, "config/compare.yaml")?;
    if let Some((source, text)) = overrides {
        p.merge_yaml_str(text, source)?;
    }
    p.set(
        "controller",
        ParamValue::String(controller.name().to_string()),
    )?;
    Ok(p)
}

/// The outcome of a comparison.
#[derive(Debug, Clone, Serialize)]
pub struct CompareReport {
    /// What was compared.
    pub options: CompareOptions,
    /// The tuning's parameters (ROS 2 parameter-file text).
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
///
/// # Examples
/// ```
/// use arm8r::compare::{compare, CompareOptions};
/// use arm8r::ControllerKind;
/// let opts = CompareOptions { scenes: 2, controllers: vec![ControllerKind::Qp], ..Default::default() };
/// let report = compare(&opts, &|| {}).unwrap();
/// assert_eq!(report.controllers[0].controller, "qp");
/// assert_eq!(report.runs.len(), 2);
/// ```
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
        .map(|&c| compare_params_with(c, opts.overrides.as_ref()).map(|p| p.settings().clone()))
        .collect::<Result<_, _>>()?;
    // Fail early rather than inside a worker.
    for s in &settings {
        Pipeline::new(&arm, &s.pipeline)?;
    }
    let influence = settings[0].influence_radius;
    let started = std::time::Instant::now();
    let runs: Vec<Vec<SimSummary>> = (0..opts.scenes)
        .into_par_iter()
        .map_init(
            || {
                settings
                    .iter()
                    .map(|s| Pipeline::new(&arm, &s.pipeline).expect("checked above"))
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
        .map(|c| stats(opts.controllers[c].name(), runs.iter().map(|r| &r[c])))
        .collect();
    Ok(CompareReport {
        options: opts.clone(),
        tuning: match &opts.overrides {
            Some((source, text)) => {
                format!("{}# overrides from {source}:\n{text}", tuning_parameters())
            }
            None => tuning_parameters().to_string(),
        },
        controllers,
        wall_time_s,
        runs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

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
    fn the_report_carries_the_tuning_and_bad_overrides_name_their_file() {
        let tuning = tuning_parameters();
        assert!(
            tuning.starts_with("arm8r:\n  ros__parameters:\n"),
            "{tuning}"
        );
        assert!(COMPARE_YAML.ends_with(tuning) && COMPARE_YAML.len() > tuning.len());
        let opts = CompareOptions {
            scenes: 1,
            overrides: Some((
                "mine.yaml".into(),
                "arm8r:\n  ros__parameters:\n    dt: 0.0\n".into(),
            )),
            ..Default::default()
        };
        let e = compare(&opts, &|| {}).unwrap_err().to_string();
        assert!(e.contains("mine.yaml") && e.contains("dt"), "{e}");
        let opts = CompareOptions {
            controllers: vec![],
            ..opts
        };
        assert!(compare(&opts, &|| {}).is_err());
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
            for c in ControllerKind::ALL {
                let p = compare_params(c).unwrap();
                let s = p.settings();
                let mut pipeline = Pipeline::new(&arm, &s.pipeline).unwrap();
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
