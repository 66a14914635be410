//! Node, topic and service names resolved as rcl resolves them (`rcl/src/rcl/node.c`,
//! `expand_topic_name.c`, `remap.c`, `node_resolve_name.c`; `rmw/validate_*.c`).
//!
//! - The node's name and namespace come from the code's defaults, then the first
//!   `__node:=` rule that applies (its `nodename:` prefix, if any, compared with the
//!   original name), then the first `__ns:=` rule (prefix compared with the new name).
//! - A topic or service name is expanded: `~` → the node's fully-qualified name, `{node}`
//!   → its name, `{ns}`/`{namespace}` → its namespace, a relative name goes under the
//!   namespace (`goal` in `/left` → `/left/goal`), an absolute one stays.
//! - Then the first matching remap rule applies: its match side, expanded the same way,
//!   must equal the expanded name exactly; its replacement is expanded too. Rules with a
//!   `nodename:` prefix apply only to the node of that (final) name.
//! - The result is validated with rmw's rules for fully-qualified names (absolute, `[A-Za-z0-9_/]`,
//!   no empty or digit-led token, no trailing `/`, at most 247 characters) and one
//!   more: no `__`, which rcl allows but ros2-client's `Name` refuses.

use super::ros_args::{RemapKind, RemapRule, RemapScope};
use crate::error::quote;
use crate::error::Error;

/// rmw's limit on a fully-qualified topic name (255 less 8 for DDS prefixes).
pub const TOPIC_MAX_LEN: usize = 247;
/// rmw's limit on a namespace.
pub const NAMESPACE_MAX_LEN: usize = TOPIC_MAX_LEN - 2;
/// rmw's limit on a node name.
pub const NODE_NAME_MAX_LEN: usize = 255;

/// Checks a node name as `rmw_validate_node_name` does.
///
/// # Examples
/// ```
/// use arm8r::rcl::names::validate_node_name;
/// assert!(validate_node_name("arm8r").is_ok());
/// assert!(validate_node_name("8arm").is_err());
/// ```
pub fn validate_node_name(name: &str) -> Result<(), String> {
    if name.is_empty() {
        return Err("node name must not be empty".into());
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '_'))
    {
        return Err(format!(
            "node name '{}' contains '{c}': only letters, digits and underscores are allowed",
            quote(name)
        ));
    }
    if name.as_bytes()[0].is_ascii_digit() {
        return Err(format!(
            "node name '{}' must not start with a digit",
            quote(name)
        ));
    }
    if name.len() > NODE_NAME_MAX_LEN {
        return Err(format!(
            "node name is longer than {NODE_NAME_MAX_LEN} characters"
        ));
    }
    Ok(())
}

/// Checks a fully-qualified topic or service name as `rmw_validate_full_topic_name`
/// does, plus ros2-client's ban on `__`.
///
/// # Examples
/// ```
/// use arm8r::rcl::names::validate_full_name;
/// assert!(validate_full_name("/left/goal").is_ok());
/// assert!(validate_full_name("goal").is_err());
/// assert!(validate_full_name("/a//b").is_err());
/// ```
pub fn validate_full_name(name: &str) -> Result<(), String> {
    let fail = |why: &str| Err(format!("'{}' is not a valid name: {why}", quote(name)));
    if name.is_empty() {
        return fail("it is empty");
    }
    if !name.starts_with('/') {
        return fail("it is not absolute");
    }
    if name.ends_with('/') {
        return fail("it ends with '/'");
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '/'))
    {
        return fail(&format!(
            "'{c}' is not allowed (letters, digits, '_' and '/')"
        ));
    }
    for token in name[1..].split('/') {
        if token.is_empty() {
            return fail("it contains '//'");
        }
        if token.as_bytes()[0].is_ascii_digit() {
            return fail(&format!("token '{token}' starts with a digit"));
        }
    }
    if name.contains("__") {
        return fail("it contains '__' (ros2-client refuses double underscores)");
    }
    if name.len() > TOPIC_MAX_LEN {
        return fail(&format!("it is longer than {TOPIC_MAX_LEN} characters"));
    }
    Ok(())
}

/// Checks a namespace as `rmw_validate_namespace` does (`/` is valid).
pub fn validate_namespace(ns: &str) -> Result<(), String> {
    if ns == "/" {
        return Ok(());
    }
    validate_full_name(ns).map_err(|e| format!("namespace {e}"))?;
    if ns.len() > NAMESPACE_MAX_LEN {
        return Err(format!(
            "namespace is longer than {NAMESPACE_MAX_LEN} characters"
        ));
    }
    Ok(())
}

/// Checks a name before expansion as `rcl_validate_topic_name` does: `~` only first
/// and followed by `/`, balanced `{..}` substitutions, no digit-led token.
pub fn validate_topic_name(name: &str) -> Result<(), String> {
    let fail = |why: &str| {
        Err(format!(
            "'{}' is not a valid topic name: {why}",
            quote(name)
        ))
    };
    if name.is_empty() {
        return fail("it is empty");
    }
    if name.ends_with('/') {
        return fail("it ends with '/'");
    }
    if name.len() > 1 && name.starts_with('~') && !name.starts_with("~/") {
        return fail("'~' must be followed by '/'");
    }
    let mut in_brace = false;
    for (i, c) in name.char_indices() {
        match c {
            c if c.is_ascii_alphanumeric() || c == '_' => {}
            '/' if !in_brace => {}
            '~' if i == 0 => {}
            '{' if !in_brace => in_brace = true,
            '}' if in_brace => in_brace = false,
            c => return fail(&format!("'{c}' is not allowed here")),
        }
    }
    if in_brace {
        return fail("unmatched '{'");
    }
    let digit_led = name
        .split(['/', '{'])
        .any(|t| t.as_bytes().first().is_some_and(u8::is_ascii_digit));
    if digit_led {
        return fail("a token starts with a digit");
    }
    Ok(())
}

/// Splits an absolute name into namespace and base name, as ros2-client's
/// `Name::new(namespace, base)` wants them.
///
/// # Examples
/// ```
/// use arm8r::rcl::names::split_name;
/// assert_eq!(split_name("/left/goal"), ("/left", "goal"));
/// assert_eq!(split_name("/goal"), ("/", "goal"));
/// ```
pub fn split_name(full: &str) -> (&str, &str) {
    match full.rsplit_once('/') {
        Some(("", base)) => ("/", base),
        Some((ns, base)) => (ns, base),
        None => ("/", full),
    }
}

/// A node's resolved name and namespace, and the remap rules that rename its topics.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeNames {
    name: String,
    namespace: String,
    rules: Vec<RemapRule>,
}

impl NodeNames {
    /// The node named `name` in `namespace` (relative namespaces are made absolute, as
    /// rcl does), after `__node:=`/`__ns:=` rules in `rules`. Errors name the bad
    /// name or namespace.
    ///
    /// # Examples
    /// ```
    /// use arm8r::rcl::names::NodeNames;
    /// use arm8r::rcl::ros_args::parse_remap_rule;
    /// let rules = ["__ns:=/left", "goal:=target"].map(|r| parse_remap_rule(r).unwrap());
    /// let n = NodeNames::new("arm8r", "/", &rules).unwrap();
    /// assert_eq!(n.fully_qualified_name(), "/left/arm8r");
    /// assert_eq!(n.resolve_topic("goal").unwrap(), "/left/target");
    /// assert_eq!(n.resolve_topic("/diagnostics").unwrap(), "/diagnostics");
    /// assert_eq!(n.resolve_service("~/get_parameters").unwrap(), "/left/arm8r/get_parameters");
    /// ```
    pub fn new(name: &str, namespace: &str, rules: &[RemapRule]) -> Result<Self, Error> {
        let first = |pick: &dyn Fn(&RemapKind) -> Option<String>, node: &str| {
            rules.iter().find_map(|r| {
                let applies = r.node.as_deref().is_none_or(|n| n == node);
                pick(&r.kind).filter(|_| applies)
            })
        };
        let name = first(
            &|k| match k {
                RemapKind::NodeName(n) => Some(n.clone()),
                _ => None,
            },
            name,
        )
        .unwrap_or_else(|| name.to_string());
        validate_node_name(&name).map_err(|e| Error::config("__node", e))?;
        let namespace = first(
            &|k| match k {
                RemapKind::Namespace(ns) => Some(ns.clone()),
                _ => None,
            },
            &name,
        )
        .unwrap_or_else(|| match namespace {
            "" => "/".to_string(),
            ns if ns.starts_with('/') => ns.to_string(),
            ns => format!("/{ns}"),
        });
        validate_namespace(&namespace).map_err(|e| Error::config("__ns", e))?;
        Ok(Self {
            name,
            namespace,
            rules: rules.to_vec(),
        })
    }

    /// The node's name (`arm8r` unless remapped).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The node's namespace (`/` unless remapped).
    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    /// `/ns/name` (`/name` in the root namespace).
    pub fn fully_qualified_name(&self) -> String {
        if self.namespace == "/" {
            format!("/{}", self.name)
        } else {
            format!("{}/{}", self.namespace, self.name)
        }
    }

    /// rcl's logger name: the namespace without its leading `/`, with `.` for `/`, then
    /// `.` and the name (`left.arm8r`; just `arm8r` in the root namespace).
    pub fn logger_name(&self) -> String {
        if self.namespace == "/" {
            self.name.clone()
        } else {
            format!("{}.{}", self.namespace[1..].replace('/', "."), self.name)
        }
    }

    /// Expands `name` against this node as `rcl_expand_topic_name` does (no remapping).
    pub fn expand(&self, name: &str) -> Result<String, Error> {
        validate_topic_name(name).map_err(|e| Error::config(quote(name), e))?;
        let mut out = match name.strip_prefix('~') {
            Some(rest) => format!("{}{rest}", self.fully_qualified_name()),
            None => name.to_string(),
        };
        while let Some(open) = out.find('{') {
            let close = open + out[open..].find('}').unwrap_or(0);
            let value = match &out[open + 1..close] {
                "node" => self.name.clone(),
                "ns" | "namespace" => self.namespace.clone(),
                other => {
                    return Err(Error::config(
                        name,
                        format!("unknown substitution {{{other}}}"),
                    ))
                }
            };
            out.replace_range(open..=close, &value);
        }
        if !out.starts_with('/') {
            out = if self.namespace == "/" {
                format!("/{out}")
            } else {
                format!("{}/{out}", self.namespace)
            };
        }
        Ok(out)
    }

    fn resolve(&self, name: &str, service: bool) -> Result<String, Error> {
        let expanded = self.expand(name)?;
        let mut out = expanded.clone();
        for rule in &self.rules {
            let RemapKind::Name { scope, from, to } = &rule.kind else {
                continue;
            };
            let scope_ok = match scope {
                RemapScope::Any => true,
                RemapScope::Topic => !service,
                RemapScope::Service => service,
            };
            if !scope_ok || rule.node.as_deref().is_some_and(|n| n != self.name) {
                continue;
            }
            // A match side that does not expand (bad substitution) never matches, as in rcl.
            if self.expand(from).ok().as_deref() == Some(expanded.as_str()) {
                out = self.expand(to)?;
                break;
            }
        }
        validate_full_name(&out).map_err(|e| Error::config(quote(name), e))?;
        Ok(out)
    }

    /// The topic `name` resolves to: expanded, then remapped, then validated.
    pub fn resolve_topic(&self, name: &str) -> Result<String, Error> {
        self.resolve(name, false)
    }

    /// The service `name` resolves to (only `rosservice://` and untyped rules apply).
    /// The parameter services are `~/get_parameters` and so on.
    pub fn resolve_service(&self, name: &str) -> Result<String, Error> {
        self.resolve(name, true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rcl::ros_args::parse_remap_rule;

    fn node(rules: &[&str]) -> NodeNames {
        let rules: Vec<RemapRule> = rules.iter().map(|r| parse_remap_rule(r).unwrap()).collect();
        NodeNames::new("arm8r", "/", &rules).unwrap()
    }

    #[test]
    fn relative_private_and_absolute_names() {
        let n = node(&["__ns:=/lab/left"]);
        assert_eq!(n.namespace(), "/lab/left");
        assert_eq!(n.logger_name(), "lab.left.arm8r");
        assert_eq!(n.resolve_topic("goal").unwrap(), "/lab/left/goal");
        assert_eq!(n.resolve_topic("a/b").unwrap(), "/lab/left/a/b");
        assert_eq!(n.resolve_topic("/diagnostics").unwrap(), "/diagnostics");
        assert_eq!(
            n.resolve_topic("~/status").unwrap(),
            "/lab/left/arm8r/status"
        );
        assert_eq!(n.resolve_topic("~").unwrap(), "/lab/left/arm8r");
        assert_eq!(n.resolve_topic("{node}/x").unwrap(), "/lab/left/arm8r/x");
        assert_eq!(n.resolve_topic("{ns}/y").unwrap(), "/lab/left/y");
        let root = node(&[]);
        assert_eq!(root.fully_qualified_name(), "/arm8r");
        assert_eq!(root.logger_name(), "arm8r");
        assert_eq!(root.resolve_topic("joint_states").unwrap(), "/joint_states");
    }

    #[test]
    fn remaps_match_the_expanded_name_exactly_and_first_wins() {
        let n = node(&[
            "__ns:=/left",
            "/left/goal:=/shared/goal",
            "goal:=ignored",
            "obstacle:=~/obs",
        ]);
        assert_eq!(n.resolve_topic("goal").unwrap(), "/shared/goal");
        assert_eq!(n.resolve_topic("/left/goal").unwrap(), "/shared/goal");
        assert_eq!(n.resolve_topic("obstacle").unwrap(), "/left/arm8r/obs");
        // `goal` in another namespace is a different name.
        assert_eq!(n.resolve_topic("/goal").unwrap(), "/goal");
        // A prefix sub-name does not match.
        assert_eq!(n.resolve_topic("goal/x").unwrap(), "/left/goal/x");
    }

    #[test]
    fn node_prefixes_and_scopes() {
        let n = node(&[
            "other:goal:=nope",
            "arm8r:obstacles:=obs",
            "rosservice://goal:=svc",
        ]);
        assert_eq!(n.resolve_topic("goal").unwrap(), "/goal");
        assert_eq!(n.resolve_service("goal").unwrap(), "/svc");
        assert_eq!(n.resolve_topic("obstacles").unwrap(), "/obs");
        // __node applies first; a later prefix compares against the new name.
        let n = node(&["__node:=right", "right:__ns:=/r", "arm8r:__ns:=/a"]);
        assert_eq!(n.fully_qualified_name(), "/r/right");
        let n = node(&["other:__node:=x", "__node:=y"]);
        assert_eq!(n.name(), "y");
    }

    #[test]
    fn namespaces_given_by_the_code_are_made_absolute() {
        assert_eq!(NodeNames::new("a", "", &[]).unwrap().namespace(), "/");
        assert_eq!(NodeNames::new("a", "ns", &[]).unwrap().namespace(), "/ns");
        let e = NodeNames::new("9a", "/", &[]).unwrap_err().to_string();
        assert!(e.contains("9a"), "{e}");
        assert!(NodeNames::new("a", "/x//y", &[]).is_err());
    }

    #[test]
    fn bad_names_are_refused_with_the_name() {
        let n = node(&[]);
        for bad in [
            "", "a/", "~x", "a b", "1a", "a/2b", "{bad}", "{node", "a__b", "x/}",
        ] {
            let e = n.resolve_topic(bad);
            assert!(e.is_err(), "{bad:?} accepted: {e:?}");
        }
        let long = "a".repeat(TOPIC_MAX_LEN);
        assert!(n.resolve_topic(&long).is_err());
        assert!(n.resolve_topic(&"a".repeat(TOPIC_MAX_LEN - 1)).is_ok());
        let e = n.resolve_topic("a b").unwrap_err().to_string();
        assert!(e.contains("a b"), "{e}");
    }

    #[test]
    fn split_names() {
        assert_eq!(split_name("/a/b/c"), ("/a/b", "c"));
        assert_eq!(split_name("/c"), ("/", "c"));
    }

    #[test]
    fn errors_quote_a_long_name_short() {
        // A 120 kB remap target (issue 16): refused, quoting 64 characters and the size.
        let long = format!("/{}-x", "a".repeat(120_000));
        let e = parse_remap_rule(&format!("goal:={long}")).unwrap_err();
        assert!(e.len() < 600 && e.contains("bytes)"), "{} bytes", e.len());
        let argv = ["arm8r", "--ros-args", "-r", &format!("goal:={long}")].map(String::from);
        let Err(e) = crate::rcl::ros_args::parse(argv) else {
            panic!("a 120 kB remap accepted");
        };
        let e = e.to_string();
        assert!(e.len() < 900 && e.contains("bytes)"), "{} bytes", e.len());
        let e = NodeNames::new(&"n-".repeat(60_000), "/", &[])
            .unwrap_err()
            .to_string();
        assert!(e.len() < 600, "{} bytes", e.len());
    }
}
