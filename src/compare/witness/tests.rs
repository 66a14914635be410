use nalgebra::Vector2;
use proptest::prelude::*;

use super::*;
use crate::compare::{compare_arm, compare_params, generate_scene, SceneOptions};
use crate::controller::{max_point_speed, ControllerKind};
use crate::geometry::Obstacle;
use crate::kinematics::{forward_kinematics, ArmPose};

fn limits() -> WitnessLimits {
    let p = compare_params(ControllerKind::Tprr).unwrap();
    witness_limits(&compare_arm(), p.settings()).unwrap()
}

/// An independent check of a witness: the limits on every step, and the clearance of
/// every link to every obstacle at 32 instants of every step above 0 (sampling, which
/// needs nothing of the swept check: it can miss a touch between samples, never invent
/// one).
fn check_independently(scene: &Scenario, l: &WitnessLimits, w: &Witness) -> Result<(), String> {
    let arm = compare_arm();
    let n = arm.dof();
    assert_eq!((w.qdot.len(), w.q.len()), (l.steps, l.steps + 1));
    assert_eq!(w.q[0], scene.q0);
    let mut pose = ArmPose::new(n);
    let mut before = vec![0.0; n];
    let sub = 32;
    let h = l.dt / sub as f64;
    for k in 0..l.steps {
        let (q, rate) = (&w.q[k], &w.qdot[k]);
        for i in 0..n {
            if rate[i].abs() > l.velocity[i] + 1e-12 {
                return Err(format!("step {k}: joint {i} at {} rad/s", rate[i]));
            }
            let a = (rate[i] - before[i]).abs() / l.dt;
            if a > l.acceleration[i] * (1.0 + 1e-9) {
                return Err(format!("step {k}: joint {i} accelerates at {a}"));
            }
            let (lo, hi) = l.position[i];
            if q[i] < lo || q[i] > hi {
                return Err(format!("step {k}: joint {i} at {}", q[i]));
            }
            let next = q[i] + rate[i] * l.dt;
            if (next - w.q[k + 1][i]).abs() > 1e-12 {
                return Err(format!("step {k}: q does not follow q̇"));
            }
        }
        before.clone_from(rate);
        forward_kinematics(&arm, q, &mut pose);
        if let Some(limit) = l.link_speed {
            let v = max_point_speed(&pose, rate);
            if v > limit + 1e-12 {
                return Err(format!("step {k}: a point moves at {v} m/s"));
            }
        }
        for j in 0..sub {
            let t = j as f64 * h;
            let qt: Vec<f64> = q.iter().zip(rate).map(|(a, v)| a + v * t).collect();
            forward_kinematics(&arm, &qt, &mut pose);
            for o in &scene.obstacles {
                let c = o.center + o.velocity * (k as f64 * l.dt + t);
                for link in 0..n {
                    let (a, b) = pose.link(link);
                    let d = crate::geometry::segment_closest_point(a, b, c).distance()
                        - o.radius
                        - l.link_radius;
                    if d <= 0.0 {
                        return Err(format!("step {k}+{t}: link {link} at {d} m"));
                    }
                }
            }
        }
    }
    Ok(())
}

#[test]
fn a_static_scene_is_witnessed_by_holding_still() {
    let arm = compare_arm();
    let l = limits();
    let opts = SceneOptions {
        obstacles: 3,
        moving: false,
        influence: 0.3,
        link_radius: l.link_radius,
    };
    let scene = generate_scene(&arm, 1, 4, &opts);
    let (a, w) = avoidability(&arm, &scene, &l);
    assert_eq!(a, Avoidability::Witnessed);
    let w = w.unwrap();
    assert!(w.moves.is_empty());
    check_independently(&scene, &l, &w).unwrap();
}

#[test]
fn a_disc_crossing_the_base_is_unavoidable_and_one_coming_at_the_arm_is_evaded() {
    let arm = compare_arm();
    let l = limits();
    let stretched = vec![0.0; 8];
    // Over the base: proven unavoidable.
    let mut over = Obstacle::disc(0.0, 3.0, 0.3, 0.3);
    over.velocity = Vector2::new(0.0, -0.2);
    let scene = Scenario {
        q0: stretched.clone(),
        goal: Vector2::new(3.0, 3.0),
        obstacles: vec![over],
    };
    assert_eq!(avoidability(&arm, &scene, &l).0, Avoidability::Unavoidable);
    // Down onto the stretched arm's outer half, stopping nowhere: the arm must get out of
    // the way, and the witness does.
    let mut down = Obstacle::disc(5.0, 4.0, 0.3, 0.3);
    down.velocity = Vector2::new(0.0, -0.2);
    let scene = Scenario {
        obstacles: vec![down],
        ..scene
    };
    let (a, w) = avoidability(&arm, &scene, &l);
    assert_eq!(a, Avoidability::Witnessed);
    let w = w.unwrap();
    assert!(!w.moves.is_empty());
    check_independently(&scene, &l, &w).unwrap();
}

proptest! {
    // The search is slow unoptimised: a debug build runs a few cases.
    #![proptest_config(ProptestConfig::with_cases(if cfg!(debug_assertions) { 4 } else { 24 }))]
    #[test]
    fn every_witness_passes_an_independent_check(index in 0u64..100_000, k in 1usize..4) {
        let arm = compare_arm();
        let l = limits();
        let opts = SceneOptions { obstacles: k, moving: true, influence: 0.3,
                                  link_radius: l.link_radius };
        let scene = generate_scene(&arm, 11, index, &opts);
        let (a, w) = avoidability(&arm, &scene, &l);
        prop_assert_eq!(a == Avoidability::Witnessed, w.is_some());
        if let Some(w) = w {
            if let Err(e) = check_independently(&scene, &l, &w) {
                return Err(TestCaseError::fail(e));
            }
        }
    }
}
