//! `arm8r reproduce`: the study's Tables 2 and 3, ours beside the paper's, each table
//! counted in its own convention.

use std::path::PathBuf;

use arm8r::study::{table2, table3, Count, Sensitivity, Trial, PERTURBATION, PERTURBATIONS};
use arm8r::{Error, SimSummary};

#[derive(clap::Args, Debug)]
pub struct ReproduceArgs {
    /// Reruns of every trial from q0 moved by up to 1e-15 rad per joint, to tell counts
    /// that rounding decides from steady ones (0: none).
    #[arg(long, default_value_t = PERTURBATIONS)]
    perturbations: usize,
    /// Also write every row as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// Our figures for one trial, and the same trial with the improvements switched on
/// (tprr_sr for Table 2, the settling APF for Table 3).
pub struct Row {
    pub trial: Trial,
    pub ours: SimSummary,
    pub count: Sensitivity,
    pub improved: SimSummary,
    pub improved_count: Sensitivity,
}

/// Runs every trial of both tables.
pub fn rows(perturbations: usize) -> Result<Vec<Row>, Error> {
    table2()
        .into_iter()
        .chain(table3())
        .map(|trial| {
            Ok(Row {
                ours: trial.run(false)?,
                count: trial.sensitivity(false, perturbations)?,
                improved: trial.run(true)?,
                improved_count: trial.sensitivity(true, perturbations)?,
                trial,
            })
        })
        .collect()
}

fn convention(count: Count) -> &'static str {
    match count {
        Count::FirstWithinEps => "steps: index of the first configuration within ε (N − 1)",
        Count::Iterations => "steps: loop iterations (N)",
    }
}

pub fn run(a: ReproduceArgs) -> Result<(), Error> {
    let rows = rows(a.perturbations)?;
    for (table, name, improved) in [
        (2u8, "Table 2: TPRR", "tprr_sr"),
        (3, "Table 3: APF", "APF settle 0.1"),
    ] {
        let count = rows
            .iter()
            .find(|r| r.trial.table == table)
            .map_or(Count::Iterations, |r| r.trial.count);
        println!(
            "{name} (paper | ours; last column: {improved}; {})",
            convention(count)
        );
        println!(
            "{:<3} {:<30} {:>13} {:>15} {:>19} {:>14}",
            "#", "tuning", "distance", "converged", "time [steps]", improved
        );
        for r in rows.iter().filter(|r| r.trial.table == table) {
            let p = &r.trial.paper;
            println!(
                "{:<3} {:<30} {:>5.2} | {:<5.2} {:>6} | {:<6} {:>5} | {:<11} {:>14}",
                r.trial.number,
                r.trial.tuning,
                p.distance,
                r.ours.last_step_clearance,
                p.converged,
                r.ours.converged,
                p.steps.map_or("inf".to_string(), |s| s.to_string()),
                r.count.shown(),
                r.improved_count.shown(),
            );
        }
        println!();
    }
    println!(
        "distance: the clearance sensed at the configuration the last loop iteration started from,"
    );
    println!("as the study's driver prints it.");
    if a.perturbations > 0 {
        println!(
            "≈a–b: rounding-chaotic; the range over q0 and {} reruns from q0 moved by up to {:e} rad per joint.",
            a.perturbations, PERTURBATION
        );
    }
    if let Some(path) = &a.json {
        let json: Vec<_> = rows
            .iter()
            .map(|r| {
                serde_json::json!({
                    "table": r.trial.table, "trial": r.trial.number, "tuning": r.trial.tuning,
                    "paper": {"distance": r.trial.paper.distance, "converged": r.trial.paper.converged, "steps": r.trial.paper.steps},
                    "count": {"convention": format!("{:?}", r.trial.count), "ours": r.count.nominal,
                              "shown": r.count.shown(), "perturbed": r.count.perturbed},
                    "ours": r.ours, "improved": r.improved,
                    "improved_count": {"ours": r.improved_count.nominal, "shown": r.improved_count.shown(),
                                       "perturbed": r.improved_count.perturbed},
                })
            })
            .collect();
        let text = serde_json::to_string_pretty(&json)
            .map_err(|e| Error::file(path.display().to_string(), e))?;
        std::fs::write(path, text).map_err(|e| Error::file(path.display().to_string(), e))?;
    }
    Ok(())
}
