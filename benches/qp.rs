//! Control-step cost of the `qp` controller through the pipeline: far from everything (the
//! unconstrained optimum is feasible, no solver call), near an obstacle (dampers in range,
//! the unconstrained optimum feasible, the pipeline's swept check) and against saturated
//! velocity limits (the structured active-set solver with all 8 bounds active); then the
//! controller alone with a solver forced, two dampers active: the structured solver, the dense one (the fallback).
//!
//! Figures: docs/qp.md.

use std::hint::black_box;

use arm8r::{
    closest_point, forward_kinematics, study_start_pose, tool_jacobian, ArmModel,
    ClosestPointMethod, ControlInput, Controller, Obstacle, ParamValue, Params, Pipeline, Qp,
    QpConfig, Sensed,
};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector2;

fn pipeline(arm: &ArmModel, velocity_limit: f64) -> Pipeline {
    let mut p = Params::new();
    p.set_many([
        ("controller".to_string(), ParamValue::String("qp".into())),
        (
            "velocity_limit".to_string(),
            ParamValue::Double(velocity_limit),
        ),
    ])
    .unwrap();
    Pipeline::new(arm, &p.settings().pipeline).unwrap()
}

fn bench(c: &mut Criterion) {
    let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    let q = study_start_pose();
    let mut qdot = vec![0.0; 8];
    let cases: [(&str, Vec<Obstacle>, f64); 3] = [
        ("qp_step_free", vec![Obstacle::point(5.0, -3.0, 0.3)], 0.0),
        // Link 2 runs from (0, 1) to (−1, 1): 0.2 m below it is inside the influence.
        (
            "qp_step_near_obstacles_unconstrained_optimum",
            vec![
                Obstacle::point(-0.5, 1.2, 0.3),
                Obstacle::disc(-1.3, 2.5, 0.1, 0.3),
            ],
            0.0,
        ),
        (
            "qp_step_velocity_bound",
            vec![Obstacle::point(5.0, -3.0, 0.3)],
            0.001,
        ),
    ];
    for (name, obstacles, vlim) in cases {
        let mut p = pipeline(&arm, vlim);
        let input = ControlInput {
            q: &q,
            goal: Vector2::new(3.0, 1.0),
            obstacles: &obstacles,
            dt: 0.05,
        };
        c.bench_function(name, |b| {
            b.iter(|| black_box(p.step(black_box(&input), &mut qdot)))
        });
    }
    // The controller alone with a solver forced on every step, two dampers active: the
    // structured active-set solver, then the dense Goldfarb–Idnani solver (the fallback).
    let obstacles = [
        Obstacle::point(-0.5, 1.2, 0.3),
        Obstacle::disc(-1.3, 2.5, 0.1, 0.3),
    ];
    let goal = Vector2::new(3.0, 1.0);
    let mut sensed = Sensed::new(8);
    forward_kinematics(&arm, &q, &mut sensed.pose);
    tool_jacobian(&sensed.pose, &mut sensed.j1);
    sensed.j1_svd.factor(&sensed.j1);
    sensed.goal_offset = goal - sensed.pose.tool();
    for o in &obstacles {
        sensed
            .closest
            .push(closest_point(&sensed.pose, o, ClosestPointMethod::Exact));
    }
    let vel: Vec<f64> = arm.velocity_limits().collect();
    let pos: Vec<(f64, f64)> = arm
        .limits
        .iter()
        .map(|l| (l.lower + 0.05, l.upper - 0.05))
        .collect();
    let input = ControlInput {
        q: &q,
        goal,
        obstacles: &obstacles,
        dt: 0.05,
    };
    for (name, dense) in [
        ("qp_structured_solve_2_obstacles", false),
        ("qp_dense_solve_2_obstacles", true),
    ] {
        let mut qp = Qp::new(8, QpConfig::default(), Some(vel.clone()), Some(pos.clone()));
        qp.set_always_solve(true);
        qp.set_dense_only(dense);
        assert!(qp.compute(&input, &sensed, &mut qdot).avoidance_active);
        assert_eq!(qp.dense_calls(), u64::from(dense));
        c.bench_function(name, |b| {
            b.iter(|| black_box(qp.compute(black_box(&input), &sensed, &mut qdot)))
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
