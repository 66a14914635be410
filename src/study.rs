//! The source study's scenarios and result tables (TPRR Table 2, APF Table 3), so they can
//! be rerun and compared figure by figure, each table counted in its own convention.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub use crate::arm::study_start_pose;
use crate::arm::ArmModel;
use crate::config::{ParamValue, Params};
use crate::controller::{ControllerKind, Pipeline};
use crate::error::Error;
use crate::sim::{simulate, Scenario, SimOptions, SimSummary};
use crate::urdf::resolve_urdf;

/// How a table counts the length of a run of the study's driver, which tests the error of
/// the configuration a loop iteration starts from and still applies that iteration's step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Count {
    /// The index of the first configuration within ε, N − 1 for N loop iterations
    /// (Table 2: the study's code rerun gives 145 where the loop runs 146 times).
    FirstWithinEps,
    /// The number of loop iterations N (Table 3: 258, 224, 273 are iteration counts).
    Iterations,
}

impl Count {
    /// A converged run's length in this convention; `None` if it did not converge.
    ///
    /// # Examples
    /// ```
    /// use arm8r::study::{table2, table3};
    /// let (t2, t3) = (&table2()[0], &table3()[0]);
    /// let run = t3.run(false).unwrap();
    /// assert_eq!(t3.count.of(&run), Some(run.steps));
    /// assert_eq!(t2.count.of(&run), Some(run.steps - 1));
    /// ```
    pub fn of(self, run: &SimSummary) -> Option<usize> {
        match self {
            Count::FirstWithinEps => run.goal_index,
            Count::Iterations => run.converged.then_some(run.steps),
        }
    }
}

/// What the paper printed for one trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperResult {
    /// Closest distance to the obstacle at the end [unit]: the driver's `dist2obstacle`,
    /// sensed at the configuration its last loop iteration started from.
    pub distance: f64,
    /// Converged?
    pub converged: bool,
    /// Convergence time [steps of dt = 1 s] in the table's [`Count`]; None for "inf".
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
    /// How the paper's table counts steps.
    pub count: Count,
    /// The paper's figures.
    pub paper: PaperResult,
}

/// Perturbations of q0 by [`PERTURBATION`] that [`Trial::sensitivity`] runs by default.
pub const PERTURBATIONS: usize = 16;
/// The largest change of each start angle in a perturbed rerun [rad]: a few units in the
/// last place of the study's angles (π/2 has an ulp of 2.2e-16).
pub const PERTURBATION: f64 = 1e-15;

/// A trial's count under rounding-level changes of its start: q0 itself and
/// `perturbed.len()` starts moved by up to [`PERTURBATION`] per joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivity {
    /// The count of the start as given (None: did not converge).
    pub nominal: Option<usize>,
    /// The counts of the perturbed starts.
    pub perturbed: Vec<Option<usize>>,
}

impl Sensitivity {
    /// Smallest and largest count of the converged runs, nominal included.
    pub fn range(&self) -> Option<(usize, usize)> {
        let all = std::iter::once(&self.nominal).chain(&self.perturbed);
        let counts: Vec<usize> = all.filter_map(|c| *c).collect();
        Some((*counts.iter().min()?, *counts.iter().max()?))
    }

    /// Whether rounding decides the count: the perturbed runs do not all agree with the
    /// nominal one.
    pub fn is_chaotic(&self) -> bool {
        self.perturbed.iter().any(|c| *c != self.nominal)
    }

    /// The count as the tables print it: `145`, `inf`, or for a chaotic trial the range
    /// measured, `≈2645–2837` (with `|inf` if some perturbed runs never converge).
    ///
    /// # Examples
    /// ```
    /// use arm8r::study::Sensitivity;
    /// let steady = Sensitivity { nominal: Some(145), perturbed: vec![Some(145); 4] };
    /// assert_eq!((steady.shown(), steady.is_chaotic()), ("145".to_string(), false));
    /// let chaotic = Sensitivity { nominal: Some(2793), perturbed: vec![Some(2645), Some(2837)] };
    /// assert_eq!(chaotic.shown(), "≈2645–2837");
    /// let never = Sensitivity { nominal: None, perturbed: vec![None, Some(4000)] };
    /// assert_eq!(never.shown(), "≈4000|inf");
    /// ```
    pub fn shown(&self) -> String {
        let all = || std::iter::once(&self.nominal).chain(&self.perturbed);
        let some_inf = all().any(|c| c.is_none());
        match (self.is_chaotic(), self.range()) {
            (false, _) | (true, None) => self.nominal.map_or("inf".into(), |c| c.to_string()),
            (true, Some((a, b))) => {
                let span = if a == b {
                    format!("≈{a}")
                } else {
                    format!("≈{a}–{b}")
                };
                if some_inf {
                    format!("{span}|inf")
                } else {
                    span
                }
            }
        }
    }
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

    /// The trial's parameters with the improvement of its table switched on when
    /// `improved`: `tprr_sr` for Table 2, the settling APF (`apf.settle_distance` 0.1) for
    /// Table 3.
    pub fn variant(&self, improved: bool) -> Result<Params, Error> {
        let mut p = self.params()?;
        if improved {
            match self.table {
                2 => p.set("controller", ParamValue::String("tprr_sr".into()))?,
                _ => p.set("apf.settle_distance", ParamValue::Double(0.1))?,
            }
        }
        Ok(p)
    }

    /// Runs the trial (or its improved variant) as the study's driver did.
    ///
    /// # Examples
    /// ```
    /// let t = &arm8r::study::table3()[0];
    /// let run = t.run(false).unwrap();
    /// assert_eq!(t.count.of(&run), t.paper.steps); // 258, as printed
    /// ```
    pub fn run(&self, improved: bool) -> Result<SimSummary, Error> {
        Ok(self.run_from(improved, None)?.0)
    }

    /// The count under rounding-level changes of q0: the nominal run and `perturbations`
    /// reruns from q0 moved by a uniform random amount in ±[`PERTURBATION`] per joint
    /// (seeded: perturbation j uses ChaCha8 seed j).
    ///
    /// # Examples
    /// ```
    /// let t = &arm8r::study::table3()[0];
    /// let s = t.sensitivity(false, 2).unwrap();
    /// assert_eq!((s.nominal, s.is_chaotic()), (Some(258), false));
    /// ```
    pub fn sensitivity(&self, improved: bool, perturbations: usize) -> Result<Sensitivity, Error> {
        let (nominal, q0) = self.run_from(improved, None)?;
        let perturbed = (0..perturbations as u64)
            .map(|j| {
                let mut rng = ChaCha8Rng::seed_from_u64(j);
                let q: Vec<f64> = q0
                    .iter()
                    .map(|q| q + rng.gen_range(-PERTURBATION..=PERTURBATION))
                    .collect();
                Ok(self.count.of(&self.run_from(improved, Some(q))?.0))
            })
            .collect::<Result<_, Error>>()?;
        Ok(Sensitivity {
            nominal: self.count.of(&nominal),
            perturbed,
        })
    }

    /// One run, from `q0` if given; also returns the start it used.
    fn run_from(
        &self,
        improved: bool,
        q0: Option<Vec<f64>>,
    ) -> Result<(SimSummary, Vec<f64>), Error> {
        let params = self.variant(improved)?;
        let s = params.settings();
        let arm: ArmModel = resolve_urdf(&s.node.urdf)?.arm()?;
        let mut scenario = Scenario::from_settings(&arm, s)?;
        if let Some(q0) = q0 {
            scenario.q0 = q0;
        }
        let mut pipeline = Pipeline::new(&arm, &s.pipeline)?;
        let run = simulate(
            &arm,
            &mut pipeline,
            &scenario,
            SimOptions::from_settings(s, false),
        );
        Ok((run.summary, scenario.q0))
    }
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
        count: if table == 2 {
            Count::FirstWithinEps
        } else {
            Count::Iterations
        },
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
