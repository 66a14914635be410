//! # arm8r
//!
//! Drives a kinematically redundant planar arm (8 revolute joints by default) to a goal
//! while keeping every link away from obstacles, as a ROS 2 node.
//!
//! The math core (arm model, kinematics, geometry, controllers, simulation) is pure Rust
//! over plain data with no ROS or tokio dependency; [`node`] is the thin ROS 2 shell.

mod arm;
mod error;
mod geometry;
mod kinematics;
mod linalg;
pub mod node;
mod placeholder; // TEMPORARY until main's controllers land

pub use arm::{ArmModel, JointLimits};
pub use error::Error;
pub use geometry::{closest_point, min_clearance, ClosestPoint, ClosestPointMethod, Obstacle};
pub use kinematics::{forward_kinematics, point_jacobian, tool_jacobian, ArmPose};
pub use linalg::{svd2, Damping, RowSvd};
pub use placeholder::{
    generate_urdf, load_urdf, ControlInput, Mode, NodeSettings, ParamSpec, ParamValue, Params,
    Pipeline, Settings, StatusCode, StepReport,
};
