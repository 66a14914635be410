//! URDF generation and loading: round trips, the committed `urdf/arm8r.urdf`, and every
//! rejection naming the offending joint or link.
//!
//! Regenerate the committed file with `ARM8R_BLESS=1 cargo test --test urdf`.

use arm8r::{generate_urdf, load_urdf, parse_urdf, ArmModel, JointLimits};
use proptest::prelude::*;

const COMMITTED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/arm8r.urdf");

fn default_arm() -> ArmModel {
    ArmModel::uniform(8, 1.0, 1.5).unwrap()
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
fn committed_urdf_matches_the_generator() {
    let generated = generate_urdf(&default_arm());
    if std::env::var_os("ARM8R_BLESS").is_some() {
        std::fs::write(COMMITTED, &generated).unwrap();
    }
    let committed = std::fs::read_to_string(COMMITTED).unwrap();
    assert!(
        committed == generated,
        "urdf/arm8r.urdf is stale: ARM8R_BLESS=1 cargo test --test urdf"
    );
    assert_eq!(load_urdf(COMMITTED).unwrap(), default_arm());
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
