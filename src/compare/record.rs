//! One record per (scene, controller): what `compare --json` lists and `simulate --scene`
//! reproduces, and its compact CSV form (docs/data/).

use std::fmt::Write as _;

use serde::Serialize;

use super::Avoidability;
use crate::sim::{RunFigures, SimSummary};

/// One run of one controller on one comparison scene: every figure is a function of the
/// scene and the tuning alone (no timing), so a rerun reproduces it exactly.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunRecord {
    /// Seed of the scene generator.
    pub seed: u64,
    /// Scene index.
    pub scene: u64,
    /// Controller name.
    pub controller: String,
    /// The `safety_filter` parameter of the run; null where the build has none.
    pub safety_filter: Option<bool>,
    /// Whether a collision-free motion within the limits was found (`witnessed`), none was
    /// (`unknown`) or an obstacle crosses the fixed base (`unavoidable`, proven); see
    /// [`avoidability`](super::avoidability).
    pub avoidable: Avoidability,
    /// Loop iterations.
    pub steps: usize,
    /// When the tool first was within ε [s]; null if never.
    pub time_to_goal: Option<f64>,
    /// Tool distance from the goal at the end [m].
    pub final_error: f64,
    /// Smallest clearance of the configurations visited (the end poses of the steps) [m].
    pub min_clearance: f64,
    /// What every step taken did (outcome, swept clearance, first collision, path,
    /// speeds): the meter's figures as the run's summary holds them, so the two cannot
    /// drift apart.
    #[serde(flatten)]
    pub measured: RunFigures,
    /// Steps the predictive filter sent without a certified backup (status 20).
    pub unprotected_steps: usize,
    /// Steps the safety filter halted the arm at (status 14).
    pub halted_steps: usize,
}

impl RunRecord {
    /// The record of `run` on scene `scene` of `seed`.
    pub fn new(
        seed: u64,
        scene: u64,
        safety_filter: Option<bool>,
        avoidable: Avoidability,
        run: &SimSummary,
    ) -> Self {
        Self {
            seed,
            scene,
            controller: run.controller.clone(),
            safety_filter,
            avoidable,
            steps: run.steps,
            time_to_goal: run.time_to_goal,
            final_error: run.final_error,
            min_clearance: run.min_clearance,
            measured: run.measured.clone(),
            unprotected_steps: run.unprotected_steps,
            halted_steps: run.halted_steps,
        }
    }
}

/// The CSV header of [`records_csv`].
pub const RECORDS_CSV_HEADER: &str = "seed,scene,controller,safety_filter,avoidable,outcome,steps,\
time_to_goal,final_error,min_swept_clearance,min_clearance,first_collision_step,path_length,\
cruise_tool_speed,peak_tool_speed,peak_joint_speed,peak_joint_acceleration,peak_jerk,\
unprotected_steps,halted_steps";

/// The records as CSV, rounded so the file stays small: clearances and the goal error to
/// 0.1 mm (the swept bound is certified to 1 mm), times to 0.01 s (a step is 0.05 s),
/// path lengths to 1 mm, speeds to 1e-3, accelerations to 0.01, jerks to 1. An empty field is a null (no goal reached, no collision, no
/// obstacle, never far from the goal).
///
/// # Examples
/// ```
/// use arm8r::compare::{compare, records_csv, CompareOptions, RECORDS_CSV_HEADER};
/// use arm8r::ControllerKind;
/// let opts = CompareOptions { scenes: 2, controllers: vec![ControllerKind::Qp], ..Default::default() };
/// let csv = records_csv(&compare(&opts, &|| {}).unwrap().records);
/// let mut lines = csv.lines();
/// assert_eq!(lines.next(), Some(RECORDS_CSV_HEADER));
/// assert!(lines.next().unwrap().starts_with("1,0,qp,"));
/// ```
pub fn records_csv(records: &[RunRecord]) -> String {
    let num = |v: f64, d: usize| {
        if v.is_finite() {
            format!("{v:.d$}")
        } else {
            String::new()
        }
    };
    let opt = |v: Option<f64>, d: usize| v.map_or(String::new(), |v| num(v, d));
    let mut out = String::with_capacity(120 * (records.len() + 1));
    out.push_str(RECORDS_CSV_HEADER);
    out.push('\n');
    for r in records {
        let m = &r.measured;
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.seed,
            r.scene,
            r.controller,
            r.safety_filter.map_or(String::new(), |f| f.to_string()),
            r.avoidable,
            m.outcome,
            r.steps,
            opt(r.time_to_goal, 2),
            num(r.final_error, 4),
            num(m.min_swept_clearance, 4),
            num(r.min_clearance, 4),
            m.first_collision
                .map_or(String::new(), |c| c.step.to_string()),
            num(m.path_length, 3),
            opt(m.cruise_tool_speed, 3),
            num(m.peak_tool_speed, 3),
            num(m.peak_joint_speed, 3),
            num(m.peak_joint_acceleration, 2),
            num(m.peak_jerk, 0),
            r.unprotected_steps,
            r.halted_steps,
        );
    }
    out
}
