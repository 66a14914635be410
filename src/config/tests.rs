//! The table's accept/reject rules, its typed view and the parameter files.

use super::*;
use crate::controller::{Alpha1, ControllerConfig, ControllerKind, VelocityLimits};
use crate::geometry::ClosestPointMethod;
use crate::study::study_start_pose;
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
            Some("parameter 'influence_radius': must be ≥ 0, got -0.1"),
        ),
        ("rate_hz", Double(10_000.0), None),
        (
            "rate_hz",
            Double(10_000.5),
            Some("parameter 'rate_hz': must be ≤ 10000, got 10000.5"),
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
        ("tprr.alpha2", Double(-3.0), None),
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
fn a_parameter_is_only_checked_while_it_is_used() {
    // The sampled search's spacing, and α1 when it is not constant, are not read.
    let mut p = Params::new();
    p.set("closest_point_dx", Double(-1.0)).unwrap();
    let e = p.set("closest_point", str("sampled")).unwrap_err();
    assert_eq!(
        e.to_string(),
        "parameter 'closest_point_dx': must be > 0, got -1"
    );
    p.set_many([
        ("tprr.alpha1_mode".to_string(), str("distance")),
        ("tprr.alpha1".to_string(), Double(f64::NAN)),
    ])
    .unwrap();
    assert!(p.set("tprr.alpha1_mode", str("constant")).is_err());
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
