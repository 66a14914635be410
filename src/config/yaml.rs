//! ROS 2 parameter files for `arm8r simulate`, `compare` and `reproduce`, read by the one
//! reader the node reads its `--params-file`s with ([`crate::rcl::RclParams`]), as rcl
//! reads them for the node `/arm8r`: every node entry whose key matches that name (`/**`,
//! `/*`, `arm8r`, `/arm8r`, `/**/arm8r`, ...) applies, in rcl's entry order, a later
//! value for a name replacing an earlier one.

use super::value::ParamValue;
use crate::error::Error;
use crate::rcl::{node_key_matches, RclParams};

/// The fully-qualified name the commands read parameter files for: the node's default
/// name in the root namespace (`arm8r node` without `__node`/`__ns` remaps).
pub const COMMAND_NODE_FQN: &str = "/arm8r";

/// The parameters of a ROS 2 parameter file's text for node [`COMMAND_NODE_FQN`],
/// flattened to dotted names. A file none of whose entries applies to that node is
/// refused (for the node it would set nothing; for a command it is a mistake). Errors
/// name `source` and, where there is one, the key.
pub(super) fn parameters(text: &str, source: &str) -> Result<Vec<(String, ParamValue)>, Error> {
    let mut file = RclParams::new();
    file.add_file(text, source)?;
    if !file
        .entries()
        .iter()
        .any(|e| node_key_matches(&e.key, COMMAND_NODE_FQN))
    {
        let keys: Vec<&str> = file.entries().iter().map(|e| e.key.as_str()).collect();
        return Err(Error::file(
            source,
            format!(
                "no node entry applies to {COMMAND_NODE_FQN} (found: {}); expected a \
                 top-level `arm8r:` (or `/**:`) node entry with `ros__parameters:`",
                if keys.is_empty() {
                    "none".to_string()
                } else {
                    keys.join(", ")
                }
            ),
        ));
    }
    Ok(file
        .for_node(COMMAND_NODE_FQN)
        .into_iter()
        .map(|a| (a.name, a.value))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(body: &str) -> Vec<(String, ParamValue)> {
        parameters(&format!("/**:\n  ros__parameters:\n{body}"), "t.yaml").unwrap()
    }

    #[test]
    fn scalars_keep_their_yaml_types_and_nesting_becomes_dots() {
        let got = parse(
            "    a: 100\n    b: 100.0\n    c: -2.5e-3\n    d: true\n    e: sim\n    f: \"1\"\n    g:\n      h: [1, -2.0, 3e1]\n      i: []\n",
        );
        use ParamValue::*;
        let want = [
            ("a", Integer(100)),
            ("b", Double(100.0)),
            ("c", Double(-0.0025)),
            ("d", Bool(true)),
            ("e", String("sim".into())),
            ("f", String("1".into())),
            ("g.h", DoubleArray(vec![1.0, -2.0, 30.0])),
            ("g.i", DoubleArray(vec![])),
        ];
        assert_eq!(got.len(), want.len());
        for ((k, v), (wk, wv)) in got.iter().zip(want) {
            assert_eq!((k.as_str(), v), (wk, &wv));
        }
    }

    #[test]
    fn special_floats_parse_to_their_values() {
        let got = parse("    a: .nan\n    b: -.inf\n    c: [.inf]\n");
        assert!(matches!(got[0].1, ParamValue::Double(v) if v.is_nan()));
        assert_eq!(got[1].1, ParamValue::Double(f64::NEG_INFINITY));
        assert_eq!(got[2].1, ParamValue::DoubleArray(vec![f64::INFINITY]));
    }

    #[test]
    fn every_matching_entry_applies_in_rcl_order() {
        // The file: before, the first matching key (`arm8r`) was taken alone.
        let got = parameters(
            "/**:\n  ros__parameters:\n    max_steps: 7\n    eps: 0.1\n\
             arm8r:\n  ros__parameters:\n    eps: 0.5\n\
             /**/arm8r:\n  ros__parameters:\n    dt: 0.02\n\
             /*:\n  ros__parameters:\n    dt: 0.03\n\
             left/arm8r:\n  ros__parameters:\n    dt: 9.0\n",
            "t.yaml",
        )
        .unwrap();
        use ParamValue::*;
        assert_eq!(
            got,
            [
                ("max_steps".to_string(), Integer(7)),
                ("eps".into(), Double(0.5)),
                ("dt".into(), Double(0.03)),
            ]
        );
    }

    #[test]
    fn malformed_files_name_the_file_and_the_key() {
        for (text, needle) in [
            (
                "other:\n  ros__parameters: {x: 1}\n",
                "no node entry applies to /arm8r (found: other)",
            ),
            (
                "left/arm8r:\n  ros__parameters: {x: 1}\n",
                "found: left/arm8r",
            ),
            ("arm8r:\n  params: {}\n", "ros__parameters"),
            ("arm8r:\n  ros__parameters:\n    goal: [1, x]\n", "goal"),
            ("arm8r:\n  ros__parameters:\n    a: ~\n", "'a'"),
            ("arm8r: [", "line"),
            ("", "found: none"),
        ] {
            let e = parameters(text, "f.yaml").unwrap_err().to_string();
            assert!(
                e.starts_with("f.yaml: ") && e.contains(needle),
                "{text:?}: {e}"
            );
        }
    }
}
