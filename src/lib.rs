//! # arm8r
//!
//! Drives a kinematically redundant planar arm (8 revolute joints by default) to a goal
//! while keeping every link away from obstacles, as a ROS 2 node.
//!
//! The math core (arm model, URDF, kinematics, geometry, controllers, configuration,
//! simulation, obstacle tracking, SVG pictures) is pure Rust over plain data with no ROS or
//! tokio dependency and builds with `--no-default-features`. The `node` feature adds the
//! thin ROS 2 shell around it ([`node`]); the `cli` feature adds what the `arm8r` command
//! needs besides (the parallel comparison runner [`compare`], GIF output).

mod arm;
#[cfg(feature = "cli")]
pub mod compare;
mod config;
/// Reading parameter files, bounded (every path that reads one goes through it).
mod controller;
mod dynamics;
mod error;
mod geometry;
mod kinematics;
mod linalg;
pub mod rcl;
pub use rcl::param_file;
#[cfg(feature = "node")]
pub mod node;
mod render;
pub mod share;
mod sim;
pub mod study;
mod swept;
mod tracking;
mod urdf;
mod xml;

pub use arm::{study_start_pose, ArmModel, JointLimits, ReachAnnulus, DEFAULT_LINK_RADIUS};
pub use config::{
    Check, Mode, NodeSettings, ParamSpec, ParamValue, Params, Settings, NODE_DEFAULT_YAML,
};
pub use controller::{
    influence_weight, limit_velocity, max_point_speed, point_speed_bound, stopping_speed,
    AccelerationLimits, Alpha1, Apf, ApfConfig, Conditions, ControlInput, Controller,
    ControllerConfig, ControllerKind, ControllerReport, LinkRadius, Pipeline, PipelineConfig, Qp,
    QpConfig, SafetyConfig, Sensed, SpeedProfile, SrConfig, StatusCode, StepReport, Tprr,
    TprrConfig, VelocityLimits,
};
pub use controller::{plan_motion, Forecast, PlanLimits, PlannedMotion, Rest, PLAN_STREAM};
pub use controller::{DiagQp, DiagQpError, DiagQpInfo, DiagQpProblem, DiagQpStart};
pub use dynamics::{
    acceleration_profile, ArmDesign, DesignAcceleration, DesignedArm, JointFigures, LinkInertial,
    DEFAULT_DENSITY, DEFAULT_EFFORT_MARGIN, DEFAULT_TOOL_ACCELERATION, LINK_WIDTH,
};
pub use error::Error;
pub use geometry::{
    closest_point, link_clearance, min_clearance, segment_closest_point, ClosestPoint,
    ClosestPointMethod, Obstacle, SegmentPoint, MAX_OBSTACLES,
};
pub use kinematics::{
    forward_kinematics, forward_kinematics_step, point_jacobian, tool_jacobian, ArmPose,
};
pub use linalg::{pinv_tolerance, svd2, Damping, RowSvd};
#[cfg(feature = "cli")]
pub use render::write_gif;
pub use render::{svg_string, write_svg, RunPicture};
pub use sim::{
    integrate, simulate, FirstCollision, Outcome, RunFigures, RunMeter, Scenario, SimOptions,
    SimRun, SimSummary, StepRecord, CRUISE_DISTANCE, STUCK_WINDOW_MIN_STEPS, STUCK_WINDOW_S,
};
pub use swept::{Contact, PairClearance, SweptClearance, SweptOptions, SweptReport};
pub use tracking::{
    estimate_velocity, ObstacleSet, TrackedObstacle, CONFIG_NS, MAX_NS_BYTES, MAX_OBSTACLE_SPEED,
    POINT_NS, WORKSPACE_BOUND,
};
pub use urdf::{
    generate_urdf, load_urdf, parse_urdf, resolve_urdf, UrdfSource, DEFAULT_URDF,
    DEFAULT_URDF_PATH, MAX_URDF_BYTES, MAX_URDF_JOINTS,
};
