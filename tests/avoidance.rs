//! Avoidance beyond the study: many random scenes, several and moving obstacles; the
//! controllers' own avoidance (safety filter off), and the safety filter under each.

use arm8r::compare::{
    compare, compare_arm, compare_params_with, generate_scene, scene_options, CompareOptions,
};
use arm8r::{integrate, ControlInput, ControllerKind, Pipeline, SweptClearance, SweptOptions};
use rayon::prelude::*;

/// The controllers alone: the safety filter and the motion limits (acceleration, link
/// speed, blend, hysteresis, which config/compare.yaml has from the node) off.
fn filter_off() -> String {
    let limits_off = include_str!("../config/motion_limits_off.yaml");
    format!("{limits_off}    safety_filter: false\n")
}

fn rates(controllers: &[&str], scenes: usize, obstacles: usize, moving: bool) -> Vec<(f64, f64)> {
    rates_with(controllers, scenes, obstacles, moving, Some(&filter_off()))
}

fn rates_with(
    controllers: &[&str],
    scenes: usize,
    obstacles: usize,
    moving: bool,
    overrides: Option<&str>,
) -> Vec<(f64, f64)> {
    let opts = CompareOptions {
        scenes,
        seed: 7,
        controllers: controllers.iter().map(|c| c.parse().unwrap()).collect(),
        obstacles,
        moving,
        overrides: overrides.map(|t| ("test overrides".to_string(), t.to_string())),
        ..Default::default()
    };
    let report = compare(&opts, &|| {}).unwrap();
    report
        .controllers
        .iter()
        .map(|c| (c.success_rate, c.collision_rate))
        .collect()
}

#[test]
fn the_robust_tprr_collides_less_than_the_studys_on_random_scenes() {
    // tprr_sr's rising escape speed and its avoidance-first margin against the study's
    // goal-always-first TPRR, on the same 200 seeded scenes.
    let r = rates(&["tprr", "tprr_sr"], 200, 1, false);
    let (tprr, sr) = (r[0], r[1]);
    assert!(tprr.1 > 0.0, "the scenes do challenge TPRR: {tprr:?}");
    assert!(sr.1 < 0.5 * tprr.1, "tprr {tprr:?} vs tprr_sr {sr:?}");
    assert!(
        sr.0 >= tprr.0,
        "and succeeds at least as often: {tprr:?} vs {sr:?}"
    );
}

#[test]
fn several_moving_obstacles_leave_every_output_finite_and_most_runs_successful() {
    let r = rates(&["tprr_sr", "apf", "qp"], 60, 3, true);
    for (name, (success, collision)) in ["tprr_sr", "apf", "qp"].iter().zip(r) {
        assert!(success.is_finite() && collision.is_finite());
        // APF at the comparison's equal task speed is too slow for drifting obstacles
        // (docs/compare.md); the others still succeed in a fair share.
        if *name != "apf" {
            assert!(success > 0.2, "{name}: success {success}");
        }
    }
}

#[test]
fn joints_held_at_their_limits_do_not_cost_the_avoidance() {
    // Limits tightened to ±1.94 rad engage in most runs; the locked joints are taken out
    // of every task and the others keep avoiding, so collisions do not rise.
    let tight = format!("{}    position_limit_margin: 1.2\n", filter_off());
    let free = rates(&["tprr_sr"], 300, 1, false)[0];
    let limited = rates_with(&["tprr_sr"], 300, 1, false, Some(&tight))[0];
    assert!(
        limited.1 <= free.1 + 0.01,
        "collisions {free:?} → {limited:?}"
    );
    assert!(limited.0 >= free.0 - 0.1, "success {free:?} → {limited:?}");
}

/// What the filter-on runs of one controller did: swept collisions (steps whose commanded
/// motion may touch, by an independent swept check), runs that reached the goal, runs.
#[derive(Debug, Default, Clone, Copy)]
struct Tally {
    collisions: usize,
    colliding_runs: usize,
    reached: usize,
    runs: usize,
}

/// Runs `controller` with the safety filter on over static comparison scenes `0..scenes`
/// of seed 1, checking every commanded step with its own swept check (cutoff 0: "does
/// anything touch?", the links' URDF thickness, the obstacles as the scene gives them).
fn filtered_runs(controller: ControllerKind, scenes: usize) -> Tally {
    let on = (
        "test".to_string(),
        "arm8r:\n  ros__parameters:\n    safety_filter: true\n    link_radius: -1.0\n".to_string(),
    );
    let p = compare_params_with(controller, Some(&on), None).unwrap();
    let s = p.settings().clone();
    assert!(s.pipeline.safety_filter.is_some());
    assert_eq!(s.pipeline.link_radius, arm8r::LinkRadius::Arm);
    let arm = compare_arm();
    let opts = SweptOptions {
        link_radius: arm.link_radius,
        cutoff: 0.0,
        ..SweptOptions::default()
    };
    (0..scenes)
        .into_par_iter()
        .map(|i| {
            let scene = generate_scene(&arm, 1, i as u64, &scene_options(&arm, &s, 1, false));
            let mut pipeline = Pipeline::new(&arm, &s.pipeline).unwrap();
            let mut swept = SweptClearance::new(arm.dof());
            let mut q = scene.q0.clone();
            let mut qdot = vec![0.0; arm.dof()];
            let mut t = Tally {
                runs: 1,
                ..Tally::default()
            };
            for _ in 0..s.max_steps {
                let input = ControlInput {
                    q: &q,
                    goal: scene.goal,
                    obstacles: &scene.obstacles,
                    dt: s.dt,
                };
                let report = pipeline.step(&input, &mut qdot);
                let r = swept
                    .check(&arm, &q, &qdot, s.dt, &scene.obstacles, &opts)
                    .unwrap();
                t.collisions += usize::from(r.contact.is_collision());
                integrate(&mut q, &qdot, s.dt, Some(&arm.limits));
                if report.goal_error <= s.pipeline.eps {
                    t.reached = 1;
                    break;
                }
            }
            t.colliding_runs = usize::from(t.collisions > 0);
            t
        })
        .reduce(Tally::default, |a, b| Tally {
            collisions: a.collisions + b.collisions,
            colliding_runs: a.colliding_runs + b.colliding_runs,
            reached: a.reached + b.reached,
            runs: a.runs + b.runs,
        })
}

#[test]
fn with_the_safety_filter_no_controller_touches_an_obstacle_on_static_scenes() {
    // 1000 scenes with `cargo test --release`; a debug build checks the first 40, the
    // same code path at a debug build's pace.
    let scenes = if cfg!(debug_assertions) { 40 } else { 1000 };
    for c in ControllerKind::ALL {
        let t = filtered_runs(c, scenes);
        eprintln!("{c}: {t:?}");
        assert_eq!(t.runs, scenes);
        assert_eq!(t.collisions, 0, "{c}: {t:?}");
    }
}
