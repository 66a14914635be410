//! Comparison at scale: every controller on many random, feasible scenes.
//!
//! Scene `i` of seed `s` is drawn from a ChaCha8 generator seeded with `s` on stream `i`, so
//! a scene depends only on (seed, index) — not on how many scenes run, in which order, or
//! on how many threads. Every controller runs on the same scenes with the gains of
//! [`COMPARE_YAML`] (physical units: dt = 0.05 s, velocity and position limits on).

use std::str::FromStr;

use rayon::prelude::*;
use serde::Serialize;

use crate::arm::ArmModel;
use crate::config::{ParamValue, Params, Settings};
use crate::controller::{ControllerKind, Pipeline, PipelineConfig};
use crate::error::Error;
use crate::sim::{simulate, Scenario, SimOptions, SimSummary};
use stats::stats;

mod plots;
mod record;
mod scene;
mod stats;
mod witness;

pub use plots::box_plot_svg;
pub use record::{records_csv, RunRecord, RECORDS_CSV_HEADER};
pub use scene::{avoidable, generate_scene, start_at_limits, SceneOptions};
pub use stats::{quantile, ControllerStats, Spread};
pub use witness::{
    avoidability, witness_clearances, witness_limits, Avoidability, Witness, WitnessLimits,
};

/// The comparison's tuning, a ROS 2 parameter file applied on top of the defaults
/// (`config/compare.yaml`; docs/compare.md tells how its gains were picked).
pub const COMPARE_YAML: &str = include_str!("../../config/compare.yaml");

/// A run "lost ground" when its goal error rose, at any time, more than this above its
/// value at the start [m] ([`SimSummary::lost_ground`]); the same margin above the
/// smallest error before counts a rise ([`SimSummary::largest_rise`]: a detour around
/// an obstacle, or ground lost after coming closer).
pub const LOST_GROUND: f64 = 0.05;

/// The parameter that switches the safety filter under every controller.
pub const SAFETY_FILTER: &str = "safety_filter";

/// The tuning's parameters without the file's leading comment.
fn tuning_parameters() -> &'static str {
    let mut rest = COMPARE_YAML;
    while rest.starts_with('#') {
        rest = rest.split_once('\n').map_or("", |(_, tail)| tail);
    }
    rest
}

/// Which safety-filter settings to run every controller with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FilterChoice {
    /// As the tuning (and `--config`) set it.
    Configured,
    /// `safety_filter: true`.
    On,
    /// `safety_filter: false`.
    Off,
    /// Each controller twice, off then on.
    Both,
}

impl FilterChoice {
    /// The values of [`SAFETY_FILTER`] to run with; `None` leaves the parameter alone.
    pub fn values(self) -> &'static [Option<bool>] {
        match self {
            FilterChoice::Configured => &[None],
            FilterChoice::On => &[Some(true)],
            FilterChoice::Off => &[Some(false)],
            FilterChoice::Both => &[Some(false), Some(true)],
        }
    }
}

impl FromStr for FilterChoice {
    type Err = Error;

    /// `on`, `off`, `both` or `configured`.
    ///
    /// # Examples
    /// ```
    /// use arm8r::compare::FilterChoice;
    /// assert_eq!("both".parse::<FilterChoice>().unwrap(), FilterChoice::Both);
    /// assert!("maybe".parse::<FilterChoice>().unwrap_err().to_string().contains("--filter"));
    /// ```
    fn from_str(s: &str) -> Result<Self, Error> {
        match s {
            "configured" => Ok(FilterChoice::Configured),
            "on" => Ok(FilterChoice::On),
            "off" => Ok(FilterChoice::Off),
            "both" => Ok(FilterChoice::Both),
            _ => Err(Error::input(
                "--filter",
                format!("expected on, off, both or configured, got '{s}'"),
            )),
        }
    }
}

/// What to compare.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareOptions {
    /// Number of scenes.
    pub scenes: usize,
    /// Index of the first scene: scenes `first_scene..first_scene + scenes` run, so a long
    /// comparison can run in slices whose records, joined, are the whole run's.
    pub first_scene: u64,
    /// Seed of the scene generator.
    pub seed: u64,
    /// The controllers, in the order reported.
    pub controllers: Vec<ControllerKind>,
    /// Obstacles per scene.
    pub obstacles: usize,
    /// Obstacles move at a constant velocity.
    pub moving: bool,
    /// The safety filter's settings to run every controller with.
    pub filter: FilterChoice,
    /// Start poses with joints at and near their position limits
    /// ([`scene::start_at_limits`]).
    pub start_at_limits: bool,
    /// A ROS 2 parameter file's text applied on top of [`COMPARE_YAML`] for every
    /// controller (e.g. another dt or gains), with the name to report errors under.
    pub overrides: Option<(String, String)>,
}

impl Default for CompareOptions {
    fn default() -> Self {
        Self {
            scenes: 1000,
            first_scene: 0,
            seed: 1,
            controllers: ControllerKind::ALL.to_vec(),
            obstacles: 1,
            moving: false,
            filter: FilterChoice::Configured,
            start_at_limits: false,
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
    compare_params_with(controller, None, None)
}

/// The comparison's parameter table for `controller` with a parameter file's
/// `(source, text)` on top and, if given, the safety filter switched on or off (an error
/// naming [`SAFETY_FILTER`] where the build has no such parameter).
pub fn compare_params_with(
    controller: ControllerKind,
    overrides: Option<&(String, String)>,
    filter: Option<bool>,
) -> Result<Params, Error> {
    let mut p = Params::from_yaml_str(COMPARE_YAML, "config/compare.yaml")?;
    if let Some((source, text)) = overrides {
        p.merge_yaml_str(text, source)?;
    }
    p.set(
        "controller",
        ParamValue::String(controller.name().to_string()),
    )?;
    if let Some(on) = filter {
        p.set(SAFETY_FILTER, ParamValue::Bool(on))?;
    }
    Ok(p)
}

/// The value of [`SAFETY_FILTER`] in `params`; `None` where the build has no such
/// parameter.
pub fn filter_setting(params: &Params) -> Option<bool> {
    match params.get(SAFETY_FILTER) {
        Some(ParamValue::Bool(on)) => Some(*on),
        _ => None,
    }
}

/// The scenes' make-up under `settings` for `arm`: their influence radius and the links'
/// thickness (as the pipeline resolves `link_radius`).
pub fn scene_options(
    arm: &ArmModel,
    settings: &Settings,
    obstacles: usize,
    moving: bool,
) -> SceneOptions {
    SceneOptions {
        obstacles,
        moving,
        influence: settings.influence_radius,
        link_radius: settings.pipeline.link_radius.resolve(arm),
    }
}

/// One comparison scene, ready to run or rerun: what `arm8r simulate --scene` runs.
#[derive(Debug, Clone)]
pub struct ComparisonScene {
    /// The run's parameter table (the tuning, overrides, controller, filter).
    pub params: Params,
    /// Start, goal and obstacles.
    pub scenario: Scenario,
    /// What the scene was generated from.
    pub options: SceneOptions,
    /// Witnessed, unknown or unavoidable (see [`avoidability`]).
    pub avoidable: Avoidability,
    /// The limits of a witness (the run's).
    pub limits: WitnessLimits,
    /// The certified collision-free motion, if one was found.
    pub witness: Option<Witness>,
}

/// Scene `index` of `seed` as `compare` runs it for `controller`.
///
/// # Examples
/// ```
/// use arm8r::compare::comparison_scene;
/// use arm8r::ControllerKind;
/// let s = comparison_scene(1, 9, ControllerKind::Tprr, None, None, 1, false).unwrap();
/// assert_eq!(s.scenario.obstacles.len(), 1);
/// // Static obstacles start clear of the arm: holding still is a witness.
/// assert_eq!(s.avoidable, arm8r::compare::Avoidability::Witnessed);
/// ```
pub fn comparison_scene(
    seed: u64,
    index: u64,
    controller: ControllerKind,
    overrides: Option<&(String, String)>,
    filter: Option<bool>,
    obstacles: usize,
    moving: bool,
) -> Result<ComparisonScene, Error> {
    let params = compare_params_with(controller, overrides, filter)?;
    let s = params.settings();
    let arm = compare_arm();
    let options = scene_options(&arm, s, obstacles, moving);
    let scenario = generate_scene(&arm, seed, index, &options);
    let limits = witness_limits(&arm, s)?;
    let (avoidable, witness) = avoidability(&arm, &scenario, &limits);
    Ok(ComparisonScene {
        params,
        scenario,
        options,
        avoidable,
        limits,
        witness,
    })
}

/// One controller and safety-filter setting of a comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Variant {
    controller: ControllerKind,
    filter: Option<bool>,
}

/// The outcome of a comparison.
#[derive(Debug, Clone, Serialize)]
pub struct CompareReport {
    /// What was compared.
    pub options: CompareOptions,
    /// What the scenes were made of.
    pub scene_options: SceneOptions,
    /// The tuning's parameters (ROS 2 parameter-file text).
    pub tuning: String,
    /// Per controller (and filter setting), in the order asked.
    pub controllers: Vec<ControllerStats>,
    /// The motion limits every run had, in words (for the table's footer).
    pub motion_limits: String,
    /// The scenes by avoidability.
    pub scenes: SceneCounts,
    /// Wall-clock time of the runs [s].
    pub wall_time_s: f64,
    /// Every run, scene-major: `records[scene * controllers.len() + c]`.
    pub records: Vec<RunRecord>,
    /// Every run's full summary, timing included, in the order of `records`.
    #[serde(skip)]
    pub runs: Vec<SimSummary>,
}

/// Runs every controller of `opts` on every scene, in parallel over the scenes;
/// `on_scene` is called once per finished scene (for a progress bar). Every run gets a
/// fresh pipeline, so a run depends only on its scene and tuning.
///
/// # Examples
/// ```
/// use arm8r::compare::{compare, CompareOptions};
/// use arm8r::ControllerKind;
/// let opts = CompareOptions { scenes: 2, controllers: vec![ControllerKind::Qp], ..Default::default() };
/// let report = compare(&opts, &|| {}).unwrap();
/// assert_eq!(report.controllers[0].controller, "qp/off"); // the tuning's filter setting
/// assert_eq!(report.records.len(), 2);
/// assert_eq!(report.records[1].scene, 1);
/// ```
pub fn compare(
    opts: &CompareOptions,
    on_scene: &(dyn Fn() + Sync),
) -> Result<CompareReport, Error> {
    if opts.controllers.is_empty() {
        return Err(Error::input("--controllers", "no controller given"));
    }
    let arm = compare_arm();
    let variants: Vec<Variant> = opts
        .controllers
        .iter()
        .flat_map(|&controller| {
            opts.filter
                .values()
                .iter()
                .map(move |&filter| Variant { controller, filter })
        })
        .collect();
    let params: Vec<Params> = variants
        .iter()
        .map(|v| compare_params_with(v.controller, opts.overrides.as_ref(), v.filter))
        .collect::<Result<_, _>>()?;
    let settings: Vec<&Settings> = params.iter().map(|p| p.settings()).collect();
    // Fail early rather than inside a worker.
    for s in &settings {
        Pipeline::new(&arm, &s.pipeline)?;
    }
    let scene_opts = scene_options(&arm, settings[0], opts.obstacles, opts.moving);
    let motion_limits = describe_motion_limits(&arm, &settings[0].pipeline)?;
    let limits = witness_limits(&arm, settings[0])?;
    let margin = settings[0].pipeline.position_limit_margin.unwrap_or(0.0);
    let started = std::time::Instant::now();
    let first = opts.first_scene;
    let last = first.checked_add(opts.scenes as u64).ok_or_else(|| {
        Error::input(
            "--first-scene",
            format!("{first} + {} scenes is past the last index", opts.scenes),
        )
    })?;
    let per_scene: Vec<(Avoidability, Vec<SimSummary>)> = (first..last)
        .into_par_iter()
        .map(|i| {
            let mut scene = generate_scene(&arm, opts.seed, i, &scene_opts);
            if opts.start_at_limits {
                scene::start_at_limits(&arm, &mut scene, opts.seed, i, &scene_opts, margin);
            }
            let runs = settings
                .iter()
                .map(|s| {
                    let mut pipeline = Pipeline::new(&arm, &s.pipeline).expect("checked above");
                    simulate(
                        &arm,
                        &mut pipeline,
                        &scene,
                        SimOptions::from_settings(s, false),
                    )
                    .summary
                })
                .collect();
            on_scene();
            (avoidability(&arm, &scene, &limits).0, runs)
        })
        .collect();
    let wall_time_s = started.elapsed().as_secs_f64();
    let filters: Vec<Option<bool>> = params.iter().map(filter_setting).collect();
    let mut records = Vec::with_capacity(opts.scenes * variants.len());
    let mut runs = Vec::with_capacity(records.capacity());
    let mut scenes = SceneCounts::default();
    for (i, (avoidable, summaries)) in per_scene.into_iter().enumerate() {
        scenes.add(avoidable);
        for (v, summary) in summaries.into_iter().enumerate() {
            records.push(RunRecord::new(
                opts.seed,
                first + i as u64,
                filters[v],
                avoidable,
                &summary,
            ));
            runs.push(summary);
        }
    }
    let k = variants.len();
    let controllers = variants
        .iter()
        .enumerate()
        .map(|(v, variant)| {
            // Every row names the filter as it ran (as configured or as `--filter` set it),
            // so a table never leaves open whether the filter was on.
            let label = match filters[v] {
                None => variant.controller.name().to_string(),
                Some(on) => format!("{}/{}", variant.controller, if on { "on" } else { "off" }),
            };
            let pick = |i: usize| i % k == v;
            stats(
                label,
                filters[v],
                records
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| pick(*i))
                    .map(|(_, r)| r),
                runs.iter()
                    .enumerate()
                    .filter(|(i, _)| pick(*i))
                    .map(|(_, r)| r),
            )
        })
        .collect();
    Ok(CompareReport {
        options: opts.clone(),
        scene_options: scene_opts,
        tuning: match &opts.overrides {
            Some((source, text)) => {
                format!("{}# overrides from {source}:\n{text}", tuning_parameters())
            }
            None => tuning_parameters().to_string(),
        },
        controllers,
        motion_limits,
        scenes,
        wall_time_s,
        records,
        runs,
    })
}

/// The motion limits of `config` on `arm` in words: the acceleration limits' range and
/// the link-speed cap, or "off".
///
/// # Examples
/// ```
/// use arm8r::compare::describe_motion_limits;
/// use arm8r::{ArmModel, Params};
/// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
/// let study = Params::new();
/// assert_eq!(describe_motion_limits(&arm, &study.settings().pipeline).unwrap(), "motion limits off");
/// ```
pub fn describe_motion_limits(arm: &ArmModel, config: &PipelineConfig) -> Result<String, Error> {
    let mut parts = Vec::new();
    if let Some(limits) = config.acceleration_limits.resolve(arm)? {
        let lo = limits.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = limits.iter().copied().fold(0.0, f64::max);
        parts.push(if lo == hi {
            format!("acceleration {lo} rad/s²")
        } else {
            format!("acceleration {lo}–{hi} rad/s²")
        });
    }
    if let Some(v) = config.max_link_speed {
        parts.push(format!("link speed {v} m/s"));
    }
    Ok(if parts.is_empty() {
        "motion limits off".to_string()
    } else {
        format!("motion limits: {}", parts.join(", "))
    })
}

/// How many scenes of a comparison were witnessed, unknown and unavoidable.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct SceneCounts {
    /// A certified collision-free motion was found.
    pub witnessed: usize,
    /// No witness found, nothing proven.
    pub unknown: usize,
    /// Proven unavoidable (an obstacle crosses the base).
    pub unavoidable: usize,
}

impl SceneCounts {
    fn add(&mut self, a: Avoidability) {
        match a {
            Avoidability::Witnessed => self.witnessed += 1,
            Avoidability::Unknown => self.unknown += 1,
            Avoidability::Unavoidable => self.unavoidable += 1,
        }
    }
}

#[cfg(test)]
mod tests;
