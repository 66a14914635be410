//! Figures of issue 9 on the comparison's scenes: per controller, with the comparison's
//! tuning as it is and with the motion limits on (acceleration 2 rad/s², link speed 1 m/s,
//! the avoidance blended in over 0.1 m, joint-limit hysteresis; the stuck watch at 3 s in
//! both): success, collisions, peak joint acceleration, peak tool and point speed, command
//! reversals, stuck runs, hold/release alternation and chattering.
//!
//! `cargo run --release --example motion_figures -- [SCENES] [--moving] [--filter]
//! [--link-speed V]`

use arm8r::compare::{compare_arm, compare_params, generate_scene, scene_options};
use arm8r::{
    forward_kinematics, integrate, max_point_speed, min_clearance, ArmPose, ControlInput,
    ControllerKind, ParamValue, Params, Pipeline, StatusCode,
};
use rayon::prelude::*;

/// One run's figures.
#[derive(Debug, Clone, Copy, Default)]
struct Run {
    converged: bool,
    touched: bool,
    peak_accel: f64,
    peak_tool: f64,
    peak_point: f64,
    /// A joint's command flipped by more than 1 rad/s within one step.
    reversal: bool,
    stuck: bool,
    /// Steps entering the joint-limit status from another (hold/release alternation).
    limit_entries: usize,
    /// Most sign flips of one joint's command (|q̇| > 0.05 rad/s on both sides).
    flips: usize,
}

fn run(params: &Params, scene: u64, obstacles: usize, moving: bool) -> Run {
    let arm = compare_arm();
    let s = params.settings();
    let mut sc = generate_scene(&arm, 1, scene, &scene_options(&arm, s, obstacles, moving));
    let mut pipeline = Pipeline::new(&arm, &s.pipeline).unwrap();
    let n = arm.dof();
    let (mut q, mut qdot, mut prev) = (sc.q0.clone(), vec![0.0; n], vec![0.0; n]);
    let mut pose = ArmPose::new(n);
    let mut r = Run::default();
    let limits = s.pipeline.position_limit_margin.map(|_| &arm.limits[..]);
    let mut was_at_limit = false;
    let mut flips = vec![0usize; n];
    for _ in 0..s.max_steps {
        let input = ControlInput {
            q: &q,
            goal: sc.goal,
            obstacles: &sc.obstacles,
            dt: s.dt,
        };
        let report = pipeline.step(&input, &mut qdot);
        forward_kinematics(&arm, &q, &mut pose);
        r.touched |= min_clearance(&pose, &sc.obstacles) - pipeline.link_radius() <= 0.0;
        r.stuck |= report.status == StatusCode::Stuck;
        let at_limit = report.status == StatusCode::JointLimit;
        r.limit_entries += usize::from(at_limit && !was_at_limit);
        was_at_limit = at_limit;
        let tool = pose.tool();
        let mut before = pose.clone();
        for (i, (v, p)) in qdot.iter().zip(&prev).enumerate() {
            flips[i] += usize::from(v * p < 0.0 && v.abs() > 0.05 && p.abs() > 0.05);
            r.peak_accel = r.peak_accel.max((v - p).abs() / s.dt);
            r.reversal |= (v - p).abs() > 1.0;
        }
        r.peak_point = r.peak_point.max(max_point_speed(&pose, &qdot));
        integrate(&mut q, &qdot, s.dt, limits);
        forward_kinematics(&arm, &q, &mut before);
        r.peak_tool = r.peak_tool.max((before.tool() - tool).norm() / s.dt);
        for o in &mut sc.obstacles {
            o.center += o.velocity * s.dt;
        }
        prev.copy_from_slice(&qdot);
        if report.goal_error <= s.pipeline.eps {
            r.converged = true;
            break;
        }
    }
    r.flips = flips.into_iter().max().unwrap_or(0);
    r
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scenes: u64 = args.first().and_then(|a| a.parse().ok()).unwrap_or(200);
    let moving = args.iter().any(|a| a == "--moving");
    let filter = args.iter().any(|a| a == "--filter");
    // `--link-speed V` (m/s, 0: off) instead of 1 m/s.
    let link_speed = args
        .iter()
        .position(|a| a == "--link-speed")
        .and_then(|i| args.get(i + 1)?.parse().ok())
        .unwrap_or(1.0);
    let obstacles = if moving { 3 } else { 1 };
    println!(
        "{scenes} scenes (seed 1), {obstacles} obstacle(s){}, safety filter {}",
        if moving { " moving" } else { "" },
        if filter { "on" } else { "off" }
    );
    println!("controller  limits  success  touched  peak accel  max tool  max point  reversals  stuck (of them reached)  limit entries  chatter");
    for kind in ControllerKind::ALL {
        for on in [false, true] {
            let mut p = compare_params(kind).unwrap();
            p.set("safety_filter", ParamValue::Bool(filter)).unwrap();
            // "off": the comparison's tuning without its motion limits (config/compare.yaml
            // has the URDF's); "on": the settings below, one acceleration for every joint.
            let off = include_str!("../config/motion_limits_off.yaml");
            p.merge_yaml_str(off, "config/motion_limits_off.yaml")
                .unwrap();
            // The watch only reports: on in both, so both columns can be compared.
            p.set("stuck_window", ParamValue::Double(3.0)).unwrap();
            if on {
                let set = [
                    ("acceleration_limit", ParamValue::Double(2.0)),
                    ("max_link_speed", ParamValue::Double(link_speed)),
                    ("tprr.influence_blend", ParamValue::Double(0.1)),
                    ("joint_limit_hysteresis", ParamValue::Bool(true)),
                ];
                p.set_many(set.iter().map(|(k, v)| (k.to_string(), v.clone())))
                    .unwrap();
            }
            let runs: Vec<Run> = (0..scenes)
                .into_par_iter()
                .map(|i| run(&p, i, obstacles, moving))
                .collect();
            let count = |f: fn(&Run) -> bool| runs.iter().filter(|r| f(r)).count();
            let peak = |f: fn(&Run) -> f64| runs.iter().map(f).fold(0.0, f64::max);
            println!(
                "{:<10}  {:<6}  {:>7}  {:>7}  {:>10.1}  {:>8.2}  {:>9.2}  {:>9}  {:>5} ({})  {:>13}  {:>7}",
                kind.name(),
                if on { "on" } else { "off" },
                count(|r| r.converged),
                count(|r| r.touched),
                peak(|r| r.peak_accel),
                peak(|r| r.peak_tool),
                peak(|r| r.peak_point),
                count(|r| r.reversal),
                count(|r| r.stuck),
                count(|r| r.stuck && r.converged),
                // Runs entering the joint-limit status 10 times or more.
                count(|r| r.limit_entries >= 10),
                // Runs where a joint's command flipped sign 20 times or more.
                count(|r| r.flips >= 20),
            );
        }
    }
}
