use super::*;
use crate::config::Params;
use crate::geometry::min_clearance;

/// A 2-link arm of unit links.
fn two_links() -> ArmModel {
    ArmModel::uniform(2, 1.0, 1.5).unwrap()
}

/// Feeds the configurations `qs` (with goal errors `errors`) to a meter as consecutive
/// steps among `obstacles`, none halted.
fn measure(arm: &ArmModel, qs: &[Vec<f64>], errors: &[f64], obstacles: &[Obstacle]) -> RunMeter {
    let mut meter = RunMeter::new(arm, 0.05, 0.01, 0.0);
    for (w, e) in qs.windows(2).zip(errors) {
        meter.step(arm, &w[0], &w[1], obstacles, *e, false);
    }
    meter
}

#[test]
fn a_chattering_run_is_stuck() {
    // Joint 2 swings ±0.5 rad every step while the goal error stays where it is.
    let arm = two_links();
    let qs: Vec<Vec<f64>> = (0..200)
        .map(|k| vec![0.0, if k % 2 == 0 { 0.5 } else { -0.5 }])
        .collect();
    let errors = vec![1.2; 199];
    let f = measure(&arm, &qs, &errors, &[]).finish(1.2, false);
    assert_eq!(f.outcome, Outcome::Stuck);
    // ±20 rad/s, reversing every step: 800 rad/s².
    assert!((f.peak_joint_speed - 20.0).abs() < 1e-9, "{f:?}");
    assert!((f.peak_joint_acceleration - 800.0).abs() < 1e-6, "{f:?}");
}

#[test]
fn a_run_still_closing_in_when_the_budget_ends_timed_out() {
    let arm = two_links();
    let qs: Vec<Vec<f64>> = (0..200).map(|k| vec![0.001 * k as f64, 0.0]).collect();
    // 1 cm closer every step: well beyond ε over the final window.
    let errors: Vec<f64> = (0..199).map(|k| 3.0 - 0.01 * k as f64).collect();
    let f = measure(&arm, &qs, &errors, &[]).finish(1.0, false);
    assert_eq!(f.outcome, Outcome::TimedOut);
    // A slow crawl, but no better than before the window: stuck.
    let errors: Vec<f64> = (0..199)
        .map(|k| if k < 100 { 3.0 - 0.01 * k as f64 } else { 2.5 })
        .collect();
    assert_eq!(
        measure(&arm, &qs, &errors, &[]).finish(2.5, false).outcome,
        Outcome::Stuck
    );
}

#[test]
fn a_run_that_reaches_without_touching_is_reached() {
    let arm = two_links();
    let qs: Vec<Vec<f64>> = (0..30).map(|k| vec![0.01 * k as f64, 0.0]).collect();
    let errors: Vec<f64> = (0..29).map(|k| 0.3 - 0.01 * k as f64).collect();
    let far = [Obstacle::point(-1.5, 0.0, 0.3)];
    let f = measure(&arm, &qs, &errors, &far).finish(0.005, true);
    assert_eq!(f.outcome, Outcome::Reached);
    assert!(
        f.first_collision.is_none() && f.min_swept_clearance > 1.0,
        "{f:?}"
    );
}

#[test]
fn a_run_through_a_point_obstacle_between_two_samples_collided() {
    // The outer link turns from −0.4 to +0.4 rad in one step, across a point at (1.5, 0):
    // both configurations are 0.19 m clear, the step is not. Reaching the goal afterwards
    // does not undo it.
    let arm = two_links();
    let point = [Obstacle::point(1.5, 0.0, 0.3)];
    let mut pose = ArmPose::new(2);
    let qs = vec![
        vec![0.0, -0.6],
        vec![0.0, -0.4],
        vec![0.0, 0.4],
        vec![0.0, 0.6],
    ];
    for q in &qs {
        forward_kinematics(&arm, q, &mut pose);
        assert!(min_clearance(&pose, &point) > 0.18);
    }
    let f = measure(&arm, &qs, &[0.3, 0.2, 0.1], &point).finish(0.0, true);
    assert_eq!(f.outcome, Outcome::Collided);
    let c = f.first_collision.unwrap();
    assert_eq!((c.step, c.obstacle, c.link, c.certain), (1, 0, 1, true));
    assert!(f.min_swept_clearance <= 0.0);
}

#[test]
fn a_safe_stop_at_the_end_is_halted() {
    let arm = two_links();
    let mut meter = RunMeter::new(&arm, 0.05, 0.01, 0.0);
    meter.step(&arm, &[0.0, 0.0], &[0.05, 0.0], &[], 2.0, false);
    meter.step(&arm, &[0.05, 0.0], &[0.05, 0.0], &[], 1.9, true);
    assert_eq!(meter.finish(1.9, false).outcome, Outcome::Halted);
    // Moving again after the stop: not halted.
    meter.step(&arm, &[0.05, 0.0], &[0.1, 0.0], &[], 1.9, false);
    assert_eq!(meter.finish(1.8, false).outcome, Outcome::TimedOut);
}

#[test]
fn path_speed_acceleration_and_jerk_of_a_steady_turn() {
    // The stretched arm turning about its base at 1 rad/s from rest: the tool moves on the
    // circle of radius 2.
    let arm = two_links();
    let dt = 0.05;
    let qs: Vec<Vec<f64>> = (0..21).map(|k| vec![k as f64 * dt, 0.0]).collect();
    let f = measure(&arm, &qs, &[2.0; 20], &[]).finish(2.0, false);
    let chord = 2.0 * 2.0 * (0.5 * dt).sin();
    assert!((f.path_length - 20.0 * chord).abs() < 1e-12, "{f:?}");
    assert!((f.peak_tool_speed - chord / dt).abs() < 1e-12);
    assert!((f.cruise_tool_speed.unwrap() - chord / dt).abs() < 1e-12);
    assert!((f.peak_joint_speed - 1.0).abs() < 1e-12);
    // From rest to 1 rad/s in the first step: 20 rad/s², and 400 rad/s³.
    assert!((f.peak_joint_acceleration - 20.0).abs() < 1e-9);
    assert!((f.peak_jerk - 400.0).abs() < 1e-6);
}

#[test]
fn the_runs_swept_minimum_is_certified_and_within_a_millimetre() {
    // A disc drifting across a turning 2-link arm; the meter's cutoff skips pairs, its
    // minimum must still bound dense sampling from below, and closely.
    let arm = two_links();
    let mut disc = Obstacle::disc(1.2, 1.0, 0.2, 0.3);
    disc.velocity = Vector2::new(0.0, -0.5);
    let dt = 0.05;
    let qs: Vec<Vec<f64>> = (0..40)
        .map(|k| vec![0.02 * k as f64, 0.5 - 0.03 * k as f64])
        .collect();
    let mut meter = RunMeter::new(&arm, dt, 0.01, 0.05);
    let mut dense = f64::INFINITY;
    let mut pose = ArmPose::new(2);
    let mut o = disc;
    for w in qs.windows(2) {
        meter.step(&arm, &w[0], &w[1], std::slice::from_ref(&o), 1.0, false);
        for j in 0..=200 {
            let s = j as f64 / 200.0;
            let q: Vec<f64> = w[0]
                .iter()
                .zip(&w[1])
                .map(|(a, b)| a + s * (b - a))
                .collect();
            let mut at = o;
            at.center += o.velocity * s * dt;
            forward_kinematics(&arm, &q, &mut pose);
            dense = dense.min(min_clearance(&pose, &[at]) - 0.05);
        }
        o.center += o.velocity * dt;
    }
    let lower = meter.finish(1.0, false).min_swept_clearance;
    assert!(lower <= dense + 1e-12, "{lower} > {dense}");
    assert!(lower > dense - 1e-3 - 1e-5, "{lower} ≪ {dense}");
}

#[test]
fn recording_adds_the_final_configuration_and_changes_no_figure() {
    let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    let p = Params::new();
    let s = p.settings();
    let scenario = Scenario::from_settings(&arm, s).unwrap();
    let run = |record| {
        let mut pipeline = Pipeline::new(&arm, &s.pipeline).unwrap();
        simulate(
            &arm,
            &mut pipeline,
            &scenario,
            SimOptions::from_settings(s, record),
        )
    };
    let (plain, recorded) = (run(false), run(true));
    let strip = |r: &SimSummary| SimSummary {
        mean_step_us: 0.0,
        ..r.clone()
    };
    assert_eq!(strip(&plain.summary), strip(&recorded.summary));
    let r = &recorded.summary;
    assert_eq!(recorded.records.len(), r.steps + 1);
    let last = recorded.records.last().unwrap();
    assert_eq!((last.step, last.status), (r.steps, None));
    assert_eq!(&last.q, recorded.trajectory.last().unwrap());
    assert!((last.error - r.final_error).abs() < 1e-12);
    // Every step's own swept bound is at least the run's minimum.
    for row in &recorded.records[..r.steps] {
        assert!(
            row.swept_clearance >= r.measured.min_swept_clearance - 1e-3,
            "{row:?}"
        );
    }
    // Counting as the study: the first configuration within ε is the last step's start.
    assert!(r.converged);
    assert_eq!(r.goal_index, Some(r.steps - 1));
    assert!(recorded.records[r.steps - 1].error <= s.pipeline.eps);
    assert!(recorded.records[r.steps - 2].error > s.pipeline.eps);
    assert_eq!(
        r.last_step_clearance,
        recorded.records[r.steps - 1].clearance
    );
}

#[test]
fn moving_obstacles_advance_by_velocity_dt_each_step() {
    let arm = ArmModel::uniform(2, 1.0, 1.5)
        .unwrap()
        .with_link_radius(0.0);
    let p = Params::new();
    let mut pipeline = Pipeline::new(&arm, &p.settings().pipeline).unwrap();
    let mut o = Obstacle::point(1.0, 1.0, 0.3);
    // The goal is where the tool is: the run ends after one step.
    let mut scenario = Scenario {
        q0: vec![0.0, 0.0],
        goal: Vector2::new(2.0, 0.0),
        obstacles: vec![o],
    };
    let opts = SimOptions {
        dt: 0.5,
        eps: 0.01,
        max_steps: 10,
        record: false,
        clamp_to_limits: false,
    };
    let run = simulate(&arm, &mut pipeline, &scenario, opts);
    assert_eq!(run.summary.steps, 1);
    assert!((run.summary.final_clearance - 1.0).abs() < 1e-12);
    o.velocity = Vector2::new(0.0, 1.0);
    scenario.obstacles = vec![o];
    let run = simulate(&arm, &mut pipeline, &scenario, opts);
    assert!((run.summary.final_clearance - 1.5).abs() < 1e-12);
    assert!((run.summary.min_clearance - 1.0).abs() < 1e-12);
    // The scenario itself is left as it was.
    assert_eq!(scenario.obstacles[0].center, Vector2::new(1.0, 1.0));
}
