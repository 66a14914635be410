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

/// README's interface table: from its header row to the first line that is not a row.
#[cfg(feature = "node")]
fn readme_interface_table(text: &str) -> String {
    let mut table = String::new();
    let rows = text
        .lines()
        .skip_while(|l| !l.starts_with("| topic | type | QoS | direction | notes |"))
        .take_while(|l| l.starts_with('|'));
    for l in rows {
        table.push_str(l);
        table.push('\n');
    }
    table
}

#[cfg(feature = "node")]
#[test]
fn the_interface_table_is_what_the_node_declares() {
    use arm8r::node::interface::{markdown_table, TopicName, TOPICS};
    let readme = readme_interface_table(&readme());
    let generated = markdown_table();
    assert!(
        readme == generated,
        "README's interface table differs from `cargo run --example interface_table`; \
         paste its output into README.md.\n--- README\n{readme}--- generated\n{generated}"
    );
    for t in &TOPICS {
        if let TopicName::Fixed(name) = t.name {
            assert!(
                readme.contains(&format!("| `{name}` | {} |", t.type_name())),
                "{name}"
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
        StatusCode::InCollision,
        StatusCode::SafetyModified,
        StatusCode::SafetyLimited,
        StatusCode::NoSafeMotion,
        StatusCode::Stuck,
        StatusCode::LinkSpeedLimited,
        StatusCode::FollowingBackup,
        StatusCode::NoCertifiedBackup,
    ] {
        let row = format!("| {} | {} |", code.code(), code.text());
        assert!(text.contains(&row), "README lacks the status row {row}");
    }
}

/// Every relative link of README.md and docs/**.md names a file of the repository, none
/// outside it (the clone is all a reader has).
#[test]
fn links_stay_inside_the_repository() {
    let root = common::root().canonicalize().unwrap();
    let mut pages = vec![root.join("README.md")];
    let mut dirs = vec![root.join("docs")];
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().is_some_and(|e| e == "md") {
                pages.push(path);
            }
        }
    }
    let mut checked = 0;
    for page in &pages {
        let text = std::fs::read_to_string(page).unwrap();
        for (i, _) in text.match_indices("](") {
            let target: String = text[i + 2..]
                .chars()
                .take_while(|c| !matches!(c, ')' | '#' | ' '))
                .collect();
            if target.is_empty() || target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            let path = page.parent().unwrap().join(&target);
            let resolved = path
                .canonicalize()
                .unwrap_or_else(|_| panic!("{}: link '{target}' names no file", page.display()));
            assert!(
                resolved.starts_with(&root),
                "{}: link '{target}' points outside the repository",
                page.display()
            );
            checked += 1;
        }
    }
    assert!(checked > 10, "only {checked} links found");
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    assert!(
        !readme.contains("../shared"),
        "README points outside the clone"
    );
}
