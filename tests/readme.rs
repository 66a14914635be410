//! README.md is the user's first page: it must name every parameter and status it serves.

mod common;

use arm8r::{Params, StatusCode};

fn readme() -> String {
    std::fs::read_to_string(common::root().join("README.md")).unwrap()
}

/// README's parameter table: from its header row to the first line that is not a row.
fn readme_parameter_table(text: &str) -> String {
    let mut lines = text
        .lines()
        .skip_while(|l| !l.starts_with("| name | type | unit | check |"));
    let mut table = String::new();
    for l in lines.by_ref().take_while(|l| l.starts_with('|')) {
        table.push_str(l);
        table.push('\n');
    }
    table
}

#[test]
fn the_parameter_table_is_the_generated_one() {
    let readme = readme_parameter_table(&readme());
    let generated = Params::markdown_table();
    assert!(
        readme == generated,
        "README's parameter table differs from `cargo run --example param_table`; \
         paste its output into README.md.\n--- README\n{readme}--- generated\n{generated}"
    );
    // Every declared parameter has its row, so the comparison above is not vacuous.
    for spec in Params::specs() {
        assert!(
            readme.contains(&format!("| `{}` |", spec.name)),
            "{}",
            spec.name
        );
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
