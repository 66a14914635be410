//! URDF generation and loading: round trips, the committed `urdf/arm8r.urdf`, and every
//! rejection naming the offending joint or link.
//!
//! Regenerate the committed files (urdf/arm8r.urdf, config/joint_limits.yaml) with
//! `ARM8R_BLESS=1 cargo test --test urdf`; docs/arm.md's table is `arm8r urdf --summary`.

use arm8r::{
    generate_urdf, load_urdf, parse_urdf, ArmDesign, ArmModel, DesignAcceleration, DesignedArm,
    JointLimits,
};
use proptest::prelude::*;

const COMMITTED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/arm8r.urdf");
const JOINT_LIMITS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/config/joint_limits.yaml");
const ARM_PAGE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/arm.md");

fn designed() -> DesignedArm {
    ArmDesign::default().build().unwrap()
}

fn default_arm() -> ArmModel {
    designed().arm
}

/// Writes `text` to `path` under ARM8R_BLESS, then demands the file holds it.
#[track_caller]
fn committed_file_is(path: &str, text: &str, regenerate: &str) {
    if std::env::var_os("ARM8R_BLESS").is_some() {
        std::fs::write(path, text).unwrap();
    }
    let committed = std::fs::read_to_string(path).unwrap();
    assert!(
        committed == text,
        "{path} is stale ({regenerate}): ARM8R_BLESS=1 cargo test --test urdf"
    );
}

/// The generated URDF of a 3-joint arm with links 1, 2, 3 m.
fn three() -> String {
    let arm = ArmModel::new(vec![1.0, 2.0, 3.0], vec![JointLimits::default(); 3]).unwrap();
    generate_urdf(&arm)
}

/// `text` with `from` replaced by `to` inside the `<joint name="joint">` element only.
fn edit_joint(text: &str, joint: &str, from: &str, to: &str) -> String {
    let start = text.find(&format!(r#"<joint name="{joint}""#)).unwrap();
    let end = start + text[start..].find("</joint>").unwrap();
    let block = &text[start..end];
    assert!(block.contains(from), "{from:?} not in joint {joint}");
    format!(
        "{}{}{}",
        &text[..start],
        block.replacen(from, to, 1),
        &text[end..]
    )
}

/// `text` with extra elements before `</robot>`.
fn add(text: &str, extra: &str) -> String {
    text.replace("</robot>", &format!("{extra}\n</robot>"))
}

/// Asserts parsing fails with a message containing every one of `needles`.
#[track_caller]
fn rejects(text: &str, needles: &[&str]) {
    let err = parse_urdf(text, "test.urdf").expect_err("should be rejected");
    let msg = err.to_string();
    assert!(msg.starts_with("URDF test.urdf: "), "{msg}");
    for needle in needles {
        assert!(msg.contains(needle), "{needle:?} not in: {msg}");
    }
}

#[test]
fn committed_urdf_and_joint_limits_match_the_generator() {
    let d = designed();
    committed_file_is(COMMITTED, &d.urdf(), "arm8r urdf");
    committed_file_is(
        JOINT_LIMITS,
        &d.joint_limits_yaml(),
        "arm8r urdf --joint-limits",
    );
    assert_eq!(load_urdf(COMMITTED).unwrap(), default_arm());
    // Kinematically still the uniform arm every comparison and study figure was made with.
    let uniform = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    let kinematics = |a: &ArmModel| {
        let l: Vec<_> = a
            .limits
            .iter()
            .map(|l| (l.lower, l.upper, l.velocity))
            .collect();
        (a.link_lengths.clone(), a.joint_names.clone(), l)
    };
    assert_eq!(kinematics(&default_arm()), kinematics(&uniform));
}

#[test]
fn the_arm_page_states_the_generated_figures() {
    let page = std::fs::read_to_string(ARM_PAGE).unwrap();
    let summary = designed().summary_markdown();
    assert!(
        page.contains(&summary),
        "docs/arm.md's arm table differs from `arm8r urdf --summary`; paste it in:\n{summary}"
    );
}

#[test]
fn the_joint_limits_file_is_a_parameter_file_with_every_joint() {
    let text = std::fs::read_to_string(JOINT_LIMITS).unwrap();
    let yaml: yaml_serde::Value = yaml_serde::from_str(&text).unwrap();
    let params = &yaml["/**"]["ros__parameters"];
    let d = designed();
    for (name, &a) in d.arm.joint_names.iter().zip(&d.acceleration_limits) {
        let joint = &params["joint_limits"][name.as_str()];
        assert_eq!(
            joint["has_acceleration_limits"].as_bool(),
            Some(true),
            "{name}"
        );
        assert_eq!(joint["max_acceleration"].as_f64(), Some(a), "{name}");
    }
    let smallest = d
        .acceleration_limits
        .iter()
        .copied()
        .fold(f64::MAX, f64::min);
    assert_eq!(params["acceleration_limit"].as_f64(), Some(smallest));
}

#[test]
fn the_node_defaults_declare_the_limits_the_urdf_is_sized_for() {
    // config/default.yaml (the node's defaults) carries the same joint_limits section, so
    // the node commands exactly the accelerations the URDF's efforts were sized for.
    // So does the comparison's tuning (config/compare.yaml, with the `cli` feature).
    let d = designed();
    let tables = [
        arm8r::Params::node_default(),
        #[cfg(feature = "cli")]
        arm8r::compare::compare_params(arm8r::ControllerKind::Tprr).unwrap(),
    ];
    for settings in tables.iter().map(|p| p.settings()) {
        let limits = settings
            .pipeline
            .acceleration_limits
            .resolve(&d.arm)
            .unwrap()
            .expect("acceleration is limited");
        assert_eq!(limits, d.acceleration_limits);
    }
}

/// τ = M(q)·q̈ for q̈ = the limits with the signs of `signs` (bit k: joint k negative).
fn torque(d: &DesignedArm, q: &[f64], signs: u32) -> Vec<f64> {
    let acc: Vec<f64> = (0..d.arm.dof())
        .map(|k| {
            let s = if signs >> k & 1 == 1 { -1.0 } else { 1.0 };
            s * d.acceleration_limits[k]
        })
        .collect();
    let m = d.mass_matrix(q);
    (0..d.arm.dof())
        .map(|j| (0..d.arm.dof()).map(|k| m[(j, k)] * acc[k]).sum())
        .collect()
}

/// Every joint reaches its acceleration limit stretched out with every other joint at its
/// own, in every combination of signs, within effort / margin; and the efforts are not
/// larger than that needs (all positive: the sizing case is attained).
#[test]
fn every_joint_reaches_its_limit_with_every_joint_accelerating() {
    let d = designed();
    let stretched = [0.0; 8];
    let mut peak = [0.0f64; 8];
    for signs in 0..256 {
        for (j, t) in torque(&d, &stretched, signs).into_iter().enumerate() {
            let reserve = d.arm.limits[j].effort / d.effort_margin;
            assert!(
                t.abs() <= reserve,
                "joint {j}, signs {signs:b}: {t} > {reserve}"
            );
            peak[j] = peak[j].max(t.abs());
        }
    }
    for (j, lim) in d.arm.limits.iter().enumerate() {
        // Rounded up to 3 digits: at most 1 % above margin × the worst case.
        assert!(lim.effort <= 1.01 * d.effort_margin * peak[j], "joint {j}");
    }
    // The lightweight arm of the issue: 12 kg, inner joints slower than outer ones.
    assert_eq!(d.total_mass(), 12.0);
    assert!(d.acceleration_limits.windows(2).all(|w| w[0] < w[1]));
}

proptest! {
    /// Stretched out is the worst pose: no entry of M(q) is larger in size than M(0)'s, so
    /// the efforts hold at every pose (velocity-product torques aside).
    #[test]
    fn stretched_out_bounds_the_inertia_at_every_pose(
        q in prop::collection::vec(-std::f64::consts::PI..std::f64::consts::PI, 8),
        signs in 0u32..256,
    ) {
        let d = designed();
        let (m0, m) = (d.mass_matrix(&[0.0; 8]), d.mass_matrix(&q));
        for j in 0..8 {
            for k in 0..8 {
                prop_assert!(m[(j, k)].abs() <= m0[(j, k)] + 1e-9, "M[{j},{k}] at {q:?}");
            }
            prop_assert!(m[(j, j)] > 0.0);
        }
        for (j, t) in torque(&d, &q, signs).into_iter().enumerate() {
            prop_assert!(t.abs() <= d.arm.limits[j].effort / d.effort_margin);
        }
    }
}

#[test]
fn the_urdf_carries_the_designed_masses_and_efforts() {
    let design = ArmDesign {
        link_lengths: vec![0.5, 2.0, 1.0],
        velocity_limit: 0.8,
        density: 3.0,
        acceleration: DesignAcceleration::PerJoint(vec![1.0, 2.0, 4.0]),
        effort_margin: 1.5,
    };
    let d = design.build().unwrap();
    let robot = urdf_rs::read_from_string(&d.urdf()).unwrap();
    for (i, want) in d.links.iter().enumerate() {
        let link = robot
            .links
            .iter()
            .find(|l| l.name == format!("link{}", i + 1))
            .unwrap();
        let got = &link.inertial;
        assert_eq!(got.mass.value, want.mass);
        assert_eq!(got.mass.value, 3.0 * design.link_lengths[i]);
        assert_eq!(got.origin.xyz[0], want.com_x);
        assert_eq!((got.inertia.ixx, got.inertia.izz), (want.ixx, want.izz));
    }
    let back = parse_urdf(&d.urdf(), "t").unwrap();
    assert_eq!(back, d.arm);
    let figures = d.joint_figures();
    for (lim, f) in back.limits.iter().zip(&figures) {
        assert!(
            lim.effort >= 1.5 * f.worst_case_torque && lim.effort <= 1.515 * f.worst_case_torque
        );
        assert_eq!(lim.velocity, 0.8);
    }
    assert!(d.urdf().contains("limits 1, 2, 4 rad/s2"));
}

#[test]
fn bad_designs_name_the_flag() {
    let base = ArmDesign::default;
    for (design, flag) in [
        (
            ArmDesign {
                density: 0.0,
                ..base()
            },
            "--density",
        ),
        (
            ArmDesign {
                density: f64::NAN,
                ..base()
            },
            "--density",
        ),
        (
            ArmDesign {
                effort_margin: 0.9,
                ..base()
            },
            "--effort-margin",
        ),
        (
            ArmDesign {
                acceleration: DesignAcceleration::ToolProfile(-1.0),
                ..base()
            },
            "--tool-acceleration",
        ),
        (
            ArmDesign {
                acceleration: DesignAcceleration::PerJoint(vec![1.0; 3]),
                ..base()
            },
            "--acceleration-limit",
        ),
        (
            ArmDesign {
                acceleration: DesignAcceleration::PerJoint(vec![f64::INFINITY; 8]),
                ..base()
            },
            "--acceleration-limit",
        ),
    ] {
        let err = design.build().unwrap_err();
        assert_eq!(err.subject(), Some(flag), "{err}");
    }
}

// The binary is a stub without its features (src/main.rs).
#[cfg(all(feature = "node", feature = "cli"))]
#[test]
fn the_urdf_command_prints_the_design_its_flags_describe() {
    let run = |args: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_arm8r"))
            .args(args)
            .output()
            .unwrap();
        (
            out.status.success(),
            String::from_utf8(out.stdout).unwrap(),
            String::from_utf8(out.stderr).unwrap(),
        )
    };
    let (ok, text, _) = run(&["urdf", "--summary"]);
    assert!(ok);
    assert_eq!(text, designed().summary_markdown());
    let (ok, text, _) = run(&["urdf", "--joint-limits"]);
    assert!(ok);
    assert_eq!(text, designed().joint_limits_yaml());
    // One --acceleration-limit is every joint's; a list gives one each.
    let (ok, text, _) = run(&[
        "urdf",
        "--dof",
        "3",
        "--acceleration-limit",
        "2",
        "--density",
        "2",
        "--joint-limits",
    ]);
    assert!(ok);
    assert_eq!(text.matches("max_acceleration: 2\n").count(), 3, "{text}");
    let (ok, text, _) = run(&["urdf", "--dof", "2", "--acceleration-limit", "1,3"]);
    assert!(ok);
    let d = ArmDesign {
        link_lengths: vec![1.0; 2],
        density: arm8r::DEFAULT_DENSITY,
        acceleration: DesignAcceleration::PerJoint(vec![1.0, 3.0]),
        ..ArmDesign::default()
    };
    assert_eq!(text, d.build().unwrap().urdf());
    let (ok, _, err) = run(&["urdf", "--dof", "3", "--acceleration-limit", "1,2"]);
    assert!(
        !ok && err.contains("--acceleration-limit") && err.contains("2 values for 3 joints"),
        "{err}"
    );
    let (ok, _, err) = run(&[
        "urdf",
        "--acceleration-limit",
        "1",
        "--tool-acceleration",
        "3",
    ]);
    assert!(!ok && err.contains("cannot be used with"), "{err}");
}

#[test]
fn missing_file_names_the_path() {
    let err = load_urdf("/nonexistent/dir/arm.urdf").unwrap_err();
    assert_eq!(err.subject(), Some("/nonexistent/dir/arm.urdf"));
    assert!(
        err.to_string().contains("/nonexistent/dir/arm.urdf"),
        "{err}"
    );
}

proptest! {
    #[test]
    fn generate_then_parse_gives_the_same_arm(
        joints in prop::collection::vec(
            (1e-3f64..10.0, -4.0f64..0.0, 1e-6f64..4.0, 1e-3f64..10.0, 0.0f64..100.0),
            2..=20,
        )
    ) {
        let lengths = joints.iter().map(|j| j.0).collect();
        let limits = joints
            .iter()
            .map(|&(_, lower, upper, velocity, effort)| JointLimits { lower, upper, velocity, effort })
            .collect();
        let arm = ArmModel::new(lengths, limits).unwrap();
        prop_assert_eq!(parse_urdf(&generate_urdf(&arm), "prop").unwrap(), arm);
    }
}

#[test]
fn rejects_joint_types_other_than_revolute() {
    for ty in ["prismatic", "continuous", "planar", "floating"] {
        let text = edit_joint(
            &three(),
            "joint2",
            r#"type="revolute""#,
            &format!(r#"type="{ty}""#),
        );
        rejects(&text, &["'joint2'", &format!("is {ty}"), "only revolute"]);
    }
}

#[test]
fn rejects_a_fixed_joint_in_the_middle() {
    let text = edit_joint(&three(), "joint2", r#"type="revolute""#, r#"type="fixed""#);
    rejects(&text, &["'joint2'", "fixed", "not the last joint"]);
}

#[test]
fn rejects_axes_other_than_plus_z() {
    for axis in ["0 0 -1", "0 1 0", "0 0.001 1"] {
        let text = edit_joint(&three(), "joint3", "0 0 1", axis);
        rejects(&text, &["'joint3'", "axis", "not +z"]);
    }
    let text = edit_joint(&three(), "joint1", r#"<axis xyz="0 0 1"/>"#, "");
    rejects(&text, &["'joint1'", "axis is (1 0 0)"]);
}

#[test]
fn rejects_offsets_and_rotations() {
    let text = edit_joint(&three(), "joint2", r#"xyz="1 0 0""#, r#"xyz="1 0.1 0""#);
    rejects(&text, &["'joint2'", "y or z offset"]);
    let text = edit_joint(
        &three(),
        "tool0_joint",
        r#"xyz="3 0 0""#,
        r#"xyz="3 0 -0.2""#,
    );
    rejects(&text, &["'tool0_joint'", "y or z offset"]);
    let text = edit_joint(&three(), "joint3", r#"rpy="0 0 0""#, r#"rpy="0 0 0.1""#);
    rejects(&text, &["'joint3'", "rotated", "rpy = 0 0 0.1"]);
    let text = edit_joint(&three(), "joint1", r#"xyz="0 0 0""#, r#"xyz="0.5 0 0""#);
    rejects(
        &text,
        &["'joint1'", "not at the origin of the root link 'base_link'"],
    );
}

#[test]
fn rejects_non_positive_lengths() {
    let text = edit_joint(&three(), "joint3", r#"xyz="2 0 0""#, r#"xyz="0 0 0""#);
    rejects(
        &text,
        &["link 'link2'", "length 0", "'joint3'", "must be positive"],
    );
    let text = edit_joint(
        &three(),
        "tool0_joint",
        r#"xyz="3 0 0""#,
        r#"xyz="-0.5 0 0""#,
    );
    rejects(&text, &["link 'link3'", "length -0.5", "'tool0_joint'"]);
}

#[test]
fn rejects_bad_limits() {
    let text = edit_joint(
        &three(),
        "joint2",
        r#"upper="3.141592653589793""#,
        r#"upper="-3.2""#,
    );
    rejects(&text, &["'joint2'", "lower < upper"]);
    let text = edit_joint(&three(), "joint3", r#"velocity="1.5""#, r#"velocity="0""#);
    rejects(&text, &["'joint3'", "velocity limit is 0", "positive"]);
    let text = edit_joint(&three(), "joint1", r#"velocity="1.5""#, r#"velocity="-1""#);
    rejects(&text, &["'joint1'", "velocity limit is -1"]);
    let start = three().find("    <limit").unwrap();
    let mut text = three();
    text.replace_range(start..start + text[start..].find('\n').unwrap(), "");
    rejects(&text, &["'joint1'", "has no <limit>"]);
}

#[test]
fn rejects_branches_cycles_and_dangling_names() {
    let spur = r#"<link name="spur"/><joint name="extra" type="revolute"><parent link="link2"/><child link="spur"/></joint>"#;
    rejects(
        &add(&three(), spur),
        &[
            "link 'link2'",
            "2 child joints",
            "joint3, extra",
            "branches",
        ],
    );
    let back = r#"<joint name="back" type="revolute"><parent link="tool0"/><child link="base_link"/></joint>"#;
    rejects(&add(&three(), back), &["no root link", "cycle"]);
    let ring = r#"<link name="a"/><link name="b"/>
      <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
      <joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint>"#;
    rejects(
        &add(&three(), ring),
        &[
            "links a, b",
            "not connected to the root link 'base_link'",
            "cycle",
        ],
    );
    let twice = r#"<joint name="twice" type="revolute"><parent link="link1"/><child link="link3"/></joint>"#;
    rejects(
        &add(&three(), twice),
        &["link 'link3'", "child of two joints", "'joint3'", "'twice'"],
    );
    rejects(
        &add(&three(), r#"<link name="island"/>"#),
        &["2 root links", "island"],
    );
    let text = edit_joint(
        &three(),
        "joint2",
        r#"<child link="link2"/>"#,
        r#"<child link="nowhere"/>"#,
    );
    rejects(
        &text,
        &["joint 'joint2'", "child link 'nowhere' is not defined"],
    );
    rejects(
        &add(&three(), r#"<link name="link2"/>"#),
        &["link 'link2'", "defined twice"],
    );
}

#[test]
fn rejects_too_few_joints_and_a_missing_tool_joint() {
    let robot = |body: &str| format!(r#"<robot name="r"><link name="base"/>{body}</robot>"#);
    let rev = |name: &str, parent: &str, child: &str, x: f64| {
        format!(
            r#"<link name="{child}"/><joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>
               <origin xyz="{x} 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1"/></joint>"#
        )
    };
    let fixed = r#"<link name="tip"/><joint name="tool" type="fixed"><parent link="l1"/><child link="tip"/>
                   <origin xyz="1 0 0"/></joint>"#;
    rejects(&robot(""), &["no revolute joints"]);
    rejects(
        &robot(&rev("j1", "base", "l1", 0.0).replace("revolute", "fixed")),
        &["no revolute joints"],
    );
    rejects(
        &robot(&(rev("j1", "base", "l1", 0.0) + fixed)),
        &["only one revolute joint ('j1')", "at least 2"],
    );
    let two = rev("j1", "base", "l0", 0.0) + &rev("j2", "l0", "l1", 0.5);
    assert_eq!(
        parse_urdf(&robot(&(two.clone() + fixed)), "t")
            .unwrap()
            .link_lengths,
        [0.5, 1.0]
    );
    rejects(
        &robot(&two),
        &[
            "last revolute joint 'j2'",
            "no fixed tool joint",
            "link 'l1'",
        ],
    );
    // Without the tool joint (and the tool link it led to).
    let mut text = three();
    for (start, end) in [
        (r#"<joint name="tool0_joint""#, "</joint>"),
        (r#"<link name="tool0""#, "</link>"),
    ] {
        let from = text.find(start).unwrap();
        let to = from + text[from..].find(end).unwrap() + end.len();
        text.replace_range(from..to, "");
    }
    rejects(&text, &["'joint3'", "no fixed tool joint", "'link3'"]);
}

#[test]
fn rejects_invalid_xml() {
    rejects("<robot name=\"r\"><link name=\"a\">", &["not a valid URDF"]);
    assert_eq!(
        parse_urdf("<robot", "broken.urdf").unwrap_err().subject(),
        Some("broken.urdf")
    );
}

#[test]
fn awkward_numbers_and_custom_names_round_trip() {
    let mut arm = ArmModel::new(
        vec![0.1, 1.0 / 3.0, 1e-7, 123456.789],
        vec![JointLimits::default(); 4],
    )
    .unwrap();
    arm.limits[1] = JointLimits {
        lower: -0.1 - 0.2,
        upper: 2f64.sqrt(),
        velocity: 1e-3,
        effort: 0.0,
    };
    arm.joint_names = vec![
        "shoulder".into(),
        "elbow<&>\"'".into(),
        "wrist".into(),
        "j4".into(),
    ];
    (arm.base_frame, arm.tool_frame) = ("world".into(), "gripper".into());
    let text = generate_urdf(&arm);
    assert_eq!(text, generate_urdf(&arm), "deterministic");
    assert!(text.contains(r#"<joint name="gripper_joint" type="fixed">"#));
    assert_eq!(parse_urdf(&text, "t").unwrap(), arm);
}
