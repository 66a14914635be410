//! Helpers shared by the integration tests.
#![allow(dead_code)]

use arm8r::{simulate, ArmModel, ParamValue, Params, Pipeline, Scenario, SimOptions, SimRun};

pub fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The built-in default arm (the committed urdf/arm8r.urdf).
pub fn default_arm() -> ArmModel {
    ArmModel::default_arm()
}

pub fn preset(name: &str) -> Params {
    Params::from_yaml_file(&root().join("config").join(name)).expect("preset loads")
}

pub fn with(mut p: Params, changes: &[(&str, ParamValue)]) -> Params {
    p.set_many(changes.iter().map(|(k, v)| (k.to_string(), v.clone())))
        .expect("valid override");
    p
}

pub fn run(params: &Params, record: bool) -> SimRun {
    let arm = default_arm();
    let s = params.settings();
    let scenario = Scenario::from_settings(&arm, s).expect("valid scenario");
    let mut pipeline = Pipeline::new(&arm, &s.pipeline).expect("pipeline builds");
    simulate(
        &arm,
        &mut pipeline,
        &scenario,
        SimOptions::from_settings(s, record),
    )
}
