//! What the predictive filter's planning search costs: `plan_motion` from the start pose of
//! each of the first N comparison scenes of seed 1 with three moving obstacles (as the
//! gatekeeper calls it at the first step: the run's 30 s, dt = 0.05 s, resting clear
//! forever, else clear to the horizon), one line per scene and the quantiles.
//!
//! `cargo run --release --example plan_cost [-- SCENES]` (default 100).

use std::time::Instant;

use arm8r::compare::{compare_arm, comparison_scene, witness_limits};
use arm8r::{plan_motion, ControllerKind, Forecast, Rest, PLAN_STREAM};

fn main() {
    let scenes: u64 = std::env::args()
        .nth(1)
        .map_or(100, |s| s.parse().expect("SCENES: a count"));
    let arm = compare_arm();
    let mut times = Vec::new();
    let mut found = 0;
    println!("scene,rests_clear,moves,ms");
    for index in 0..scenes {
        let sc = comparison_scene(1, index, ControllerKind::Tprr, None, Some(true), 3, true)
            .expect("comparison scene");
        let mut limits = witness_limits(&arm, sc.params.settings()).expect("limits");
        // The gatekeeper hands the search obstacles grown by the links' radius.
        let grown: Vec<_> = sc
            .scenario
            .obstacles
            .iter()
            .map(|o| arm8r::Obstacle {
                radius: o.radius + limits.link_radius,
                ..*o
            })
            .collect();
        limits.link_radius = 0.0;
        let forecast = Forecast {
            obstacles: &grown,
            growth: 0.0,
        };
        let forever = Rest::Forever {
            reach: arm.reach(),
            margin: 2e-4,
        };
        let t = Instant::now();
        let plan = |rest| plan_motion(&arm, &sc.scenario.q0, forecast, &limits, rest, PLAN_STREAM);
        let (plan, rest) = match plan(forever) {
            Some(p) => (Some(p), "forever"),
            None => (plan(Rest::UntilEnd), "horizon"),
        };
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let moves = plan.as_ref().map_or(0, |p| p.moves.len());
        let rest = if plan.is_some() { rest } else { "none" };
        found += usize::from(plan.is_some());
        println!("{index},{rest},{moves},{ms:.2}");
        times.push(ms);
    }
    times.sort_by(f64::total_cmp);
    let q = |f: f64| times[((times.len() - 1) as f64 * f).round() as usize];
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    println!(
        "# {scenes} scenes, {found} planned: mean {mean:.1} ms, median {:.1}, p95 {:.1}, max {:.1}",
        q(0.5),
        q(0.95),
        q(1.0)
    );
}
