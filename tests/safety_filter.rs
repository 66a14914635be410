//! The safety filter's promises, checked from outside: on random single steps every link
//! keeps the safety distance over the whole step (dense sub-sampling, not the filter's own
//! swept bound, is the judge); it moves a resting arm out of an approaching obstacle's way;
//! with the filter off a step that sweeps through an obstacle is reported "in collision".

mod common;

use arm8r::{
    forward_kinematics, min_clearance, ArmModel, ArmPose, ControlInput, Obstacle, ParamValue,
    Params, Pipeline, StatusCode,
};
use common::with;
use nalgebra::Vector2;
use proptest::prelude::*;

const N: usize = 8;
/// How far below its floor the filter lets a certified pair come [m] (its swept check's
/// tolerance), and the reference's own sampling slack.
const SLACK: f64 = 1e-4 + 1e-6;

fn arm() -> ArmModel {
    ArmModel::default_arm()
}

fn params(controller: &str, dt: f64) -> Params {
    with(
        Params::new(),
        &[
            ("controller", ParamValue::String(controller.into())),
            ("safety_filter", ParamValue::Bool(true)),
            ("link_radius", ParamValue::Double(-1.0)),
            ("dt", ParamValue::Double(dt)),
            ("tprr.vmax", ParamValue::Double(0.5)),
            ("tprr.eps_p", ParamValue::Double(0.01)),
            ("tprr.vmin", ParamValue::Double(0.01)),
            ("apf.alpha", ParamValue::Double(1.0)),
        ],
    )
}

/// The smallest clearance of the link capsules over the step q + q̇·t, obstacles moving,
/// by 400 sub-steps (an upper estimate of the true minimum, independent of the filter).
fn sampled_min_clearance(
    arm: &ArmModel,
    q: &[f64],
    qdot: &[f64],
    dt: f64,
    obstacles: &[Obstacle],
) -> f64 {
    let mut pose = ArmPose::new(N);
    let mut worst = f64::INFINITY;
    for k in 0..=400 {
        let t = dt * k as f64 / 400.0;
        let qt: Vec<f64> = q.iter().zip(qdot).map(|(a, v)| a + v * t).collect();
        forward_kinematics(arm, &qt, &mut pose);
        let moved: Vec<Obstacle> = obstacles
            .iter()
            .map(|o| Obstacle {
                center: o.center + o.velocity * t,
                ..*o
            })
            .collect();
        worst = worst.min(min_clearance(&pose, &moved) - arm.link_radius);
    }
    worst
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    /// Discs placed at 0–0.4 m of random links' surfaces (some inside the safety
    /// distance already), static or moving at up to 1 m/s, any controller and goal, with
    /// the nominal pushed hard by a far goal. A step the filter certifies keeps every link
    /// at least min(safety distance, its clearance now) from every obstacle over the whole
    /// step; with static obstacles it always certifies one (standing still at worst).
    #[test]
    fn a_filtered_step_keeps_the_safety_distance(
        q in prop::collection::vec(-2.5f64..2.5, N),
        picks in prop::collection::vec((0usize..N, 0.0f64..1.0, -3.2f64..3.2, 0.0f64..0.4, 0.0f64..0.3), 1..4),
        goal in (-8.0f64..8.0, -8.0f64..8.0),
        which in 0usize..4,
        moving in any::<bool>(),
        speed in 0.0f64..1.0,
        dt in prop::sample::select(vec![0.01, 0.05, 0.2]),
    ) {
        let arm = arm();
        let p = params(["tprr", "tprr_sr", "apf", "qp"][which], dt);
        let ds = p.settings().pipeline.safety_filter.unwrap().safety_distance;
        let mut pose = ArmPose::new(N);
        forward_kinematics(&arm, &q, &mut pose);
        let obstacles: Vec<Obstacle> = picks
            .iter()
            .map(|&(link, s, angle, gap, radius)| {
                let d = Vector2::new(angle.cos(), angle.sin());
                let c = pose.point_on_link(link, s) + d * (arm.link_radius + radius + gap);
                let mut o = Obstacle::disc(c.x, c.y, radius, 0.3);
                if moving {
                    o.velocity = -d * speed; // toward the arm
                }
                o
            })
            // A disc placed by one link may overlap another: not a start the filter is for.
            .filter(|o| min_clearance(&pose, std::slice::from_ref(o)) > arm.link_radius)
            .collect();
        prop_assume!(!obstacles.is_empty());
        let now = min_clearance(&pose, &obstacles) - arm.link_radius;
        let mut pipeline = Pipeline::new(&arm, &p.settings().pipeline).unwrap();
        let input = ControlInput { q: &q, goal: Vector2::new(goal.0, goal.1), obstacles: &obstacles, dt };
        let mut qdot = vec![0.0; N];
        let report = pipeline.step(&input, &mut qdot);
        prop_assert!(qdot.iter().all(|v| v.is_finite()));
        let uncertified = matches!(report.status, StatusCode::ClearanceAtRisk | StatusCode::InCollision);
        if !moving {
            prop_assert!(!uncertified, "{report:?}");
        }
        if !uncertified {
            let min = sampled_min_clearance(&arm, &q, &qdot, dt, &obstacles);
            prop_assert!(min >= ds.min(now) - SLACK, "{min} < min({ds}, {now}): {report:?}");
            prop_assert!(report.min_swept_clearance <= min + 1e-9, "the bound is above the samples");
        }
    }
}

#[test]
fn a_resting_arm_steps_out_of_the_way_of_an_approaching_disc() {
    // The arm holds at its goal (the controller commands zero) while a disc comes down on
    // link 5 at 0.3 m/s: the filter moves the arm away and keeps the safety distance.
    let arm = arm();
    let dt = 0.05;
    let p = params("tprr_sr", dt);
    let ds = p.settings().pipeline.safety_filter.unwrap().safety_distance;
    let mut pipeline = Pipeline::new(&arm, &p.settings().pipeline).unwrap();
    pipeline.set_hold_at_goal(true);
    let mut q = vec![0.0; N];
    let goal = Vector2::new(8.0, 0.0); // the tool of the stretched arm
    let mut o = Obstacle::disc(4.5, 0.6, 0.1, 0.3);
    o.velocity = Vector2::new(0.0, -0.3);
    let mut qdot = vec![0.0; N];
    let mut moved = false;
    for _ in 0..40 {
        let obstacles = [o];
        let input = ControlInput {
            q: &q,
            goal,
            obstacles: &obstacles,
            dt,
        };
        let report = pipeline.step(&input, &mut qdot);
        moved |= qdot.iter().any(|v| *v != 0.0);
        assert!(
            !matches!(
                report.status,
                StatusCode::InCollision | StatusCode::ClearanceAtRisk
            ),
            "{report:?}"
        );
        let min = sampled_min_clearance(&arm, &q, &qdot, dt, &obstacles);
        assert!(min >= ds - SLACK, "{min}: {report:?}");
        for (qi, v) in q.iter_mut().zip(&qdot) {
            *qi += v * dt;
        }
        o.center += o.velocity * dt;
    }
    assert!(moved, "the arm moved out of the way");
    // The disc has come down 0.6 m, through where link 5 was.
    assert!(o.center.y < 0.0);
}

#[test]
fn a_step_through_a_point_is_in_collision_with_the_filter_off() {
    // Link 2 sweeps across a point obstacle between the two ends of the step: both ends
    // are clear, the swept check is not.
    let arm = ArmModel::uniform(2, 1.0, 10.0)
        .unwrap()
        .with_link_radius(0.0);
    let p = with(
        Params::new(),
        &[
            ("controller", ParamValue::String("apf".into())),
            ("apf.alpha", ParamValue::Double(8.0)),
            ("apf.settle_distance", ParamValue::Double(0.0)),
            ("influence_radius", ParamValue::Double(0.0)),
        ],
    );
    let mut pipeline = Pipeline::new(&arm, &p.settings().pipeline).unwrap();
    // The arm points along +x, the goal is straight up from joint 2: APF turns joint 2
    // counter-clockwise through the point at (1.5, 0.1).
    let obstacles = [Obstacle::point(1.5, 0.1, 0.0)];
    let input = ControlInput {
        q: &[0.0, 0.0],
        goal: Vector2::new(1.0, 1.0),
        obstacles: &obstacles,
        dt: 0.1,
    };
    let mut qdot = [0.0; 2];
    let report = pipeline.step(&input, &mut qdot);
    assert!(qdot[1] > 0.0, "{qdot:?}");
    assert!(report.min_clearance > 0.0);
    assert!(report.min_swept_clearance <= 0.0, "{report:?}");
    assert_eq!(report.status, StatusCode::InCollision);
    assert_eq!(report.status.level(), 2);
}
