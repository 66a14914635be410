//! # arm8r
//!
//! Drives a kinematically redundant planar arm (8 revolute joints by default) to a goal
//! while keeping every link away from obstacles, as a ROS 2 node.
//!
//! The math core (arm model, kinematics, geometry, controllers, simulation) is pure Rust
//! over plain data with no ROS or tokio dependency; the `node` module is the thin ROS 2
//! shell around it.

mod arm;
pub mod compare;
mod config;
mod controller;
mod error;
mod geometry;
mod kinematics;
mod linalg;
pub mod node;
mod render;
mod sim;
pub mod study;
mod urdf;
mod xml;

pub use arm::{ArmModel, JointLimits};
pub use config::{
    study_start_pose, Mode, NodeSettings, ParamSpec, ParamValue, Params, Settings, CONTROLLERS,
    NODE_DEFAULT_YAML,
};
pub use controller::{
    limit_velocity, Alpha1, Apf, ApfConfig, ControlInput, Controller, ControllerReport, Pipeline,
    Qp, QpConfig, Sensed, SpeedProfile, SrConfig, StatusCode, StepReport, Tprr, TprrConfig,
};
pub use controller::{DiagQp, DiagQpError, DiagQpInfo, DiagQpProblem, DiagQpStart};
pub use error::Error;
pub use geometry::{closest_point, min_clearance, ClosestPoint, ClosestPointMethod, Obstacle};
pub use kinematics::{forward_kinematics, point_jacobian, tool_jacobian, ArmPose};
pub use linalg::{svd2, Damping, RowSvd};
pub use render::{svg_string, write_gif, write_svg, RunPicture};
pub use sim::{simulate, Scenario, SimOptions, SimRun, SimSummary, StepRecord};
pub use urdf::{generate_urdf, load_urdf, parse_urdf};
