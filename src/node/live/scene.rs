//! The live view's messages, built from a [`LiveFrame`] (pure functions, no I/O): the
//! Foxglove `SceneUpdate` and `FrameTransforms`, and the JSON of the other channels.
//! Every number is finite: a non-finite one becomes JSON `null` (serde_json's rule) or is
//! left out of the scene.

use nalgebra::{Unit, UnitQuaternion, Vector2, Vector3 as V3};
use serde_json::{json, Value};

use foxglove::schemas::{
    Color, CubePrimitive, CylinderPrimitive, FrameTransform, FrameTransforms, LinePrimitive,
    Point3, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp, Vector3,
};

use super::LiveFrame;
use crate::{forward_kinematics, ArmModel, ArmPose};

/// Width drawn for links of zero half-width (the study's default arm) [m].
const MIN_DRAWN_WIDTH: f64 = 0.02;
/// Segments of an influence circle.
const CIRCLE_SEGMENTS: usize = 48;

/// One URDF joint as the transforms need it: parent and child frames, the joint's origin
/// and axis, and which of the arm's joints moves it (`None`: a fixed joint).
#[derive(Debug, Clone, PartialEq)]
pub struct ChainJoint {
    pub parent: String,
    pub child: String,
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
    pub axis: [f64; 3],
    pub index: Option<usize>,
}

/// What the encoder knows of the arm: the model, its URDF text and its joints.
#[derive(Debug, Clone)]
pub struct ArmInfo {
    pub arm: ArmModel,
    pub urdf: String,
    pub joints: Vec<ChainJoint>,
}

impl ArmInfo {
    /// The arm `arm` read from `urdf` (already accepted by the node: it parses). Joints of
    /// the URDF the arm does not move are fixed at their origin.
    pub fn new(arm: ArmModel, urdf: &str) -> Self {
        let joints = urdf_rs::read_from_string(urdf)
            .map(|robot| {
                robot
                    .joints
                    .iter()
                    .map(|j| ChainJoint {
                        parent: j.parent.link.clone(),
                        child: j.child.link.clone(),
                        xyz: j.origin.xyz.0,
                        rpy: j.origin.rpy.0,
                        axis: j.axis.xyz.0,
                        index: arm.joint_names.iter().position(|n| *n == j.name),
                    })
                    .collect()
            })
            .unwrap_or_default();
        Self {
            arm,
            urdf: urdf.to_string(),
            joints,
        }
    }

    /// The pose of `q` (joint 1 .. joint N, then the tool).
    pub fn pose(&self, q: &[f64]) -> ArmPose {
        let mut pose = ArmPose::new(self.arm.dof());
        if q.len() == self.arm.dof() {
            forward_kinematics(&self.arm, q, &mut pose);
        }
        pose
    }

    /// Half-width of the links as drawn [m]: the URDF's (never zero-width).
    pub fn drawn_radius(&self) -> f64 {
        (self.arm.link_radius).max(MIN_DRAWN_WIDTH / 2.0)
    }
}

/// A foxglove timestamp of `ns` (before the epoch: the epoch).
pub fn timestamp(ns: i64) -> Timestamp {
    let ns = ns.max(0);
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    Timestamp::new(sec, (ns % 1_000_000_000) as u32)
}

/// The colour of a clearance against its obstacle's `influence`: red when touching (≤ 0),
/// through yellow to green at the edge of the influence, blue-grey beyond.
pub fn clearance_color(clearance: f64, influence: f64) -> [f64; 3] {
    if clearance.is_nan() || clearance <= 0.0 {
        return [0.9, 0.05, 0.05];
    }
    if influence <= 0.0 || clearance >= influence {
        return [0.45, 0.55, 0.65];
    }
    let t = clearance / influence;
    if t < 0.5 {
        [0.9, 0.05 + 1.6 * t, 0.05]
    } else {
        [0.9 - 1.6 * (t - 0.5), 0.85, 0.05]
    }
}

/// `clearance_color` as `#rrggbb`, for the page.
pub fn hex(c: [f64; 3]) -> String {
    let b = |v: f64| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    format!("#{:02x}{:02x}{:02x}", b(c[0]), b(c[1]), b(c[2]))
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn rgba(c: [f64; 3], a: f64) -> Option<Color> {
    Some(Color {
        r: c[0],
        g: c[1],
        b: c[2],
        a,
    })
}

fn v3(x: f64, y: f64, z: f64) -> Option<Vector3> {
    Some(Vector3 { x, y, z })
}

fn quat(q: UnitQuaternion<f64>) -> Option<Quaternion> {
    Some(Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    })
}

fn pose_at(p: Vector2<f64>, yaw: f64) -> Option<Pose> {
    Some(Pose {
        position: v3(p.x, p.y, 0.0),
        orientation: quat(UnitQuaternion::from_euler_angles(0.0, 0.0, yaw)),
    })
}

fn pt(p: Vector2<f64>) -> Point3 {
    Point3 {
        x: p.x,
        y: p.y,
        z: 0.0,
    }
}

fn entity(id: &str, frame: &str, stamp: Timestamp) -> SceneEntity {
    SceneEntity {
        timestamp: Some(stamp),
        frame_id: frame.to_string(),
        id: id.to_string(),
        ..Default::default()
    }
}

fn line(kind: i32, points: Vec<Point3>, width: f64, color: Option<Color>) -> LinePrimitive {
    LinePrimitive {
        r#type: kind,
        pose: pose_at(Vector2::zeros(), 0.0),
        thickness: width,
        scale_invariant: false,
        points,
        color,
        ..Default::default()
    }
}

/// The scene: entity `arm` (a box per link with the URDF's width, a sphere per joint),
/// `goal`, `obstacles` (body discs and influence circles) and `clearance` (a line from the
/// arm's closest point to each obstacle, coloured by [`clearance_color`]). Each entity is
/// replaced whole at every update, so an obstacle that goes leaves nothing behind.
pub fn scene_update(info: &ArmInfo, f: &LiveFrame) -> SceneUpdate {
    use foxglove::schemas::line_primitive::Type;
    let frame = info.arm.base_frame.as_str();
    let stamp = timestamp(f.stamp_ns);
    let pose = info.pose(&f.q);
    let w = 2.0 * info.drawn_radius();

    let mut arm = entity("arm", frame, stamp);
    for (i, seg) in pose.points.windows(2).enumerate() {
        let (a, b) = (seg[0], seg[1]);
        let len = (b - a).norm();
        if !finite(&[a.x, a.y, b.x, b.y]) {
            continue;
        }
        arm.cubes.push(CubePrimitive {
            pose: pose_at((a + b) / 2.0, pose.angles[i]),
            size: v3(len, w, w),
            color: rgba([1.0, 0.5, 0.0], 1.0),
        });
    }
    for p in pose.points.iter().filter(|p| finite(&[p.x, p.y])) {
        arm.spheres.push(SpherePrimitive {
            pose: pose_at(*p, 0.0),
            size: v3(1.3 * w, 1.3 * w, 1.3 * w),
            color: rgba([0.3, 0.3, 0.3], 1.0),
        });
    }

    let mut goal = entity("goal", frame, stamp);
    if finite(&[f.goal.x, f.goal.y]) {
        goal.spheres.push(SpherePrimitive {
            pose: pose_at(f.goal, 0.0),
            size: v3(0.12, 0.12, 0.12),
            color: rgba([0.1, 0.8, 0.2], 1.0),
        });
    }

    let mut obstacles = entity("obstacles", frame, stamp);
    let mut clearance = entity("clearance", frame, stamp);
    for (o, cp) in f.obstacles.iter().zip(&f.closest) {
        let r = o.radius + o.influence;
        if !finite(&[o.center.x, o.center.y, r, cp.point.x, cp.point.y]) {
            continue;
        }
        let d = if o.radius > 0.0 { 2.0 * o.radius } else { 0.05 };
        obstacles.cylinders.push(CylinderPrimitive {
            pose: pose_at(o.center, 0.0),
            size: v3(d, d, 0.05),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: rgba([0.45, 0.45, 0.45], 0.9),
        });
        let circle = (0..CIRCLE_SEGMENTS)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / CIRCLE_SEGMENTS as f64;
                pt(o.center + r * Vector2::new(a.cos(), a.sin()))
            })
            .collect();
        obstacles.lines.push(line(
            Type::LineLoop as i32,
            circle,
            0.01,
            rgba([0.5, 0.5, 0.5], 0.8),
        ));
        let c = clearance_color(cp.clearance, o.influence);
        clearance.lines.push(line(
            Type::LineList as i32,
            vec![pt(cp.point), pt(o.center)],
            0.02,
            rgba(c, 1.0),
        ));
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![arm, goal, obstacles, clearance],
    }
}

/// A transform per URDF joint, parent to child: the origin, then the rotation of the
/// joint's position about its axis (the arm's joints; fixed joints at their origin).
pub fn frame_transforms(info: &ArmInfo, f: &LiveFrame) -> FrameTransforms {
    let stamp = timestamp(f.stamp_ns);
    let transforms = info
        .joints
        .iter()
        .map(|j| {
            let origin = UnitQuaternion::from_euler_angles(j.rpy[0], j.rpy[1], j.rpy[2]);
            let q = j.index.and_then(|i| f.q.get(i)).copied().unwrap_or(0.0);
            let axis = V3::from(j.axis);
            let turn = if q.is_finite() && axis.norm() > 0.0 {
                UnitQuaternion::from_axis_angle(&Unit::new_normalize(axis), q)
            } else {
                UnitQuaternion::identity()
            };
            FrameTransform {
                timestamp: Some(stamp),
                parent_frame_id: j.parent.clone(),
                child_frame_id: j.child.clone(),
                translation: v3(j.xyz[0], j.xyz[1], j.xyz[2]),
                rotation: quat(origin * turn),
            }
        })
        .collect();
    FrameTransforms { transforms }
}

fn xy(v: Vector2<f64>) -> Value {
    json!([v.x, v.y])
}

/// A stamp as `{sec, nsec}` (whole nanoseconds since the epoch do not fit a JavaScript
/// number).
fn stamp_json(ns: i64) -> Value {
    let ns = ns.max(0);
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

/// `/joint_states` as JSON, laid out as sensor_msgs/JointState.
pub fn joint_state_json(info: &ArmInfo, f: &LiveFrame) -> Value {
    json!({
        "header": {"stamp": stamp_json(f.stamp_ns), "frame_id": info.arm.base_frame},
        "name": info.arm.joint_names,
        "position": f.q,
        "velocity": f.qdot,
    })
}

/// `/status`: the status code, its text and level (as in `/diagnostics`), the goal error
/// and the smallest clearance.
pub fn status_json(f: &LiveFrame) -> Value {
    json!({
        "code": f.status.code(),
        "text": f.status.text(),
        "level": f.status.level(),
        "goal_error": f.goal_error,
        "min_clearance": f.min_clearance,
    })
}

/// `/arm8r/view`: everything the page draws, in the base frame, with the colours of the
/// scene (one rule for both viewers).
pub fn view_json(info: &ArmInfo, f: &LiveFrame) -> Value {
    let pose = info.pose(&f.q);
    let obstacles: Vec<Value> = f
        .obstacles
        .iter()
        .map(|o| json!({"center": xy(o.center), "radius": o.radius, "influence": o.influence}))
        .collect();
    let closest: Vec<Value> = f
        .obstacles
        .iter()
        .zip(&f.closest)
        .map(|(o, cp)| {
            json!({
                "arm": xy(cp.point),
                "obstacle": xy(o.center),
                "clearance": cp.clearance,
                "color": hex(clearance_color(cp.clearance, o.influence)),
            })
        })
        .collect();
    json!({
        "stamp": stamp_json(f.stamp_ns),
        "frame": info.arm.base_frame,
        "points": pose.points.iter().map(|p| xy(*p)).collect::<Vec<_>>(),
        "link_radius": info.drawn_radius(),
        "clearance_radius": f.clearance_radius,
        "goal": xy(f.goal),
        "obstacles": obstacles,
        "closest": closest,
        "status": status_json(f),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::ControlLoop;
    use crate::{Obstacle, Params, StatusCode};

    fn info() -> ArmInfo {
        let urdf = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/arm8r.urdf"))
            .unwrap();
        ArmInfo::new(crate::parse_urdf(&urdf, "arm8r.urdf").unwrap(), &urdf)
    }

    fn frame(obstacles: Vec<Obstacle>) -> LiveFrame {
        let info = info();
        let c = ControlLoop::new(info.arm.clone(), &Params::new()).unwrap();
        let mut f = LiveFrame::capture(1_500_000_000, &c);
        let mut sensed = crate::Sensed::new(info.arm.dof());
        sensed.update(
            &info.arm,
            &f.q,
            f.goal,
            &obstacles,
            crate::ClosestPointMethod::Exact,
        );
        f.closest = sensed.closest.clone();
        f.obstacles = obstacles;
        f
    }

    #[test]
    fn the_transforms_chained_put_the_tool_where_the_kinematics_do() {
        let info = info();
        let f = frame(vec![]);
        let tf = frame_transforms(&info, &f);
        // Walk base -> tool through the parent/child chain.
        let mut frame_id = info.arm.base_frame.clone();
        let mut at = nalgebra::Isometry3::identity();
        while let Some(t) = tf.transforms.iter().find(|t| t.parent_frame_id == frame_id) {
            let tr = t.translation.unwrap();
            let r = t.rotation.unwrap();
            let rot =
                UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(r.w, r.x, r.y, r.z));
            at *= nalgebra::Isometry3::from_parts(V3::new(tr.x, tr.y, tr.z).into(), rot);
            frame_id = t.child_frame_id.clone();
        }
        assert_eq!(frame_id, info.arm.tool_frame);
        let tool = *info.pose(&f.q).points.last().unwrap();
        let p = at.translation.vector;
        assert!(
            (p.x - tool.x).abs() < 1e-9 && (p.y - tool.y).abs() < 1e-9,
            "{p:?} vs {tool:?}"
        );
        assert_eq!(
            tf.transforms[0].timestamp,
            Some(Timestamp::new(1, 500_000_000))
        );
    }

    #[test]
    fn the_scene_has_a_box_per_link_and_a_coloured_line_per_obstacle() {
        let info = info();
        // The study's start pose has link 1 along +y from the origin: 0.2 m from this disc.
        let near = Obstacle::disc(0.3, 0.5, 0.1, 0.5);
        let far = Obstacle::disc(-5.0, -5.0, 0.1, 0.3);
        let f = frame(vec![near, far]);
        let s = scene_update(&info, &f);
        let get = |id: &str| s.entities.iter().find(|e| e.id == id).unwrap();
        let arm = get("arm");
        assert_eq!(arm.cubes.len(), info.arm.dof());
        let size = arm.cubes[0].size.unwrap();
        assert!((size.x - info.arm.link_lengths[0]).abs() < 1e-12);
        assert_eq!(size.y, 2.0 * info.arm.link_radius, "the URDF's box width");
        assert_eq!(get("obstacles").cylinders.len(), 2);
        let lines = &get("clearance").lines;
        assert_eq!(lines.len(), 2);
        let (c0, c1) = (lines[0].color.unwrap(), lines[1].color.unwrap());
        assert!(
            c0.r > 0.8 && c0.g < 0.9,
            "within influence: red to yellow, {c0:?}"
        );
        assert_eq!([c1.r, c1.g, c1.b], clearance_color(f64::INFINITY, 0.3));
        assert_eq!(lines[0].points[1].x, near.center.x);
    }

    #[test]
    fn clearance_colours_go_red_to_green_and_never_leave_the_unit_range() {
        assert_eq!(clearance_color(-0.1, 0.3), [0.9, 0.05, 0.05]);
        assert_eq!(clearance_color(f64::NAN, 0.3), [0.9, 0.05, 0.05]);
        let mid = clearance_color(0.15, 0.3);
        assert!(mid[0] > 0.8 && mid[1] > 0.8, "yellow half-way: {mid:?}");
        let edge = clearance_color(0.2999, 0.3);
        assert!(edge[1] > edge[0], "green near the edge: {edge:?}");
        for k in 0..100 {
            let c = clearance_color(k as f64 * 0.004, 0.3);
            assert!(c.iter().all(|v| (0.0..=1.0).contains(v)), "{c:?}");
        }
        assert_eq!(hex([1.0, 0.0, 0.5]), "#ff0080");
    }

    #[test]
    fn the_view_is_finite_json_with_the_pose_of_q() {
        let info = info();
        let mut f = frame(vec![Obstacle::disc(0.3, 0.5, 0.1, 0.5)]);
        f.goal_error = f64::NAN;
        f.status = StatusCode::GoalReached;
        let v = view_json(&info, &f);
        let text = serde_json::to_string(&v).unwrap();
        assert!(
            !text.contains("NaN") && !text.contains("Infinity"),
            "{text}"
        );
        assert_eq!(v["status"]["goal_error"], Value::Null);
        assert_eq!(v["status"]["code"], StatusCode::GoalReached.code());
        let pts = v["points"].as_array().unwrap();
        let pose = info.pose(&f.q);
        assert_eq!(pts.len(), pose.points.len());
        assert_eq!(pts[3][0].as_f64().unwrap(), pose.points[3].x);
        assert_eq!(v["closest"][0]["color"].as_str().unwrap().len(), 7);
        let js = joint_state_json(&info, &f);
        assert_eq!(js["header"]["stamp"]["sec"], 1);
        assert_eq!(js["name"].as_array().unwrap().len(), info.arm.dof());
    }
}
