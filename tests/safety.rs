//! The pipeline's guarantees on any input: finite output, velocity and position limits
//! kept (the safety filter on or off: it never takes a joint past its limits either), bad
//! input refused with the field named. The filter's own guarantees: tests/safety_filter.rs.

mod common;

use arm8r::{
    forward_kinematics, ArmPose, ControlInput, Obstacle, ParamValue, Params, Pipeline, Scenario,
    StatusCode,
};
use common::{default_arm, run, with};
use nalgebra::Vector2;
use proptest::prelude::*;

fn params_for(controller: &str) -> Params {
    with(
        Params::new(),
        &[
            ("controller", ParamValue::String(controller.into())),
            ("dt", ParamValue::Double(0.05)),
            ("tprr.vmax", ParamValue::Double(0.5)),
            ("tprr.eps_p", ParamValue::Double(0.01)),
            ("tprr.vmin", ParamValue::Double(0.01)),
            ("apf.alpha", ParamValue::Double(1.0)),
            ("apf.settle_distance", ParamValue::Double(0.2)),
        ],
    )
}

const CONTROLLERS: &[&str] = &["tprr", "tprr_sr", "apf"];

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn output_is_finite_and_inside_velocity_and_position_limits(
        q in prop::collection::vec(-3.0f64..3.0, 8),
        gx in -10.0f64..10.0, gy in -10.0f64..10.0,
        obstacles in prop::collection::vec((-6.0f64..6.0, -6.0f64..6.0, 0.0f64..0.5, -2.0f64..2.0, -2.0f64..2.0), 0..4),
        which in 0usize..4,
        filter in any::<bool>(),
    ) {
        let arm = default_arm();
        let p = with(
            params_for(["tprr", "tprr_sr", "apf", "qp"][which]),
            &[("safety_filter", ParamValue::Bool(filter)), ("link_radius", ParamValue::Double(-1.0))],
        );
        let mut pipeline = Pipeline::new(&arm, &p.settings().pipeline).unwrap();
        let obstacles: Vec<Obstacle> = obstacles
            .iter()
            .map(|&(x, y, r, vx, vy)| {
                let mut o = Obstacle::disc(x, y, r, 0.3);
                o.velocity = Vector2::new(vx, vy);
                o
            })
            .collect();
        let mut qdot = vec![0.0; 8];
        let dt = 0.05;
        let input = ControlInput { q: &q, goal: Vector2::new(gx, gy), obstacles: &obstacles, dt };
        let report = pipeline.step(&input, &mut qdot);
        prop_assert!(qdot.iter().all(|v| v.is_finite()));
        prop_assert!(report.sigma_min.is_finite());
        prop_assert!(!report.min_swept_clearance.is_nan());
        // OK is never shown for a step that may touch.
        if report.min_swept_clearance <= 0.0 || report.min_clearance <= 0.0 {
            prop_assert_eq!(report.status, StatusCode::InCollision);
        }
        for (i, (v, lim)) in qdot.iter().zip(&arm.limits).enumerate() {
            prop_assert!(v.abs() <= lim.velocity * (1.0 + 1e-12), "joint {i}: {v}");
            let next = q[i] + v * dt;
            // Inside the limits less the margin, or not moving further out.
            prop_assert!(next <= lim.upper - 0.05 + 1e-12 || *v <= 0.0);
            prop_assert!(next >= lim.lower + 0.05 - 1e-12 || *v >= 0.0);
        }
    }
}

#[test]
fn joints_never_pass_their_position_limits_over_whole_runs() {
    // A goal that pulls the arm into a tight curl drives joints into their limits.
    for c in CONTROLLERS {
        let p = with(
            params_for(c),
            &[
                ("goal", ParamValue::DoubleArray(vec![0.3, 0.2])),
                ("obstacles", ParamValue::DoubleArray(vec![])),
                ("max_steps", ParamValue::Integer(800)),
            ],
        );
        let r = run(&p, true);
        let arm = default_arm();
        for q in &r.trajectory {
            for (qi, lim) in q.iter().zip(&arm.limits) {
                assert!(*qi <= lim.upper && *qi >= lim.lower, "{c}: {qi}");
            }
        }
    }
}

#[test]
fn non_finite_input_gives_zero_velocity_and_says_why() {
    let arm = default_arm();
    let p = Params::new();
    let mut pipeline = Pipeline::new(&arm, &p.settings().pipeline).unwrap();
    let q = p.settings().initial_positions.clone();
    let mut bad_q = q.clone();
    bad_q[3] = f64::NAN;
    let bad_obstacle = [Obstacle::point(f64::INFINITY, 1.0, 0.3)];
    let cases: [(&[f64], Vector2<f64>, &[Obstacle]); 3] = [
        (&bad_q, Vector2::new(3.0, 1.0), &[]),
        (&q, Vector2::new(f64::NAN, 1.0), &[]),
        (&q, Vector2::new(3.0, 1.0), &bad_obstacle),
    ];
    for (q, goal, obstacles) in cases {
        let mut qdot = vec![1.0; 8];
        let r = pipeline.step(
            &ControlInput {
                q,
                goal,
                obstacles,
                dt: 0.01,
            },
            &mut qdot,
        );
        assert_eq!(r.status, StatusCode::InvalidInput);
        assert_eq!(qdot, vec![0.0; 8]);
    }
}

#[test]
fn scenario_and_parameters_name_the_bad_field() {
    let arm = default_arm();
    let mut s = Params::new().settings().clone();
    s.initial_positions[2] = f64::NAN;
    let e = Scenario::from_settings(&arm, &s).unwrap_err().to_string();
    assert!(e.contains("initial_positions"), "{e}");
    s.initial_positions.pop();
    let e = Scenario::from_settings(&arm, &s).unwrap_err().to_string();
    assert!(e.contains("initial_positions") && e.contains('8'), "{e}");
    let mut p = Params::new();
    for (key, v) in [
        ("goal", ParamValue::DoubleArray(vec![f64::INFINITY, 0.0])),
        (
            "obstacles",
            ParamValue::DoubleArray(vec![1.0, f64::NAN, 0.0]),
        ),
        ("tprr.alpha2", ParamValue::Double(f64::NAN)),
        ("influence_radius", ParamValue::Double(-1.0)),
    ] {
        let e = p.set(key, v).unwrap_err().to_string();
        assert!(e.contains(key), "{e}");
    }
}

#[test]
fn unreachable_goal_runs_stably_toward_it() {
    for c in CONTROLLERS {
        let p = with(
            params_for(c),
            &[
                ("goal", ParamValue::DoubleArray(vec![20.0, 5.0])),
                ("max_steps", ParamValue::Integer(1500)),
            ],
        );
        let arm = default_arm();
        let mut pipeline = Pipeline::new(&arm, &p.settings().pipeline).unwrap();
        let s = p.settings();
        let r = run(&p, true);
        assert!(!r.summary.converged);
        assert!(r.trajectory.iter().flatten().all(|v| v.is_finite()), "{c}");
        // It ends stretched toward the goal: the tool is near full reach, on the goal's side.
        let mut pose = ArmPose::new(8);
        forward_kinematics(&arm, r.trajectory.last().unwrap(), &mut pose);
        let dir = s.goal.normalize();
        assert!(
            pose.tool().dot(&dir) > 0.85 * arm.reach(),
            "{c}: {:?}",
            pose.tool()
        );
        let mut qdot = vec![0.0; 8];
        let input = ControlInput {
            q: r.trajectory.last().unwrap(),
            goal: s.goal,
            obstacles: &s.obstacles,
            dt: s.dt,
        };
        // Said, as the status or among the conditions beside it (plain tprr stretched at
        // its singularity is scaled by the velocity limits, and that ranks higher).
        let report = pipeline.step(&input, &mut qdot);
        assert!(
            [StatusCode::UnreachableGoal, StatusCode::NearSingularity]
                .iter()
                .any(|s| report.conditions.contains(*s)),
            "{c}: {report:?}"
        );
    }
}

#[test]
fn closest_point_on_the_obstacle_and_singular_poses_stay_finite() {
    let arm = default_arm();
    let stretched = vec![0.0; 8]; // a singular configuration: every link along x
                                  // An obstacle exactly on link 3 of the stretched arm.
    let on_arm = [Obstacle::point(2.5, 0.0, 0.3)];
    for c in CONTROLLERS {
        let p = params_for(c);
        let mut pipeline = Pipeline::new(&arm, &p.settings().pipeline).unwrap();
        for goal in [
            Vector2::new(8.0, 0.0),
            Vector2::new(3.0, 1.0),
            Vector2::new(9.0, 0.0),
        ] {
            let mut qdot = vec![0.0; 8];
            let input = ControlInput {
                q: &stretched,
                goal,
                obstacles: &on_arm,
                dt: 0.05,
            };
            let r = pipeline.step(&input, &mut qdot);
            assert!(qdot.iter().all(|v| v.is_finite()), "{c} {goal:?}: {qdot:?}");
            // To the link's surface: the point is inside the link, by its radius.
            assert_eq!(r.min_clearance, -pipeline.link_radius());
            assert_eq!(r.status, StatusCode::InCollision);
        }
    }
}
