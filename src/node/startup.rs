//! What the node does before it joins the graph: its start-up parameters, layered as a
//! ROS user expects, and its logging (stderr, `/rosout`, `--log-level`).
//!
//! Parameters: the node's own defaults (`config/default.yaml`, built in) first, then the
//! command line's `--params-file`s and `-p` overrides for this node, as rcl layers them
//! ([`crate::rcl::params_layering`]): every source in command-line order goes into one list
//! of node entries (`/**`, `arm8r`, `/**/arm8r`, ...), a value replacing an earlier one of
//! the same entry, and the entries matching the node's fully-qualified name apply in the
//! order they were first created. So a later file wins over an earlier one within an
//! entry, and `-p name:=value` (an entry `/**`) wins over every `/**` file before it, but
//! a file's `arm8r:` entry created after the first `/**` entry is applied after it, as
//! rclcpp and rclpy do. Run-time sets come after all of that, through the services.

use std::sync::atomic::AtomicU64;
use std::sync::Arc;

use tracing::level_filters::LevelFilter;

use super::params;
use crate::rcl::names::NodeNames;
use crate::rcl::params_layering::{self, Assignment, RclParams};
use crate::rcl::ros_args::{LogLevel, LogLevels, ParamSource, RosArgs};
use crate::rcl::rosout::{self, RosoutLayer, RosoutReceiver};
use crate::{Error, Params, NODE_DEFAULT_YAML};

/// The node's tables at start-up.
#[derive(Debug, Clone)]
pub struct StartupParams {
    /// The parameter table.
    pub params: Params,
    /// Which values the command line set, and where: `(name, source)`.
    pub overridden: Vec<(String, String)>,
}

/// The start-up parameters for node `fqn` from `sources` (files read from disk).
pub fn parameters(sources: &[ParamSource], fqn: &str) -> Result<StartupParams, Error> {
    let command_line = RclParams::from_sources(sources, params_layering::read_file)?;
    layered(NODE_DEFAULT_YAML, &command_line, fqn)
}

/// The start-up parameters: `defaults` (a params file of ours, whatever its node key),
/// then `command_line`'s values for node `fqn`. Errors name the source (file or `-p`
/// rule) and the parameter; nothing is applied unless everything is valid.
///
/// # Examples
/// ```
/// use arm8r::rcl::params_layering::RclParams;
/// use arm8r::node::startup::layered;
/// use arm8r::{ParamValue, NODE_DEFAULT_YAML};
/// let mut cmd = RclParams::new();
/// cmd.add_file("/**:\n  ros__parameters:\n    mode: external\n", "ext.yaml").unwrap();
/// let p = layered(NODE_DEFAULT_YAML, &cmd, "/arm8r").unwrap();
/// // The node's speeds stay (config/default.yaml), the file only changes the mode.
/// assert_eq!(p.params.get("tprr.vmax"), Some(&ParamValue::Double(0.5)));
/// assert_eq!(p.params.get("mode"), Some(&ParamValue::String("external".into())));
/// ```
pub fn layered(
    defaults: &str,
    command_line: &RclParams,
    fqn: &str,
) -> Result<StartupParams, Error> {
    let defaults_source = "config/default.yaml (built in)";
    let defaults = params_layering::defaults_from_yaml(defaults, defaults_source)?;
    let all = params_layering::layer(defaults, command_line, fqn);
    let mut core = Vec::new();
    let mut overridden = Vec::new();
    for Assignment {
        name,
        value,
        source,
    } in &all
    {
        let in_source = |e: Error| e.in_file(source);
        let spec = params::spec(name).ok_or_else(|| {
            in_source(Error::config(
                name.as_str(),
                "unknown parameter (not declared by arm8r)",
            ))
        })?;
        let value = params::to_core(spec, value.clone())
            .map_err(|e| in_source(Error::config(name.as_str(), e)))?;
        if source != defaults_source {
            overridden.push((name.clone(), source.clone()));
        }
        core.push((name.clone(), value));
    }
    let mut params = Params::new();
    params.set_many(core).map_err(|e| {
        let source = e
            .subject()
            .and_then(|key| all.iter().find(|a| a.name == key))
            .map(|a| a.source.clone());
        match source {
            Some(s) => e.in_file(&s),
            None => e,
        }
    })?;
    Ok(StartupParams { params, overridden })
}

/// The stderr filter: `RUST_LOG` if set, else info with DDS internals at error; a
/// `--log-level` default replaces the info, and a level for the node's logger (`arm8r`,
/// or `ns.arm8r` in a namespace, resolved as rcutils does) sets the `arm8r` target.
///
/// # Examples
/// ```
/// use arm8r::rcl::ros_args::{LogLevel, LogLevels};
/// use arm8r::node::startup::filter_directives;
/// let l = LogLevels { default: Some(LogLevel::Warn), loggers: vec![("left.arm8r".into(), LogLevel::Debug)] };
/// let f = filter_directives(&l, "left.arm8r", None);
/// assert!(f.starts_with("warn,") && f.ends_with(",arm8r=debug"), "{f}");
/// ```
pub fn filter_directives(levels: &LogLevels, logger: &str, rust_log: Option<&str>) -> String {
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
        out.push_str(&format!(",arm8r={}", word(level)));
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

/// Sets up logging for the node `names`: stderr (unless `--disable-stdout-logs`) and
/// `/rosout` (unless `--disable-rosout-logs`) at the levels of `--log-level` and
/// `RUST_LOG`. Only the first call in a process takes effect.
pub fn init_logging(ros: &RosArgs, names: &NodeNames) -> Logging {
    use std::io::IsTerminal;
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    use tracing_subscriber::EnvFilter;

    let logger = names.logger_name();
    let rust_log = std::env::var("RUST_LOG").ok();
    let filter = EnvFilter::new(filter_directives(
        &ros.log_levels,
        &logger,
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
    use crate::rcl::ros_args::parse;
    use crate::ParamValue;

    fn command_line(args: &[&str], files: &[(&str, &str)]) -> RclParams {
        let argv = std::iter::once("arm8r").chain(args.iter().copied());
        let ros = parse(argv.map(String::from)).unwrap().ros;
        RclParams::from_sources(&ros.params, |p| {
            let name = p.to_str().unwrap();
            Ok(files
                .iter()
                .find(|(n, _)| *n == name)
                .unwrap()
                .1
                .to_string())
        })
        .unwrap()
    }

    fn double(p: &StartupParams, name: &str) -> f64 {
        match p.params.get(name) {
            Some(ParamValue::Double(d)) => *d,
            other => panic!("{name}: {other:?}"),
        }
    }

    #[test]
    fn defaults_then_files_then_overrides() {
        let files = [
            (
                "a.yaml",
                "/**:\n  ros__parameters:\n    mode: external\n    eps: 0.02\n",
            ),
            (
                "b.yaml",
                "/**:\n  ros__parameters:\n    eps: 0.03\n    rate_hz: 50\n",
            ),
        ];
        let cmd = command_line(
            &[
                "--ros-args",
                "--params-file",
                "a.yaml",
                "--params-file",
                "b.yaml",
                "-p",
                "rate_hz:=25.0",
            ],
            &files,
        );
        let p = layered(NODE_DEFAULT_YAML, &cmd, "/arm8r").unwrap();
        let node = Params::node_default();
        // Untouched: the node's default, not the study's.
        assert_eq!(p.params.get("tprr.vmax"), node.get("tprr.vmax"));
        assert_ne!(p.params.get("tprr.vmax"), Params::new().get("tprr.vmax"));
        assert_eq!(double(&p, "eps"), 0.03); // the later file
        assert_eq!(double(&p, "rate_hz"), 25.0); // -p after the files
        assert_eq!(
            p.params.get("mode"),
            Some(&ParamValue::String("external".into()))
        );
        let mut set: Vec<(&str, &str)> = p
            .overridden
            .iter()
            .map(|(n, s)| (n.as_str(), s.as_str()))
            .collect();
        set.sort();
        let want = [
            ("eps", "b.yaml"),
            ("mode", "a.yaml"),
            ("rate_hz", "-p rate_hz:=25.0"),
        ];
        assert_eq!(set, want);
    }

    #[test]
    fn node_keys_follow_the_namespace() {
        let files = [(
            "f.yaml",
            "arm8r:\n  ros__parameters:\n    eps: 0.02\n/**/arm8r:\n  ros__parameters:\n    rate_hz: 40.0\n",
        )];
        let cmd = command_line(&["--ros-args", "--params-file", "f.yaml"], &files);
        let root = layered(NODE_DEFAULT_YAML, &cmd, "/arm8r").unwrap();
        assert_eq!(
            (double(&root, "eps"), double(&root, "rate_hz")),
            (0.02, 40.0)
        );
        let left = layered(NODE_DEFAULT_YAML, &cmd, "/left/arm8r").unwrap();
        assert_eq!(double(&left, "eps"), 0.001);
        assert_eq!(double(&left, "rate_hz"), 40.0);
    }

    #[test]
    fn errors_name_the_source_and_the_parameter() {
        for (args, files, needles) in [
            (
                &["--ros-args", "-p", "rate_hz:=-5.0"][..],
                &[][..],
                &["-p rate_hz:=-5.0", "rate_hz"][..],
            ),
            (
                &["--ros-args", "--params-file", "t.yaml"],
                &[("t.yaml", "/**:\n  ros__parameters:\n    no_such: 1\n")],
                &["t.yaml", "no_such", "unknown"],
            ),
            (
                &["--ros-args", "-p", "controller:=3"],
                &[],
                &["controller", "has type string, not integer"],
            ),
            (
                &["--ros-args", "-p", "tprr.vmin:=0.9"],
                &[],
                &["-p tprr.vmin:=0.9", "tprr.vmin"],
            ),
        ] {
            let cmd = command_line(args, files);
            let e = layered(NODE_DEFAULT_YAML, &cmd, "/arm8r")
                .unwrap_err()
                .to_string();
            for n in needles {
                assert!(e.contains(n), "{args:?}: {e}");
            }
        }
        let cmd = command_line(&["--ros-args", "-p", "use_sim_time:=true"], &[]);
        let p = layered(NODE_DEFAULT_YAML, &cmd, "/arm8r").unwrap();
        assert!(p.params.settings().node.use_sim_time);
    }

    #[test]
    fn log_filters() {
        let none = LogLevels::default();
        assert_eq!(
            filter_directives(&none, "arm8r", None),
            "info,rustdds=error,rustdds::network::udp_listener=off,rustdds::oversized=warn,\
             ros2_client=error"
        );
        assert_eq!(filter_directives(&none, "arm8r", Some("debug")), "debug");
        let node = LogLevels {
            default: None,
            loggers: vec![("arm8r".into(), LogLevel::Error)],
        };
        assert_eq!(
            filter_directives(&node, "arm8r", Some("debug")),
            "debug,arm8r=error"
        );
        // Another node's logger does not touch ours.
        assert!(!filter_directives(&node, "left.arm8r", None).contains("arm8r=error"));
    }
}
