//! The predictive safety filter's promise, checked from outside: with exact predictions
//! (obstacles at constant velocity, no growth, no margin), once it holds a certified
//! backup no later step touches anything — judged by an independent swept check of every
//! step taken — and every step keeps the acceleration limits. On random comparison scenes
//! with moving discs, every controller (a run that never certifies a backup checks only
//! the acceleration limits).

use arm8r::compare::{compare_params_with, generate_scene, SceneOptions};
use arm8r::{
    integrate, ArmModel, ControlInput, ControllerKind, ParamValue, Pipeline, SweptClearance,
    SweptOptions,
};
use proptest::prelude::*;

/// The comparison's tuning (the URDF's acceleration limits, 1 m/s per point) with the
/// filter on and a backup of up to 20 s (config/predictive.yaml).
fn params(controller: ControllerKind) -> arm8r::Params {
    let mut p = compare_params_with(controller, None, Some(true)).unwrap();
    p.set("safety_horizon", ParamValue::Double(20.0)).unwrap();
    p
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
    let check = SweptOptions {
        link_radius: lr,
        cutoff: 0.0,
        ..SweptOptions::default()
    };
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
        integrate(&mut q, &qdot, s.dt, Some(&arm.limits));
        for o in &mut obstacles {
            o.center += o.velocity * s.dt;
        }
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
    let predictive = (
        "config/predictive.yaml".to_string(),
        include_str!("../config/predictive.yaml").to_string(),
    );
    let sc = comparison_scene(
        1,
        8,
        ControllerKind::Tprr,
        Some(&predictive),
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
