//! The source study's scenarios and result tables (TPRR Table 2, APF Table 3), so they can
//! be rerun and compared figure by figure.

use crate::config::{ParamValue, Params};
use crate::controller::ControllerKind;
use crate::error::Error;

/// What the paper printed for one trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperResult {
    /// Closest distance to the obstacle at the end [unit].
    pub distance: f64,
    /// Converged?
    pub converged: bool,
    /// Convergence time [steps of dt = 1 s]; None for "inf".
    pub steps: Option<usize>,
}

/// One row of a study table.
#[derive(Debug, Clone)]
pub struct Trial {
    /// Which table: 2 (TPRR) or 3 (APF).
    pub table: u8,
    /// Trial number in that table.
    pub number: u8,
    /// The tuning, as the paper lists it.
    pub tuning: String,
    /// The parameters of the trial, on top of the study's table scenario.
    pub overrides: Vec<(&'static str, ParamValue)>,
    /// The paper's figures.
    pub paper: PaperResult,
}

impl Trial {
    /// The full parameter table of this trial.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ControllerKind, ParamValue};
    /// let trial = &arm8r::study::table3()[0];
    /// let p = trial.params().unwrap();
    /// assert_eq!(p.settings().pipeline.controller.kind(), ControllerKind::Apf);
    /// assert_eq!(p.get("apf.alpha"), Some(&ParamValue::Double(0.005)));
    /// ```
    pub fn params(&self) -> Result<Params, Error> {
        let mut p = Params::from_yaml_str(STUDY_TABLE_YAML, "config/paper_table.yaml")?;
        let changes = self
            .overrides
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()));
        p.set_many(changes)
            .map_err(|e| e.in_file(&format!("table {} trial {}", self.table, self.number)))?;
        Ok(p)
    }
}

/// The study's start pose q0 = [90 90 −90 90 −90 90 −90 0]°, in radians.
///
/// # Examples
/// ```
/// let q0 = arm8r::study_start_pose();
/// assert_eq!(q0.len(), 8);
/// assert_eq!(q0[0], std::f64::consts::FRAC_PI_2);
/// ```
pub fn study_start_pose() -> Vec<f64> {
    [90.0f64, 90.0, -90.0, 90.0, -90.0, 90.0, -90.0, 0.0]
        .iter()
        .map(|d| d.to_radians())
        .collect()
}

fn text(s: &str) -> ParamValue {
    ParamValue::String(s.to_string())
}

/// The paper's table scenario: q0, goal (3, 1), point obstacle (0.9, 1.8), ρ0 = 0.3, the
/// sampled closest point, dt = 1 and no velocity or position limit stage, as the study ran.
pub const STUDY_TABLE_YAML: &str = include_str!("../config/paper_table.yaml");

fn trial(
    table: u8,
    number: u8,
    tuning: &str,
    overrides: Vec<(&'static str, ParamValue)>,
    paper: (f64, bool, Option<usize>),
) -> Trial {
    Trial {
        table,
        number,
        tuning: tuning.to_string(),
        overrides,
        paper: PaperResult {
            distance: paper.0,
            converged: paper.1,
            steps: paper.2,
        },
    }
}

/// Table 2 (TPRR). Blank cells repeat trial 1; trials 5 and 6 set α1 to 0.5 and 10 with α2 = 1,
/// as the paper's discussion says.
///
/// # Examples
/// ```
/// let t = arm8r::study::table2();
/// assert_eq!(t.len(), 6);
/// assert_eq!((t[0].paper.steps, t[0].paper.converged), (Some(145), true));
/// ```
pub fn table2() -> Vec<Trial> {
    // α1 is a constant, or None for the table's ‖x2 − x_obs‖.
    let t = |n, tuning, eps: f64, a1: Option<f64>, a2: f64, paper| {
        let mut overrides = vec![
            ("controller", text(ControllerKind::Tprr.name())),
            ("eps", ParamValue::Double(eps)),
        ];
        match a1 {
            Some(v) => overrides.extend([
                ("tprr.alpha1_mode", text("constant")),
                ("tprr.alpha1", ParamValue::Double(v)),
            ]),
            None => overrides.push(("tprr.alpha1_mode", text("distance"))),
        }
        overrides.push(("tprr.alpha2", ParamValue::Double(a2)));
        trial(2, n, tuning, overrides, paper)
    };
    vec![
        t(
            1,
            "ε=1e-2 α1=‖x2−x_obs‖ α2=1",
            1e-2,
            None,
            1.0,
            (0.45, true, Some(145)),
        ),
        t(
            2,
            "ε=1e-1 α1=‖x2−x_obs‖ α2=1",
            1e-1,
            None,
            1.0,
            (0.31, true, Some(143)),
        ),
        t(
            3,
            "ε=1e-2 α1=‖x2−x_obs‖ α2=0.5",
            1e-2,
            None,
            0.5,
            (0.34, true, Some(145)),
        ),
        t(
            4,
            "ε=1e-2 α1=‖x2−x_obs‖ α2=10",
            1e-2,
            None,
            10.0,
            (0.90, true, Some(162)),
        ),
        t(
            5,
            "ε=1e-2 α1=0.5 α2=1",
            1e-2,
            Some(0.5),
            1.0,
            (0.25, true, Some(145)),
        ),
        t(
            6,
            "ε=1e-2 α1=10 α2=1",
            1e-2,
            Some(10.0),
            1.0,
            (0.56, true, Some(147)),
        ),
    ]
}

/// Table 3 (APF). Blank cells repeat trial 1; trial 6 is η = 10.
///
/// # Examples
/// ```
/// let t = arm8r::study::table3();
/// assert_eq!(t.len(), 8);
/// assert!(t.iter().filter(|t| !t.paper.converged).count() == 4);
/// ```
pub fn table3() -> Vec<Trial> {
    let t = |n, eps: f64, zeta: f64, eta: f64, alpha: f64, paper| {
        trial(
            3,
            n,
            &format!("ε={eps:e} ζ={zeta} η={eta} α={alpha}"),
            vec![
                ("controller", text(ControllerKind::Apf.name())),
                ("eps", ParamValue::Double(eps)),
                ("apf.zeta", ParamValue::Double(zeta)),
                ("apf.eta", ParamValue::Double(eta)),
                ("apf.alpha", ParamValue::Double(alpha)),
            ],
            paper,
        )
    };
    vec![
        t(1, 1e-2, 1.0, 1.0, 0.005, (0.31, true, Some(258))),
        t(2, 1e-1, 1.0, 1.0, 0.005, (0.30, true, Some(224))),
        t(3, 1e-2, 1.0, 1.0, 0.01, (0.30, false, None)),
        t(4, 1e-1, 1.0, 1.0, 0.01, (0.30, true, Some(188))),
        t(5, 1e-2, 1.0, 0.5, 0.005, (0.30, false, None)),
        t(6, 1e-2, 1.0, 10.0, 0.005, (0.30, false, None)),
        t(7, 1e-2, 0.5, 1.0, 0.005, (0.31, true, Some(273))),
        t(8, 1e-2, 10.0, 1.0, 0.005, (0.30, false, None)),
    ]
}
