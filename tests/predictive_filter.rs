//! The predictive safety filter's promise, checked from outside: with exact predictions
//! (obstacles at constant velocity, no growth, no margin), once it holds a certified
//! backup no later step touches anything — judged by an independent swept check of every
//! step taken — and every step keeps the acceleration limits. On random comparison scenes
//! with moving discs, every controller (a run that never certifies a backup checks only
//! the acceleration limits). And where the comparison's oracle witnesses a collision-free
//! motion, the filter (whose planner runs the same search) certifies a backup at the first
//! step and never touches.

use arm8r::compare::{compare_params_with, generate_scene, SceneOptions};
use arm8r::{
    integrate, ArmModel, ControlInput, ControllerKind, ParamValue, Pipeline, SweptClearance,
    SweptOptions,
};
use proptest::prelude::*;

/// The comparison's tuning (the URDF's acceleration limits, 1 m/s per point) with the
/// filter on and a backup of up to 30 s, the run's length (config/predictive.yaml).
fn params(controller: ControllerKind) -> arm8r::Params {
    let mut p = compare_params_with(controller, None, Some(true)).unwrap();
    p.set("safety_horizon", ParamValue::Double(30.0)).unwrap();
    p
}

/// The independent judge of a step: the swept clearance between its samples, every pair
/// refined, links `link_radius` thick.
fn independent_check(link_radius: f64) -> SweptOptions {
    SweptOptions {
        link_radius,
        cutoff: 0.0,
        ..SweptOptions::default()
    }
}

/// One step of the world, as the simulator takes it: q integrated (clamped to the URDF's
/// limits), every obstacle moved on at its velocity.
fn advance(
    arm: &ArmModel,
    q: &mut [f64],
    qdot: &[f64],
    obstacles: &mut [arm8r::Obstacle],
    dt: f64,
) {
    integrate(q, qdot, dt, Some(&arm.limits));
    for o in obstacles {
        o.center += o.velocity * dt;
    }
}

/// config/predictive.yaml, as `compare --config` applies it.
fn predictive() -> (String, String) {
    (
        "config/predictive.yaml".to_string(),
        include_str!("../config/predictive.yaml").to_string(),
    )
}

/// Runs `steps` steps of scene `index` of `seed`; panics (with the step) where a step
/// after the first certified backup touches, or where a step breaks an acceleration limit.
/// Returns the step of the first certified backup, if any.
fn run(
    controller: ControllerKind,
    seed: u64,
    index: u64,
    obstacles: usize,
    steps: usize,
) -> Option<usize> {
    let arm = ArmModel::default_arm();
    let p = params(controller);
    let s = p.settings();
    let accel = s
        .pipeline
        .acceleration_limits
        .resolve(&arm)
        .unwrap()
        .unwrap();
    let mut pipeline = Pipeline::new(&arm, &s.pipeline).unwrap();
    let lr = pipeline.link_radius();
    let opts = SceneOptions {
        obstacles,
        moving: true,
        influence: s.influence_radius,
        link_radius: lr,
    };
    let scene = generate_scene(&arm, seed, index, &opts);
    let mut q = scene.q0.clone();
    let mut obstacles = scene.obstacles.clone();
    let mut qdot = vec![0.0; arm.dof()];
    let mut prev = vec![0.0; arm.dof()];
    let mut swept = SweptClearance::new(arm.dof());
    let check = independent_check(lr);
    let mut certified_at = None;
    for step in 0..steps {
        let input = ControlInput {
            q: &q,
            goal: scene.goal,
            obstacles: &obstacles,
            dt: s.dt,
        };
        let report = pipeline.step(&input, &mut qdot);
        if pipeline.backup_certified() && certified_at.is_none() {
            certified_at = Some(step);
        }
        for (i, (v, w)) in qdot.iter().zip(&prev).enumerate() {
            let a = (v - w).abs() / s.dt;
            assert!(
                a <= accel[i] * (1.0 + 1e-6),
                "{controller} scene {index} step {step}: joint {i} at {a} rad/s² ({:?})",
                report.status
            );
        }
        let r = swept
            .check(&arm, &q, &qdot, s.dt, &obstacles, &check)
            .unwrap();
        if let Some(at) = certified_at {
            assert!(
                !r.contact.is_collision(),
                "{controller} scene {index} step {step}: touches after the backup certified at step {at} ({:?}, bound {})",
                report.status,
                r.lower
            );
        }
        advance(&arm, &mut q, &qdot, &mut obstacles, s.dt);
        prev.copy_from_slice(&qdot);
    }
    certified_at
}

#[test]
fn a_resting_arm_on_the_paths_of_three_discs_certifies_a_retreat_at_once_and_keeps_clear() {
    // Scene 1:8: three discs heading for the arm, every path across it.
    assert_eq!(run(ControllerKind::Tprr, 1, 8, 3, 200), Some(0));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(if cfg!(debug_assertions) { 4 } else { 48 }))]
    #[test]
    fn once_certified_no_step_touches(index in 0u64..100_000, k in 1usize..5, c in 0usize..4) {
        let steps = if cfg!(debug_assertions) { 150 } else { 600 };
        run(ControllerKind::ALL[c], 5, index, k, steps);
    }
}

#[test]
fn a_resting_arm_on_the_paths_of_moving_discs_commits_a_retreat_at_once() {
    // Comparison scene 1:8: three discs heading for the arm, each path across it, so
    // braking where it stands is no backup; a retreat within the limits is.
    use arm8r::compare::{compare_arm, comparison_scene};
    use arm8r::StatusCode;
    // The comparison's tuning with the prediction on, as `--config config/predictive.yaml`.
    let sc = comparison_scene(
        1,
        8,
        ControllerKind::Tprr,
        Some(&predictive()),
        Some(true),
        3,
        true,
    )
    .unwrap();
    let s = sc.params.settings();
    let arm = compare_arm();
    let mut pipeline = Pipeline::new(&arm, &s.pipeline).unwrap();
    let mut qdot = vec![0.0; 8];
    let input = ControlInput {
        q: &sc.scenario.q0,
        goal: sc.scenario.goal,
        obstacles: &sc.scenario.obstacles,
        dt: s.dt,
    };
    let r = pipeline.step(&input, &mut qdot);
    assert!(pipeline.backup_certified(), "{:?}", r.status);
    assert_ne!(r.status, StatusCode::NoCertifiedBackup);
}

/// Runs comparison scene `index` of `seed` (`k` moving obstacles) as `compare --config
/// config/predictive.yaml --filter on` does, for its whole length; `Err` names the first
/// step that touches by an independent swept check (links with their thickness). Also
/// returns whether the scene was witnessed and whether a backup was certified at step 0.
fn run_compared(
    controller: ControllerKind,
    seed: u64,
    index: u64,
    k: usize,
) -> (bool, bool, Result<(), String>) {
    use arm8r::compare::{compare_arm, comparison_scene, Avoidability};
    let sc = comparison_scene(
        seed,
        index,
        controller,
        Some(&predictive()),
        Some(true),
        k,
        true,
    )
    .unwrap();
    let s = sc.params.settings();
    let arm = compare_arm();
    let mut pipeline = Pipeline::new(&arm, &s.pipeline).unwrap();
    let lr = pipeline.link_radius();
    let check = independent_check(lr);
    let mut swept = SweptClearance::new(arm.dof());
    let mut q = sc.scenario.q0.clone();
    let mut obstacles = sc.scenario.obstacles.clone();
    let mut qdot = vec![0.0; arm.dof()];
    let mut at_once = false;
    for step in 0..s.max_steps {
        let input = ControlInput {
            q: &q,
            goal: sc.scenario.goal,
            obstacles: &obstacles,
            dt: s.dt,
        };
        let report = pipeline.step(&input, &mut qdot);
        at_once |= step == 0 && pipeline.backup_certified();
        let r = swept
            .check(&arm, &q, &qdot, s.dt, &obstacles, &check)
            .unwrap();
        let witnessed = sc.avoidable == Avoidability::Witnessed;
        if r.contact.is_collision() {
            let why = format!(
                "{controller} scene {seed}:{index} step {step}: touches ({:?}, bound {})",
                report.status, r.lower
            );
            return (witnessed, at_once, Err(why));
        }
        if report.status == arm8r::StatusCode::GoalReached {
            break;
        }
        advance(&arm, &mut q, &qdot, &mut obstacles, s.dt);
    }
    (sc.avoidable == Avoidability::Witnessed, at_once, Ok(()))
}

// Whole 30 s runs with the planner: minutes unoptimised. launch_scripts/run_tests.sh runs
// them with `cargo test --release --test predictive_filter`.
#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "whole runs: cargo test --release --test predictive_filter"
)]
fn a_witnessed_scene_the_one_step_filter_lost_is_kept_clear_by_every_controller() {
    // Comparison scene 1:31 (three moving obstacles): witnessed, and tprr, tprr_sr and qp
    // touched with the gatekeeper's short list of retreats alone (a move had to start at
    // once). The planned backup is certified at the first step.
    for c in ControllerKind::ALL {
        let (witnessed, at_once, clear) = run_compared(c, 1, 31, 3);
        assert!(witnessed);
        assert!(at_once, "{c}: no backup certified at the first step");
        clear.unwrap();
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// Where the comparison's oracle finds a collision-free motion, the filter certifies a
    /// backup at the first step and no step touches: the oracle and the filter's planner
    /// are one search with one library, and the planner's backup, once certified, keeps
    /// every later step clear (recursive feasibility, exact predictions).
    #[test]
    #[cfg_attr(debug_assertions, ignore = "whole runs: cargo test --release --test predictive_filter")]
    fn on_a_witnessed_scene_no_step_touches(index in 0u64..100_000, k in 1usize..5, c in 0usize..4) {
        let (witnessed, at_once, clear) = run_compared(ControllerKind::ALL[c], 7, index, k);
        if witnessed {
            prop_assert!(clear.is_ok(), "{}", clear.unwrap_err());
            prop_assert!(at_once, "no backup certified at the first step");
        }
    }
}

/// A disc whose path covers every pose of the arm (20 m across, through the base) comes at
/// 1 m/s from 60 m: nothing within the limits stays clear once it arrives. While it is
/// more than a horizon away, holding still is clear to the horizon's end: the planner
/// commits such a backup, marked as expiring, and the status is not 20. Before the disc
/// touches, no backup is certified any more and the status says so (20), seconds early.
#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "whole runs: cargo test --release --test predictive_filter"
)]
fn an_unavoidable_disc_is_reported_before_it_touches_and_not_while_it_is_far() {
    use arm8r::{Obstacle, StatusCode};
    let arm = ArmModel::default_arm();
    let p = params(ControllerKind::Tprr);
    let s = p.settings();
    let mut pipeline = Pipeline::new(&arm, &s.pipeline).unwrap();
    let lr = pipeline.link_radius();
    let check = independent_check(lr);
    let mut swept = SweptClearance::new(arm.dof());
    let mut q = arm8r::study_start_pose();
    let mut disc = Obstacle::disc(60.0, 0.0, 20.0, 0.3);
    disc.velocity = nalgebra::Vector2::new(-1.0, 0.0);
    let mut obstacles = vec![disc];
    let mut qdot = vec![0.0; arm.dof()];
    let (mut first_unprotected, mut first_contact) = (None, None);
    let steps = (60.0 / s.dt) as usize;
    for step in 0..steps {
        let input = ControlInput {
            q: &q,
            goal: nalgebra::Vector2::new(3.0, 1.0),
            obstacles: &obstacles,
            dt: s.dt,
        };
        let report = pipeline.step(&input, &mut qdot);
        let t = step as f64 * s.dt;
        if report.conditions.contains(StatusCode::NoCertifiedBackup) {
            first_unprotected.get_or_insert(t);
        } else if first_unprotected.is_none() {
            assert!(pipeline.backup_certified(), "t = {t}: {:?}", report.status);
        }
        let r = swept
            .check(&arm, &q, &qdot, s.dt, &obstacles, &check)
            .unwrap();
        if r.contact.is_collision() {
            first_contact = Some(t);
            break;
        }
        advance(&arm, &mut q, &qdot, &mut obstacles, s.dt);
    }
    let contact = first_contact.expect("the disc reaches the arm");
    let warned = first_unprotected.expect("status 20 before the contact");
    // More than a horizon away at the start (its edge 40 m off, the arm's reach 8 m).
    assert!(
        warned > 1.0,
        "status 20 at {warned} s, while the disc was far"
    );
    assert!(
        contact - warned > 2.0,
        "status 20 at {warned} s, contact at {contact} s"
    );
}
