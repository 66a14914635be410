//! The node's parameter backend without DDS: sets as the services make them, descriptors.

use std::sync::{Arc, Mutex};

use super::*;
use crate::node::msgs::Time;
use crate::rcl::param_services::{ParamServices, REASON_MAX};
use crate::rcl::rcl_interfaces::{
    DescribeParametersRequest, Parameter, ParameterValue as Wire, SetParametersRequest, WireValue,
};

fn backend() -> (NodeParams, Arc<Mutex<Shared>>) {
    let shared = Arc::new(Mutex::new(Shared::new(Params::node_default())));
    let arm = Arc::new(ArmModel::default_arm());
    (NodeParams::new(arm, shared.clone()), shared)
}

fn d(v: f64) -> ParamValue {
    ParamValue::Double(v)
}

fn change(name: &str, v: ParamValue) -> (String, ParamValue) {
    (name.to_string(), v)
}

fn value(p: &NodeParams, name: &str) -> ParamValue {
    p.get(name).unwrap()
}

#[test]
fn an_atomic_set_is_checked_with_all_its_new_values() {
    let (p, shared) = backend();
    let (vmin, vmax) = (value(&p, "tprr.vmin"), value(&p, "tprr.vmax"));
    assert_eq!((&vmin, &vmax), (&d(0.01), &d(0.5)));
    // Each valid on its own, invalid together: nothing applied, not even vmin.
    let e = p
        .set_atomically(&[change("tprr.vmin", d(0.4)), change("tprr.vmax", d(0.3))])
        .unwrap_err();
    assert!(e.contains("tprr.vmin"), "{e}");
    assert_eq!(
        (value(&p, "tprr.vmin"), value(&p, "tprr.vmax")),
        (vmin, vmax)
    );
    assert!(shared.lock().unwrap().pending.is_none());
    // vmin 0.8 alone is above vmax 0.5, but valid with vmax 1.0: accepted together.
    p.set_atomically(&[change("tprr.vmin", d(0.8)), change("tprr.vmax", d(1.0))])
        .unwrap();
    assert_eq!(
        (value(&p, "tprr.vmin"), value(&p, "tprr.vmax")),
        (d(0.8), d(1.0))
    );
    let s = shared.lock().unwrap();
    assert_eq!(s.params_generation, 1, "one change, not two");
    let pending = s.pending.as_ref().expect("pipeline handed to the loop");
    assert_eq!(pending.settings, *s.params.settings());
}

#[test]
fn set_parameters_applies_each_parameter_on_its_own() {
    let (p, _) = backend();
    let services = ParamServices::new(p, "/arm8r");
    let param = |name: &str, v: ParamValue| Parameter {
        name: name.into(),
        value: Wire::from_value(&v),
    };
    let req = SetParametersRequest {
        parameter: vec![param("tprr.vmin", d(0.8)), param("tprr.vmax", d(1.0))],
    };
    let (resp, events) = services.set(&req, Time::ZERO);
    let ok: Vec<bool> = resp.results.iter().map(|r| r.successful).collect();
    // As rclcpp: vmin first, against vmax 0.5, refused; then vmax alone, accepted.
    assert_eq!(ok, [false, true]);
    assert!(resp.results[0].reason.contains("tprr.vmin"));
    assert_eq!(events.len(), 1);
    assert_eq!(value(services.backend(), "tprr.vmin"), d(0.01));
    assert_eq!(value(services.backend(), "tprr.vmax"), d(1.0));
}

#[test]
fn read_only_types_and_unknown_names() {
    let (p, _) = backend();
    // A read-only parameter takes its own value, refuses another.
    p.set_atomically(&[change("mode", ParamValue::String("sim".into()))])
        .unwrap();
    let e = p
        .set_atomically(&[change("mode", ParamValue::String("external".into()))])
        .unwrap_err();
    assert!(e.contains("read-only") && e.contains("mode"), "{e}");
    // An integer for a double is taken as that double.
    p.set_atomically(&[change("rate_hz", ParamValue::Integer(50))])
        .unwrap();
    assert_eq!(value(&p, "rate_hz"), d(50.0));
    p.set_atomically(&[change("goal", ParamValue::IntegerArray(vec![2, 1]))])
        .unwrap();
    assert_eq!(value(&p, "goal"), ParamValue::DoubleArray(vec![2.0, 1.0]));
    let e = p
        .set_atomically(&[change("rate_hz", ParamValue::String("fast".into()))])
        .unwrap_err();
    assert!(e.contains("rate_hz") && e.contains("type"), "{e}");
    let e = p
        .set_atomically(&[change("eps", d(0.5)), change("no_such", d(1.0))])
        .unwrap_err();
    assert!(e.contains("no_such"), "{e}");
    assert_eq!(value(&p, "eps"), d(0.001));
    assert!(p.get("no_such").is_none() && p.describe("no_such").is_none());
}

#[test]
fn use_sim_time_is_served_and_fixed_after_start_up() {
    let (p, shared) = backend();
    assert!(p.names().iter().any(|n| n == "use_sim_time"));
    assert_eq!(value(&p, "use_sim_time"), ParamValue::Bool(false));
    assert!(p.describe("use_sim_time").unwrap().read_only);
    p.set_atomically(&[change("use_sim_time", ParamValue::Bool(false))])
        .unwrap();
    let e = p
        .set_atomically(&[
            change("eps", d(0.5)),
            change("use_sim_time", ParamValue::Bool(true)),
        ])
        .unwrap_err();
    assert!(e.contains("use_sim_time") && e.contains("read-only"), "{e}");
    assert_eq!(value(&p, "eps"), d(0.001));
    assert_eq!(shared.lock().unwrap().params_generation, 0);
}

#[test]
fn reasons_are_short() {
    let (p, _) = backend();
    let services = ParamServices::new(p, "/arm8r");
    let huge = "x".repeat(70_000);
    let req = SetParametersRequest {
        parameter: vec![Parameter {
            name: "controller".into(),
            value: Wire::from_value(&ParamValue::String(huge)),
        }],
    };
    let (resp, _) = services.set(&req, Time::ZERO);
    assert!(!resp.results[0].successful);
    assert!(resp.results[0].reason.len() <= REASON_MAX);
    assert!(resp.results[0].reason.contains("controller"));
}

#[test]
fn descriptors_come_from_the_declarations() {
    let (p, _) = backend();
    let services = ParamServices::new(p, "/arm8r");
    let names: Vec<String> = services.backend().names();
    let all = services.describe(&DescribeParametersRequest {
        names: names.clone(),
    });
    assert_eq!(all.values.len(), names.len());
    for (d, name) in all.values.iter().zip(&names) {
        assert_eq!(&d.name, name);
        let spec = spec(name).unwrap();
        assert!(d.description.starts_with(spec.description), "{name}");
        if !spec.unit.is_empty() {
            assert!(
                d.description.ends_with(&format!("[{}]", spec.unit)),
                "{name}"
            );
        }
        assert_eq!(d.read_only, spec.read_only, "{name}");
        assert_eq!(d.additional_constraints, spec.checks_text(), "{name}");
        assert!(!d.description.contains("missing"), "{name}");
    }
    let ro: Vec<&str> = all
        .values
        .iter()
        .filter(|d| d.read_only)
        .map(|d| d.name.as_str())
        .collect();
    for name in ["urdf", "mode", "command_topic", "initial_positions"] {
        assert!(ro.contains(&name), "{name} should be read-only: {ro:?}");
    }
}

#[test]
fn ranges_follow_the_checks() {
    let range = |name: &str| descriptor(spec(name).unwrap()).range;
    // A closed range.
    assert_eq!(
        range("rate_hz"),
        Some(NumericRange::Floating {
            from: 1.0,
            to: 1000.0,
            step: 0.0
        })
    );
    // > 0: from the first double above 0.
    assert_eq!(
        bounds(&[Check::Positive, Check::AtMost(2.0)]),
        (Some((0.0, true)), Some(2.0))
    );
    assert_eq!(
        range("tprr.vmax").map(|r| match r {
            NumericRange::Floating { from, .. } => from,
            NumericRange::Integer { .. } => f64::NAN,
        }),
        Some(0.0f64.next_up())
    );
    // ≥ 0 up to the workspace bound.
    assert_eq!(
        range("influence_radius"),
        Some(NumericRange::Floating {
            from: 0.0,
            to: crate::WORKSPACE_BOUND,
            step: 0.0
        })
    );
    // An integer from 1 to a million.
    assert_eq!(
        range("max_steps"),
        Some(NumericRange::Integer {
            from: 1,
            to: 1_000_000,
            step: 0
        })
    );
    assert_eq!(range("controller"), None);
    assert_eq!(range("use_sim_time"), None);
    // Bounds combine to the tightest.
    let (lo, hi) = bounds(&[
        Check::NonNegative,
        Check::GreaterThan(0.5),
        Check::Range { min: 0.2, max: 3.0 },
        Check::AtMost(2.0),
    ]);
    assert_eq!((lo, hi), (Some((0.5, true)), Some(2.0)));
    assert_eq!(
        bounds(&[Check::AtLeast(1.0), Check::GreaterThan(1.0)]).0,
        Some((1.0, true))
    );
}
