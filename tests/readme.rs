//! README.md is the user's first page: it must name every parameter and status it serves.

mod common;

use arm8r::{Params, StatusCode};

fn readme() -> String {
    std::fs::read_to_string(common::root().join("README.md")).unwrap()
}

#[test]
fn every_parameter_is_documented_with_its_node_default() {
    let text = readme();
    let node = Params::node_default();
    for spec in Params::specs() {
        let row = text
            .lines()
            .find(|l| l.starts_with(&format!("| `{}` |", spec.name)))
            .unwrap_or_else(|| panic!("README has no row for parameter {}", spec.name));
        assert!(row.contains(spec.default.type_name()), "{row}");
        if let Some(arm8r::ParamValue::Double(d)) = node.get(spec.name) {
            assert!(
                row.contains(&format!("| {d} |")),
                "node default of {}: {row}",
                spec.name
            );
        }
    }
}

#[test]
fn every_status_code_is_documented() {
    let text = readme();
    for code in [
        StatusCode::Ok,
        StatusCode::GoalReached,
        StatusCode::UnreachableGoal,
        StatusCode::AvoidingObstacle,
        StatusCode::NearSingularity,
        StatusCode::JointLimit,
        StatusCode::VelocityLimited,
        StatusCode::StaleState,
        StatusCode::InvalidInput,
        StatusCode::SolverFailure,
        StatusCode::ClearanceAtRisk,
    ] {
        let row = format!("| {} | {} |", code.code(), code.text());
        assert!(text.contains(&row), "README lacks the status row {row}");
    }
}
