use nalgebra::Vector2;
use proptest::prelude::*;

use super::*;
use crate::geometry::segment_closest_point;
use crate::kinematics::{forward_kinematics, ArmPose};

fn limits(steps: usize) -> PlanLimits {
    PlanLimits {
        velocity: vec![1.5; 3],
        acceleration: vec![2.0; 3],
        position: vec![(-3.0, 3.0); 3],
        link_speed: Some(1.0),
        link_radius: 0.025,
        dt: 0.05,
        steps,
    }
}

fn disc(x: f64, y: f64, r: f64, vx: f64, vy: f64) -> Obstacle {
    let mut o = Obstacle::disc(x, y, r, 0.3);
    o.velocity = Vector2::new(vx, vy);
    o
}

/// The smallest clearance of pose `q` (links with `link_radius`) to obstacle `o` at 400
/// instants of its path from `t0` to where it is `far` m from the base.
fn clearance_along_path(arm: &ArmModel, q: &[f64], o: &Obstacle, t0: f64, far: f64) -> f64 {
    let mut pose = ArmPose::new(arm.dof());
    forward_kinematics(arm, q, &mut pose);
    let speed = o.velocity.norm().max(1e-12);
    let start = o.center + o.velocity * t0;
    let length = start.norm() + far;
    (0..=400)
        .map(|k| {
            let c = start + o.velocity / speed * (length * k as f64 / 400.0);
            (0..arm.dof())
                .map(|i| {
                    let (a, b) = pose.link(i);
                    segment_closest_point(a, b, c).distance() - o.radius - 0.025
                })
                .fold(f64::INFINITY, f64::min)
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_plan_that_rests_forever_moves_out_of_a_path_the_run_would_not_reach() {
    let arm = ArmModel::uniform(3, 1.0, 1.5).unwrap();
    let q0 = [0.0; 3];
    // Coming down at x = 2.5 onto the stretched arm, 2.6 m above it: in a 2 s run it stays
    // far above, so holding still is clear to the end; forever, the path crosses link 3.
    let obstacles = [disc(2.5, 3.0, 0.2, 0.0, -0.2)];
    let forecast = Forecast {
        obstacles: &obstacles,
        growth: 0.0,
    };
    let short = limits(40);
    let held = plan_motion(&arm, &q0, forecast, &short, Rest::UntilEnd, 0).unwrap();
    assert!(
        held.moves.is_empty(),
        "holding still is the first plan tried"
    );
    let long = limits(200);
    let forever = Rest::Forever {
        reach: arm.reach(),
        margin: 0.0,
    };
    let moved = plan_motion(&arm, &q0, forecast, &long, forever, 0).unwrap();
    assert!(!moved.moves.is_empty());
    let end = moved.q.last().unwrap();
    let d = clearance_along_path(&arm, end, &obstacles[0], 200.0 * 0.05, arm.reach() + 1.0);
    assert!(
        d > 0.0,
        "the resting pose is {d} m from the path after the plan"
    );
}

#[test]
fn the_rows_grow_the_radius_and_end_beyond_the_reach() {
    let obstacles = [disc(1.0, 0.5, 0.1, 0.2, 0.0)];
    let forecast = Forecast {
        obstacles: &obstacles,
        growth: 0.02,
    };
    let rows = predicted_rows(
        forecast,
        0.05,
        10,
        Rest::Forever {
            reach: 3.0,
            margin: 0.0,
        },
    );
    assert_eq!(rows.len(), 12);
    assert!((rows[10][0].radius - (0.1 + 0.02 * 0.5)).abs() < 1e-15);
    assert!((rows[10][0].center.x - 1.1).abs() < 1e-12);
    assert_eq!(rows[11][0].radius, rows[10][0].radius);
    assert!(rows[11][0].center.norm() > 3.0 + rows[11][0].radius);
    let until = predicted_rows(forecast, 0.05, 10, Rest::UntilEnd);
    assert_eq!(until.len(), 11);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// Whatever it plans keeps the limits, and every step is clear of the grown discs by
    /// sampling (which needs nothing of the swept check); a plan that rests forever rests
    /// clear of every remaining path.
    #[test]
    fn every_plan_keeps_the_limits_and_the_grown_discs_clear(
        angle in -3.0f64..3.0, side in 0.3f64..2.0, speed in 0.05f64..0.3,
        growth in 0.0f64..0.02, stream in 0u64..1000,
    ) {
        let arm = ArmModel::uniform(3, 1.0, 1.5).unwrap();
        let q0 = [0.3, -0.4, 0.5];
        let (s, c) = angle.sin_cos();
        // Coming from 3.5 m out, aimed to pass `side` m from the base.
        let start = Vector2::new(c, s) * 3.5;
        let normal = Vector2::new(-s, c) * side;
        let v = (normal - start).normalize() * speed;
        let obstacles = [disc(start.x, start.y, 0.15, v.x, v.y)];
        let forecast = Forecast { obstacles: &obstacles, growth };
        let l = limits(300);
        let rest = Rest::Forever { reach: arm.reach(), margin: 0.0 };
        if let Some(p) = plan_motion(&arm, &q0, forecast, &l, rest, stream) {
            let mut pose = ArmPose::new(3);
            let mut before = [0.0; 3];
            for k in 0..l.steps {
                for (i, (v, w)) in p.qdot[k].iter().zip(&before).enumerate() {
                    prop_assert!(v.abs() <= l.velocity[i] + 1e-12);
                    prop_assert!((v - w).abs() <= l.acceleration[i] * l.dt * (1.0 + 1e-9));
                }
                before.copy_from_slice(&p.qdot[k]);
                for j in 0..8 {
                    let t = j as f64 / 8.0 * l.dt;
                    let q: Vec<f64> = p.q[k].iter().zip(&p.qdot[k]).map(|(a, w)| a + w * t).collect();
                    forward_kinematics(&arm, &q, &mut pose);
                    let time = k as f64 * l.dt + t;
                    let o = &obstacles[0];
                    let centre = o.center + o.velocity * time;
                    let radius = o.radius + growth * k as f64 * l.dt;
                    for i in 0..3 {
                        let (a, b) = pose.link(i);
                        let d = segment_closest_point(a, b, centre).distance() - radius - 0.025;
                        prop_assert!(d > 0.0, "step {k}+{t}: link {i} at {d} m");
                    }
                }
            }
            let mut grown = obstacles[0];
            grown.radius += growth * l.steps as f64 * l.dt;
            let d = clearance_along_path(&arm, p.q.last().unwrap(), &grown, l.steps as f64 * l.dt, arm.reach() + 1.0);
            prop_assert!(d > 0.0, "rests {d} m from the path after the plan");
        }
    }
}
