//! The `arm8r` command as a user runs it.

mod common;

use std::process::Command;

fn arm8r(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_arm8r"))
        .args(args)
        .current_dir(common::root())
        .output()
        .expect("arm8r runs")
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("arm8r-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn urdf_subcommand_prints_the_committed_default() {
    let out = arm8r(&["urdf"]);
    assert!(out.status.success());
    let committed = std::fs::read_to_string(common::root().join("urdf/arm8r.urdf")).unwrap();
    assert_eq!(String::from_utf8(out.stdout).unwrap(), committed);
    let out = arm8r(&["urdf", "--dof", "3", "--link-lengths", "0.5,1,2"]);
    let arm = arm8r::parse_urdf(&String::from_utf8(out.stdout).unwrap(), "stdout").unwrap();
    assert_eq!(arm.link_lengths, vec![0.5, 1.0, 2.0]);
}

#[test]
fn simulate_writes_summary_json_csv_and_pictures() {
    let (json, csv, svg, gif) = (tmp("s.json"), tmp("s.csv"), tmp("s.svg"), tmp("s.gif"));
    let out = arm8r(&[
        "simulate",
        "--config",
        "config/seed_apf.yaml",
        "--json",
        json.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--svg",
        svg.to_str().unwrap(),
        "--gif",
        gif.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(
        stdout.contains("converged") && stdout.contains("min clearance"),
        "{stdout}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for key in [
        "controller",
        "converged",
        "steps",
        "final_error",
        "min_clearance",
        "final_clearance",
        "max_dq_norm",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["controller"], "apf");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "step,t,q1,q2,q3,q4,q5,q6,q7,q8,ee_x,ee_y,cp_x,cp_y,clearance,error,swept_clearance,status"
    );
    // One row per step, then the final configuration (no swept clearance, no status).
    let rows: Vec<&str> = lines.collect();
    let steps = v["steps"].as_u64().unwrap() as usize;
    assert_eq!(rows.len(), steps + 1);
    let last: Vec<&str> = rows[steps].split(',').collect();
    assert_eq!(last[0], steps.to_string());
    assert!(
        last[last.len() - 2].is_empty() && last[last.len() - 1].is_empty(),
        "{last:?}"
    );
    let error: f64 = last[last.len() - 3].parse().unwrap();
    assert!((error - v["final_error"].as_f64().unwrap()).abs() < 1e-12);
    assert_eq!(v["outcome"], "reached");
    assert!(v["scenario"]["q0"].as_array().unwrap().len() == 8);
    assert!(
        std::fs::read_to_string(&svg).unwrap().starts_with("<?xml")
            || std::fs::read_to_string(&svg).unwrap().starts_with("<svg")
    );
    assert!(std::fs::read(&gif).unwrap().starts_with(b"GIF89a"));
}

#[test]
fn simulate_flags_override_the_configuration() {
    let json = tmp("o.json");
    let out = arm8r(&[
        "simulate",
        "--controller",
        "tprr_sr",
        "--goal",
        "2,-1",
        "--obstacle",
        "1.5,0.5,0.1",
        "--obstacle",
        "-1,1",
        "--q0",
        "10,20,30,0,0,0,0,0",
        "--eps",
        "0.001",
        "--max-steps",
        "3000",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["controller"], "tprr_sr");
    assert!(v["final_error"].as_f64().unwrap() < 0.001 || !v["converged"].as_bool().unwrap());
}

#[test]
fn bad_input_is_refused_with_the_field_named() {
    let out = arm8r(&["simulate", "--goal", "nan,1"]);
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("goal"), "{err}");

    let bad = tmp("bad.yaml");
    std::fs::write(
        &bad,
        "arm8r:\n  ros__parameters:\n    tprr:\n      alpha9: 1.0\n",
    )
    .unwrap();
    let out = arm8r(&["simulate", "--config", bad.to_str().unwrap()]);
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(!out.status.success());
    assert!(
        err.contains("bad.yaml") && err.contains("tprr.alpha9"),
        "{err}"
    );

    let out = arm8r(&["simulate", "--q0", "0,0,0"]);
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        !out.status.success() && err.contains("initial_positions"),
        "{err}"
    );
}

#[test]
fn unreachable_goal_warns_and_still_runs() {
    let out = arm8r(&["simulate", "--goal", "30,0", "--max-steps", "200"]);
    assert!(out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("warning") && err.contains("reach"), "{err}");
}

#[test]
fn reproduce_prints_both_tables_with_the_papers_figures() {
    let out = arm8r(&["reproduce", "--perturbations", "3"]);
    assert!(out.status.success());
    let s = String::from_utf8(out.stdout).unwrap();
    assert!(
        s.contains("Table 2: TPRR") && s.contains("Table 3: APF"),
        "{s}"
    );
    // The paper's figures are printed beside ours, each table in its own count: Table 2
    // trial 1 as the index of the first configuration within ε, Table 3 trial 1 in loop
    // iterations.
    let line = |table: &str, n: &str| {
        let from = s.find(table).unwrap();
        s[from..]
            .lines()
            .find(|l| l.starts_with(n))
            .unwrap()
            .to_string()
    };
    assert!(line("Table 2", "1 ").contains("145 | 145 "), "{s}");
    assert!(line("Table 3", "1 ").contains("258 | 258 "), "{s}");
    // Trial 3.6's count is a measured range, marked as decided by rounding.
    let t36 = line("Table 3", "6 ");
    assert!(t36.contains("inf | ≈"), "{t36}");
    assert!(s.contains("rounding-chaotic"), "{s}");
}

fn json_of(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn simulate_scene_reproduces_the_comparisons_record_exactly() {
    let (cmp, csv) = (tmp("cmp.json"), tmp("cmp.csv"));
    let out = arm8r(&[
        "compare",
        "--scenes",
        "4",
        "--seed",
        "11",
        "--obstacles",
        "2",
        "--moving",
        "--json",
        cmp.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = json_of(&cmp);
    let records = report["records"].as_array().unwrap();
    assert_eq!(records.len(), 4 * 4);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 1 + 16);
    assert!(text.starts_with(arm8r::compare::RECORDS_CSV_HEADER));
    for record in [&records[3 * 4 + 3], &records[2 * 4]] {
        let (controller, scene) = (
            record["controller"].as_str().unwrap(),
            record["scene"].as_u64().unwrap(),
        );
        let sim = tmp(&format!("scene-{controller}-{scene}.json"));
        let out = arm8r(&[
            "simulate",
            "--scene",
            &format!("11:{scene}"),
            "--controller",
            controller,
            "--obstacles",
            "2",
            "--moving",
            "--json",
            sim.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let rerun = json_of(&sim);
        assert_eq!(&rerun["record"], record);
        // The scene is named in full: start, goal, every obstacle with its velocity.
        let scenario = &rerun["scenario"];
        assert_eq!(scenario["q0"].as_array().unwrap().len(), 8);
        assert_eq!(scenario["goal"].as_array().unwrap().len(), 2);
        for o in scenario["obstacles"].as_array().unwrap() {
            for key in ["center", "radius", "velocity", "influence"] {
                assert!(o.get(key).is_some(), "missing {key}: {o}");
            }
            assert!(
                o["velocity"][0].as_f64().unwrap() != 0.0
                    || o["velocity"][1].as_f64().unwrap() != 0.0
            );
        }
        assert_eq!(rerun["scene"]["avoidable"], record["avoidable"]);
    }
}

#[test]
fn a_scene_sets_its_own_start_goal_and_obstacles() {
    let out = arm8r(&["simulate", "--scene", "1:0", "--goal", "1,1"]);
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(!out.status.success() && err.contains("--goal"), "{err}");
    let out = arm8r(&["simulate", "--scene", "1"]);
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(!out.status.success() && err.contains("SEED:INDEX"), "{err}");
    let out = arm8r(&["compare", "--scenes", "1", "--filter", "sometimes"]);
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(!out.status.success() && err.contains("--filter"), "{err}");
}

#[test]
fn the_default_arm_is_built_in_and_other_urdfs_must_exist() {
    // From a directory without urdf/arm8r.urdf the default arm still loads (built in).
    let elsewhere = tmp("cwd");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_arm8r"))
            .args(args)
            .current_dir(&elsewhere)
            .output()
            .expect("arm8r runs")
    };
    let out = run(&["simulate", "--max-steps", "5"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let missing = elsewhere.join("other.yaml");
    std::fs::write(
        &missing,
        "arm8r:\n  ros__parameters:\n    urdf: urdf/other.urdf\n",
    )
    .unwrap();
    let out = run(&["simulate", "--config", missing.to_str().unwrap()]);
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("parameter 'urdf'") && err.contains("urdf/other.urdf"),
        "{err}"
    );
}

/// rcl's command line is parsed before clap: a bad ROS argument, a bad `-p` value or ROS
/// arguments given to a command other than the node are refused, naming what is wrong,
/// before the node joins any graph.
#[test]
fn ros_arguments_are_checked_and_named() {
    for (args, needles) in [
        (
            &["node", "--ros-args", "--frobnicate"][..],
            &["--frobnicate", "unknown ROS argument"][..],
        ),
        (
            &["--ros-args", "-r", "__ns:=relative"],
            &["__ns:=relative", "fully qualified"],
        ),
        (
            &["node", "--ros-args", "-p", "rate_hz:=-1.0"],
            &["-p rate_hz:=-1.0", "rate_hz"],
        ),
        (
            &["node", "--ros-args", "-p", "no_such:=1"],
            &["no_such", "unknown parameter"],
        ),
        (
            &["node", "--ros-args", "--params-file", "no/such.yaml"],
            &["no/such.yaml"],
        ),
        (&["node", "--ros-args", "--log-level", "loud"], &["loud"]),
        (
            &["simulate", "--ros-args", "-p", "eps:=0.1"],
            &["only apply to the node"],
        ),
    ] {
        let out = arm8r(args);
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        for n in needles {
            assert!(err.contains(n), "{args:?}: {err}");
        }
    }
}

/// Sizes from the command line are bounded: an error naming the flag, never an abort or a
/// run without end.
#[test]
fn huge_sizes_on_the_command_line_are_refused_naming_the_flag() {
    for (args, flag) in [
        (&["urdf", "--dof", "100000000000"][..], "--dof"),
        (&["urdf", "--dof", "0"][..], "--dof"),
        (
            &["urdf", "--dof", "2", "--link-lengths", "1,2,3"][..],
            "--link-lengths",
        ),
        (
            &["compare", "--scenes", "1", "--obstacles", "100000"][..],
            "--obstacles",
        ),
    ] {
        let out = arm8r(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?}: {err}");
        assert!(
            err.contains(flag) && err.contains("error"),
            "{args:?}: {err}"
        );
    }
    // The largest arm it writes is the largest the node reads back.
    let cap = arm8r::MAX_URDF_JOINTS.to_string();
    let out = arm8r(&["urdf", "--dof", &cap]);
    assert!(out.status.success());
    let written = String::from_utf8(out.stdout).unwrap();
    arm8r::parse_urdf(&written, "urdf --dof").expect("the node reads back what urdf writes");
    let over = (arm8r::MAX_URDF_JOINTS + 1).to_string();
    assert!(!arm8r(&["urdf", "--dof", &over]).status.success());
}
