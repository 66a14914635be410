//! The node's start-up parameters, layered as a ROS user expects (its logging is
//! [`crate::rcl::logging`]).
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

use super::params;
use crate::rcl::params_layering::{self, Assignment, RclParams};
use crate::rcl::ros_args::ParamSource;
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
    let command_line = RclParams::from_sources(sources, crate::rcl::param_file::read)?;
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
}
