//! The control loop without DDS: inputs land in [`Shared`] as the subscribers and the
//! parameter services put them there, and [`ControlLoop::tick`] is driven by hand.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use nalgebra::Vector2;

use super::ControlLoop;
use crate::rcl::param_services::ParamBackend;
// The parameter value type under its former name (keeps this file's diff to one line).
use crate::node::params::NodeParams;
use crate::node::shared::Shared;
use crate::ParamValue as RosValue;
use crate::{
    simulate, ArmModel, Obstacle, ParamValue, Params, Pipeline, Scenario, SimOptions, StatusCode,
};

/// The node's default scenario with `changes` on top.
fn params(changes: &[(&str, ParamValue)]) -> Params {
    let mut p = Params::node_default();
    let changes = changes.iter().map(|(k, v)| (k.to_string(), v.clone()));
    p.set_many(changes).unwrap();
    p
}

struct Rig {
    arm: Arc<ArmModel>,
    shared: Arc<Mutex<Shared>>,
    control: ControlLoop,
    now: Instant,
}

impl Rig {
    fn new(p: Params) -> Self {
        let arm = ArmModel::default_arm();
        let control = ControlLoop::new(arm.clone(), &p).unwrap();
        Self {
            arm: Arc::new(arm),
            shared: Arc::new(Mutex::new(Shared::new(p))),
            control,
            now: Instant::now(),
        }
    }

    fn tick(&mut self) {
        self.now += self.control.period();
        self.control.tick(&self.shared, self.now);
        assert!(
            self.control.qdot.iter().all(|v| v.is_finite()),
            "non-finite command {:?}",
            self.control.qdot
        );
    }

    fn ticks(&mut self, n: usize) {
        (0..n).for_each(|_| self.tick());
    }

    /// A parameter set as the parameter services make it.
    fn set(&self, name: &str, value: RosValue) -> Result<(), String> {
        NodeParams::new(self.arm.clone(), self.shared.clone())
            .set_atomically(&[(name.to_string(), value)])
    }

    fn shared(&self) -> std::sync::MutexGuard<'_, Shared> {
        self.shared.lock().unwrap()
    }
}

fn doubles(v: &[f64]) -> RosValue {
    RosValue::DoubleArray(v.to_vec())
}

#[test]
fn a_new_goal_is_taken_at_the_next_tick() {
    let mut rig = Rig::new(params(&[]));
    rig.tick();
    let before = rig.control.report.goal_error;
    {
        let mut s = rig.shared();
        s.goal = Vector2::new(-2.0, 3.0);
        s.goal_generation += 1;
    }
    rig.tick();
    assert_eq!(rig.control.goal, Vector2::new(-2.0, 3.0));
    let tool = rig.control.pose.tool();
    let expected = (Vector2::new(-2.0, 3.0) - tool).norm();
    assert!((rig.control.report.goal_error - expected).abs() < 1e-12);
    assert_ne!(rig.control.report.goal_error, before);
}

#[test]
fn obstacles_from_the_topics_are_taken_with_the_influence_parameter() {
    let mut rig = Rig::new(params(&[("obstacles", ParamValue::DoubleArray(vec![]))]));
    rig.tick();
    assert!(rig.control.obstacles.is_empty() && rig.control.closest_points().is_empty());
    rig.shared()
        .obstacles
        .upsert("user", 4, Vector2::new(2.0, 2.0), 0.25, Some(rig.now))
        .unwrap();
    rig.tick();
    assert_eq!(rig.control.obstacles.len(), 1);
    let (_, o) = rig.control.obstacles[0];
    assert_eq!((o.center, o.radius), (Vector2::new(2.0, 2.0), 0.25));
    assert_eq!(o.influence, rig.control.settings.influence_radius);
    assert_eq!(rig.control.closest_points().len(), 1);
    // Changing the influence radius re-applies it to the obstacles in force.
    rig.set("influence_radius", RosValue::Double(0.7)).unwrap();
    rig.tick();
    assert_eq!(rig.control.obstacles[0].1.influence, 0.7);
    assert!(rig.shared().obstacles.remove("user", 4));
    rig.tick();
    assert!(rig.control.obstacles.is_empty());
}

#[test]
fn parameter_sets_are_built_outside_and_swapped_in_at_the_tick() {
    let mut rig = Rig::new(params(&[]));
    rig.tick();
    assert_eq!(rig.control.controller_name(), "qp");
    rig.set("controller", RosValue::String("apf".into()))
        .unwrap();
    // The set action left a built pipeline for the loop; the loop has not run yet.
    assert!(rig.shared().pending.is_some());
    assert_eq!(rig.control.controller_name(), "qp");
    rig.tick();
    assert!(rig.shared().pending.is_none());
    assert_eq!(rig.control.controller_name(), "apf");
    assert_eq!(
        rig.control.settings.pipeline.controller.kind().name(),
        "apf"
    );

    // A goal or obstacles set as parameters replace the ones in force.
    rig.set("goal", doubles(&[2.0, -1.0])).unwrap();
    assert_eq!(rig.shared().goal, Vector2::new(2.0, -1.0));
    rig.set("obstacles", doubles(&[1.0, 1.0, 0.1, 3.0, 0.0, 0.0]))
        .unwrap();
    assert_eq!(rig.shared().obstacles.len(), 2);
    rig.tick();
    assert_eq!(rig.control.goal, Vector2::new(2.0, -1.0));
    assert_eq!(rig.control.obstacles.len(), 2);

    rig.set("rate_hz", RosValue::Double(250.0)).unwrap();
    rig.tick();
    assert!(rig.control.rate_changed);
    assert_eq!(rig.control.period(), Duration::from_secs_f64(1.0 / 250.0));
    rig.tick();
    assert!(!rig.control.rate_changed);

    // Refused sets leave everything as it was.
    let generation = rig.shared().params_generation;
    assert!(rig.set("eps", RosValue::Double(-1.0)).is_err());
    assert!(rig
        .set("controller", RosValue::String("pid".into()))
        .is_err());
    assert!(rig
        .set("mode", RosValue::String("external".into()))
        .is_err());
    assert_eq!(rig.shared().params_generation, generation);
    assert!(rig.shared().pending.is_none());
    // Setting a value to what it is changes nothing either.
    rig.set("eps", RosValue::Double(rig.control.settings.pipeline.eps))
        .unwrap();
    assert_eq!(rig.shared().params_generation, generation);
}

#[test]
fn a_controller_switch_continues_from_the_current_pose() {
    let mut rig = Rig::new(params(&[]));
    let q0 = rig.control.q.clone();
    rig.ticks(50);
    let dt = 1.0 / rig.control.settings.node.rate_hz;
    let vmax = rig.arm.velocity_limits().fold(0.0, f64::max);
    for controller in ["qp", "apf", "tprr_sr", "tprr"] {
        let before = rig.control.q.clone();
        rig.set("controller", RosValue::String(controller.into()))
            .unwrap();
        rig.tick();
        assert_eq!(rig.control.controller_name(), controller);
        for (a, b) in before.iter().zip(&rig.control.q) {
            assert!(
                (b - a).abs() <= vmax * dt + 1e-12,
                "{controller}: joint jumped from {a} to {b}"
            );
        }
        rig.ticks(10);
    }
    assert_ne!(rig.control.q, q0, "the arm moved");
}

#[test]
fn commands_keep_the_acceleration_limit_across_parameter_changes() {
    // The node's default limits acceleration; a controller switch or a retune rebuilds
    // the pipeline, which continues from the last command instead of from rest.
    let mut rig = Rig::new(params(&[]));
    let a = rig
        .control
        .settings
        .pipeline
        .acceleration_limits
        .resolve(&rig.arm)
        .unwrap()
        .expect("the node's default limits acceleration");
    let dt = 1.0 / rig.control.settings.node.rate_hz;
    let mut prev = vec![0.0; rig.arm.dof()];
    let mut check = |rig: &Rig, what: &str| {
        for ((v, p), a) in rig.control.qdot.iter().zip(&prev).zip(&a) {
            assert!((v - p).abs() <= a * dt + 1e-9, "{what}: {p} → {v}");
        }
        prev.copy_from_slice(&rig.control.qdot);
    };
    for _ in 0..100 {
        rig.tick();
        check(&rig, "start");
    }
    for controller in ["qp", "apf", "tprr_sr", "tprr"] {
        rig.set("controller", RosValue::String(controller.into()))
            .unwrap();
        for _ in 0..30 {
            rig.tick();
            check(&rig, controller);
        }
    }
    rig.set("max_link_speed", RosValue::Double(0.2)).unwrap();
    for _ in 0..30 {
        rig.tick();
        check(&rig, "retuned");
    }
    assert!(prev.iter().any(|v| *v != 0.0), "the arm moves");
}

#[test]
fn external_mode_commands_zero_on_a_missing_or_stale_state() {
    let mut rig = Rig::new(params(&[
        ("mode", ParamValue::String("external".into())),
        ("state_timeout", ParamValue::Double(0.3)),
    ]));
    rig.tick();
    assert_eq!(rig.control.report.status, StatusCode::StaleState);
    assert!(rig.control.qdot.iter().all(|v| *v == 0.0));

    let q: Vec<f64> = rig.control.q.iter().map(|v| v + 0.1).collect();
    rig.shared().joint_state = Some((q.clone(), rig.now));
    rig.tick();
    assert_ne!(rig.control.report.status, StatusCode::StaleState);
    assert_eq!(
        rig.control.q, q,
        "external mode runs from the state it is given"
    );
    assert!(rig.control.qdot.iter().any(|v| *v != 0.0));
    // Not integrated: the robot moves, the loop only reads.
    rig.tick();
    assert_eq!(rig.control.q, q);

    rig.now += Duration::from_millis(400);
    rig.tick();
    assert_eq!(rig.control.report.status, StatusCode::StaleState);
    assert!(rig.control.qdot.iter().all(|v| *v == 0.0));
    assert_eq!(rig.control.report.velocity_scale, 0.0);
}

#[test]
fn commands_stay_finite_on_awkward_inputs() {
    let mut rig = Rig::new(params(&[("mode", ParamValue::String("external".into()))]));
    let n = rig.arm.dof();
    let awkward_states = [
        vec![0.0; n],                  // stretched out: singular
        vec![1e12; n],                 // huge angles
        vec![std::f64::consts::PI; n], // folded onto itself
        vec![-3.0, 3.0, -3.0, 3.0, -3.0, 3.0, -3.0, 3.0],
    ];
    let goals = [
        Vector2::zeros(),
        Vector2::new(1e9, -1e9),
        Vector2::new(8.0, 0.0),
    ];
    for q in &awkward_states {
        for goal in goals {
            {
                let mut s = rig.shared();
                s.joint_state = Some((q.clone(), rig.now + rig.control.period()));
                s.goal = goal;
                s.goal_generation += 1;
                // An obstacle right on the base joint and one on the tool.
                s.obstacles
                    .upsert("x", 0, Vector2::zeros(), 0.0, None)
                    .unwrap();
                s.obstacles
                    .upsert("x", 1, Vector2::new(8.0, 0.0), 0.5, None)
                    .unwrap();
            }
            rig.tick(); // asserts a finite command
            assert_ne!(rig.control.report.status, StatusCode::StaleState);
        }
    }
}

#[test]
fn sim_mode_integrates_exactly_as_the_simulator() {
    // A start with joint 1 at its +π limit, the position-limit stage on (the node refuses
    // to start beyond a limit or to switch the stage off: node/limits.rs).
    let mut q0 = crate::study_start_pose();
    q0[0] = std::f64::consts::PI;
    let p = params(&[
        ("initial_positions", ParamValue::DoubleArray(q0.clone())),
        ("dt", ParamValue::Double(0.01)),
        ("rate_hz", ParamValue::Double(100.0)),
        ("eps", ParamValue::Double(1e-9)),
    ]);
    let arm = ArmModel::default_arm();
    let s = p.settings();
    let mut pipeline = Pipeline::new(&arm, &s.pipeline).unwrap();
    let scenario = Scenario::from_settings(&arm, s).unwrap();
    let mut opts = SimOptions::from_settings(s, true);
    opts.max_steps = 40;
    let run = simulate(&arm, &mut pipeline, &scenario, opts);
    let mut rig = Rig::new(p.clone());
    for expected in &run.trajectory[1..] {
        rig.tick();
        assert_eq!(&rig.control.q, expected);
    }
    assert!(run.trajectory.iter().all(|q| q[0] <= std::f64::consts::PI));
}

#[test]
fn config_obstacles_reach_the_loop() {
    let mut rig = Rig::new(params(&[(
        "obstacles",
        ParamValue::DoubleArray(vec![0.9, 1.8, 0.0]),
    )]));
    rig.tick();
    assert_eq!(rig.control.obstacles.len(), 1);
    let expected = Obstacle::point(0.9, 1.8, rig.control.settings.influence_radius);
    assert_eq!(rig.control.obstacles[0].1, expected);
}

#[test]
fn a_moving_obstacle_is_carried_forward_for_the_age_of_its_estimate() {
    let t0 = Instant::now();
    let mut moving = Obstacle::disc(1.0, 2.0, 0.1, 0.3);
    moving.velocity = Vector2::new(0.2, -0.4);
    let still = Obstacle::disc(-1.0, 0.5, 0.2, 0.3);
    let configured = {
        let mut o = Obstacle::point(0.0, 3.0, 0.3);
        o.velocity = Vector2::new(1.0, 0.0);
        o
    };
    let with_slots = [(0, moving), (1, still), (2, configured)];
    let updates = [Some(t0), Some(t0), None];
    let mut list = Vec::new();
    let now = t0 + Duration::from_millis(500);
    super::age_obstacles(&with_slots, &updates, now, 0.02, &mut list);
    assert!((list[0].center - Vector2::new(1.1, 1.8)).norm() < 1e-12);
    assert!((list[0].radius - 0.11).abs() < 1e-12);
    // A static estimate stays where it was seen; one without a time is not aged.
    assert_eq!((list[1], list[2]), (still, configured));
    // A fresh estimate is used as it is.
    super::age_obstacles(&with_slots, &updates, t0, 0.02, &mut list);
    assert_eq!(list[0], moving);
}
