//! The ROS 2 node: a thin shell around the core's [`Pipeline`].
//!
//! One tokio runtime; the ros2-client spinner (parameter services, graph), one task per
//! subscription, and the fixed-rate control loop in the main task. Inputs land in a small
//! [`shared::Shared`] struct behind a mutex; the loop copies what it needs at the start
//! of a tick and never waits on DDS: it hands its messages to a publishing thread over a
//! bounded channel ([`publish`]); every publisher is reliable with `WhenFull::Fail`, so a
//! full send window or a full channel drops that one sample (counted in `/diagnostics` as
//! `publish_dropped`) instead of blocking the loop.
//!
//! The loop's interval uses `MissedTickBehavior::Burst`, bounded: a tick that is late
//! (tokio's timer has a 1 ms grain, and this VM stalls the whole guest for up to ~70 ms a
//! few times a minute) is caught up at once, so the average rate is exactly `rate_hz` and
//! sim time keeps pace with the wall clock; a loop more than 100 ms behind (a real stall)
//! gives those ticks up (`missed_ticks` in `/diagnostics`) and restarts its grid, so a
//! stall never turns into a long burst of commands. Measured: Skip loses ~8 % of the ticks
//! at 1 kHz here (see README.md, "The loop and its timing").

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
pub mod ros_args;
pub mod rosout;
pub mod share;
pub mod shared;

mod control;
mod ros;

use std::path::{Path, PathBuf};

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
        .map_err(|e| Error::runtime(format!("cannot start the tokio runtime: {e}")))?;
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

/// Finds the URDF: `path` as given, or, if relative and missing, relative to the crate's
/// source directory (so the default works from any working directory of a dev build).
pub fn resolve_urdf(path: &str) -> Result<PathBuf, Error> {
    let p = Path::new(path);
    if p.exists() {
        return Ok(p.to_path_buf());
    }
    if p.is_relative() {
        let q = Path::new(env!("CARGO_MANIFEST_DIR")).join(p);
        if q.exists() {
            return Ok(q);
        }
    }
    Err(Error::config("urdf", format!("file '{path}' not found")))
}
