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

pub use arm::{ArmModel, JointLimits};
pub use error::Error;
pub use geometry::{closest_point, min_clearance, ClosestPoint, ClosestPointMethod, Obstacle};
pub use kinematics::{forward_kinematics, point_jacobian, tool_jacobian, ArmPose};
pub use linalg::{svd2, Damping, RowSvd};
mod config;
mod controller;

pub use config::{
    study_start_pose, Mode, NodeSettings, ParamSpec, ParamValue, Params, Settings, CONTROLLERS,
    NODE_DEFAULT_YAML,
};
pub use controller::{
    limit_velocity, Alpha1, Apf, ApfConfig, ControlInput, Controller, ControllerReport, Pipeline,
    QpConfig, Sensed, SpeedProfile, SrConfig, StatusCode, StepReport, Tprr, TprrConfig,
};
mod sim;

pub use sim::{simulate, Scenario, SimOptions, SimRun, SimSummary, StepRecord};
