//! ROS 2 command-line arguments, parsed as rcl parses them (`rcl/src/rcl/arguments.c`,
//! Jazzy): what a launch file's `Node()` action or a user's `--ros-args ...` passes.
//!
//! - `--ros-args` starts a ROS section; `--` ends it; several sections may appear, and
//!   `--ros-args` inside a section is ignored, as in rcl.
//! - `-r`/`--remap RULE`: `from:=to` (topics and services), `rostopic://from:=to`,
//!   `rosservice://from:=to`, `__node:=name` (or `__name:=`), `__ns:=/ns`, each optionally
//!   prefixed `nodename:` so it only applies to that node ([`RemapRule`]).
//! - `-p`/`--param [nodename:]name:=value`: the value typed as rcl types YAML
//!   ([`super::param_value`]); without a prefix the override is for every node (`/**`).
//! - `--params-file FILE` (repeatable; sources are kept in command-line order, see
//!   [`super::params_layering`] for how rcl layers them).
//! - `--log-level [logger:=]level` (`debug`, `info`, `warn`, `error`, `fatal`, `unset`,
//!   any case), `--log-file-name PREFIX`, `--log-config-file FILE`,
//!   `--enable-/--disable-{stdout,rosout,external-lib}-logs`, `-e`/`--enclave NAME`: all
//!   accepted and kept; arm8r uses the log levels and the rosout switch.
//!
//! Anything else inside a ROS section is an error naming the argument (rclpy and rclcpp
//! refuse unknown ROS arguments the same way). Outside a section, an argument that parses
//! as a remap rule is taken as one (rcl's deprecated form, kept with a warning in
//! [`RosArgs::warnings`]); all other arguments are returned, in order, for clap.

use std::path::PathBuf;

use super::param_value::{parse_param_value, ParamValue};
use crate::error::quote;
use crate::error::Error;

/// What a remap rule applies to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RemapScope {
    /// `from:=to`: topics and services.
    Any,
    /// `rostopic://from:=to`.
    Topic,
    /// `rosservice://from:=to`.
    Service,
}

/// What a remap rule does.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RemapKind {
    /// Renames a topic or service: `from` and `to` as written (relative, absolute or
    /// `~/private`); both are expanded against the node's name and namespace when used.
    Name {
        /// Topics, services or both.
        scope: RemapScope,
        /// The name to match (after expansion, exactly).
        from: String,
        /// Its replacement.
        to: String,
    },
    /// `__node:=name`: the node's name.
    NodeName(String),
    /// `__ns:=/ns`: the node's namespace (absolute; a trailing `/` is dropped).
    Namespace(String),
}

/// One `-r`/`--remap` rule.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RemapRule {
    /// `nodename:` prefix: the rule only applies to a node of that name.
    pub node: Option<String>,
    /// What it does.
    pub kind: RemapKind,
}

/// A source of parameter values, in command-line order.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamSource {
    /// `-p [node:]name:=value`.
    Override {
        /// The node key: the prefix, or `/**` for every node (as rcl stores it).
        node: String,
        /// The parameter's dotted name.
        name: String,
        /// The value, typed as rcl types it.
        value: ParamValue,
        /// The rule as given, for messages.
        rule: String,
    },
    /// `--params-file FILE`.
    File(PathBuf),
}

/// A log severity as rcutils names them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum LogLevel {
    /// `unset`: inherit.
    Unset = 0,
    /// `debug`
    Debug = 10,
    /// `info`
    Info = 20,
    /// `warn`
    Warn = 30,
    /// `error`
    Error = 40,
    /// `fatal`
    Fatal = 50,
}

impl LogLevel {
    /// Parses a severity as rcutils does: the names above, in any case.
    ///
    /// # Examples
    /// ```
    /// use arm8r::rcl::ros_args::LogLevel;
    /// assert_eq!(LogLevel::parse("WARN"), Some(LogLevel::Warn));
    /// assert_eq!(LogLevel::parse("warning"), None);
    /// ```
    pub fn parse(text: &str) -> Option<Self> {
        Some(match text.to_ascii_uppercase().as_str() {
            "UNSET" => Self::Unset,
            "DEBUG" => Self::Debug,
            "INFO" => Self::Info,
            "WARN" => Self::Warn,
            "ERROR" => Self::Error,
            "FATAL" => Self::Fatal,
            _ => return None,
        })
    }

    /// The `tracing` level filter this severity maps to (`fatal` shows errors only;
    /// `unset` is `None`: inherit). With the `node` feature (the `tracing` crate).
    #[cfg(feature = "node")]
    pub fn tracing_filter(self) -> Option<tracing::level_filters::LevelFilter> {
        use tracing::level_filters::LevelFilter as F;
        match self {
            Self::Unset => None,
            Self::Debug => Some(F::DEBUG),
            Self::Info => Some(F::INFO),
            Self::Warn => Some(F::WARN),
            Self::Error | Self::Fatal => Some(F::ERROR),
        }
    }
}

/// `--log-level` settings: a default and per-logger levels (rcutils logger names,
/// dot-separated: `arm8r`, `ns.arm8r`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LogLevels {
    /// `--log-level LEVEL` (the last one given wins).
    pub default: Option<LogLevel>,
    /// `--log-level logger:=LEVEL`, in order (a later one for the same logger wins).
    pub loggers: Vec<(String, LogLevel)>,
}

impl LogLevels {
    /// The level for `logger` as rcutils resolves it: its own setting, else its nearest
    /// dotted ancestor's (`ns.arm8r` → `ns`), else the default; `Unset` settings are
    /// skipped. `None`: nothing was asked for.
    ///
    /// # Examples
    /// ```
    /// use arm8r::rcl::ros_args::{LogLevel, LogLevels};
    /// let l = LogLevels { default: Some(LogLevel::Warn), loggers: vec![("ns".into(), LogLevel::Debug)] };
    /// assert_eq!(l.effective("ns.arm8r"), Some(LogLevel::Debug));
    /// assert_eq!(l.effective("arm8r"), Some(LogLevel::Warn));
    /// ```
    pub fn effective(&self, logger: &str) -> Option<LogLevel> {
        let mut name = logger;
        loop {
            let own = self
                .loggers
                .iter()
                .rev()
                .find(|(n, _)| n == name)
                .map(|(_, l)| *l);
            if let Some(level) = own.filter(|l| *l != LogLevel::Unset) {
                return Some(level);
            }
            match name.rsplit_once('.') {
                Some((parent, _)) => name = parent,
                None => break,
            }
        }
        self.default.filter(|l| *l != LogLevel::Unset)
    }
}

/// Everything rcl would take from the command line.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// Remap rules in order (rcl uses the first that matches).
    pub remaps: Vec<RemapRule>,
    /// `-p` overrides and `--params-file`s, in command-line order.
    pub params: Vec<ParamSource>,
    /// `--log-level` settings.
    pub log_levels: LogLevels,
    /// `-e`/`--enclave` (accepted; arm8r has no DDS security).
    pub enclave: Option<String>,
    /// `--log-file-name` (accepted, unused: arm8r logs to stderr).
    pub log_file_name: Option<String>,
    /// `--log-config-file` (accepted, unused).
    pub log_config_file: Option<PathBuf>,
    /// `--enable-stdout-logs` (`true`) / `--disable-stdout-logs` (`false`).
    pub stdout_logs: Option<bool>,
    /// `--enable-rosout-logs` / `--disable-rosout-logs`.
    pub rosout_logs: Option<bool>,
    /// `--enable-external-lib-logs` / `--disable-external-lib-logs`.
    pub external_lib_logs: Option<bool>,
    /// Warnings rcl would print (deprecated remap rules outside `--ros-args`).
    pub warnings: Vec<String>,
}

/// The result of [`parse`]: the ROS arguments and what is left for the program.
#[derive(Debug, Clone, PartialEq)]
pub struct Parsed {
    /// The ROS arguments.
    pub ros: RosArgs,
    /// The other arguments in order, the program name first: hand these to clap.
    pub rest: Vec<String>,
}

/// Splits `argv` (program name first) into ROS arguments and the rest, as rcl does.
///
/// Errors name the offending argument: an unknown ROS argument, a flag without its
/// value, or a value rcl would refuse (a bad remap rule, parameter rule or log level).
///
/// # Examples
/// ```
/// use arm8r::rcl::ros_args::{parse, RemapKind};
/// let argv = ["arm8r", "node", "--ros-args", "-r", "__ns:=/left", "-p", "rate_hz:=50", "--", "-v"];
/// let p = parse(argv.iter().map(|s| s.to_string())).unwrap();
/// assert_eq!(p.rest, ["arm8r", "node", "-v"]);
/// assert_eq!(p.ros.remaps[0].kind, RemapKind::Namespace("/left".into()));
/// let err = parse(["arm8r", "--ros-args", "--bogus"].iter().map(|s| s.to_string())).unwrap_err();
/// assert!(err.to_string().contains("--bogus"));
/// ```
pub fn parse(argv: impl IntoIterator<Item = String>) -> Result<Parsed, Error> {
    let args: Vec<String> = argv.into_iter().collect();
    let mut ros = RosArgs::default();
    let mut rest = Vec::new();
    let mut in_ros = false;
    let mut i = 0;
    if let Some(program) = args.first() {
        rest.push(program.clone());
        i = 1;
    }
    while i < args.len() {
        let arg = args[i].as_str();
        i += 1;
        if !in_ros {
            if arg == "--ros-args" {
                in_ros = true;
            } else if let Ok(rule) = parse_remap_rule(arg) {
                ros.warnings.push(format!(
                    "found remap rule '{arg}': this syntax is deprecated, use '--ros-args --remap {arg}'"
                ));
                ros.remaps.push(rule);
            } else {
                rest.push(arg.to_string());
            }
            continue;
        }
        match arg {
            "--ros-args" => {}
            "--" => in_ros = false,
            "-p" | "--param" => {
                let rule = value_of(&args, &mut i, arg, "no parameter override rule")?;
                ros.params
                    .push(parse_param_rule(rule).map_err(|e| arg_error(arg, rule, &e))?);
            }
            "-r" | "--remap" => {
                let rule = value_of(&args, &mut i, arg, "no remap rule")?;
                ros.remaps
                    .push(parse_remap_rule(rule).map_err(|e| arg_error(arg, rule, &e))?);
            }
            "--params-file" => {
                let file = value_of(&args, &mut i, arg, "no file path")?;
                ros.params.push(ParamSource::File(PathBuf::from(file)));
            }
            "--log-level" => {
                let rule = value_of(&args, &mut i, arg, "no log level")?;
                parse_log_level(rule, &mut ros.log_levels).map_err(|e| arg_error(arg, rule, &e))?;
            }
            "--log-file-name" => {
                let v = value_of(&args, &mut i, arg, "no file name prefix")?;
                ros.log_file_name = Some(v.to_string());
            }
            "--log-config-file" => {
                let v = value_of(&args, &mut i, arg, "no file path")?;
                ros.log_config_file = Some(PathBuf::from(v));
            }
            "-e" | "--enclave" => {
                let v = value_of(&args, &mut i, arg, "no enclave path")?;
                ros.enclave = Some(v.to_string());
            }
            other => {
                let switch = [
                    ("stdout-logs", &mut ros.stdout_logs),
                    ("rosout-logs", &mut ros.rosout_logs),
                    ("external-lib-logs", &mut ros.external_lib_logs),
                ]
                .into_iter()
                .find_map(|(suffix, slot)| {
                    if other.strip_prefix("--enable-") == Some(suffix) {
                        Some((slot, true))
                    } else if other.strip_prefix("--disable-") == Some(suffix) {
                        Some((slot, false))
                    } else {
                        None
                    }
                });
                match switch {
                    Some((slot, on)) => *slot = Some(on),
                    None => return Err(Error::input(
                        format!("ROS argument '{other}'"),
                        "unknown ROS argument (after --ros-args; end the ROS arguments with '--')",
                    )),
                }
            }
        }
    }
    Ok(Parsed { ros, rest })
}

fn value_of<'a>(
    args: &'a [String],
    i: &mut usize,
    flag: &str,
    what: &str,
) -> Result<&'a str, Error> {
    match args.get(*i) {
        Some(v) => {
            *i += 1;
            Ok(v)
        }
        None => Err(Error::input(
            format!("ROS argument '{flag}'"),
            format!("trailing {flag} flag: {what} found"),
        )),
    }
}

fn arg_error(flag: &str, rule: &str, reason: &str) -> Error {
    Error::input(
        format!("ROS argument '{flag} {}'", quote(rule)),
        reason.to_string(),
    )
}

/// A name token as rcl's lexer reads it: `(([a-zA-Z](_)?)|_)([0-9a-zA-Z](_)?)*`, i.e.
/// letters, digits and single underscores, not starting with a digit.
pub fn is_token(s: &str) -> bool {
    let b = s.as_bytes();
    !b.is_empty()
        && !b[0].is_ascii_digit()
        && b.iter().all(|c| c.is_ascii_alphanumeric() || *c == b'_')
        && !s.contains("__")
}

/// `/`, or `/` then tokens separated by single slashes (one trailing slash allowed).
fn is_fq_namespace(ns: &str) -> bool {
    if ns == "/" {
        return true;
    }
    let Some(body) = ns.strip_prefix('/') else {
        return false;
    };
    let body = body.strip_suffix('/').unwrap_or(body);
    !body.is_empty() && body.split('/').all(is_token)
}

/// Splits an optional `nodename:` prefix (a token followed by a single `:`).
fn node_prefix(rule: &str) -> (Option<&str>, &str) {
    if let Some(pos) = rule.find(':') {
        let (head, tail) = (&rule[..pos], &rule[pos + 1..]);
        // `rostopic://` and `rosservice://` are one lexeme in rcl, not a prefix.
        if !tail.starts_with('=') && !tail.starts_with("//") && is_token(head) {
            return (Some(head), tail);
        }
    }
    (None, rule)
}

/// `'/'`- or `'~/'`-led, then tokens separated by single slashes.
fn check_name_side(side: &str, what: &str) -> Result<(), String> {
    let body = side
        .strip_prefix("~/")
        .or_else(|| side.strip_prefix('/'))
        .unwrap_or(side);
    for part in body.split('/') {
        if part == "*" || part == "**" {
            return Err(format!(
                "wildcard '{part}' is not implemented (in the {what})"
            ));
        }
        if part.len() == 2 && part.starts_with('\\') {
            return Err(format!(
                "backreferences are not implemented (in the {what})"
            ));
        }
        if !is_token(part) {
            return Err(format!(
                "'{}' is not a valid {what}: names are letters, digits and single \
                 underscores between slashes, not starting with a digit",
                quote(side)
            ));
        }
    }
    Ok(())
}

/// Parses one remap rule as rcl does (`_rcl_parse_remap_rule`).
///
/// # Examples
/// ```
/// use arm8r::rcl::ros_args::{parse_remap_rule, RemapKind, RemapScope};
/// let r = parse_remap_rule("arm8r:goal:=/left/goal").unwrap();
/// assert_eq!(r.node.as_deref(), Some("arm8r"));
/// assert_eq!(r.kind, RemapKind::Name { scope: RemapScope::Any, from: "goal".into(), to: "/left/goal".into() });
/// assert!(parse_remap_rule("__ns:=relative").is_err());
/// ```
pub fn parse_remap_rule(rule: &str) -> Result<RemapRule, String> {
    let (node, body) = node_prefix(rule);
    let (lhs, rhs) = body
        .split_once(":=")
        .ok_or_else(|| "a remap rule is 'from:=to' (no ':=' found)".to_string())?;
    let node = node.map(str::to_string);
    if lhs == "__node" || lhs == "__name" {
        if !is_token(rhs) {
            return Err(format!("node name not remapped to invalid name '{rhs}'"));
        }
        return Ok(RemapRule {
            node,
            kind: RemapKind::NodeName(rhs.to_string()),
        });
    }
    if lhs == "__ns" {
        if !is_fq_namespace(rhs) {
            return Err(format!(
                "namespace not remapped to a fully qualified name (found: '{rhs}')"
            ));
        }
        let ns = if rhs.len() > 1 {
            rhs.trim_end_matches('/')
        } else {
            rhs
        };
        return Ok(RemapRule {
            node,
            kind: RemapKind::Namespace(ns.to_string()),
        });
    }
    let (scope, from) = if let Some(f) = lhs.strip_prefix("rostopic://") {
        (RemapScope::Topic, f)
    } else if let Some(f) = lhs.strip_prefix("rosservice://") {
        (RemapScope::Service, f)
    } else {
        (RemapScope::Any, lhs)
    };
    check_name_side(from, "match name")?;
    check_name_side(rhs, "replacement name")?;
    Ok(RemapRule {
        node,
        kind: RemapKind::Name {
            scope,
            from: from.to_string(),
            to: rhs.to_string(),
        },
    })
}

/// Parses `[node:]name:=value` as rcl does (`_rcl_parse_param_rule`): the name is
/// tokens joined by `.` (or `/`), the value is typed as rcl types YAML.
pub fn parse_param_rule(rule: &str) -> Result<ParamSource, String> {
    let (node, body) = node_prefix(rule);
    let (name, value) = body
        .split_once(":=")
        .ok_or_else(|| "a parameter rule is 'name:=value' (no ':=' found)".to_string())?;
    let name_ok = !name.is_empty() && name.split(['.', '/']).all(is_token);
    if !name_ok {
        return Err(format!(
            "'{}' is not a valid parameter name: dot-separated tokens of letters, \
             digits and single underscores, not starting with a digit",
            quote(name)
        ));
    }
    let value =
        parse_param_value(value).map_err(|e| format!("parameter '{}': {e}", quote(name)))?;
    Ok(ParamSource::Override {
        node: node.unwrap_or("/**").to_string(),
        name: name.to_string(),
        value,
        rule: rule.to_string(),
    })
}

/// Parses `--log-level`'s value: `level` or `logger:=level` (`_rcl_parse_log_level`).
fn parse_log_level(rule: &str, levels: &mut LogLevels) -> Result<(), String> {
    let bad = || {
        format!(
            "'{rule}' does not use a valid severity level (debug, info, warn, error, fatal, unset)"
        )
    };
    match rule.split_once(":=") {
        Some((logger, level)) => {
            if logger.is_empty() {
                return Err("the logger name is empty".into());
            }
            if !logger
                .bytes()
                .all(|c| c.is_ascii_alphanumeric() || c == b'_' || c == b'.' || c == b'/')
            {
                return Err(format!("'{logger}' is not a valid logger name"));
            }
            let level = LogLevel::parse(level).ok_or_else(bad)?;
            levels.loggers.push((logger.to_string(), level));
        }
        None => levels.default = Some(LogLevel::parse(rule).ok_or_else(bad)?),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(args: &[&str]) -> Result<Parsed, Error> {
        parse(
            std::iter::once("arm8r")
                .chain(args.iter().copied())
                .map(String::from),
        )
    }

    #[test]
    fn sections_end_with_double_dash_and_may_repeat() {
        let r = p(&[
            "node",
            "--ros-args",
            "-r",
            "a:=b",
            "--",
            "--verbose",
            "--ros-args",
            "--remap",
            "c:=d",
            "--ros-args",
            "-p",
            "x:=1",
        ])
        .unwrap();
        assert_eq!(r.rest, ["arm8r", "node", "--verbose"]);
        assert_eq!(r.ros.remaps.len(), 2);
        assert_eq!(r.ros.params.len(), 1);
        // Without a section nothing is taken.
        let r = p(&["node", "--params-file", "f.yaml"]).unwrap();
        assert_eq!(r.rest, ["arm8r", "node", "--params-file", "f.yaml"]);
        assert_eq!(r.ros, RosArgs::default());
    }

    #[test]
    fn unknown_or_incomplete_ros_arguments_name_the_argument() {
        let e = p(&["--ros-args", "--frobnicate"]).unwrap_err().to_string();
        assert!(e.contains("--frobnicate"), "{e}");
        let e = p(&["--ros-args", "-r"]).unwrap_err().to_string();
        assert!(e.contains("-r") && e.contains("no remap rule"), "{e}");
        let e = p(&["--ros-args", "-p", "rate_hz"]).unwrap_err().to_string();
        assert!(e.contains("rate_hz") && e.contains(":="), "{e}");
        let e = p(&["--ros-args", "--log-level", "loud"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("loud"), "{e}");
        let e = p(&["--ros-args", "-r", "goal:=a//b"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("a//b"), "{e}");
        // After `--`, the same word is the program's.
        assert_eq!(
            p(&["--ros-args", "--", "--frobnicate"]).unwrap().rest[1],
            "--frobnicate"
        );
    }

    #[test]
    fn remap_rules() {
        use RemapKind::*;
        let r = parse_remap_rule("__node:=left_arm").unwrap();
        assert_eq!((r.node, r.kind), (None, NodeName("left_arm".into())));
        assert_eq!(
            parse_remap_rule("__name:=x").unwrap().kind,
            NodeName("x".into())
        );
        assert_eq!(
            parse_remap_rule("__ns:=/a/b/").unwrap().kind,
            Namespace("/a/b".into())
        );
        assert_eq!(
            parse_remap_rule("__ns:=/").unwrap().kind,
            Namespace("/".into())
        );
        for bad in [
            "__ns:=a",
            "__ns:=/a//b",
            "__node:=9x",
            "__node:=a/b",
            "x:=",
            ":=y",
            "a__b:=c",
            "/*:=x",
            "a:=\\1",
            "__foo:=x",
            "goal",
        ] {
            assert!(parse_remap_rule(bad).is_err(), "{bad}");
        }
        let r = parse_remap_rule("rosservice://~/get_parameters:=/p").unwrap();
        assert_eq!(
            r.kind,
            Name {
                scope: RemapScope::Service,
                from: "~/get_parameters".into(),
                to: "/p".into()
            }
        );
        let r = parse_remap_rule("arm8r:__ns:=/left").unwrap();
        assert_eq!(r.node.as_deref(), Some("arm8r"));
    }

    #[test]
    fn param_rules_default_to_every_node() {
        let r = p(&[
            "--ros-args",
            "-p",
            "tprr.vmax:=0.4",
            "--param",
            "arm8r:controller:=apf",
        ])
        .unwrap();
        match &r.ros.params[..] {
            [ParamSource::Override {
                node: n1,
                name: a,
                value: v1,
                ..
            }, ParamSource::Override {
                node: n2,
                name: b,
                value: v2,
                ..
            }] => {
                assert_eq!((n1.as_str(), a.as_str()), ("/**", "tprr.vmax"));
                assert_eq!(v1, &ParamValue::Double(0.4));
                assert_eq!((n2.as_str(), b.as_str()), ("arm8r", "controller"));
                assert_eq!(v2, &ParamValue::String("apf".into()));
            }
            other => panic!("{other:?}"),
        }
        assert!(parse_param_rule("3d:=1").is_err());
        assert!(parse_param_rule("a..b:=1").is_err());
        assert!(parse_param_rule("a:=").is_err());
    }

    #[test]
    fn files_keep_their_order_with_overrides() {
        let r = p(&[
            "--ros-args",
            "--params-file",
            "a.yaml",
            "-p",
            "x:=1",
            "--params-file",
            "b.yaml",
        ])
        .unwrap();
        let kinds: Vec<String> = r
            .ros
            .params
            .iter()
            .map(|s| match s {
                ParamSource::File(f) => f.display().to_string(),
                ParamSource::Override { name, .. } => name.clone(),
            })
            .collect();
        assert_eq!(kinds, ["a.yaml", "x", "b.yaml"]);
    }

    #[test]
    fn log_levels_and_switches() {
        let r = p(&[
            "--ros-args",
            "--log-level",
            "WARN",
            "--log-level",
            "arm8r:=debug",
            "--log-level",
            "rcl:=Error",
            "--disable-rosout-logs",
            "--enable-stdout-logs",
            "-e",
            "/enc",
            "--log-file-name",
            "x",
            "--log-config-file",
            "c.conf",
        ])
        .unwrap();
        let l = &r.ros.log_levels;
        assert_eq!(l.default, Some(LogLevel::Warn));
        assert_eq!(l.effective("arm8r"), Some(LogLevel::Debug));
        assert_eq!(l.effective("arm8r.child"), Some(LogLevel::Debug));
        assert_eq!(l.effective("rcl"), Some(LogLevel::Error));
        assert_eq!(l.effective("other"), Some(LogLevel::Warn));
        assert_eq!(r.ros.rosout_logs, Some(false));
        assert_eq!(r.ros.stdout_logs, Some(true));
        assert_eq!(r.ros.enclave.as_deref(), Some("/enc"));
        assert_eq!(LogLevels::default().effective("arm8r"), None);
        assert!(p(&["--ros-args", "--log-level", ":=debug"]).is_err());
    }

    #[test]
    fn deprecated_remaps_outside_a_section_warn() {
        let r = p(&["node", "goal:=g2"]).unwrap();
        assert_eq!(r.rest, ["arm8r", "node"]);
        assert_eq!(r.ros.remaps.len(), 1);
        assert!(r.ros.warnings[0].contains("deprecated"));
    }
}
