//! A control step allocates nothing once the pipeline is built (the hot path of a 1 kHz
//! loop must not touch the heap).

mod common;

use arm8r::{
    forward_kinematics, ArmPose, Contact, ControlInput, Obstacle, ParamValue, Params, Pipeline,
    SweptClearance, SweptOptions, MAX_OBSTACLES,
};
use common::{default_arm, with};
use nalgebra::Vector2;

#[path = "support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::allocations;

/// Two obstacles near the start pose, and 64 (`MAX_OBSTACLES`, the node's limit) along
/// both sides of every link, most of them in range.
fn obstacle_sets() -> [Vec<Obstacle>; 2] {
    let arm = default_arm();
    let q = Params::new().settings().initial_positions.clone();
    let mut pose = ArmPose::new(arm.dof());
    forward_kinematics(&arm, &q, &mut pose);
    let mut many = Vec::with_capacity(MAX_OBSTACLES);
    for k in 0..MAX_OBSTACLES {
        let link = k % arm.dof();
        let s = 0.1 + 0.8 * ((k / arm.dof()) as f64 / 8.0);
        let a = pose.angles[link];
        let side = if k % 2 == 0 { 1.0 } else { -1.0 };
        let normal = Vector2::new(-a.sin(), a.cos()) * side;
        let c = pose.point_on_link(link, s) + normal * (0.2 + 0.01 * (k % 7) as f64);
        many.push(Obstacle::disc(c.x, c.y, 0.02, 0.3));
    }
    [
        vec![
            Obstacle::point(-0.8, 1.5, 0.3),
            Obstacle::disc(0.2, 1.2, 0.1, 0.3),
        ],
        many,
    ]
}

#[test]
fn pipeline_step_does_not_allocate() {
    let arm = default_arm();
    let mut filtered_total = 0;
    for obstacles in obstacle_sets() {
        for controller in ["tprr", "tprr_sr", "apf", "qp"] {
            // The last three with the motion limits of the node's default (issue 9), the
            // last with the predictive gatekeeper (issue 15).
            for (method, filter, motion, horizon) in [
                ("exact", false, false, 0.0),
                ("sampled", false, false, 0.0),
                ("exact", true, false, 0.0),
                ("exact", false, true, 0.0),
                ("exact", true, true, 0.0),
                ("exact", true, true, 10.0),
            ] {
                let mut p = with(
                    Params::new(),
                    &[
                        ("controller", ParamValue::String(controller.into())),
                        ("closest_point", ParamValue::String(method.into())),
                        ("safety_filter", ParamValue::Bool(filter)),
                        ("link_radius", ParamValue::Double(-1.0)),
                        ("safety_horizon", ParamValue::Double(horizon)),
                        ("safety_prediction_growth", ParamValue::Double(0.02)),
                        // The planning search allocates (at most once per interval; see
                        // docs/safety-filter.md): the per-step path is what is counted.
                        ("safety_plan_interval", ParamValue::Double(0.0)),
                    ],
                );
                if motion {
                    p = with(
                        p,
                        &[
                            ("acceleration_limit", ParamValue::Double(2.0)),
                            ("max_link_speed", ParamValue::Double(1.0)),
                            ("tprr.influence_blend", ParamValue::Double(0.1)),
                            ("stuck_window", ParamValue::Double(0.5)),
                            ("joint_limit_hysteresis", ParamValue::Bool(true)),
                        ],
                    );
                }
                let mut pipeline = Pipeline::new(&arm, &p.settings().pipeline).unwrap();
                let mut q = p.settings().initial_positions.clone();
                let mut qdot = vec![0.0; 8];
                let before = allocations();
                let (mut active, mut filtered) = (0, 0);
                for _ in 0..50 {
                    let input = ControlInput {
                        q: &q,
                        goal: Vector2::new(3.0, 1.0),
                        obstacles: &obstacles,
                        dt: 0.05,
                    };
                    let r = pipeline.step(&input, &mut qdot);
                    active += usize::from(r.avoidance_active);
                    filtered += usize::from(r.safety_correction > 0.0);
                    for (qi, v) in q.iter_mut().zip(&qdot) {
                        *qi += v * 0.05;
                    }
                }
                let after = allocations();
                let k = obstacles.len();
                assert_eq!(
                    after - before,
                    0,
                    "{controller}/{method} with {k} obstacles allocated"
                );
                assert!(
                    active > 0,
                    "{controller}/{method} with {k} obstacles: the avoidance path was exercised"
                );
                filtered_total += filtered;
            }
        }
    }
    // The filter changed some commands (its QP, certification and fallbacks ran).
    assert!(filtered_total > 0, "the safety filter was exercised");
}

#[test]
fn swept_check_does_not_allocate() {
    let arm = default_arm();
    let mut swept = SweptClearance::new(8);
    let q0 = [1.2, 0.15, 0.15, 0.15, 0.15, 0.15, 0.15, 0.15];
    let qdot = [0.3, -0.4, 0.5, -0.2, 0.6, -0.5, 0.4, -0.3];
    let mut pose = arm8r::ArmPose::new(8);
    forward_kinematics(&arm, &q0, &mut pose);
    // A point on link 4 halfway through the step (crossed), a disc beside link 2, a
    // moving point far away: the search, the crossing proof and the early out all run.
    let q_mid: Vec<f64> = q0.iter().zip(&qdot).map(|(q, v)| q + v * 0.025).collect();
    let mut mid = arm8r::ArmPose::new(8);
    forward_kinematics(&arm, &q_mid, &mut mid);
    let on_link = mid.point_on_link(4, 0.3);
    let beside = pose.point_on_link(2, 0.2) + Vector2::new(0.05, 0.05);
    let mut far = Obstacle::point(-3.0, -3.0, 0.3);
    far.velocity = Vector2::new(0.5, 0.0);
    let obstacles = [
        Obstacle::point(on_link.x, on_link.y, 0.3),
        Obstacle::disc(beside.x, beside.y, 0.02, 0.3),
        far,
    ];
    let opts = SweptOptions {
        link_radius: 0.025,
        cutoff: 0.3,
        ..SweptOptions::default()
    };
    let mut q = q0;
    let mut touching = 0;
    let before = allocations();
    for k in 0..50 {
        q[0] = q0[0] + 1e-4 * k as f64;
        let r = swept
            .check(&arm, &q, &qdot, 0.05, &obstacles, &opts)
            .unwrap();
        touching += usize::from(r.contact == Contact::Touching);
        assert!(r.samples > 8 * obstacles.len(), "the search ran");
    }
    let after = allocations();
    assert_eq!(after - before, 0, "the swept check allocated");
    assert!(touching > 0, "the crossing proof was exercised");
}

/// The QP policy's fallback (the dense solver, here forced on every solve) allocates
/// nothing either: the `qp` controller with dampers in range, up to `MAX_OBSTACLES`.
#[test]
fn qp_dense_fallback_does_not_allocate() {
    use arm8r::{ClosestPointMethod, Controller, Qp, QpConfig, Sensed};
    let arm = default_arm();
    let q = Params::new().settings().initial_positions.clone();
    let goal = Vector2::new(3.0, 1.0);
    let vel: Vec<f64> = arm.velocity_limits().collect();
    let pos = arm
        .limits
        .iter()
        .map(|l| (l.lower + 0.05, l.upper - 0.05))
        .collect();
    let mut qp = Qp::new(arm.dof(), QpConfig::default(), Some(vel), Some(pos));
    qp.set_always_solve(true);
    qp.set_dense_only(true);
    let mut sensed = Sensed::new(arm.dof());
    let mut qdot = vec![0.0; arm.dof()];
    for obstacles in obstacle_sets() {
        sensed.update(&arm, &q, goal, &obstacles, ClosestPointMethod::Exact);
        let input = ControlInput {
            q: &q,
            goal,
            obstacles: &obstacles,
            dt: 0.01,
        };
        qp.compute(&input, &sensed, &mut qdot); // warm-up
        let before = allocations();
        for _ in 0..20 {
            let report = qp.compute(&input, &sensed, &mut qdot);
            assert!(report.avoidance_active && !report.failed, "{report:?}");
        }
        assert_eq!(allocations() - before, 0, "{} obstacles", obstacles.len());
    }
    assert!(qp.dense_calls() >= 40, "the dense solver answered");
}
