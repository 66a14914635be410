use super::*;
use crate::sim::Outcome;
use proptest::prelude::*;

fn small(scenes: usize, moving: bool) -> CompareOptions {
    CompareOptions {
        scenes,
        seed: 3,
        obstacles: if moving { 3 } else { 1 },
        moving,
        ..Default::default()
    }
}

#[test]
fn small_compare_reports_every_figure_and_one_record_per_run() {
    let opts = small(20, true);
    let report = compare(&opts, &|| {}).unwrap();
    assert_eq!(report.records.len(), 20 * 4);
    let json = serde_json::to_value(&report).unwrap();
    let cs = json["controllers"].as_array().unwrap();
    assert_eq!(cs.len(), 4);
    for key in [
        "controller",
        "runs",
        "success_rate",
        "collision_rate",
        "halted_rate",
        "stuck_rate",
        "timed_out_rate",
        "avoidable_runs",
        "avoidable_collision_rate",
        "unavoidable_collision_rate",
        "min_swept_clearance",
        "time_to_goal",
        "cruise_tool_speed",
        "peak_tool_speed",
        "peak_joint_acceleration",
        "peak_jerk",
        "step_cost_mean_us",
    ] {
        assert!(cs[0].get(key).is_some(), "missing {key}");
    }
    // The outcome rates partition the runs.
    for c in &report.controllers {
        let sum =
            c.success_rate + c.collision_rate + c.halted_rate + c.stuck_rate + c.timed_out_rate;
        assert!((sum - 1.0).abs() < 1e-12, "{c:?}");
    }
    let names: Vec<_> = cs
        .iter()
        .map(|c| c["controller"].as_str().unwrap())
        .collect();
    // Each row names the filter as it ran (the tuning's default is off).
    assert_eq!(names, ["tprr/off", "tprr_sr/off", "apf/off", "qp/off"]);
    let records = json["records"].as_array().unwrap();
    for key in [
        "seed",
        "scene",
        "controller",
        "avoidable",
        "outcome",
        "steps",
        "time_to_goal",
        "min_swept_clearance",
        "path_length",
        "peak_tool_speed",
        "peak_joint_acceleration",
        "peak_jerk",
    ] {
        assert!(records[0].get(key).is_some(), "missing {key}");
    }
    assert_eq!(
        (
            records[5]["scene"].as_u64(),
            records[5]["controller"].as_str()
        ),
        (Some(1), Some("tprr_sr"))
    );
    // Same seed, same records, bit for bit.
    assert_eq!(compare(&opts, &|| {}).unwrap().records, report.records);
    for (name, svg) in report.svg_plots() {
        assert!(
            svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
            "{name}"
        );
        assert!(!svg.contains("NaN") && !svg.contains("inf"), "{name}");
    }
    let table = report.table();
    assert!(table.contains("qp/off"));
    // The footer says how the runs were made: the filter and the motion limits.
    let footer = table.lines().last().unwrap();
    assert!(footer.contains("safety filter off"), "{footer}");
    assert!(
        footer.contains("motion limits: acceleration 0.31–2.5 rad/s², link speed 1 m/s"),
        "{footer}"
    );
}

#[test]
fn every_record_is_consistent_with_its_outcome() {
    for moving in [false, true] {
        let report = compare(&small(40, moving), &|| {}).unwrap();
        for r in &report.records {
            let collided = r.measured.first_collision.is_some();
            assert_eq!(r.measured.outcome == Outcome::Collided, collided, "{r:?}");
            // Collision means swept clearance ≤ 0 (or a touch not excluded).
            assert_eq!(collided, r.measured.min_swept_clearance <= 0.0, "{r:?}");
            // The swept minimum never exceeds the sampled one.
            assert!(
                r.measured.min_swept_clearance <= r.min_clearance + 1e-12,
                "{r:?}"
            );
            if r.measured.outcome == Outcome::Reached {
                assert!(r.time_to_goal.is_some() && r.final_error < 0.05, "{r:?}");
            }
            if r.time_to_goal.is_none() {
                assert_eq!(r.steps, 600, "{r:?}");
            }
        }
    }
}

#[test]
fn a_record_is_reproduced_by_rerunning_its_scene_alone() {
    let opts = small(6, true);
    let report = compare(&opts, &|| {}).unwrap();
    let arm = compare_arm();
    for (i, c) in [(2u64, ControllerKind::Qp), (5, ControllerKind::Tprr)] {
        let scene = comparison_scene(opts.seed, i, c, None, None, 3, true).unwrap();
        let s = scene.params.settings();
        let mut pipeline = Pipeline::new(&arm, &s.pipeline).unwrap();
        let run = simulate(
            &arm,
            &mut pipeline,
            &scene.scenario,
            SimOptions::from_settings(s, true),
        );
        let rerun = RunRecord::new(
            opts.seed,
            i,
            filter_setting(&scene.params),
            scene.avoidable,
            &run.summary,
        );
        let k = ControllerKind::ALL.iter().position(|&x| x == c).unwrap();
        assert_eq!(report.records[i as usize * 4 + k], rerun);
    }
}

#[test]
fn a_slice_of_scenes_gives_the_records_of_the_whole_run() {
    let whole = compare(&small(3, true), &|| {}).unwrap();
    let slice = CompareOptions {
        first_scene: 1,
        ..small(2, true)
    };
    let sliced = compare(&slice, &|| {}).unwrap();
    assert_eq!(sliced.records.len(), 2 * 4);
    assert_eq!(sliced.records[0].scene, 1);
    // Every field of every record, the scene index included.
    let json = |r: &[RunRecord]| serde_json::to_value(r).unwrap();
    assert_eq!(json(&sliced.records), json(&whole.records[4..]));
    assert!(
        sliced.table().contains("2 scenes (indices 1–2)"),
        "{}",
        sliced.table()
    );
    let past = CompareOptions {
        first_scene: u64::MAX,
        ..small(2, false)
    };
    let e = compare(&past, &|| {}).unwrap_err().to_string();
    assert!(e.contains("--first-scene"), "{e}");
}

#[test]
fn the_filter_choice_sets_the_safety_filter_or_names_it() {
    let opts = CompareOptions {
        scenes: 2,
        controllers: vec![ControllerKind::Qp],
        filter: FilterChoice::Both,
        ..Default::default()
    };
    match Params::new().get(SAFETY_FILTER) {
        // Not in this build: the option says which parameter it misses.
        None => {
            let e = compare(&opts, &|| {}).unwrap_err().to_string();
            assert!(e.contains(SAFETY_FILTER), "{e}");
        }
        Some(_) => {
            let report = compare(&opts, &|| {}).unwrap();
            let labels: Vec<_> = report
                .controllers
                .iter()
                .map(|c| c.controller.as_str())
                .collect();
            assert_eq!(labels, ["qp/off", "qp/on"]);
            assert_eq!(report.records[1].safety_filter, Some(true));
        }
    }
}

#[test]
fn the_report_carries_the_tuning_and_bad_overrides_name_their_file() {
    let tuning = tuning_parameters();
    assert!(
        tuning.starts_with("arm8r:\n  ros__parameters:\n"),
        "{tuning}"
    );
    assert!(COMPARE_YAML.ends_with(tuning) && COMPARE_YAML.len() > tuning.len());
    let opts = CompareOptions {
        scenes: 1,
        overrides: Some((
            "mine.yaml".into(),
            "arm8r:\n  ros__parameters:\n    dt: 0.0\n".into(),
        )),
        ..Default::default()
    };
    let e = compare(&opts, &|| {}).unwrap_err().to_string();
    assert!(e.contains("mine.yaml") && e.contains("dt"), "{e}");
    let opts = CompareOptions {
        controllers: vec![],
        ..opts
    };
    assert!(compare(&opts, &|| {}).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn no_nan_on_random_scenes(
        seed in any::<u64>(),
        index in 0u64..1_000_000,
        k in 0usize..4,
        moving in any::<bool>(),
    ) {
        let arm = compare_arm();
        let opts = SceneOptions { obstacles: k, moving, influence: 0.3, link_radius: 0.0 };
        let scene = generate_scene(&arm, seed, index, &opts);
        for c in ControllerKind::ALL {
            let p = compare_params(c).unwrap();
            let s = p.settings();
            let mut pipeline = Pipeline::new(&arm, &s.pipeline).unwrap();
            let mut opts = SimOptions::from_settings(s, true);
            opts.max_steps = 150;
            let run = simulate(&arm, &mut pipeline, &scene, opts);
            for q in &run.trajectory {
                prop_assert!(q.iter().all(|v| v.is_finite()), "{c}: non-finite q");
            }
            // q̇ = Δq/dt along the trajectory.
            for w in run.trajectory.windows(2) {
                for (a, b) in w[0].iter().zip(&w[1]) {
                    let qdot = (b - a) / s.dt;
                    prop_assert!(qdot.is_finite() && qdot.abs() <= 1.5 + 1e-9, "{c}: q̇ = {qdot}");
                }
            }
            let r = &run.summary;
            let m = &r.measured;
            for v in [r.sim_time, r.final_error, r.max_dq_norm, r.max_joint_step, r.mean_step_us,
                      m.path_length, m.peak_tool_speed, m.peak_joint_speed, m.peak_joint_acceleration, m.peak_jerk] {
                prop_assert!(v.is_finite(), "{c}: {r:?}");
            }
            prop_assert!(m.peak_joint_speed <= 1.5 + 1e-9, "{c}: {r:?}");
            prop_assert!(!r.min_clearance.is_nan() && !r.final_clearance.is_nan(), "{c}: {r:?}");
            prop_assert!(!m.min_swept_clearance.is_nan(), "{c}: {r:?}");
            if k > 0 {
                prop_assert!(r.min_clearance.is_finite() && m.min_swept_clearance.is_finite());
            }
        }
    }
}
