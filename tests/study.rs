//! The source study's claims that hold, rerun on our implementation, and the improvements
//! over it (issue 4) on the same scenarios.

mod common;

use arm8r::study::{table2, table3, Count};
use arm8r::{simulate, ArmModel, ParamValue, Pipeline, Scenario, SimOptions};
use common::{preset, run, with};

#[test]
fn both_appendix_scenarios_converge() {
    for (file, controller) in [("seed_tprr.yaml", "tprr"), ("seed_apf.yaml", "apf")] {
        let r = run(&preset(file), false).summary;
        assert_eq!(r.controller, controller);
        assert!(r.converged, "{file}: {r:?}");
        assert!(r.final_error < 0.02, "{file}: {r:?}");
    }
}

#[test]
fn apf_with_a_long_fixed_step_hops_around_the_goal_without_converging() {
    // Table 3 trial 3: α = 0.01, ε = 1e-2. A limit cycle, not a divergence: the tool stays
    // within a few step lengths of the goal for all 5000 steps but never inside ε.
    let trial = table3().into_iter().find(|t| t.number == 3).unwrap();
    let r = run(&trial.params().unwrap(), true);
    assert!(!r.summary.converged);
    assert_eq!(r.summary.steps, 5000);
    let tail = &r.records[4000..];
    assert!(
        tail.iter().all(|s| s.error > 0.01 && s.error < 0.1),
        "hops stay near the goal"
    );
    let min = tail.iter().map(|s| s.error).fold(f64::INFINITY, f64::min);
    let max = tail.iter().map(|s| s.error).fold(0.0, f64::max);
    assert!(max - min > 1e-4, "the error keeps changing: it hops");
}

#[test]
fn tprr_keeps_farther_from_the_obstacle_as_alpha2_grows() {
    let distance = |alpha2: f64| {
        let t = &table2()[0];
        let p = with(
            t.params().unwrap(),
            &[("tprr.alpha2", ParamValue::Double(alpha2))],
        );
        run(&p, false).summary.final_clearance
    };
    let (low, mid, high) = (distance(0.5), distance(1.0), distance(10.0));
    assert!(low < mid && mid < high, "{low} {mid} {high}");
}

#[test]
fn every_table2_trial_converges_as_the_paper_says() {
    for t in table2() {
        let r = run(&t.params().unwrap(), false).summary;
        assert_eq!(r.converged, t.paper.converged, "trial {}", t.number);
    }
}

#[test]
fn undamped_tprr_jumps_on_the_appendix_scenario_and_tprr_sr_stays_bounded() {
    let undamped = run(&preset("seed_tprr.yaml"), false).summary;
    // The study's erratic pose change: one step of many radians.
    assert!(undamped.max_dq_norm > 1e3, "{undamped:?}");

    let limit = 1.5; // rad/s, the URDF's
    let sr = run(
        &with(
            preset("seed_tprr.yaml"),
            &[
                ("controller", ParamValue::String("tprr_sr".into())),
                ("velocity_limits", ParamValue::Bool(true)),
                ("dt", ParamValue::Double(0.05)),
                ("max_steps", ParamValue::Integer(20000)),
            ],
        ),
        false,
    )
    .summary;
    assert!(sr.converged, "{sr:?}");
    assert!(sr.max_joint_step <= limit * 0.05 + 1e-12, "{sr:?}");
}

#[test]
fn settling_apf_converges_on_the_trials_that_hop_forever() {
    for t in table3().into_iter().filter(|t| !t.paper.converged) {
        let p = with(
            t.params().unwrap(),
            &[("apf.settle_distance", ParamValue::Double(0.1))],
        );
        let r = run(&p, false).summary;
        assert!(r.converged, "trial {}: {r:?}", t.number);
        assert!(r.min_clearance > 0.0, "trial {}: {r:?}", t.number);
    }
}

#[test]
fn qp_reaches_the_appendix_goal_without_collision() {
    let p = with(
        preset("seed_tprr.yaml"),
        &[
            ("controller", ParamValue::String("qp".into())),
            ("velocity_limits", ParamValue::Bool(true)),
        ],
    );
    let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    let s = p.settings();
    let mut pipeline = Pipeline::new(&arm, &s.pipeline).unwrap();
    let scenario = Scenario::from_settings(&arm, s).unwrap();
    let run = simulate(
        &arm,
        &mut pipeline,
        &scenario,
        SimOptions::from_settings(s, false),
    );
    let r = &run.summary;
    assert_eq!(r.controller, "qp");
    assert!(r.converged, "{r:?}");
    assert!(r.min_clearance >= 0.0, "{r:?}");
    assert!(r.final_error <= s.pipeline.eps);
}

#[test]
fn each_table_counts_in_its_own_convention_and_matches_the_paper_where_the_code_does() {
    // Table 2 prints the index of the first configuration within ε, Table 3 the loop
    // iterations; in those conventions the study's rerun code and ours agree with the
    // paper on Table 2 trials 1, 2, 3, 5 and Table 3 trials 1, 2, 7.
    for (table, trials) in [(table2(), [1, 2, 3, 5].as_slice()), (table3(), &[1, 2, 7])] {
        for t in table.iter().filter(|t| trials.contains(&t.number)) {
            let run = t.run(false).unwrap();
            assert_eq!(
                t.count.of(&run),
                t.paper.steps,
                "table {} trial {}",
                t.table,
                t.number
            );
            let n = run.steps;
            let expected = match t.count {
                Count::FirstWithinEps => n - 1,
                Count::Iterations => n,
            };
            assert_eq!(t.count.of(&run), Some(expected));
        }
    }
}

#[test]
fn table3_distances_at_the_drivers_step_match_the_paper() {
    // The driver prints the distance sensed at the start of its last iteration; measured
    // there, ours round to the paper's two decimals in 7 of the 8 trials.
    let matching = table3()
        .iter()
        .filter(|t| {
            let d = t.run(false).unwrap().last_step_clearance;
            (d * 100.0).round() == (t.paper.distance * 100.0).round()
        })
        .count();
    assert!(matching >= 7, "{matching} of 8");
}

#[test]
fn trial_3_6_counts_are_decided_by_rounding_and_the_others_are_not() {
    let t3 = table3();
    let chaotic = t3[5].sensitivity(false, 4).unwrap();
    assert!(chaotic.is_chaotic(), "{chaotic:?}");
    let (lo, hi) = chaotic.range().unwrap();
    assert!(hi > lo + 50, "{chaotic:?}");
    assert!(chaotic.shown().starts_with('≈'));
    for t in [&t3[0], &table2()[0]] {
        let s = t.sensitivity(false, 4).unwrap();
        assert!(!s.is_chaotic(), "trial {}.{}: {s:?}", t.table, t.number);
    }
}
