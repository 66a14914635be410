//! The node's refusals through the paths that reach them: a parameter set, a start.

use crate::node::params;
use crate::node::ControlLoop;
use crate::{ArmModel, ParamValue, Params};

fn arm() -> ArmModel {
    ArmModel::default_arm()
}

/// The node's check of one set, as its parameter services make it.
fn check_set(arm: &ArmModel, p: &Params, name: &str, value: &ParamValue) -> Result<(), String> {
    let changes = [(name.to_string(), value.clone())];
    params::check_set(arm, p, &changes).map(|_| ())
}

#[test]
fn the_limit_stages_cannot_be_switched_off_in_the_node() {
    let p = Params::node_default();
    for key in ["velocity_limits", "position_limits"] {
        let e = check_set(&arm(), &p, key, &ParamValue::Bool(false));
        assert!(e.is_err(), "{key} = false accepted by the node");
        assert!(e.unwrap_err().contains(key));
        // The offline simulator may, for the study's presets.
        let mut offline = p.clone();
        offline.set(key, ParamValue::Bool(false)).unwrap();
        let e = ControlLoop::new(arm(), &offline)
            .err()
            .map(|e| e.to_string());
        assert!(e.is_some_and(|e| e.contains(key)), "{key}: node started");
    }
}

#[test]
fn velocity_limit_may_only_tighten_the_urdf_s() {
    let p = Params::node_default();
    let urdf = arm().limits[0].velocity;
    for (v, ok) in [
        (urdf, true),
        (0.5 * urdf, true),
        (0.0, true),
        (urdf + 0.01, false),
        (100.0, false),
    ] {
        let got = check_set(&arm(), &p, "velocity_limit", &ParamValue::Double(v));
        assert_eq!(got.is_ok(), ok, "velocity_limit {v}: {:?}", got.err());
        if let Err(e) = got {
            assert!(e.contains("velocity_limit") && e.contains("URDF"), "{e}");
        }
    }
}

#[test]
fn the_sampled_search_is_bounded_by_the_arm_s_length() {
    let mut p = Params::node_default();
    p.set("closest_point", ParamValue::String("sampled".into()))
        .unwrap();
    // 8 m of links at 0.1 mm: 80,000 samples per obstacle.
    let e = check_set(&arm(), &p, "closest_point_dx", &ParamValue::Double(1e-4));
    assert!(e.is_err_and(|e| e.contains("closest_point_dx") && e.contains("4096")));
    assert!(check_set(&arm(), &p, "closest_point_dx", &ParamValue::Double(0.002)).is_ok());
}

#[test]
fn the_node_starts_only_inside_the_joint_limits() {
    let mut q = crate::study_start_pose();
    q[2] = 3.3; // beyond joint 3's +π
    let mut p = Params::node_default();
    p.set("initial_positions", ParamValue::DoubleArray(q))
        .unwrap();
    let e = ControlLoop::new(arm(), &p).err().map(|e| e.to_string());
    assert!(
        e.as_deref()
            .is_some_and(|e| e.contains("initial_positions") && e.contains("joint3")),
        "{e:?}"
    );
}
