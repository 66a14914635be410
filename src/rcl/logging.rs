//! A node's logging as rcl sets it up: stderr and `/rosout` at the levels of
//! `--log-level` (rcutils logger names) and `RUST_LOG`, `--disable-stdout-logs` and
//! `--disable-rosout-logs`, and RustDDS's own lines rate-limited ([`super::log_limit`]).

use std::sync::atomic::AtomicU64;
use std::sync::Arc;

use tracing::level_filters::LevelFilter;

use super::names::NodeNames;
use super::ros_args::{LogLevel, LogLevels, RosArgs};
use super::rosout::{self, RosoutLayer, RosoutReceiver};

/// The stderr filter: `RUST_LOG` if set, else info with DDS internals at error; a
/// `--log-level` default replaces the info, and a level for the node's logger (`arm8r`,
/// or `ns.arm8r` in a namespace, resolved as rcutils does) sets the node's own `tracing`
/// target (`target`, the crate that logs for the node).
///
/// # Examples
/// ```
/// use arm8r::rcl::ros_args::{LogLevel, LogLevels};
/// use arm8r::rcl::logging::filter_directives;
/// let l = LogLevels { default: Some(LogLevel::Warn), loggers: vec![("left.arm8r".into(), LogLevel::Debug)] };
/// let f = filter_directives(&l, "left.arm8r", "arm8r", None);
/// assert!(f.starts_with("warn,") && f.ends_with(",arm8r=debug"), "{f}");
/// ```
pub fn filter_directives(
    levels: &LogLevels,
    logger: &str,
    target: &str,
    rust_log: Option<&str>,
) -> String {
    let word = |l: LevelFilter| l.to_string().to_ascii_lowercase();
    let default = levels
        .default
        .and_then(LogLevel::tracing_filter)
        .map_or("info".to_string(), word);
    // rustdds' udp_listener reports leaving multicast groups on loopback-only sockets at
    // shutdown as errors; they are harmless. Samples refused for their size
    // (interface::MAX_SAMPLE_BYTES) are worth a warning.
    let mut out = match rust_log.filter(|s| !s.trim().is_empty()) {
        Some(env) => env.to_string(),
        None => {
            format!(
                "{default},rustdds=error,rustdds::network::udp_listener=off,\
                 rustdds::oversized=warn,ros2_client=error"
            )
        }
    };
    if let Some(level) = levels.effective(logger).and_then(LogLevel::tracing_filter) {
        out.push_str(&format!(",{target}={}", word(level)));
    }
    out
}

/// The node's logging, once set up.
pub struct Logging {
    /// The `/rosout` records waiting for the node's publisher (`None`: rosout disabled).
    pub rosout: Option<RosoutReceiver>,
    /// Records the rosout layer dropped because its channel was full.
    pub rosout_dropped: Option<Arc<AtomicU64>>,
    /// The rate limit on RustDDS's lines (its counts of suppressed lines).
    pub rustdds_limit: super::log_limit::RustddsLimit,
}

/// Sets up logging for the node `names`, whose own records have the `tracing` target
/// `target` (see [`filter_directives`]): stderr (unless `--disable-stdout-logs`) and
/// `/rosout` (unless `--disable-rosout-logs`) at the levels of `--log-level` and
/// `RUST_LOG`. Only the first call in a process takes effect.
pub fn init_logging(ros: &RosArgs, names: &NodeNames, target: &str) -> Logging {
    use std::io::IsTerminal;
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    use tracing_subscriber::EnvFilter;

    let logger = names.logger_name();
    let rust_log = std::env::var("RUST_LOG").ok();
    let filter = EnvFilter::new(filter_directives(
        &ros.log_levels,
        &logger,
        target,
        rust_log.as_deref(),
    ));
    let stderr = (ros.stdout_logs != Some(false)).then(|| {
        tracing_subscriber::fmt::layer()
            .with_ansi(std::io::stderr().is_terminal())
            .with_writer(std::io::stderr)
    });
    // rcl publishes at the logger's level, info unless --log-level says otherwise.
    let level = ros
        .log_levels
        .effective(&logger)
        .and_then(LogLevel::tracing_filter)
        .and_then(LevelFilter::into_level)
        .unwrap_or(tracing::Level::INFO);
    let (layer, rosout, rosout_dropped) = if ros.rosout_logs != Some(false) {
        let (layer, rx) = RosoutLayer::new(logger, rosout::DEFAULT_CAPACITY);
        let dropped = layer.dropped();
        (Some(layer.max_level(level)), Some(rx), Some(dropped))
    } else {
        (None, None, None)
    };
    // RustDDS's own lines: at most a few a second per call site, on every output.
    let rustdds_limit = super::log_limit::RustddsLimit::new();
    // Inside the level filter, so only lines that would be written count.
    let _ = tracing_subscriber::registry()
        .with(rustdds_limit.clone())
        .with(filter)
        .with(stderr)
        .with(layer)
        .try_init();
    Logging {
        rosout,
        rosout_dropped,
        rustdds_limit,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_filters() {
        let none = LogLevels::default();
        assert_eq!(
            filter_directives(&none, "arm8r", "arm8r", None),
            "info,rustdds=error,rustdds::network::udp_listener=off,rustdds::oversized=warn,\
             ros2_client=error"
        );
        assert_eq!(
            filter_directives(&none, "arm8r", "arm8r", Some("debug")),
            "debug"
        );
        let node = LogLevels {
            default: None,
            loggers: vec![("arm8r".into(), LogLevel::Error)],
        };
        assert_eq!(
            filter_directives(&node, "arm8r", "arm8r", Some("debug")),
            "debug,arm8r=error"
        );
        // Another node's logger does not touch ours.
        assert!(!filter_directives(&node, "left.arm8r", "arm8r", None).contains("arm8r=error"));
    }
}
