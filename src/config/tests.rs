//! The table's accept/reject rules, its typed view and the parameter files.

use super::*;
use crate::arm::study_start_pose;
use crate::controller::{Alpha1, ControllerConfig, ControllerKind, VelocityLimits};
use crate::geometry::ClosestPointMethod;
use ParamValue::{Bool, Double, DoubleArray, Integer};

fn str(s: &str) -> ParamValue {
    ParamValue::String(s.into())
}

#[test]
fn unknown_key_and_wrong_type_name_the_key() {
    let mut p = Params::new();
    let e = p.set("tprr.alpha3", Double(1.0)).unwrap_err();
    assert_eq!(e.to_string(), "parameter 'tprr.alpha3': unknown parameter");
    let e = p.set("controller", Double(1.0)).unwrap_err();
    assert_eq!(
        e.to_string(),
        "parameter 'controller': expected a string, got a double"
    );
    let e = p.set("controller", str("pid")).unwrap_err();
    assert_eq!(
        e.to_string(),
        "parameter 'controller': 'pid' is not one of: tprr, tprr_sr, apf, qp"
    );
    assert_eq!(
        p.settings().pipeline.controller.kind(),
        ControllerKind::Tprr
    );
}

/// Each parameter's rule, at and around its bounds, with the message it gives.
#[test]
fn declared_rules_accept_and_refuse_as_documented() {
    let cases: &[(&str, ParamValue, Option<&str>)] = &[
        ("eps", Double(1e-9), None),
        (
            "eps",
            Double(0.0),
            Some("parameter 'eps': must be > 0, got 0"),
        ),
        (
            "eps",
            Double(f64::INFINITY),
            Some("parameter 'eps': must be finite, got inf"),
        ),
        ("influence_radius", Double(0.0), None),
        (
            "influence_radius",
            Double(-0.1),
            Some("parameter 'influence_radius': must be in [0, 1000000], got -0.1"),
        ),
        ("rate_hz", Double(1000.0), None),
        (
            "rate_hz",
            Double(1000.5),
            Some("parameter 'rate_hz': must be in [1, 1000], got 1000.5"),
        ),
        ("rate_hz", Integer(50), None),
        ("max_steps", Integer(1), None),
        (
            "max_steps",
            Integer(0),
            Some("parameter 'max_steps': must be ≥ 1, got 0"),
        ),
        (
            "tprr.lambda_p",
            Double(1.0),
            Some("parameter 'tprr.lambda_p': must be > 1, got 1"),
        ),
        ("tprr.lambda_p", Double(1.5), None),
        (
            "tprr.alpha2",
            Double(-3.0),
            Some("parameter 'tprr.alpha2': must be in [0, 1000], got -3"),
        ),
        (
            "goal",
            DoubleArray(vec![0.0, 2e6]),
            Some("parameter 'goal': element 1 must be in [-1000000, 1000000], got 2000000"),
        ),
        (
            "mode",
            str("real"),
            Some("parameter 'mode': 'real' is not one of: sim, external"),
        ),
        (
            "initial_positions",
            DoubleArray(vec![0.0, f64::NAN]),
            Some("parameter 'initial_positions': element 1 must be finite, got NaN"),
        ),
        (
            "goal",
            DoubleArray(vec![1.0]),
            Some("parameter 'goal': expected [x, y], got 1 numbers"),
        ),
        (
            "obstacles",
            DoubleArray(vec![1.0, 1.0, -0.2]),
            Some("parameter 'obstacles': obstacle 0: radius must be ≥ 0, got -0.2"),
        ),
        ("obstacles", DoubleArray(vec![]), None),
        (
            "tprr.vmin",
            Double(0.06),
            Some("parameter 'tprr.vmin': must not exceed tprr.vmax (0.05), got 0.06"),
        ),
        ("urdf", str(""), None),
        ("velocity_limits", Bool(false), None),
    ];
    for (key, value, refusal) in cases {
        let mut p = Params::new();
        let got = p.set(key, value.clone()).map_err(|e| e.to_string());
        match refusal {
            None => assert!(got.is_ok(), "{key} = {value}: {got:?}"),
            Some(msg) => assert_eq!(got.unwrap_err(), *msg, "{key} = {value}"),
        }
    }
}

#[test]
fn settings_carry_the_selected_controller_and_the_stages() {
    let mut p = Params::new();
    for kind in ControllerKind::ALL {
        p.set("controller", str(kind.name())).unwrap();
        assert_eq!(p.settings().pipeline.controller.kind(), kind);
    }
    p.set_many([
        ("controller".to_string(), str("apf")),
        ("velocity_limit".to_string(), Double(0.7)),
        ("position_limits".to_string(), Bool(false)),
        ("tprr_sr.sigma_threshold".to_string(), Double(0.2)),
        ("closest_point".to_string(), str("sampled")),
        ("closest_point_dx".to_string(), Double(0.02)),
    ])
    .unwrap();
    let c = &p.settings().pipeline;
    match c.controller {
        ControllerConfig::Apf(apf) => assert_eq!(apf.conic_distance, f64::INFINITY),
        other => panic!("{other:?}"),
    }
    assert_eq!(c.velocity_limits, VelocityLimits::Uniform(0.7));
    assert_eq!(c.position_limit_margin, None);
    assert_eq!(c.singular_threshold, 0.2);
    assert_eq!(c.closest_point, ClosestPointMethod::Sampled { dx: 0.02 });
    p.set("velocity_limits", Bool(false)).unwrap();
    assert_eq!(p.settings().pipeline.velocity_limits, VelocityLimits::Off);
    p.set("velocity_limit", Double(0.0)).unwrap();
    p.set("velocity_limits", Bool(true)).unwrap();
    assert_eq!(p.settings().pipeline.velocity_limits, VelocityLimits::Arm);
}

#[test]
fn yaml_file_nests_and_reports_the_file_and_key() {
    let y = "arm8r:\n  ros__parameters:\n    controller: apf\n    apf:\n      alpha: 0.01\n      eta: 2\n";
    let p = Params::from_yaml_str(y, "x.yaml").unwrap();
    match p.settings().pipeline.controller {
        ControllerConfig::Apf(apf) => assert_eq!((apf.alpha, apf.eta), (0.01, 2.0)),
        other => panic!("{other:?}"),
    }
    let bad = "arm8r:\n  ros__parameters:\n    goal: [1.0, .nan]\n";
    let e = Params::from_yaml_str(bad, "bad.yaml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad.yaml") && e.contains("goal"), "{e}");
    let bad = "arm8r:\n  ros__parameters:\n    apf: {alpah: 1}\n";
    let e = Params::from_yaml_str(bad, "typo.yaml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("typo.yaml") && e.contains("apf.alpah"), "{e}");
    let e = Params::from_yaml_str("arm8r: [", "broken.yaml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("broken.yaml"), "{e}");
}

#[test]
fn committed_parameter_files_read_as_written() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config");
    let q0 = study_start_pose();
    let seed = Params::from_yaml_file(&root.join("seed_tprr.yaml")).unwrap();
    let s = seed.settings();
    assert_eq!(
        s.initial_positions, q0,
        "written to 16 digits, read back exactly"
    );
    assert_eq!(
        (s.goal.x, s.goal.y, s.dt, s.max_steps),
        (2.0, 2.5, 1.0, 5000)
    );
    assert_eq!(s.obstacles.len(), 1);
    assert_eq!(s.obstacles[0].center.x, -0.5);
    let c = &s.pipeline;
    assert_eq!(c.closest_point, ClosestPointMethod::Sampled { dx: 0.01 });
    assert_eq!(
        (c.velocity_limits, c.position_limit_margin),
        (VelocityLimits::Off, None)
    );
    match c.controller {
        ControllerConfig::Tprr(t) => assert_eq!(t.alpha1, Alpha1::Constant(10.0)),
        other => panic!("{other:?}"),
    }
    let table = Params::from_yaml_file(&root.join("paper_table.yaml")).unwrap();
    match table.settings().pipeline.controller {
        ControllerConfig::Tprr(t) => assert_eq!(t.alpha1, Alpha1::Distance),
        other => panic!("{other:?}"),
    }
    let apf = Params::from_yaml_file(&root.join("seed_apf.yaml")).unwrap();
    assert_eq!(
        apf.settings().pipeline.controller.kind(),
        ControllerKind::Apf
    );
    let compare = Params::from_yaml_file(&root.join("compare.yaml")).unwrap();
    assert_eq!(compare.get("max_steps"), Some(&Integer(600)));
    assert_eq!(compare.get("qp.slack_weight"), Some(&Double(1000.0)));
    let node = Params::node_default();
    assert_eq!(node.get("rate_hz"), Some(&Double(100.0)));
    assert_eq!(node.get("goal"), Some(&DoubleArray(vec![3.0, 1.0])));
}

#[test]
fn set_many_is_atomic() {
    let mut p = Params::new();
    let r = p.set_many([
        ("apf.zeta".to_string(), Double(2.0)),
        ("obstacles".to_string(), DoubleArray(vec![1.0, 2.0])),
    ]);
    assert!(r.unwrap_err().to_string().contains("obstacles"));
    assert_eq!(p.get("apf.zeta"), Some(&Double(1.0)));
}

#[test]
fn embedded_node_default_is_valid_and_sized_for_the_default_arm() {
    let p = Params::node_default();
    assert_eq!(p.settings().initial_positions.len(), 8);
    assert!(!p.settings().obstacles.is_empty());
}

#[test]
fn every_default_round_trips_through_set() {
    let mut p = Params::new();
    for s in Params::specs() {
        p.set(s.name, s.default.clone()).unwrap();
        s.validate(&s.default).unwrap();
    }
}

#[test]
fn every_name_is_declared_once() {
    let mut names: Vec<_> = Params::specs().iter().map(|s| s.name).collect();
    names.sort();
    let n = names.len();
    names.dedup();
    assert_eq!(names.len(), n);
}

// ---- hostile input (issue 11) ----

fn triples(n: usize) -> ParamValue {
    DoubleArray((0..n).flat_map(|i| [i as f64, 5.0, 0.1]).collect())
}

#[test]
fn obstacles_past_the_cap_are_refused_and_the_old_value_stays() {
    let mut p = Params::new();
    p.set("obstacles", triples(crate::MAX_OBSTACLES)).unwrap();
    let e = p
        .set("obstacles", triples(crate::MAX_OBSTACLES + 1))
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "parameter 'obstacles': at most 64 obstacles (shared with the topics' ones), got 65"
    );
    assert_eq!(p.settings().obstacles.len(), crate::MAX_OBSTACLES);
    let yaml = format!(
        "/**:\n  ros__parameters:\n    obstacles: {:?}\n",
        match triples(65) {
            DoubleArray(a) => a,
            _ => unreachable!(),
        }
    );
    let e = Params::from_yaml_str(&yaml, "many.yaml").unwrap_err();
    assert!(e.to_string().contains("at most 64 obstacles"), "{e}");
}

#[test]
fn rate_hz_keeps_to_a_real_range() {
    for (hz, ok) in [
        (1.0, true),
        (1000.0, true),
        (0.999, false),
        (1e-9, false),
        (5e-21, false),
        (1000.5, false),
        (10_000.0, false),
    ] {
        let mut p = Params::node_default();
        let got = p.set("rate_hz", Double(hz));
        assert_eq!(got.is_ok(), ok, "rate_hz {hz}: {got:?}");
        if !ok {
            assert_eq!(p.settings().node.rate_hz, 100.0);
        }
    }
}

#[test]
fn closest_point_dx_is_checked_whatever_the_method() {
    let mut p = Params::new();
    assert_eq!(p.get("closest_point"), Some(&str("exact")));
    for bad in [f64::NAN, -1.0, 0.0, 1e-9, f64::INFINITY, 1e6] {
        let e = p.set("closest_point_dx", Double(bad));
        assert!(e.is_err(), "closest_point_dx {bad} accepted");
        assert!(e.unwrap_err().to_string().contains("closest_point_dx"));
    }
    assert_eq!(p.get("closest_point_dx"), Some(&Double(0.01)));
    p.set("closest_point_dx", Double(0.001)).unwrap();
}

/// Every number has a range: nothing a peer sends can be astronomically large or small.
#[test]
fn every_numeric_parameter_is_bounded_on_both_sides() {
    for spec in Params::specs() {
        let extremes: Vec<ParamValue> = match &spec.default {
            Double(_) => vec![Double(1e300), Double(-1e300)],
            Integer(_) => vec![Integer(i64::MAX), Integer(i64::MIN)],
            DoubleArray(a) => {
                let n = a.len().max(3) / 3 * 3;
                vec![DoubleArray(vec![1e300; n]), DoubleArray(vec![-1e300; n])]
            }
            _ => continue,
        };
        for v in extremes {
            let mut p = Params::new();
            let got = p.set(spec.name, v.clone());
            assert!(got.is_err(), "{} = {v} accepted", spec.name);
        }
    }
}

#[test]
fn gains_are_never_negative() {
    for key in [
        "tprr.alpha1",
        "tprr.alpha2",
        "apf.zeta",
        "apf.eta",
        "qp.gain",
    ] {
        let mut p = Params::new();
        assert!(p.set(key, Double(-0.5)).is_err(), "{key} = -0.5 accepted");
    }
    // Also while α1's mode is not constant: no value is ever stored unchecked.
    let mut p = Params::new();
    p.set("tprr.alpha1_mode", str("distance")).unwrap();
    assert!(p.set("tprr.alpha1", Double(f64::NAN)).is_err());
}

#[test]
fn coordinates_beyond_the_workspace_bound_are_refused() {
    for (key, v) in [
        ("goal", vec![1e7, 1.0]),
        ("goal", vec![1.0, -1e300]),
        ("obstacles", vec![1.0, 1.7e308, 0.0]),
        ("obstacles", vec![1.0, 1.0, 1e307]),
        ("initial_positions", {
            let mut q = study_start_pose();
            q[3] = 1e300;
            q
        }),
    ] {
        let mut p = Params::new();
        let e = p.set(key, DoubleArray(v.clone()));
        assert!(e.is_err(), "{key} = {v:?} accepted");
    }
    let mut p = Params::new();
    p.set("goal", DoubleArray(vec![1e6, -1e6])).unwrap();
}

#[test]
fn errors_quote_at_most_a_short_prefix_of_long_strings() {
    let long = "x".repeat(70_000);
    let mut p = Params::new();
    for e in [
        p.set("controller", str(&long)).unwrap_err(),
        p.set(&long, Double(1.0)).unwrap_err(),
        Params::from_yaml_str(
            &format!("/**:\n  ros__parameters:\n    controller: {long}\n"),
            "long.yaml",
        )
        .unwrap_err(),
    ] {
        let text = e.to_string();
        assert!(text.len() < 300, "{} bytes: {}", text.len(), &text[..300]);
        assert!(text.contains("(70000 bytes)"), "{text}");
    }
}

#[test]
fn deeply_nested_yaml_is_refused_before_parsing() {
    for text in [
        format!(
            "/**:\n  ros__parameters:\n    a: {}{}\n",
            "[".repeat(100_000),
            "]".repeat(100_000)
        ),
        format!(
            "/**:\n  ros__parameters:\n    a: {}1{}\n",
            "{a: ".repeat(100_000),
            "}".repeat(100_000)
        ),
        format!(
            "/**:\n  ros__parameters:\n    a:\n      {}1\n",
            "- ".repeat(100_000)
        ),
    ] {
        let e = Params::from_yaml_str(&text, "deep.yaml").unwrap_err();
        assert!(
            e.to_string().starts_with("deep.yaml: ") && e.to_string().contains("nested deeper"),
            "{e}"
        );
    }
}
