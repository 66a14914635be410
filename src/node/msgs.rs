//! ROS 2 Jazzy message types the node sends and receives, as serde structs.
//!
//! CDR serialization is positional: every struct lists its fields in exactly the order and
//! with exactly the types of the Jazzy `.msg` definition (checked against rclpy's
//! `get_fields_and_field_types()`). Do not reorder.

use std::time::SystemTime;

use serde::{Deserialize, Serialize};

/// builtin_interfaces/msg/Time: ros2-client's, which counts nanoseconds in an `i64` and
/// saturates (instead of wrapping) the wire's `int32` seconds after 2038.
pub use ros2_client::builtin_interfaces::Time;

pub use crate::rcl::clock::stamp;

/// The stamp of now.
pub fn stamp_now() -> Time {
    stamp(SystemTime::now())
}

/// builtin_interfaces/msg/Duration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Duration {
    pub sec: i32,
    pub nanosec: u32,
}

/// std_msgs/msg/Header.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

impl Default for Header {
    fn default() -> Self {
        Self::new(Time::ZERO, "")
    }
}

impl Header {
    /// A header stamped `stamp` in frame `frame_id`.
    pub fn new(stamp: Time, frame_id: &str) -> Self {
        Self {
            stamp,
            frame_id: frame_id.to_string(),
        }
    }
}

/// std_msgs/msg/String (used for /robot_description).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StringMsg {
    pub data: String,
}

/// std_msgs/msg/ColorRGBA.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ColorRGBA {
    pub r: f32,
    pub g: f32,
    pub b: f32,
    pub a: f32,
}

impl ColorRGBA {
    /// An opaque-or-not colour.
    pub const fn new(r: f32, g: f32, b: f32, a: f32) -> Self {
        Self { r, g, b, a }
    }
}

/// std_msgs/msg/MultiArrayDimension.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    pub label: String,
    pub size: u32,
    pub stride: u32,
}

/// std_msgs/msg/MultiArrayLayout.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    pub dim: Vec<MultiArrayDimension>,
    pub data_offset: u32,
}

/// std_msgs/msg/Float64MultiArray (what ros2_control's forward_command_controller takes).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Float64MultiArray {
    pub layout: MultiArrayLayout,
    pub data: Vec<f64>,
}

impl Float64MultiArray {
    /// A joint velocity command: `qdot` in URDF joint order, laid out as one dimension
    /// `joints` (every command the node sends, the final zero one included, is built here).
    pub fn joint_velocities(qdot: &[f64]) -> Self {
        let n = qdot.len() as u32;
        Self {
            layout: MultiArrayLayout {
                dim: vec![MultiArrayDimension {
                    label: "joints".into(),
                    size: n,
                    stride: n,
                }],
                data_offset: 0,
            },
            data: qdot.to_vec(),
        }
    }

    /// The command that leaves `dof` joints standing still (sent at shutdown).
    pub fn stop(dof: usize) -> Self {
        Self::joint_velocities(&vec![0.0; dof])
    }
}

/// geometry_msgs/msg/Point.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Point {
    /// A point in the z = 0 plane.
    pub const fn xy(x: f64, y: f64) -> Self {
        Self { x, y, z: 0.0 }
    }
}

/// geometry_msgs/msg/PointStamped.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PointStamped {
    pub header: Header,
    pub point: Point,
}

/// geometry_msgs/msg/Quaternion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// geometry_msgs/msg/Vector3.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// geometry_msgs/msg/Pose.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}

/// geometry_msgs/msg/PoseStamped.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    pub header: Header,
    pub pose: Pose,
}

/// sensor_msgs/msg/JointState.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

/// sensor_msgs/msg/CompressedImage (only embedded in Marker).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressedImage {
    pub header: Header,
    pub format: String,
    pub data: Vec<u8>,
}

/// visualization_msgs/msg/UVCoordinate.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct UVCoordinate {
    pub u: f32,
    pub v: f32,
}

/// visualization_msgs/msg/MeshFile.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshFile {
    pub filename: String,
    pub data: Vec<u8>,
}

/// visualization_msgs/msg/Marker (Jazzy layout, with the texture and mesh-file fields).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    pub header: Header,
    pub ns: String,
    pub id: i32,
    pub r#type: i32,
    pub action: i32,
    pub pose: Pose,
    pub scale: Vector3,
    pub color: ColorRGBA,
    pub lifetime: Duration,
    pub frame_locked: bool,
    pub points: Vec<Point>,
    pub colors: Vec<ColorRGBA>,
    pub texture_resource: String,
    pub texture: CompressedImage,
    pub uv_coordinates: Vec<UVCoordinate>,
    pub text: String,
    pub mesh_resource: String,
    pub mesh_file: MeshFile,
    pub mesh_use_embedded_materials: bool,
}

impl Marker {
    pub const ARROW: i32 = 0;
    pub const CUBE: i32 = 1;
    pub const SPHERE: i32 = 2;
    pub const CYLINDER: i32 = 3;
    pub const LINE_STRIP: i32 = 4;
    pub const LINE_LIST: i32 = 5;
    pub const ADD: i32 = 0;
    pub const MODIFY: i32 = 0;
    pub const DELETE: i32 = 2;
    pub const DELETEALL: i32 = 3;
}

/// visualization_msgs/msg/MarkerArray.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MarkerArray {
    pub markers: Vec<Marker>,
}

/// diagnostic_msgs/msg/KeyValue.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}

/// diagnostic_msgs/msg/DiagnosticStatus.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}

/// diagnostic_msgs/msg/DiagnosticArray.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    pub header: Header,
    pub status: Vec<DiagnosticStatus>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    /// The wire form of a stamp: (sec, nanosec).
    fn wire(t: Time) -> (i64, u64) {
        let v = serde_json::to_value(t).unwrap();
        (v["sec"].as_i64().unwrap(), v["nanosec"].as_u64().unwrap())
    }

    #[test]
    fn stamps_after_2038_do_not_wrap() {
        let at = SystemTime::UNIX_EPOCH + Duration::new(i32::MAX as u64 + 10, 5);
        let t = stamp(at);
        assert_eq!(t.to_nanos(), (i32::MAX as i64 + 10) * 1_000_000_000 + 5);
        // On the wire the int32 seconds saturate: never a stamp in 1901.
        assert_eq!(wire(t).0, i32::MAX as i64);
        let now = stamp_now();
        assert!(wire(now).0 > 1_700_000_000, "{now:?}");
        let t = stamp(SystemTime::UNIX_EPOCH + Duration::new(1_800_000_000, 250));
        assert_eq!(wire(t), (1_800_000_000, 250));
    }

    #[test]
    fn every_command_has_a_joints_dimension() {
        for cmd in [
            Float64MultiArray::joint_velocities(&[0.5, -1.0, 0.0]),
            Float64MultiArray::stop(3),
        ] {
            assert_eq!(
                cmd.layout.dim,
                [MultiArrayDimension {
                    label: "joints".into(),
                    size: 3,
                    stride: 3
                }]
            );
            assert_eq!((cmd.layout.data_offset, cmd.data.len()), (0, 3));
        }
        assert_eq!(Float64MultiArray::stop(3).data, [0.0; 3]);
    }
}
