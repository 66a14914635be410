//! The shared state through the parameter services that change it.

use std::sync::{Arc, Mutex};

use crate::rcl::param_services::ParamBackend;
use nalgebra::Vector2;

use super::*;
use crate::node::params::NodeParams;
use crate::{ArmModel, ParamValue, MAX_OBSTACLES};

#[test]
fn warnings_are_limited_by_count_and_by_bytes() {
    let t0 = Instant::now();
    let mut l = WarnLimiter::new(Duration::from_secs(1), 5, 3000);
    let short: Vec<bool> = (0..7)
        .map(|_| l.warn_at("/a", &"bad", t0).is_some())
        .collect();
    assert_eq!(short, [true, true, true, true, true, false, false]);
    // Long lines are cut, and the byte budget stops them before the count does.
    let long = "x".repeat(100_000);
    let lines: Vec<String> = (0..5).filter_map(|_| l.warn_at("/b", &long, t0)).collect();
    assert_eq!(lines.len(), 1, "3000 bytes hold one cut line of ~2060");
    assert!(
        lines[0].len() < 2100 && lines[0].ends_with("(100004 bytes)"),
        "{}",
        lines[0]
    );
    // A new window starts afresh.
    let t1 = t0 + Duration::from_millis(1500);
    assert!(l.warn_at("/b", &"again", t1).is_some());
    assert!(l.warn_at("/a", &"again", t1).is_some());
}

#[test]
fn an_influence_change_does_not_bring_back_deleted_configured_obstacles() {
    let p = Params::node_default();
    assert_eq!(p.settings().obstacles.len(), 1);
    let shared = Arc::new(Mutex::new(Shared::new(p)));
    let arm = Arc::new(ArmModel::default_arm());
    shared.lock().unwrap().obstacles.clear_ns(crate::CONFIG_NS);
    let backend = NodeParams::new(arm, shared.clone());
    let set = |name: &str, v: ParamValue| backend.set_atomically(&[(name.to_string(), v)]);
    set("influence_radius", ParamValue::Double(0.45)).unwrap();
    let s = shared.lock().unwrap();
    assert!(s.obstacles.is_empty(), "{:?}", s.obstacles);
    assert_eq!(s.params.settings().influence_radius, 0.45);
}

#[test]
fn a_config_set_that_needs_room_taken_by_the_topics_is_refused() {
    let mut p = Params::node_default();
    p.set("obstacles", ParamValue::DoubleArray(vec![])).unwrap();
    let shared = Arc::new(Mutex::new(Shared::new(p)));
    let arm = Arc::new(ArmModel::default_arm());
    for id in 0..60 {
        let at = Vector2::new(id as f64, 6.0);
        let mut s = shared.lock().unwrap();
        s.obstacles.upsert("user", id, at, 0.1, None).unwrap();
    }
    let ten = ParamValue::DoubleArray((0..10).flat_map(|i| [i as f64, -3.0, 0.1]).collect());
    let backend = NodeParams::new(arm.clone(), shared.clone());
    let set = |name: &str, v: ParamValue| backend.set_atomically(&[(name.to_string(), v)]);
    let e = set("obstacles", ten);
    assert!(e.as_ref().is_err_and(|e| e.contains("64")), "{e:?}");
    let s = shared.lock().unwrap();
    assert_eq!(s.obstacles.len(), 60, "the topics' obstacles stay");
    assert_eq!(
        s.params.get("obstacles"),
        Some(&ParamValue::DoubleArray(vec![]))
    );
    assert!(s.pending.is_none());
    drop(s);
    let four = ParamValue::DoubleArray((0..4).flat_map(|i| [i as f64, -3.0, 0.1]).collect());
    set("obstacles", four).unwrap();
    assert_eq!(shared.lock().unwrap().obstacles.len(), MAX_OBSTACLES);
}
