//! Black-box cost of one `simulate` step against a bare TPRR step written with nalgebra,
//! in the same process (issue 18): the study's defaults (tprr, 8 joints, dt = 1 s), the
//! goal (20, 0) out of reach so the arm never stops, one point obstacle at (4, 0.2).
//!
//! - `simulate`: the whole loop per step (the pipeline's sensing, controller, every stage
//!   and the swept check; the simulator's meter with its own swept check; the integrator),
//!   wall clock of `arm8r::simulate` over the run divided by its steps.
//! - `pipeline`: `Pipeline::step` alone, as `simulate` times it (its `mean_step_us`).
//! - `bare`: the study's TPRR with nothing certified: forward kinematics, J1, nalgebra's
//!   SVD pseudo-inverses, the null-space projector I − J1⁺J1 as a dense N×N matrix, the
//!   closest point by segments, q += q̇·dt (the stand-in for an Orocos KDL + Eigen step).
//!
//! Each is run `ROUNDS` times; the medians and every round are printed, then the ratios.
//!
//! Run: `cargo bench --bench step_ratio` (`STEPS=200000 ROUNDS=7` to change the run).

use std::time::Instant;

use arm8r::{simulate, ArmModel, ParamValue, Params, Pipeline, Scenario, SimOptions};
use nalgebra::{DMatrix, DVector, Vector2};

fn env_or(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The study's defaults with the goal and obstacle, the filter on or off.
fn params(filter: bool, steps: usize) -> Params {
    let mut p = Params::new();
    p.set_many([
        ("goal".to_string(), ParamValue::DoubleArray(vec![20.0, 0.0])),
        (
            "obstacles".to_string(),
            ParamValue::DoubleArray(vec![4.0, 0.2, 0.0]),
        ),
        ("max_steps".to_string(), ParamValue::Integer(steps as i64)),
        ("safety_filter".to_string(), ParamValue::Bool(filter)),
    ])
    .unwrap();
    p
}

/// (µs per whole simulate step, µs per pipeline step) of one run.
fn simulate_round(arm: &ArmModel, p: &Params) -> (f64, f64) {
    let s = p.settings();
    let scenario = Scenario::from_settings(arm, s).unwrap();
    let mut pipeline = Pipeline::new(arm, &s.pipeline).unwrap();
    let started = Instant::now();
    let run = simulate(
        arm,
        &mut pipeline,
        &scenario,
        SimOptions::from_settings(s, false),
    );
    let whole = started.elapsed().as_secs_f64() * 1e6 / run.summary.steps as f64;
    (whole, run.summary.mean_step_us)
}

/// The bare TPRR step of the study (Eq. 3), dense nalgebra, nothing reused between steps
/// but the configuration.
struct Bare {
    lengths: Vec<f64>,
    goal: Vector2<f64>,
    obstacle: Vector2<f64>,
    influence: f64,
    dt: f64,
}

impl Bare {
    fn step(&self, q: &mut [f64]) {
        let n = q.len();
        let mut points = vec![Vector2::zeros(); n + 1];
        let mut angle = 0.0;
        for i in 0..n {
            angle += q[i];
            let (s, c) = f64::sin_cos(angle);
            points[i + 1] = points[i] + self.lengths[i] * Vector2::new(c, s);
        }
        let tool = points[n];
        let jacobian = |p: Vector2<f64>, upto: usize| {
            DMatrix::from_fn(2, n, |r, c| {
                if c > upto {
                    0.0
                } else if r == 0 {
                    -(p.y - points[c].y)
                } else {
                    p.x - points[c].x
                }
            })
        };
        let j1 = jacobian(tool, n - 1);
        let j1_pinv = j1.clone().pseudo_inverse(1e-12).unwrap();
        let offset = self.goal - tool;
        let error = offset.norm();
        let speed = arm8r::SpeedProfile::default().speed(error);
        let x1dot = offset * (speed / error);
        let x1 = DVector::from_column_slice(x1dot.as_slice());
        let mut qdot = &j1_pinv * &x1;
        // The closest point over the links' segments.
        let (mut best, mut link, mut point) = (f64::INFINITY, 0, Vector2::zeros());
        for i in 0..n {
            let (a, b) = (points[i], points[i + 1]);
            let ab = b - a;
            let t = ((self.obstacle - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
            let p = a + ab * t;
            let d = (self.obstacle - p).norm();
            if d < best {
                (best, link, point) = (d, i, p);
            }
        }
        if best < self.influence {
            let j2 = jacobian(point, link);
            let x2dot = (point - self.obstacle) / best * speed;
            let projector = DMatrix::identity(n, n) - &j1_pinv * &j1;
            let j2p = &j2 * projector;
            let j2p_pinv = j2p.pseudo_inverse(1e-12).unwrap();
            let x2 = DVector::from_column_slice(x2dot.as_slice());
            let alpha1 = 10.0;
            qdot += j2p_pinv * (x2 - &j2 * &j1_pinv * &x1) * alpha1;
        }
        for (qi, v) in q.iter_mut().zip(qdot.iter()) {
            *qi += v * self.dt;
        }
    }
}

/// µs per bare step over `steps` steps from the study's start.
fn bare_round(arm: &ArmModel, p: &Params, steps: usize) -> f64 {
    let s = p.settings();
    let bare = Bare {
        lengths: arm.link_lengths.clone(),
        goal: s.goal,
        obstacle: s.obstacles[0].center,
        influence: s.obstacles[0].influence,
        dt: s.dt,
    };
    let mut q = s.initial_positions.clone();
    let started = Instant::now();
    for _ in 0..steps {
        bare.step(std::hint::black_box(&mut q));
    }
    assert!(q.iter().all(|v| v.is_finite()));
    started.elapsed().as_secs_f64() * 1e6 / steps as f64
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn show(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.3}"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn main() {
    // `cargo bench` passes `--bench`; a filter argument is not used here.
    let steps = env_or("STEPS", 100_000);
    let rounds = env_or("ROUNDS", 5).max(1);
    let arm = ArmModel::default_arm();
    println!("step_ratio: {steps} steps × {rounds} rounds, tprr, study defaults, goal (20, 0), obstacle (4, 0.2)");
    let mut bare: Vec<f64> = (0..rounds)
        .map(|_| bare_round(&arm, &params(false, steps), steps))
        .collect();
    let bare_median = median(&mut bare);
    println!(
        "bare TPRR (nalgebra)      {bare_median:8.3} µs/step   rounds: {}",
        show(&bare)
    );
    for filter in [false, true] {
        let p = params(filter, steps);
        let (mut whole, mut pipe): (Vec<f64>, Vec<f64>) =
            (0..rounds).map(|_| simulate_round(&arm, &p)).unzip();
        let (w, s) = (median(&mut whole), median(&mut pipe));
        let name = if filter { "on " } else { "off" };
        println!(
            "simulate step, filter {name} {w:8.3} µs/step   rounds: {}",
            show(&whole)
        );
        println!(
            "pipeline step, filter {name} {s:8.3} µs/step   rounds: {}",
            show(&pipe)
        );
        println!(
            "  bare / simulate = {:.2}×, bare / pipeline = {:.2}×",
            bare_median / w,
            bare_median / s
        );
    }
}
