//! The predictive filter's bench scene (`cargo bench --bench controllers -- predictive`)
//! run for a fixed number of ticks: a deterministic workload, so that instruction counts
//! compare one build with another where wall time on a shared machine does not.
//!
//! `cargo run --release --example predictive_ticks [-- DISCS [RUNS [planner]]]`
//! (default 3 discs, 10 runs of 300 ticks, without the planning search); under
//! `valgrind --tool=callgrind` its instructions over its ticks are the cost a tick.

use std::time::Instant;

#[path = "../benches/common/predictive_scene.rs"]
mod predictive_scene;
use predictive_scene::{PredictiveRun, RUN_TICKS};

fn main() {
    let mut args = std::env::args().skip(1);
    let discs: usize = args
        .next()
        .map_or(3, |s| s.parse().expect("DISCS: a count"));
    let runs: usize = args
        .next()
        .map_or(10, |s| s.parse().expect("RUNS: a count"));
    let with_planner = args.next().as_deref() == Some("planner");
    let arm = arm8r::ArmModel::default_arm();
    let (planned, short_list) = predictive_scene::settings();
    let settings = if with_planner { &planned } else { &short_list };
    let mut run = PredictiveRun::new(&arm, settings, discs);
    let ticks = runs * RUN_TICKS;
    // Ticks per status (the bench's scene is a hard one: which statuses it measures).
    let mut statuses = std::collections::BTreeMap::<String, usize>::new();
    let mut safe = 0usize;
    let started = Instant::now();
    for _ in 0..ticks {
        let r = run.tick();
        *statuses.entry(format!("{:?}", r.status)).or_default() += 1;
        safe += usize::from(r.min_clearance > 0.0);
    }
    let us = started.elapsed().as_secs_f64() * 1e6 / ticks as f64;
    println!(
        "discs {discs}, {ticks} ticks ({}): {us:.1} µs a tick; clearance > 0 in {safe}; statuses {statuses:?}",
        if with_planner { "with the planner" } else { "short list only" }
    );
}
