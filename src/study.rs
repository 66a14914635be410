//! The source study's scenarios and result tables (TPRR Table 2, APF Table 3), so they can
//! be rerun and compared figure by figure.

use crate::config::Params;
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
    /// The parameters of the trial (ROS 2 parameter-file text, on top of the study's
    /// table scenario).
    pub overrides: String,
    /// The paper's figures.
    pub paper: PaperResult,
}

impl Trial {
    /// The full parameter table of this trial.
    pub fn params(&self) -> Result<Params, Error> {
        let mut p = Params::from_yaml_str(STUDY_TABLE_YAML, "config/paper_table.yaml")?;
        p.merge_yaml_str(
            &self.overrides,
            &format!("table {} trial {}", self.table, self.number),
        )?;
        Ok(p)
    }
}

/// The paper's table scenario: q0, goal (3, 1), point obstacle (0.9, 1.8), ρ0 = 0.3, the
/// sampled closest point, dt = 1 and no velocity or position limit stage, as the study ran.
pub const STUDY_TABLE_YAML: &str = include_str!("../config/paper_table.yaml");

fn trial(
    table: u8,
    number: u8,
    tuning: &str,
    overrides: &str,
    paper: (f64, bool, Option<usize>),
) -> Trial {
    Trial {
        table,
        number,
        tuning: tuning.to_string(),
        overrides: format!("arm8r:\n  ros__parameters:\n{overrides}"),
        paper: PaperResult {
            distance: paper.0,
            converged: paper.1,
            steps: paper.2,
        },
    }
}

/// Table 2 (TPRR). Blank cells repeat trial 1; trials 5 and 6 set α1 to 0.5 and 10 with α2 = 1,
/// as the paper's discussion says.
pub fn table2() -> Vec<Trial> {
    let t = |n, tuning, eps: f64, a1: &str, a2: f64, paper| {
        let alpha1 = match a1.parse::<f64>() {
            Ok(v) => format!("      alpha1_mode: constant\n      alpha1: {v}\n"),
            Err(_) => format!("      alpha1_mode: {a1}\n"),
        };
        trial(
            2,
            n,
            tuning,
            &format!(
                "    controller: tprr\n    eps: {eps}\n    tprr:\n{alpha1}      alpha2: {a2}\n"
            ),
            paper,
        )
    };
    vec![
        t(
            1,
            "ε=1e-2 α1=‖x2−x_obs‖ α2=1",
            1e-2,
            "distance",
            1.0,
            (0.45, true, Some(145)),
        ),
        t(
            2,
            "ε=1e-1 α1=‖x2−x_obs‖ α2=1",
            1e-1,
            "distance",
            1.0,
            (0.31, true, Some(143)),
        ),
        t(
            3,
            "ε=1e-2 α1=‖x2−x_obs‖ α2=0.5",
            1e-2,
            "distance",
            0.5,
            (0.34, true, Some(145)),
        ),
        t(
            4,
            "ε=1e-2 α1=‖x2−x_obs‖ α2=10",
            1e-2,
            "distance",
            10.0,
            (0.90, true, Some(162)),
        ),
        t(
            5,
            "ε=1e-2 α1=0.5 α2=1",
            1e-2,
            "0.5",
            1.0,
            (0.25, true, Some(145)),
        ),
        t(
            6,
            "ε=1e-2 α1=10 α2=1",
            1e-2,
            "10",
            1.0,
            (0.56, true, Some(147)),
        ),
    ]
}

/// Table 3 (APF). Blank cells repeat trial 1; trial 6 is η = 10.
pub fn table3() -> Vec<Trial> {
    let t = |n, eps: f64, zeta: f64, eta: f64, alpha: f64, paper| {
        trial(
            3,
            n,
            &format!("ε={eps:e} ζ={zeta} η={eta} α={alpha}"),
            &format!("    controller: apf\n    eps: {eps}\n    apf:\n      zeta: {zeta}\n      eta: {eta}\n      alpha: {alpha}\n"),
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
