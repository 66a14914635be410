//! `arm8r compare`: every controller on many random scenes.

use std::io::IsTerminal;
use std::path::PathBuf;

use arm8r::compare::{compare, records_csv, CompareOptions};
use arm8r::Error;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

#[derive(clap::Args, Debug)]
pub struct CompareArgs {
    /// Number of random scenes.
    #[arg(long, default_value_t = 1000)]
    scenes: usize,
    /// Index of the first scene: scenes K..K+scenes run (a long comparison in slices;
    /// records carry the scene's index, so joined slices are the whole run's).
    #[arg(long, value_name = "K", default_value_t = 0)]
    first_scene: u64,
    /// Seed of the scene generator (scene i depends only on the seed and i).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Controllers, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "tprr,tprr_sr,apf,qp")]
    controllers: Vec<String>,
    /// Obstacles per scene (points or discs), at most MAX_OBSTACLES (64).
    #[arg(long, default_value_t = 1,
          value_parser = clap::value_parser!(u64).range(0..=arm8r::MAX_OBSTACLES as u64))]
    obstacles: u64,
    /// Give each obstacle a constant velocity toward the arm.
    #[arg(long)]
    moving: bool,
    /// Start poses with 1–3 joints at or near their position limits.
    #[arg(long)]
    start_at_limits: bool,
    /// Run every controller with the safety filter on, off, or both (the parameter
    /// `safety_filter`); default: as the tuning sets it.
    #[arg(long, value_name = "on|off|both")]
    filter: Option<String>,
    /// Write the figures and one record per run as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write one record per run as CSV (rounded; docs/data/ holds these).
    #[arg(long)]
    csv: Option<PathBuf>,
    /// A ROS 2 parameter file applied on top of the comparison's tuning (e.g. `dt`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Write box plots (SVG) into this directory.
    #[arg(long)]
    svg_dir: Option<PathBuf>,
}

pub fn run(a: CompareArgs) -> Result<(), Error> {
    let opts = CompareOptions {
        scenes: a.scenes,
        first_scene: a.first_scene,
        seed: a.seed,
        controllers: a
            .controllers
            .iter()
            .map(|c| c.parse())
            .collect::<Result<_, _>>()?,
        obstacles: a.obstacles as usize,
        moving: a.moving,
        start_at_limits: a.start_at_limits,
        filter: match &a.filter {
            Some(f) => f.parse()?,
            None => arm8r::compare::FilterChoice::Configured,
        },
        overrides: match &a.config {
            Some(p) => {
                let shown = p.display().to_string();
                let text = arm8r::param_file::read(p)?;
                Some((shown, text))
            }
            None => None,
        },
    };
    let bar = ProgressBar::with_draw_target(
        Some(opts.scenes as u64),
        if std::io::stderr().is_terminal() {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        },
    );
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} scenes, {elapsed} elapsed, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let report = compare(&opts, &|| bar.inc(1));
    bar.finish_and_clear();
    let report = report?;
    print!("{}", report.table());
    if let Some(p) = &a.json {
        let shown = p.display().to_string();
        let text = serde_json::to_string_pretty(&report).map_err(|e| Error::file(&shown, e))?;
        std::fs::write(p, text + "\n").map_err(|e| Error::file(&shown, e))?;
    }
    if let Some(p) = &a.csv {
        let shown = p.display().to_string();
        std::fs::write(p, records_csv(&report.records)).map_err(|e| Error::file(&shown, e))?;
    }
    if let Some(dir) = &a.svg_dir {
        std::fs::create_dir_all(dir).map_err(|e| Error::file(dir.display().to_string(), e))?;
        for (name, svg) in report.svg_plots() {
            let p = dir.join(name);
            std::fs::write(&p, svg).map_err(|e| Error::file(p.display().to_string(), e))?;
        }
    }
    Ok(())
}
