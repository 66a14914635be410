//! The ROS 2 node: a thin shell around the core's [`Pipeline`](crate::Pipeline) and
//! [`ObstacleSet`](crate::ObstacleSet): messages in and out, DDS, timing.
//!
//! One tokio runtime for DDS: the ros2-client spinner (parameter services, graph) and one
//! task per subscription. The control loop runs on a thread of its own ([`runner`]),
//! sleeping to absolute deadlines on the monotonic clock (or ticking on `/clock` with
//! `use_sim_time`, [`clock`]). Inputs land in a small [`shared::Shared`] struct behind a
//! mutex; the loop copies what it needs at the start of a tick and never waits on DDS: it
//! hands its messages to a publishing thread over a bounded channel ([`publish`]); every
//! publisher is reliable with `WhenFull::Fail`, so a full send window or a full channel
//! drops that one sample (counted in `/diagnostics` as `publish_dropped`) instead of
//! blocking the loop.
//!
//! A missed deadline is counted (`missed_ticks`) and given up, the grid kept: never a
//! burst of catch-up ticks; a late tick integrates the real elapsed time, bounded. Why, and
//! the figures behind it: docs/node-timing.md.

pub mod clock;
pub mod diagnostics;
pub mod inputs;
pub mod markers;
pub mod msgs;
pub mod names;
pub mod param_server;
pub mod param_services;
pub mod param_value;
pub mod params;
pub mod params_layering;
pub mod publish;
pub mod rcl_interfaces;
pub mod realtime;
pub mod ros_args;
pub mod rosout;
pub mod runner;
pub mod share;
pub mod shared;

mod control;
mod ros;

use std::path::PathBuf;

use crate::{Error, Params};

pub use control::ControlLoop;
pub use ros::{discovery_settings, DiscoverySettings};

/// Name of the node in the ROS graph.
pub const NODE_NAME: &str = "arm8r";

/// Runs the node until SIGINT or SIGTERM: on the parameters in `params_file` (a ROS 2
/// params YAML, `arm8r:`/`/**:` → `ros__parameters:`) or, without one, on the embedded
/// default scenario [`Params::node_default`].
pub fn run(params_file: Option<PathBuf>) -> Result<(), Error> {
    init_tracing();
    let params = match &params_file {
        Some(path) => Params::from_yaml_file(path)?,
        None => Params::node_default(),
    };
    run_with(params)
}

/// Runs the node on `params` until SIGINT or SIGTERM.
pub fn run_with(params: Params) -> Result<(), Error> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .thread_name("arm8r-node")
        .build()
        .map_err(|e| Error::runtime_caused("cannot start the tokio runtime", e))?;
    let result = runtime.block_on(ros::serve(params));
    runtime.shutdown_timeout(std::time::Duration::from_millis(200));
    result
}

/// Logs to stderr; `RUST_LOG` overrides the default filter (info, DDS internals at error).
fn init_tracing() {
    use std::io::IsTerminal;
    use tracing_subscriber::EnvFilter;
    // rustdds' udp_listener reports leaving multicast groups on loopback-only sockets at
    // shutdown as errors; they are harmless.
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        EnvFilter::new("info,rustdds=error,rustdds::network::udp_listener=off,ros2_client=error")
    });
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_ansi(std::io::stderr().is_terminal())
        .with_writer(std::io::stderr)
        .try_init();
}
