//! ROS 2 parameter files: `arm8r:` (or `/**:`) → `ros__parameters:` → nested names.

use yaml_serde::Value as Y;

use super::param_file::check_text;
use super::value::ParamValue;
use crate::error::{quote, Error};

/// The parameters of a ROS 2 parameter file's text, flattened to dotted names, in file
/// order. Errors name `source` and, where there is one, the key.
pub(super) fn parameters(text: &str, source: &str) -> Result<Vec<(String, ParamValue)>, Error> {
    check_text(text).map_err(|e| Error::file(source, e))?;
    let doc: Y = yaml_serde::from_str(text).map_err(|e| Error::file(source, e))?;
    let node = ["arm8r", "/arm8r", "/**"]
        .iter()
        .find_map(|k| doc.get(*k))
        .ok_or_else(|| {
            Error::file(
                source,
                "expected a top-level `arm8r:` (or `/**:`) node entry",
            )
        })?;
    let params = node
        .get("ros__parameters")
        .ok_or_else(|| Error::file(source, "expected `ros__parameters:` under the node entry"))?;
    let mut flat = Vec::new();
    flatten("", params, &mut flat).map_err(|e| e.in_file(source))?;
    Ok(flat)
}

fn flatten(prefix: &str, v: &Y, out: &mut Vec<(String, ParamValue)>) -> Result<(), Error> {
    let Y::Mapping(map) = v else {
        return Err(Error::config(
            quote(prefix),
            "expected a mapping of parameters",
        ));
    };
    for (k, v) in map {
        let key = match k {
            Y::String(s) => s.clone(),
            other => {
                let shown = quote(&format!("{other:?}"));
                return Err(Error::config(
                    quote(prefix),
                    format!("non-string key {shown}"),
                ));
            }
        };
        let name = if prefix.is_empty() {
            key
        } else {
            format!("{prefix}.{key}")
        };
        let value = match v {
            Y::Mapping(_) => {
                flatten(&name, v, out)?;
                continue;
            }
            Y::Bool(b) => ParamValue::Bool(*b),
            Y::Number(n) if n.is_i64() => ParamValue::Integer(n.as_i64().unwrap_or_default()),
            Y::Number(n) => ParamValue::Double(n.as_f64().unwrap_or(f64::NAN)),
            Y::String(s) => ParamValue::String(s.clone()),
            Y::Sequence(items) => {
                let nums: Option<Vec<f64>> = items.iter().map(|i| i.as_f64()).collect();
                ParamValue::DoubleArray(
                    nums.ok_or_else(|| Error::config(quote(&name), "expected a list of numbers"))?,
                )
            }
            other => {
                return Err(Error::config(
                    quote(&name),
                    format!("unsupported value {}", quote(&format!("{other:?}"))),
                ))
            }
        };
        out.push((name, value));
    }
    Ok(())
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
    fn malformed_files_name_the_file_and_the_key() {
        for (text, needle) in [
            ("other:\n  ros__parameters: {}\n", "node entry"),
            ("arm8r:\n  params: {}\n", "ros__parameters"),
            ("arm8r:\n  ros__parameters:\n    goal: [1, x]\n", "goal"),
            ("arm8r:\n  ros__parameters:\n    a: ~\n", "'a'"),
            ("arm8r:\n  ros__parameters:\n    1: 2\n", "non-string key"),
            ("arm8r: [", "line"),
        ] {
            let e = parameters(text, "f.yaml").unwrap_err().to_string();
            assert!(
                e.starts_with("f.yaml: ") && e.contains(needle),
                "{text:?}: {e}"
            );
        }
    }
}
