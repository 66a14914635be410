//! Which parameter values reach the node, and in what order, as rcl and rclpy decide it
//! (`rcl_yaml_param_parser/src/parse.c`, rclpy's `_populate_node_parameters_from_rcl_params`).
//!
//! rcl gathers every `--params-file` and every `-p` override, in command-line order, into
//! one list of *node entries* ([`RclParams`]), each keyed by the node name it was written
//! for and holding its parameters in order. A key seen again (in the same file, a later
//! file, or as a `-p` prefix) reuses its entry: the new value replaces the old one in
//! place. rclpy then walks the entries in order and takes every entry whose key matches
//! the node's fully-qualified name ([`node_key_matches`]), a later value for a name
//! replacing an earlier one. So "later wins" holds between entries, not strictly
//! between files: a `/**` entry first created by an early file is applied before an
//! `arm8r` entry created later, even if the later file sets `/**` again.
//! `-p x:=1` is an entry `/**` like any other.
//!
//! Keys: nested mappings above `ros__parameters` join with `/` (`ns:` → `arm8r:` is
//! `ns/arm8r`); a key without a leading `/` gets one (`arm8r` is `/arm8r`, so it only
//! matches a node in the root namespace); `/*` stands for one name token, `/**` for any
//! number, so `/**` matches every node and `/**/arm8r` an `arm8r` in any namespace.
//! Mappings under `ros__parameters` join with `.` (`tprr: {vmax: 1}` is `tprr.vmax`).
//!
//! [`layer`] puts the node's own defaults (`config/default.yaml`, taken whatever its
//! node key) under all of that; run-time sets come after, through the parameter services.

use std::path::Path;

use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use yaml_serde::Value as Y;

use super::param_value::{from_yaml, ParamValue};
use super::ros_args::ParamSource;
use crate::error::Error;

/// One parameter value and where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    /// Dotted parameter name.
    pub name: String,
    /// Its value, typed as rcl types it.
    pub value: ParamValue,
    /// Where it was set: a file path, `-p rule`, or the defaults' source.
    pub source: String,
}

/// One node entry: a node key and its parameters, in first-set order.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeEntry {
    /// The key as rcl stores it (`/**`, `arm8r`, `ns/arm8r`, `/**/arm8r`, ...).
    pub key: String,
    /// Its parameters (each name once, with its latest value).
    pub params: Vec<Assignment>,
}

/// All node entries from the command line, as rcl's `rcl_params_t` holds them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RclParams {
    entries: Vec<NodeEntry>,
}

/// A YAML node with mapping entries in order and duplicate keys kept (libyaml, which
/// rcl reads files with, allows them; yaml_serde's own `Mapping` refuses them).
enum Tree {
    Value(Y),
    Map(Vec<(Y, Tree)>),
}

impl<'de> Deserialize<'de> for Tree {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(TreeVisitor)
    }
}

struct TreeVisitor;

impl<'de> Visitor<'de> for TreeVisitor {
    type Value = Tree;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a YAML value")
    }
    fn visit_bool<E>(self, v: bool) -> Result<Tree, E> {
        Ok(Tree::Value(Y::Bool(v)))
    }
    fn visit_i64<E>(self, v: i64) -> Result<Tree, E> {
        Ok(Tree::Value(Y::Number(v.into())))
    }
    fn visit_u64<E>(self, v: u64) -> Result<Tree, E> {
        Ok(Tree::Value(Y::Number(v.into())))
    }
    fn visit_f64<E>(self, v: f64) -> Result<Tree, E> {
        Ok(Tree::Value(Y::Number(v.into())))
    }
    fn visit_str<E>(self, v: &str) -> Result<Tree, E> {
        Ok(Tree::Value(Y::String(v.to_string())))
    }
    fn visit_unit<E>(self) -> Result<Tree, E> {
        Ok(Tree::Value(Y::Null))
    }
    fn visit_none<E>(self) -> Result<Tree, E> {
        Ok(Tree::Value(Y::Null))
    }
    fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Tree, D::Error> {
        Tree::deserialize(d)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Tree, A::Error> {
        let mut items = Vec::new();
        while let Some(item) = seq.next_element::<Y>()? {
            items.push(item);
        }
        Ok(Tree::Value(Y::Sequence(items)))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Tree, A::Error> {
        let mut entries = Vec::new();
        while let Some(key) = map.next_key::<Y>()? {
            entries.push((key, map.next_value::<Tree>()?));
        }
        Ok(Tree::Map(entries))
    }
    fn visit_enum<A: de::EnumAccess<'de>>(self, _: A) -> Result<Tree, A::Error> {
        Err(de::Error::custom(
            "YAML tags are not supported in parameter files",
        ))
    }
}

fn key_text(k: &Y) -> Result<String, String> {
    match k {
        Y::String(s) if !s.is_empty() => Ok(s.clone()),
        Y::Bool(b) => Ok(b.to_string()),
        Y::Number(n) => Ok(n.to_string()),
        other => Err(format!("a key must be a non-empty name, found {other:?}")),
    }
}

/// Joins node-key parts with `/` as rcl's namespace tracker does (no doubled `/`).
fn join_key(parts: &[String]) -> String {
    let mut out = String::new();
    for p in parts {
        if !out.is_empty() && !out.ends_with('/') {
            out.push('/');
        }
        out.push_str(p);
    }
    out
}

/// Checks a node key as rcl's `_validate_name` does: tokens of `[A-Za-z0-9_]` (or `*`,
/// `**`), a leading `/` optional.
fn validate_key(key: &str) -> Result<(), String> {
    if key == "/**" || key == "/*" {
        return Ok(());
    }
    let body = key.strip_prefix('/').unwrap_or(key);
    for token in body.split('/') {
        let ok = token == "*"
            || token == "**"
            || (!token.is_empty()
                && !token.as_bytes()[0].is_ascii_digit()
                && token
                    .bytes()
                    .all(|c| c.is_ascii_alphanumeric() || c == b'_'));
        if !ok {
            return Err(format!("'{key}' is not a valid node name or namespace"));
        }
    }
    Ok(())
}

/// Whether a params-file node key applies to the node `fqn` (`/ns/name`), by rclpy's
/// rule: the key gets a leading `/`, then `/*` matches one `/token` and `/**` any number
/// (including none); the whole name must match.
///
/// # Examples
/// ```
/// use arm8r::rcl::params_layering::node_key_matches;
/// assert!(node_key_matches("/**", "/left/arm8r"));
/// assert!(node_key_matches("/**/arm8r", "/left/arm8r"));
/// assert!(node_key_matches("arm8r", "/arm8r"));
/// assert!(!node_key_matches("arm8r", "/left/arm8r"));
/// assert!(node_key_matches("left/*", "/left/arm8r"));
/// ```
pub fn node_key_matches(key: &str, fqn: &str) -> bool {
    let key = if key.starts_with('/') {
        key.to_string()
    } else {
        format!("/{key}")
    };
    let pattern: Vec<&str> = key[1..].split('/').collect();
    let name: Vec<&str> = fqn.strip_prefix('/').unwrap_or(fqn).split('/').collect();
    fn token(s: &str) -> bool {
        !s.is_empty() && s.bytes().all(|c| c.is_ascii_alphanumeric() || c == b'_')
    }
    fn go(p: &[&str], n: &[&str]) -> bool {
        match p.split_first() {
            None => n.is_empty(),
            Some((&"**", rest)) => (0..=n.len())
                .take_while(|&k| n[..k].iter().all(|s| token(s)))
                .any(|k| go(rest, &n[k..])),
            Some((&"*", rest)) => n.first().is_some_and(|s| token(s)) && go(rest, &n[1..]),
            Some((lit, rest)) => n.first() == Some(lit) && go(rest, &n[1..]),
        }
    }
    go(&pattern, &name)
}

impl RclParams {
    /// No entries.
    pub fn new() -> Self {
        Self::default()
    }

    /// The entries in rcl's order.
    pub fn entries(&self) -> &[NodeEntry] {
        &self.entries
    }

    fn entry(&mut self, key: &str) -> &mut NodeEntry {
        let idx = match self.entries.iter().position(|e| e.key == key) {
            Some(i) => i,
            None => {
                self.entries.push(NodeEntry {
                    key: key.to_string(),
                    params: Vec::new(),
                });
                self.entries.len() - 1
            }
        };
        &mut self.entries[idx]
    }

    fn set(&mut self, key: &str, a: Assignment) {
        let entry = self.entry(key);
        match entry.params.iter_mut().find(|p| p.name == a.name) {
            Some(p) => *p = a,
            None => entry.params.push(a),
        }
    }

    /// Adds a `-p` override for node key `node` (`/**` without a prefix).
    pub fn add_override(&mut self, node: &str, name: &str, value: ParamValue, source: &str) {
        self.set(
            node,
            Assignment {
                name: name.to_string(),
                value,
                source: source.to_string(),
            },
        );
    }

    /// Adds a params file's entries (every YAML document in it). Errors name `source`
    /// and the offending key.
    ///
    /// # Examples
    /// ```
    /// use arm8r::rcl::params_layering::RclParams;
    /// use arm8r::rcl::ParamValue;
    /// let mut p = RclParams::new();
    /// p.add_file("/**:\n  ros__parameters:\n    tprr: {vmax: 0.4}\n", "f.yaml").unwrap();
    /// let got = p.for_node("/left/arm8r");
    /// assert_eq!((got[0].name.as_str(), &got[0].value), ("tprr.vmax", &ParamValue::Double(0.4)));
    /// assert!(p.add_file("arm8r:\n  rate_hz: 5\n", "g.yaml").unwrap_err().to_string().contains("g.yaml"));
    /// ```
    pub fn add_file(&mut self, text: &str, source: &str) -> Result<(), Error> {
        // Size, nesting and aliases, before the parser (as for every parameter file).
        super::param_file::check_text(text).map_err(|e| Error::file(source, e))?;
        for doc in yaml_serde::Deserializer::from_str(text) {
            let tree = Tree::deserialize(doc).map_err(|e| Error::file(source, e))?;
            match tree {
                Tree::Value(Y::Null) => {}
                Tree::Map(entries) => {
                    let mut path = Vec::new();
                    self.walk_node_level(&entries, &mut path, source)
                        .map_err(|e| Error::file(source, e))?;
                }
                Tree::Value(_) => {
                    return Err(Error::file(
                        source,
                        "expected a mapping of node names (e.g. `/**:` or `arm8r:`)",
                    ))
                }
            }
        }
        Ok(())
    }

    fn walk_node_level(
        &mut self,
        entries: &[(Y, Tree)],
        path: &mut Vec<String>,
        source: &str,
    ) -> Result<(), String> {
        for (k, v) in entries {
            let key = key_text(k)?;
            if key.starts_with("ros__parameters") {
                if path.is_empty() {
                    return Err(format!("no node name before '{key}'"));
                }
                let node = join_key(path);
                validate_key(&node)?;
                let Tree::Map(params) = v else {
                    return Err(format!(
                        "'{node}' → '{key}': expected a mapping of parameters"
                    ));
                };
                let mut flat = Vec::new();
                flatten("", params, &mut flat)?;
                for (name, value) in flat {
                    let source = source.to_string();
                    self.set(
                        &node,
                        Assignment {
                            name,
                            value,
                            source,
                        },
                    );
                }
            } else {
                let Tree::Map(inner) = v else {
                    return Err(format!(
                        "'{}': expected `ros__parameters:` under the node name",
                        join_key(&[join_key(path), key])
                    ));
                };
                path.push(key);
                self.walk_node_level(inner, path, source)?;
                path.pop();
            }
        }
        Ok(())
    }

    /// Collects `sources` (from [`super::ros_args::RosArgs::params`]) in order, reading
    /// each file with `read`.
    pub fn from_sources(
        sources: &[ParamSource],
        mut read: impl FnMut(&Path) -> Result<String, Error>,
    ) -> Result<Self, Error> {
        let mut out = Self::new();
        for s in sources {
            match s {
                ParamSource::File(path) => {
                    let text = read(path)?;
                    out.add_file(&text, &path.display().to_string())?;
                }
                ParamSource::Override {
                    node,
                    name,
                    value,
                    rule,
                } => out.add_override(
                    node,
                    name,
                    value.clone(),
                    &format!("-p {}", crate::error::quote(rule)),
                ),
            }
        }
        Ok(out)
    }

    /// The values for node `fqn`: every matching entry in order, each name once (in
    /// first-seen order) with its last value, as rclpy builds a node's overrides.
    pub fn for_node(&self, fqn: &str) -> Vec<Assignment> {
        let mut out: Vec<Assignment> = Vec::new();
        for e in self
            .entries
            .iter()
            .filter(|e| node_key_matches(&e.key, fqn))
        {
            for a in &e.params {
                merge(&mut out, a.clone());
            }
        }
        out
    }
}

fn merge(out: &mut Vec<Assignment>, a: Assignment) {
    match out.iter_mut().find(|p| p.name == a.name) {
        Some(p) => *p = a,
        None => out.push(a),
    }
}

fn flatten(
    prefix: &str,
    map: &[(Y, Tree)],
    out: &mut Vec<(String, ParamValue)>,
) -> Result<(), String> {
    for (k, v) in map {
        let key = key_text(k)?;
        let name = if prefix.is_empty() {
            key
        } else {
            format!("{prefix}.{key}")
        };
        match v {
            Tree::Map(inner) => flatten(&name, inner, out)?,
            Tree::Value(y) => out.push((name.clone(), from_yaml(y, &name)?)),
        }
    }
    Ok(())
}

/// The node's own defaults from a params file of ours (`config/default.yaml`): the
/// parameters of every entry, whatever its node key, so they hold in any namespace and
/// under any `__node` name.
pub fn defaults_from_yaml(text: &str, source: &str) -> Result<Vec<Assignment>, Error> {
    let mut p = RclParams::new();
    p.add_file(text, source)?;
    let mut out = Vec::new();
    for e in p.entries {
        for a in e.params {
            merge(&mut out, a);
        }
    }
    Ok(out)
}

/// The node's start-up parameters, layered: `defaults` first, then the command line's
/// values for node `fqn` ([`RclParams::for_node`]). Each name appears once, in
/// first-seen order, with the value that wins and where it came from; hand the list to
/// the parameter table as (name, value) pairs, all or nothing.
///
/// # Examples
/// ```
/// use arm8r::rcl::params_layering::{defaults_from_yaml, layer, RclParams};
/// use arm8r::rcl::ParamValue;
/// let defaults = defaults_from_yaml("arm8r:\n  ros__parameters:\n    rate_hz: 100.0\n    mode: sim\n", "default.yaml").unwrap();
/// let mut cmd = RclParams::new();
/// cmd.add_file("/**:\n  ros__parameters:\n    mode: external\n", "f.yaml").unwrap();
/// let got = layer(defaults, &cmd, "/left/arm8r");
/// assert_eq!(got[0].value, ParamValue::Double(100.0));
/// assert_eq!((&got[1].value, got[1].source.as_str()), (&ParamValue::String("external".into()), "f.yaml"));
/// ```
pub fn layer(defaults: Vec<Assignment>, command_line: &RclParams, fqn: &str) -> Vec<Assignment> {
    let mut out = defaults;
    for a in command_line.for_node(fqn) {
        merge(&mut out, a);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rcl::ros_args::parse;
    use std::string::String as S;
    use ParamValue::*;

    fn values(a: &[Assignment]) -> Vec<(S, ParamValue)> {
        a.iter()
            .map(|a| (a.name.clone(), a.value.clone()))
            .collect()
    }

    /// rclpy's own test resource (test/resources/test_node/wildcards.yaml), with its
    /// expectations from test_node.py for node2 in /ns and in /.
    const WILDCARDS: &str = r#"
/**:
  ros__parameters:
    full_wild: "full_wild"
/**:
  node2:
    ros__parameters:
      namespace_wild: "namespace_wild"
/**/node2:
  ros__parameters:
    namespace_wild_another: "namespace_wild_another"
/*:
  node2:
    ros__parameters:
      namespace_wild_one_star: "namespace_wild_one_star"
ns:
  "*":
    ros__parameters:
      node_wild_in_ns: "node_wild_in_ns"
/ns/*:
  ros__parameters:
    node_wild_in_ns_another: "node_wild_in_ns_another"
ns:
  node2:
    ros__parameters:
      explicit_in_ns: "explicit_in_ns"
"*":
  ros__parameters:
    node_wild_no_ns: "node_wild_no_ns"
node2:
  ros__parameters:
    explicit_no_ns: "explicit_no_ns"
ns:
  nodeX:
    ros__parameters:
      should_not_appear: "incorrect_node_name"
/**/nodeX:
  ros__parameters:
    should_not_appear: "incorrect_node_name"
nsX:
  node2:
    ros__parameters:
      should_not_appear: "incorrect_namespace"
/nsX/*:
  ros__parameters:
    should_not_appear: "incorrect_namespace"
"#;

    fn names(a: &[Assignment]) -> Vec<&str> {
        a.iter().map(|a| a.name.as_str()).collect()
    }

    #[test]
    fn rclpy_wildcard_resource() {
        let mut p = RclParams::new();
        p.add_file(WILDCARDS, "wildcards.yaml").unwrap();
        let in_ns = p.for_node("/ns/node2");
        let mut got = names(&in_ns);
        got.sort();
        assert_eq!(
            got,
            [
                "explicit_in_ns",
                "full_wild",
                "namespace_wild",
                "namespace_wild_another",
                "namespace_wild_one_star",
                "node_wild_in_ns",
                "node_wild_in_ns_another",
            ]
        );
        let root = p.for_node("/node2");
        let mut got = names(&root);
        got.sort();
        assert_eq!(
            got,
            [
                "explicit_no_ns",
                "full_wild",
                "namespace_wild",
                "namespace_wild_another",
                "node_wild_no_ns"
            ]
        );
    }

    #[test]
    fn later_entries_win_in_entry_order() {
        // rclpy's params_by_order.yaml: the last matching entry wins.
        let text = "/**:\n  node2:\n    ros__parameters:\n      a_value: first\n      foo: foo\n\
                    /ns:\n  node2:\n    ros__parameters:\n      a_value: second\n      bar: bar\n\
                    /*:\n  node2:\n    ros__parameters:\n      a_value: last_one_win\n";
        let mut p = RclParams::new();
        p.add_file(text, "f").unwrap();
        let got = p.for_node("/ns/node2");
        assert_eq!(
            values(&got),
            [
                (S::from("a_value"), String("last_one_win".into())),
                ("foo".into(), String("foo".into())),
                ("bar".into(), String("bar".into())),
            ]
        );
    }

    #[test]
    fn command_line_sources_share_one_entry_list() {
        let files = |path: &Path| -> Result<S, Error> {
            Ok(match path.to_str().unwrap() {
                "a.yaml" => "arm8r:\n  ros__parameters:\n    x: 1\n    y: 1\n",
                "b.yaml" => "/**:\n  ros__parameters:\n    x: 2\n",
                "c.yaml" => "arm8r:\n  ros__parameters:\n    x: 3\n    y: 3\n",
                other => panic!("{other}"),
            }
            .to_string())
        };
        let argv = [
            "arm8r",
            "--ros-args",
            "--params-file",
            "a.yaml",
            "--params-file",
            "b.yaml",
            "--params-file",
            "c.yaml",
        ];
        let ros = parse(argv.iter().map(|s| s.to_string())).unwrap().ros;
        let p = RclParams::from_sources(&ros.params, files).unwrap();
        // Entries: arm8r (created by a.yaml, updated by c.yaml), then /** (b.yaml): /**'s
        // x is applied after arm8r's although c.yaml came last. y from c.yaml wins.
        let got = p.for_node("/arm8r");
        assert_eq!(
            values(&got),
            [(S::from("x"), Integer(2)), ("y".into(), Integer(3))]
        );
        assert_eq!(got[0].source, "b.yaml");
        // In a namespace, `arm8r:` no longer matches.
        assert_eq!(
            values(&p.for_node("/left/arm8r")),
            [(S::from("x"), Integer(2))]
        );

        // -p is an entry /** like any other: after a /** file it wins...
        let argv = [
            "arm8r",
            "--ros-args",
            "--params-file",
            "b.yaml",
            "-p",
            "x:=9",
        ];
        let ros = parse(argv.iter().map(|s| s.to_string())).unwrap().ros;
        let p = RclParams::from_sources(&ros.params, files).unwrap();
        assert_eq!(values(&p.for_node("/arm8r")), [(S::from("x"), Integer(9))]);
        assert_eq!(p.for_node("/arm8r")[0].source, "-p x:=9");
        // ...and a later /** file replaces it.
        let argv = [
            "arm8r",
            "--ros-args",
            "-p",
            "x:=9",
            "--params-file",
            "b.yaml",
        ];
        let ros = parse(argv.iter().map(|s| s.to_string())).unwrap().ros;
        let p = RclParams::from_sources(&ros.params, files).unwrap();
        assert_eq!(values(&p.for_node("/arm8r")), [(S::from("x"), Integer(2))]);
    }

    #[test]
    fn nested_parameters_and_documents() {
        let text = "---\n/**:\n  ros__parameters:\n    tprr:\n      vmax: 0.5\n      alpha1_mode: constant\n\
                    ---\n/**:\n  ros__parameters:\n    tprr: {vmax: 0.25}\n    goal: [3, 1.5]\n";
        let mut p = RclParams::new();
        p.add_file(text, "f").unwrap();
        assert_eq!(
            values(&p.for_node("/arm8r")),
            [
                (S::from("tprr.vmax"), Double(0.25)),
                ("tprr.alpha1_mode".into(), String("constant".into())),
                ("goal".into(), DoubleArray(vec![3.0, 1.5])),
            ]
        );
        assert!(p.add_file("", "empty").is_ok());
    }

    #[test]
    fn malformed_files_name_the_file_and_key() {
        for (text, needle) in [
            ("ros__parameters:\n  x: 1\n", "no node name"),
            ("arm8r:\n  rate_hz: 5\n", "arm8r/rate_hz"),
            ("arm8r:\n  ros__parameters: 5\n", "expected a mapping"),
            ("arm8r:\n  ros__parameters:\n    goal: [1, [2]]\n", "goal"),
            ("arm8r:\n  ros__parameters:\n    goal:\n", "goal"),
            ("9bad:\n  ros__parameters:\n    x: 1\n", "9bad"),
            ("[1, 2]\n", "mapping of node names"),
            ("arm8r: {ros__parameters: {x: 1}\n", "bad.yaml"),
        ] {
            let e = RclParams::new()
                .add_file(text, "bad.yaml")
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("bad.yaml") && e.contains(needle),
                "{text:?}: {e}"
            );
        }
    }

    #[test]
    fn key_matching() {
        for (key, fqn, want) in [
            ("/**", "/arm8r", true),
            ("/**", "/a/b/arm8r", true),
            ("/*", "/arm8r", true),
            ("/*", "/a/arm8r", false),
            ("/**/arm8r", "/arm8r", true),
            ("/**/arm8r", "/a/b/arm8r", true),
            ("/**/arm8r", "/a/b/other", false),
            ("/a/*", "/a/arm8r", true),
            ("/a/*", "/a/b/arm8r", false),
            ("/**/foo/*/bar/node2", "/a/b/c/foo/d/bar/node2", true),
            ("/left/arm8r", "/left/arm8r", true),
            ("left/arm8r", "/left/arm8r", true),
            ("arm8r", "/left/arm8r", false),
            ("/left/arm8r", "/right/arm8r", false),
        ] {
            assert_eq!(node_key_matches(key, fqn), want, "{key} vs {fqn}");
        }
    }

    #[test]
    fn defaults_hold_in_any_namespace_and_come_first() {
        let d = defaults_from_yaml(
            "arm8r:\n  ros__parameters:\n    mode: sim\n    tprr:\n      vmax: 0.5\n",
            "config/default.yaml",
        )
        .unwrap();
        let mut cmd = RclParams::new();
        cmd.add_file(
            "/**/arm8r:\n  ros__parameters:\n    mode: external\n",
            "f.yaml",
        )
        .unwrap();
        cmd.add_override("/**", "tprr.vmax", Double(0.1), "-p tprr.vmax:=0.1");
        let got = layer(d, &cmd, "/lab/arm8r");
        assert_eq!(
            values(&got),
            [
                (S::from("mode"), String("external".into())),
                ("tprr.vmax".into(), Double(0.1))
            ]
        );
        assert_eq!(got[1].source, "-p tprr.vmax:=0.1");
        let got = layer(got, &RclParams::new(), "/x");
        assert_eq!(got[0].source, "f.yaml");
    }
}
