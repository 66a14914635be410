//! The ROS 2 node: a thin shell around the core's [`Pipeline`](crate::Pipeline) and
//! [`ObstacleSet`](crate::ObstacleSet): messages in and out, DDS, timing.
//!
//! A ROS 2 citizen through the client-library layer, [`crate::rcl`]: rcl's command line
//! ([`crate::rcl::ros_args`]), names resolved and remapped as rcl does
//! ([`crate::rcl::names`]), parameters layered as rcl layers them ([`startup`], over
//! [`crate::rcl::params_layering`]) and served with real descriptors by the parameter
//! services ([`params`], the arm8r backend of [`crate::rcl::param_services`]), log
//! records on `/rosout` besides stderr ([`crate::rcl::logging`]); what it declares on the
//! graph is listed in [`interface`].
//!
//! One tokio runtime for DDS: the ros2-client spinner (graph), the parameter services and
//! one task per subscription. The control loop runs on a thread of its own ([`runner`]),
//! sleeping to absolute deadlines on the monotonic clock (or ticking on `/clock` with
//! `use_sim_time`, [`crate::rcl::clock`]). Inputs land in a small [`shared::Shared`] struct behind a
//! mutex; the loop copies what it needs at the start of a tick and never waits on DDS: it
//! hands its messages to a publishing thread over a bounded channel ([`publish`]); every
//! publisher is reliable with `WhenFull::Fail`, so a full send window or a full channel
//! drops that one sample (counted in `/diagnostics` as `publish_dropped`) instead of
//! blocking the loop.
//!
//! A missed deadline is counted (`missed_ticks`) and given up, the grid kept: never a
//! burst of catch-up ticks; a late tick integrates the real elapsed time, bounded. Why, and
//! the figures behind it: docs/node-timing.md.

pub mod diagnostics;
pub mod inputs;
pub mod interface;
pub mod limits;
pub mod live;
pub mod liveness;
pub mod markers;
pub mod msgs;
pub mod params;
pub mod publish;
pub mod realtime;
pub mod runner;
pub mod shared;
pub mod startup;
pub mod status_dwell;

mod control;
mod ros;

use crate::rcl::{names, ros_args};
use crate::Error;

pub use crate::share;
pub use control::ControlLoop;
pub use ros::{discovery_settings, DiscoverySettings};

/// Name of the node in the ROS graph (unless remapped with `__node:=`).
pub const NODE_NAME: &str = "arm8r";

/// The `tracing` target of the node's own records (this crate's), which `--log-level`
/// for the node's logger sets.
pub const NODE_LOG_TARGET: &str = "arm8r";

/// Runs the node until SIGINT or SIGTERM, configured by rcl's command-line arguments
/// `ros` ([`ros_args::parse`]): its name and namespace (`__node`, `__ns`) and topic remaps,
/// its parameters (the built-in `config/default.yaml`, then `--params-file`s and `-p`
/// overrides as rcl layers them, see [`startup`]) and its logging (`--log-level`,
/// stderr and `/rosout`).
pub fn run(ros: ros_args::RosArgs) -> Result<(), Error> {
    let names = names::NodeNames::new(NODE_NAME, "/", &ros.remaps)?;
    let logging = crate::rcl::logging::init_logging(&ros, &names, NODE_LOG_TARGET);
    for w in &ros.warnings {
        tracing::warn!("{w}");
    }
    let start = startup::parameters(&ros.params, &names.fully_qualified_name())?;
    for (name, source) in &start.overridden {
        tracing::debug!("parameter {name} from {source}");
    }
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .thread_name("arm8r-node")
        .build()
        .map_err(|e| Error::runtime_caused("cannot start the tokio runtime", e))?;
    let result = runtime.block_on(ros::serve(names, start, logging));
    runtime.shutdown_timeout(std::time::Duration::from_millis(200));
    result
}
