//! `arm8r reproduce`: the study's Tables 2 and 3, ours beside the paper's.

use std::path::PathBuf;

use arm8r::study::{table2, table3, Trial};
use arm8r::{simulate, Error, ParamValue, Pipeline, Scenario, SimOptions, SimSummary};

use super::simulate::arm_for;

#[derive(clap::Args, Debug)]
pub struct ReproduceArgs {
    /// Also write every row as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// Our figures for one trial, and the same trial with the improvements switched on
/// (tprr_sr for Table 2, the settling APF for Table 3).
pub struct Row {
    pub trial: Trial,
    pub ours: SimSummary,
    pub improved: SimSummary,
}

fn run_trial(trial: &Trial, improved: bool) -> Result<SimSummary, Error> {
    let mut params = trial.params()?;
    if improved {
        match trial.table {
            2 => params.set("controller", ParamValue::String("tprr_sr".into()))?,
            _ => params.set("apf.settle_distance", ParamValue::Double(0.1))?,
        }
    }
    let arm = arm_for(&params)?;
    let s = params.settings();
    let scenario = Scenario::from_settings(&arm, s)?;
    let mut pipeline = Pipeline::new(&arm, &s.pipeline)?;
    Ok(simulate(
        &arm,
        &mut pipeline,
        &scenario,
        SimOptions::from_settings(s, false),
    )
    .summary)
}

/// Runs every trial of both tables.
pub fn rows() -> Result<Vec<Row>, Error> {
    table2()
        .into_iter()
        .chain(table3())
        .map(|trial| {
            Ok(Row {
                ours: run_trial(&trial, false)?,
                improved: run_trial(&trial, true)?,
                trial,
            })
        })
        .collect()
}

fn steps(converged: bool, steps: usize) -> String {
    if converged {
        format!("{steps}")
    } else {
        "inf".into()
    }
}

pub fn run(a: ReproduceArgs) -> Result<(), Error> {
    let rows = rows()?;
    for (table, name, improved) in [
        (2u8, "Table 2: TPRR", "tprr_sr"),
        (3, "Table 3: APF", "APF settle 0.1"),
    ] {
        println!("{name} (paper | ours; last column: {improved})");
        println!(
            "{:<3} {:<30} {:>13} {:>15} {:>13} {:>14}",
            "#", "tuning", "distance", "converged", "time [steps]", improved
        );
        for r in rows.iter().filter(|r| r.trial.table == table) {
            let p = &r.trial.paper;
            println!(
                "{:<3} {:<30} {:>5.2} | {:<5.2} {:>6} | {:<6} {:>5} | {:<5} {:>14}",
                r.trial.number,
                r.trial.tuning,
                p.distance,
                r.ours.final_clearance,
                p.converged,
                r.ours.converged,
                p.steps.map_or("inf".to_string(), |s| s.to_string()),
                steps(r.ours.converged, r.ours.steps),
                steps(r.improved.converged, r.improved.steps),
            );
        }
        println!();
    }
    if let Some(path) = &a.json {
        let json: Vec<_> = rows
            .iter()
            .map(|r| {
                serde_json::json!({
                    "table": r.trial.table, "trial": r.trial.number, "tuning": r.trial.tuning,
                    "paper": {"distance": r.trial.paper.distance, "converged": r.trial.paper.converged, "steps": r.trial.paper.steps},
                    "ours": r.ours, "improved": r.improved,
                })
            })
            .collect();
        let text = serde_json::to_string_pretty(&json)
            .map_err(|e| Error::file(path.display().to_string(), e))?;
        std::fs::write(path, text).map_err(|e| Error::file(path.display().to_string(), e))?;
    }
    Ok(())
}
