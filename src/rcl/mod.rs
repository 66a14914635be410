//! The client-library layer: what rcl and rclcpp give a C++ node and ros2-client 0.12
//! does not, for any node, knowing nothing about arms.
//!
//! Without the `node` feature (no ROS crate needed):
//! - [`ros_args`]: rcl's command line (`--ros-args`, `-r`, `-p`, `--params-file`,
//!   `--log-level`, ...), parsed and checked as rcl does ([`parse`]);
//! - [`names`]: node, topic and service names resolved and remapped as rcl does
//!   ([`NodeNames`]);
//! - [`param_value`]: the parameter value ([`ParamValue`]) and its typing from YAML and
//!   from `-p` as rcl types them;
//! - [`param_file`]: the one bounded reader of parameter files and the check of their text;
//! - [`params_layering`]: parameter files and `-p` overrides as rcl gathers them into node
//!   entries ([`RclParams`]) and which of them apply to a node, in which order
//!   ([`RclParams::for_node`], [`node_key_matches`]).
//!
//!
//! With the `node` feature (ros2-client, tokio, tracing):
//! - [`param_services`]: the six parameter services' answers over any
//!   [`ParamBackend`] (a node's parameter table), with descriptors (description,
//!   read-only, ranges, constraints in words) and sets checked as a whole;
//!   [`param_server`] serves them on DDS with `/parameter_events`;
//! - [`rcl_interfaces`]: the services' and `/rosout`'s wire types;
//! - [`rosout`]: a `tracing` layer that forwards log records to `/rosout` without ever
//!   blocking the logging thread;
//! - [`clock`]: the monotonic clock, absolute-deadline sleeps and `/clock` (`use_sim_time`);
//! - [`peers`]: a warning when another node of the same name joins the graph;
//! - [`logging`]: stderr and `/rosout` at `--log-level`'s levels ([`logging::init_logging`]),
//!   RustDDS's own lines rate-limited ([`log_limit`]).
//!
//! The crate's own parameter table (`arm8r::Params`) reads its files through
//! [`RclParams`] too, so a file means the same to `arm8r simulate --config` as to the
//! node's `--params-file`.

pub mod names;
pub mod param_file;
pub mod param_value;
pub mod params_layering;
pub mod ros_args;

#[cfg(feature = "node")]
pub mod clock;
#[cfg(feature = "node")]
pub mod log_limit;
#[cfg(feature = "node")]
pub mod logging;
#[cfg(feature = "node")]
pub mod param_server;
#[cfg(feature = "node")]
pub mod param_services;
#[cfg(feature = "node")]
pub mod peers;
#[cfg(feature = "node")]
pub mod rcl_interfaces;
#[cfg(feature = "node")]
pub mod rosout;

pub use names::NodeNames;
#[cfg(feature = "node")]
pub use param_services::{Descriptor, NumericRange, ParamBackend, ParamServices};
pub use param_value::ParamValue;
pub use params_layering::{node_key_matches, Assignment, NodeEntry, RclParams};
pub use ros_args::{parse, ParamSource, RosArgs};
