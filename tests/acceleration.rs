//! Commands a real arm can follow (issue 9): every controller's q̇ changes by at most a·dt
//! per step; a joint at full speed toward its limit, and a link toward an obstacle, stop
//! without passing it; no point of the arm moves faster than `max_link_speed`.

mod common;

use arm8r::{
    forward_kinematics, integrate, max_point_speed, min_clearance, ArmModel, ArmPose, ControlInput,
    ControllerKind, JointLimits, Obstacle, ParamValue, Params, Pipeline, StatusCode,
};
use common::{preset, with};
use nalgebra::Vector2;
use proptest::prelude::*;

/// Rounding allowed on a·dt [rad/s].
const ROUNDING: f64 = 1e-9;

/// What a closed-loop run saw.
#[derive(Debug, Default)]
struct Trace {
    /// Largest |Δq̇_i| / (a_i·dt) over the run (≤ 1: inside the bound).
    accel_ratio: f64,
    /// Largest speed of any point of the arm [m/s].
    point_speed: f64,
    /// Smallest link clearance at the start of any step [m].
    min_clearance: f64,
    /// Largest q_i − upper limit (≤ 0: never past it) [rad].
    past_upper: f64,
    statuses: Vec<StatusCode>,
    /// The last command.
    last: Vec<f64>,
}

/// Runs `pipeline` on `arm` for `steps` steps from `q` (the arm already moving at `v0`).
#[allow(clippy::too_many_arguments)]
fn run(
    arm: &ArmModel,
    pipeline: &mut Pipeline,
    q: &mut [f64],
    v0: &[f64],
    goal: Vector2<f64>,
    obstacles: &mut [Obstacle],
    dt: f64,
    steps: usize,
    accel: f64,
    upper: f64,
) -> Trace {
    let n = arm.dof();
    let mut prev = v0.to_vec();
    pipeline.set_current_velocity(v0);
    let mut qdot = vec![0.0; n];
    let mut pose = ArmPose::new(n);
    let mut t = Trace {
        min_clearance: f64::INFINITY,
        past_upper: f64::NEG_INFINITY,
        ..Trace::default()
    };
    for _ in 0..steps {
        let input = ControlInput {
            q,
            goal,
            obstacles,
            dt,
        };
        let report = pipeline.step(&input, &mut qdot);
        t.statuses.push(report.status);
        for (v, p) in qdot.iter().zip(&prev) {
            t.accel_ratio = t.accel_ratio.max((v - p).abs() / (accel * dt + ROUNDING));
        }
        forward_kinematics(arm, q, &mut pose);
        t.point_speed = t.point_speed.max(max_point_speed(&pose, &qdot));
        t.min_clearance = t
            .min_clearance
            .min(min_clearance(&pose, obstacles) - pipeline.link_radius());
        integrate(q, &qdot, dt, Some(&arm.limits));
        t.past_upper = q.iter().map(|q| q - upper).fold(t.past_upper, f64::max);
        for o in obstacles.iter_mut() {
            o.center += o.velocity * dt;
        }
        prev.copy_from_slice(&qdot);
    }
    t.last = qdot;
    t
}

/// The comparison's tuning (config/compare.yaml) for `controller`.
/// The comparison's tuning without its motion limits (config/motion_limits_off.yaml on
/// top): each test switches on the ones it studies.
fn compare_params(controller: ControllerKind) -> Params {
    let mut p = preset("compare.yaml");
    let off = include_str!("../config/motion_limits_off.yaml");
    p.merge_yaml_str(off, "config/motion_limits_off.yaml")
        .expect("the limits-off file loads");
    p.set("controller", ParamValue::String(controller.name().into()))
        .expect("valid controller");
    p
}

fn accel_params(controller: ControllerKind, accel: f64, filter: bool) -> Params {
    with(
        compare_params(controller),
        &[
            ("acceleration_limit", ParamValue::Double(accel)),
            ("safety_filter", ParamValue::Bool(filter)),
        ],
    )
}

// The comparison's scenes come with the comparison runner (feature `cli`).
#[cfg(feature = "cli")]
#[test]
fn every_controller_keeps_the_acceleration_limit_on_compare_scenes() {
    use arm8r::compare::{generate_scene, scene_options};
    let arm = ArmModel::default_arm();
    let accel = 2.0;
    for filter in [false, true] {
        for kind in ControllerKind::ALL {
            let p = accel_params(kind, accel, filter);
            let s = p.settings();
            for index in 0..6 {
                let moving = index % 2 == 1;
                let mut scene = generate_scene(&arm, 1, index, &scene_options(&arm, s, 2, moving));
                let mut pipeline = Pipeline::new(&arm, &s.pipeline).unwrap();
                let mut q = scene.q0.clone();
                let t = run(
                    &arm,
                    &mut pipeline,
                    &mut q,
                    &[0.0; 8],
                    scene.goal,
                    &mut scene.obstacles,
                    s.dt,
                    300,
                    accel,
                    f64::INFINITY,
                );
                // A halt for bad input is the one stop allowed to be abrupt; none occurs.
                assert!(!t.statuses.contains(&StatusCode::InvalidInput));
                assert!(
                    t.accel_ratio <= 1.0,
                    "{kind} filter {filter} scene {index}: Δq̇ {}·a·dt",
                    t.accel_ratio
                );
            }
        }
    }
}

/// A one-joint arm (1 m, 1.5 rad/s) whose controllers are told to hurry: every one
/// commands the joint at its full speed toward a goal ahead.
fn hurried(kind: ControllerKind, accel: f64, dt: f64, filter: bool) -> Params {
    with(
        accel_params(kind, accel, filter),
        &[
            ("dt", ParamValue::Double(dt)),
            ("tprr.vmax", ParamValue::Double(5.0)),
            ("qp.max_speed", ParamValue::Double(5.0)),
            ("apf.alpha", ParamValue::Double(1.5)),
            ("apf.settle_distance", ParamValue::Double(0.0)),
        ],
    )
}

/// A two-link arm (0.5 m links, 1.5 rad/s) whose elbow cannot move (its limits are
/// ±1 mm, inside any margin): the one-joint arm the pipeline needs two joints for.
fn one_joint_arm() -> ArmModel {
    let free = JointLimits {
        velocity: 1.5,
        ..JointLimits::default()
    };
    let fixed = JointLimits {
        lower: -1e-3,
        upper: 1e-3,
        ..free
    };
    ArmModel::new(vec![0.5, 0.5], vec![free, fixed]).unwrap()
}

/// The goal at angle `a` on the one-joint arm's circle.
fn on_circle(a: f64) -> Vector2<f64> {
    Vector2::new(a.cos(), a.sin())
}

/// `kind` on the one-joint arm (a = 1 rad/s², dt = 0.02 s, the position limit 1.2 rad in
/// from the URDF's), started `room` short of that limit at 1.5 rad/s toward it (v²/2a =
/// 1.125 rad to brake in), toward a goal past it: the trace, the final q and the limit.
fn toward_the_limit(kind: ControllerKind, room: f64) -> (Trace, [f64; 2], f64) {
    let arm = one_joint_arm();
    let (accel, dt, margin) = (1.0, 0.02, 1.2);
    let upper = arm.limits[0].upper - margin;
    let p = with(
        hurried(kind, accel, dt, false),
        &[("position_limit_margin", ParamValue::Double(margin))],
    );
    let mut pipeline = Pipeline::new(&arm, &p.settings().pipeline).unwrap();
    let mut q = [upper - room, 0.0];
    let t = run(
        &arm,
        &mut pipeline,
        &mut q,
        &[1.5, 0.0],
        on_circle(3.0),
        &mut [],
        dt,
        200,
        accel,
        upper,
    );
    (t, q, upper)
}

#[test]
fn a_joint_at_full_speed_toward_its_limit_stops_short_of_it() {
    for kind in ControllerKind::ALL {
        // 1.2 rad to go: room enough to brake at a.
        let (t, q, upper) = toward_the_limit(kind, 1.2);
        assert!(
            t.past_upper <= 1e-12,
            "{kind}: {} past the limit",
            t.past_upper
        );
        assert!(t.accel_ratio <= 1.0, "{kind}: Δq̇ {}·a·dt", t.accel_ratio);
        // It came to rest at the limit and is held there.
        assert!(
            t.last[0].abs() < 1e-9,
            "{kind}: still moving at {:?}",
            t.last
        );
        assert!(
            q[0] > upper - 1e-3,
            "{kind}: stopped at {} short of {upper}",
            q[0]
        );
        // Held at the limit is news (JointLimit, or for the QP, whose bounds hold it
        // there, the Jacobian of the one moving joint losing rank toward the goal).
        assert!(
            t.statuses.last().unwrap().level() >= 1,
            "{kind}: {:?}",
            t.statuses.last()
        );
    }
}

#[test]
fn started_inside_its_braking_distance_the_joint_is_braked_harder_than_a() {
    // Where the braking room is already gone (0.9 rad left, 1.125 rad needed), the
    // position limit wins over the acceleration limit: the check above is not vacuous.
    let (t, _, _) = toward_the_limit(ControllerKind::Tprr, 0.9);
    assert!(t.past_upper <= 1e-12 && t.accel_ratio > 1.0, "{t:?}");
}

#[test]
fn a_link_at_full_speed_toward_an_obstacle_stops_short_of_it() {
    let arm = one_joint_arm();
    let (accel, dt) = (2.0, 0.02);
    for kind in ControllerKind::ALL {
        // A barrier gain the braking room binds before (one step closes up to κ = 0.5).
        let p = with(
            hurried(kind, accel, dt, true),
            &[("safety_gain", ParamValue::Double(25.0))],
        );
        let ds = p.settings().pipeline.safety_filter.unwrap().safety_distance;
        let mut pipeline = Pipeline::new(&arm, &p.settings().pipeline).unwrap();
        // The tool moves at 1.5 m/s along its circle toward a disc 1.2 rad ahead on it
        // that no controller sees (no influence region), the goal behind it.
        let c = on_circle(1.2);
        let mut disc = [Obstacle::disc(c.x, c.y, 0.1, 0.0)];
        let mut q = [0.0, 0.0];
        let t = run(
            &arm,
            &mut pipeline,
            &mut q,
            &[1.5, 0.0],
            on_circle(2.0),
            &mut disc,
            dt,
            200,
            accel,
            f64::INFINITY,
        );
        assert!(
            t.min_clearance >= ds - 1e-3,
            "{kind}: came within {} of the disc",
            t.min_clearance
        );
        assert!(t.accel_ratio <= 1.0, "{kind}: Δq̇ {}·a·dt", t.accel_ratio);
        assert!(
            t.last[0].abs() < 1e-6,
            "{kind}: still moving at {:?}",
            t.last
        );
        assert!(!t.statuses.contains(&StatusCode::InCollision), "{kind}");
    }
}

#[test]
fn the_node_default_limits_acceleration_and_the_study_does_not() {
    let node = Params::node_default();
    let study = Params::new();
    assert!(node
        .settings()
        .pipeline
        .acceleration_limits
        .default
        .is_some());
    assert!(node.settings().pipeline.max_link_speed.is_some());
    assert_eq!(study.settings().pipeline.acceleration_limits.default, None);
    assert_eq!(study.settings().pipeline.max_link_speed, None);
}

#[test]
fn joint_limits_read_in_the_moveit_layout() {
    let yaml = "arm8r:\n  ros__parameters:\n    acceleration_limit: 2.0\n    joint_limits:\n      joint1:\n        has_acceleration_limits: true\n        max_acceleration: 0.5\n      joint2:\n        has_acceleration_limits: false\n        max_acceleration: 9.0\n";
    let p = Params::from_yaml_str(yaml, "limits.yaml").unwrap();
    let arm = ArmModel::default_arm();
    let limits = p.settings().pipeline.acceleration_limits.resolve(&arm);
    let mut want = vec![2.0; 8];
    want[0] = 0.5;
    assert_eq!(limits.unwrap(), Some(want));
    // A joint said to have a limit needs one.
    let bad =
        "arm8r:\n  ros__parameters:\n    joint_limits: {joint3: {has_acceleration_limits: true}}\n";
    let e = Params::from_yaml_str(bad, "bad.yaml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("joint_limits.joint3.max_acceleration"), "{e}");
    let e = Params::new()
        .set("acceleration_limit", ParamValue::Double(-1.0))
        .unwrap_err()
        .to_string();
    assert!(e.contains("acceleration_limit"), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Whatever the controller commands, no point of the arm moves faster than
    /// max_link_speed, and q̇ is only scaled (its direction kept), except where the
    /// goal-progress stage's exact half bent one of the two steps to take back a growth of
    /// the goal error over the tick: then the limited step is the scaled one within 10⁻³ of
    /// its size and does not let the error grow.
    #[test]
    fn no_point_of_the_arm_exceeds_max_link_speed(
        q in proptest::collection::vec(-3.0f64..3.0, 8),
        goal in (-7.0f64..7.0, -7.0f64..7.0),
        obstacle in (-6.0f64..6.0, -6.0f64..6.0, 0.0f64..0.5),
        limit in 0.05f64..3.0,
        kind in 0usize..4,
    ) {
        let arm = ArmModel::default_arm();
        let kind = ControllerKind::ALL[kind];
        let free = compare_params(kind);
        let limited = with(free.clone(), &[("max_link_speed", ParamValue::Double(limit))]);
        let obstacles = [Obstacle::disc(obstacle.0, obstacle.1, obstacle.2, 0.3)];
        let input = ControlInput { q: &q, goal: Vector2::new(goal.0, goal.1), obstacles: &obstacles, dt: 0.05 };
        let (mut a, mut b) = (vec![0.0; 8], vec![0.0; 8]);
        Pipeline::new(&arm, &free.settings().pipeline).unwrap().step(&input, &mut a);
        let report = Pipeline::new(&arm, &limited.settings().pipeline).unwrap().step(&input, &mut b);
        let mut pose = ArmPose::new(8);
        forward_kinematics(&arm, &q, &mut pose);
        let speed = max_point_speed(&pose, &b);
        prop_assert!(speed <= limit * (1.0 + 1e-12), "{speed} > {limit}");
        let s = report.link_speed_scale;
        prop_assert!(s > 0.0 && s <= 1.0);
        let scaled: Vec<f64> = a.iter().map(|x| x * s).collect();
        let bent = a.iter().zip(&b).any(|(x, y)| (x * s - y).abs() > 1e-12 * (1.0 + x.abs()));
        if bent {
            let goal = Vector2::new(goal.0, goal.1);
            let growth = |qdot: &[f64]| {
                let next: Vec<f64> = q.iter().zip(qdot).map(|(q, v)| q + v * 0.05).collect();
                let mut at = ArmPose::new(8);
                forward_kinematics(&arm, &next, &mut at);
                (at.tool() - goal).norm() - (pose.tool() - goal).norm()
            };
            // The bend takes back a second-order growth: small beside the step (6.5e-5 of
            // it in the one case of 2,000 that bent).
            let off = b.iter().zip(&scaled).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt();
            let size = scaled.iter().map(|y| y * y).sum::<f64>().sqrt();
            prop_assert!(off <= 1e-3 * size, "{a:?} vs {b:?}: bent by {off}");
            prop_assert!(
                growth(&b) <= 1e-8 || report.conditions.contains(StatusCode::LosingGround),
                "{a:?} vs {b:?}: bent, and grew {}", growth(&b)
            );
        }
        if s < 1.0 && !bent {
            prop_assert!((max_point_speed(&pose, &a) * s - limit).abs() <= 1e-9 * limit);
        }
    }
}

#[test]
fn the_avoidance_is_blended_in_across_the_influence_boundary() {
    // An obstacle just outside and just inside the influence distance of the arm's
    // closest point: with the blend, q̇ barely differs; without, it jumps.
    let arm = ArmModel::default_arm();
    let q = [0.3, 0.5, -0.4, 0.6, -0.2, 0.7, -0.5, 0.4];
    let mut pose = ArmPose::new(8);
    forward_kinematics(&arm, &q, &mut pose);
    let (a, b) = pose.link(3);
    let mid = (a + b) * 0.5;
    let normal = Vector2::new(-(b - a).y, (b - a).x).normalize();
    let influence = 0.3;
    let command = |blend: f64, gap: f64| {
        let mut p = with(
            compare_params(ControllerKind::Tprr),
            &[
                ("tprr.influence_blend", ParamValue::Double(blend)),
                // Zero-width links: the clearance is the distance to the segment.
                ("link_radius", ParamValue::Double(0.0)),
            ],
        );
        p.set("position_limits", ParamValue::Bool(false)).unwrap();
        let c = mid + normal * gap;
        let obstacles = [Obstacle::disc(c.x, c.y, 0.0, influence)];
        let input = ControlInput {
            q: &q,
            goal: Vector2::new(3.0, 1.0),
            obstacles: &obstacles,
            dt: 0.05,
        };
        let mut qdot = vec![0.0; 8];
        let report = Pipeline::new(&arm, &p.settings().pipeline)
            .unwrap()
            .step(&input, &mut qdot);
        (qdot, report.avoidance_active)
    };
    let jump = |blend: f64| {
        let (outside, off) = command(blend, influence + 1e-4);
        let (inside, on) = command(blend, influence - 1e-4);
        assert!(!off && on, "the boundary lies between the two");
        outside
            .iter()
            .zip(&inside)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    let (hard, smooth) = (jump(0.0), jump(0.1));
    assert!(hard > 0.05, "without the blend q̇ jumps by {hard} rad/s");
    // C1: the weight's slope is 0 at the boundary, so the change is second order.
    assert!(smooth < 1e-5, "with the blend q̇ changes by {smooth} rad/s");
}

/// Issue 15, item 3: where the safety filter finds no step it can certify but standing
/// still, it halts the arm at once (status 14), past the acceleration limits; the record
/// counts those steps, so no run breaks a joint's acceleration limit silently. On the
/// comparison's own scenes (the URDF's limits, static and moving): every run whose peak
/// joint acceleration is above the largest limit has halted steps.
#[cfg(feature = "cli")]
#[test]
fn every_run_past_the_acceleration_limits_counts_its_halts() {
    use arm8r::compare::{compare, compare_arm, compare_params_with, CompareOptions};
    let scenes = if cfg!(debug_assertions) { 24 } else { 300 };
    let tuning = compare_params_with(ControllerKind::Qp, None, None).unwrap();
    let largest = tuning
        .settings()
        .pipeline
        .acceleration_limits
        .resolve(&compare_arm())
        .unwrap()
        .expect("the comparison limits acceleration")
        .into_iter()
        .fold(0.0f64, f64::max);
    let (mut past, mut halted) = (0, 0);
    for moving in [false, true] {
        let opts = CompareOptions {
            scenes,
            seed: 1,
            obstacles: 2,
            moving,
            filter: arm8r::compare::FilterChoice::On,
            ..Default::default()
        };
        let report = compare(&opts, &|| {}).unwrap();
        for r in &report.records {
            // The meter's acceleration is a second difference of the joint positions:
            // rounding on top of the limit, a margin of 1 %.
            if r.measured.peak_joint_acceleration > 1.01 * largest {
                past += 1;
                assert!(
                    r.halted_steps > 0,
                    "scene {} {}: {} rad/s² with no halted step",
                    r.scene,
                    r.controller,
                    r.measured.peak_joint_acceleration
                );
            }
            halted += usize::from(r.halted_steps > 0);
        }
    }
    eprintln!("{past} runs past the limits, {halted} with halted steps");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// With the acceleration stage off (config/motion_limits_off.yaml) nothing bounds a
    /// step but the velocity limits and the braking rates: every stage after the
    /// controller keeps inside them too, filter on or off (the goal-progress stage once
    /// projected without bounds there and sent tprr_sr at 27 times its velocity limit).
    #[test]
    fn without_acceleration_limits_every_step_keeps_the_velocity_limits(
        q0 in proptest::collection::vec(-2.0f64..2.0, 8),
        goal_q in proptest::collection::vec(-2.0f64..2.0, 8),
        obstacle in (-4.0f64..4.0, -4.0f64..4.0),
        kind in 0usize..4,
        filter in proptest::bool::ANY,
    ) {
        let arm = ArmModel::default_arm();
        let kind = ControllerKind::ALL[kind];
        let params = with(compare_params(kind), &[("safety_filter", ParamValue::Bool(filter))]);
        let mut pipeline = Pipeline::new(&arm, &params.settings().pipeline).unwrap();
        let mut pose = ArmPose::new(8);
        forward_kinematics(&arm, &goal_q, &mut pose);
        let goal = pose.tool();
        let obstacles = [Obstacle::point(obstacle.0, obstacle.1, 0.3)];
        let (mut q, mut qdot) = (q0.clone(), vec![0.0; 8]);
        for tick in 0..400 {
            let input = ControlInput { q: &q, goal, obstacles: &obstacles, dt: 0.05 };
            pipeline.step(&input, &mut qdot);
            for (i, (v, l)) in qdot.iter().zip(&arm.limits).enumerate() {
                prop_assert!(v.abs() <= l.velocity * (1.0 + 1e-12), "{kind} tick {tick}: joint {i} at {v} rad/s");
            }
            integrate(&mut q, &qdot, 0.05, Some(&arm.limits));
        }
    }
}
