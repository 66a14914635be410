//! The parameter table: every tunable of arm8r with the study's values as defaults, read
//! from ROS 2 parameter files and served as ROS 2 parameters by the node.
//!
//! Names are flat and dotted like ROS 2 parameters (`tprr.alpha1`); a YAML file may nest
//! them (`tprr: {alpha1: 10}`). Every change is validated as a whole: [`Params::set`] either
//! takes the new value or leaves everything as it was and says why.

mod settings;
mod specs;
mod value;

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::OnceLock;

use crate::error::Error;

pub use settings::{Mode, NodeSettings, Settings, CONTROLLERS};
pub use specs::study_start_pose;
pub use value::{ParamSpec, ParamValue};

#[derive(Debug, Clone)]
pub struct Params {
    values: BTreeMap<&'static str, ParamValue>,
    settings: Settings,
}

impl Default for Params {
    fn default() -> Self {
        Self::new()
    }
}

/// The embedded default node scenario: the study's arm, start pose, goal and obstacle with
/// gains in physical units fast enough to watch.
pub const NODE_DEFAULT_YAML: &str = include_str!("../../config/default.yaml");

impl Params {
    /// All parameters at their defaults (the study's values).
    pub fn new() -> Self {
        let values = Self::specs()
            .iter()
            .map(|s| (s.name, s.default.clone()))
            .collect();
        let settings = Settings::from_values(&values).expect("defaults are valid");
        Self { values, settings }
    }

    /// The node's embedded default scenario (`config/default.yaml`).
    pub fn node_default() -> Self {
        Self::from_yaml_str(NODE_DEFAULT_YAML, "config/default.yaml")
            .expect("embedded default is valid")
    }

    /// The declared parameters, in a stable order.
    pub fn specs() -> &'static [ParamSpec] {
        static SPECS: OnceLock<Vec<ParamSpec>> = OnceLock::new();
        SPECS.get_or_init(specs::build_specs)
    }

    /// The declaration of `name`.
    pub fn spec(name: &str) -> Option<&'static ParamSpec> {
        Self::specs().iter().find(|s| s.name == name)
    }

    /// The current value of `name`.
    pub fn get(&self, name: &str) -> Option<&ParamValue> {
        self.values.get(name)
    }

    /// Every parameter and its value, sorted by name.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &ParamValue)> {
        self.values.iter().map(|(k, v)| (*k, v))
    }

    /// The typed view of the current values.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Sets one parameter. Unknown names, wrong types, non-finite numbers and values out of
    /// range are refused with an error naming the key; then nothing changes.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{Params, ParamValue};
    /// let mut p = Params::new();
    /// p.set("apf.alpha", ParamValue::Double(0.01)).unwrap();
    /// assert_eq!(p.settings().apf.alpha, 0.01);
    /// let err = p.set("apf.alpha", ParamValue::Double(f64::NAN)).unwrap_err();
    /// assert!(err.to_string().contains("apf.alpha"));
    /// assert_eq!(p.settings().apf.alpha, 0.01);
    /// ```
    pub fn set(&mut self, name: &str, value: ParamValue) -> Result<(), Error> {
        self.set_many(std::iter::once((name.to_string(), value)))
    }

    /// Sets several parameters at once: all or none.
    pub fn set_many(
        &mut self,
        changes: impl IntoIterator<Item = (String, ParamValue)>,
    ) -> Result<(), Error> {
        let mut values = self.values.clone();
        for (name, value) in changes {
            let spec = Self::spec(&name)
                .ok_or_else(|| Error::config(name.as_str(), "unknown parameter".to_string()))?;
            let type_name = value.type_name();
            let value = value.coerce_to(&spec.default).ok_or_else(|| {
                Error::config(
                    spec.name,
                    format!("expected a {}, got a {type_name}", spec.default.type_name()),
                )
            })?;
            values.insert(spec.name, value);
        }
        let settings = Settings::from_values(&values)?;
        self.values = values;
        self.settings = settings;
        Ok(())
    }

    /// Reads a ROS 2 parameter file (`arm8r:` or `/**:` → `ros__parameters:`) on top of the
    /// defaults. Errors name the file and the key.
    pub fn from_yaml_str(text: &str, source: &str) -> Result<Self, Error> {
        let mut params = Self::new();
        params.merge_yaml_str(text, source)?;
        Ok(params)
    }

    /// Reads a ROS 2 parameter file from disk on top of the defaults.
    pub fn from_yaml_file(path: &Path) -> Result<Self, Error> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| Error::file(&shown, e))?;
        Self::from_yaml_str(&text, &shown)
    }

    /// Applies a ROS 2 parameter file's values on top of the current ones.
    pub fn merge_yaml_str(&mut self, text: &str, source: &str) -> Result<(), Error> {
        let doc: yaml_serde::Value =
            yaml_serde::from_str(text).map_err(|e| Error::file(source, e))?;
        let node = ["arm8r", "/arm8r", "/**"]
            .iter()
            .find_map(|k| doc.get(*k))
            .ok_or_else(|| {
                Error::file(
                    source,
                    "expected a top-level `arm8r:` (or `/**:`) node entry",
                )
            })?;
        let params = node.get("ros__parameters").ok_or_else(|| {
            Error::file(source, "expected `ros__parameters:` under the node entry")
        })?;
        let mut flat = Vec::new();
        flatten("", params, &mut flat).map_err(|e| e.in_file(source))?;
        self.set_many(flat).map_err(|e| e.in_file(source))
    }
}

fn flatten(
    prefix: &str,
    v: &yaml_serde::Value,
    out: &mut Vec<(String, ParamValue)>,
) -> Result<(), Error> {
    use yaml_serde::Value as Y;
    let Y::Mapping(map) = v else {
        return Err(Error::config(prefix, "expected a mapping of parameters"));
    };
    for (k, v) in map {
        let key = match k {
            Y::String(s) => s.clone(),
            other => return Err(Error::config(prefix, format!("non-string key {other:?}"))),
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
                    nums.ok_or_else(|| Error::config(name.as_str(), "expected a list of numbers"))?,
                )
            }
            other => {
                return Err(Error::config(
                    name.as_str(),
                    format!("unsupported value {other:?}"),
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

    #[test]
    fn unknown_key_and_wrong_type_name_the_key() {
        let mut p = Params::new();
        let e = p.set("tprr.alpha3", ParamValue::Double(1.0)).unwrap_err();
        assert!(e.to_string().contains("tprr.alpha3"), "{e}");
        let e = p.set("controller", ParamValue::Double(1.0)).unwrap_err();
        assert!(
            e.to_string().contains("controller") && e.to_string().contains("string"),
            "{e}"
        );
        let e = p
            .set("controller", ParamValue::String("pid".into()))
            .unwrap_err();
        assert!(e.to_string().contains("pid"), "{e}");
        assert_eq!(p.settings().controller, "tprr");
    }

    #[test]
    fn yaml_file_nests_and_reports_the_file_and_key() {
        let y = "arm8r:\n  ros__parameters:\n    controller: apf\n    apf:\n      alpha: 0.01\n      eta: 2\n";
        let p = Params::from_yaml_str(y, "x.yaml").unwrap();
        assert_eq!(p.settings().controller, "apf");
        assert_eq!(p.settings().apf.alpha, 0.01);
        assert_eq!(p.settings().apf.eta, 2.0);
        let bad = "arm8r:\n  ros__parameters:\n    goal: [1.0, .nan]\n";
        let e = Params::from_yaml_str(bad, "bad.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("bad.yaml") && e.contains("goal"), "{e}");
        let bad = "arm8r:\n  ros__parameters:\n    apf: {alpah: 1}\n";
        let e = Params::from_yaml_str(bad, "typo.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("typo.yaml") && e.contains("apf.alpah"), "{e}");
        let e = Params::from_yaml_str("arm8r: [", "broken.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("broken.yaml"), "{e}");
    }

    #[test]
    fn set_many_is_atomic() {
        let mut p = Params::new();
        let r = p.set_many([
            ("apf.zeta".to_string(), ParamValue::Double(2.0)),
            (
                "obstacles".to_string(),
                ParamValue::DoubleArray(vec![1.0, 2.0]),
            ),
        ]);
        assert!(r.unwrap_err().to_string().contains("obstacles"));
        assert_eq!(p.settings().apf.zeta, 1.0);
    }

    #[test]
    fn embedded_node_default_is_valid_and_sized_for_the_default_arm() {
        let p = Params::node_default();
        assert_eq!(p.settings().initial_positions.len(), 8);
        assert!(!p.settings().obstacles.is_empty());
    }

    #[test]
    fn every_default_round_trips_through_set() {
        let mut p = Params::new();
        for s in Params::specs() {
            p.set(s.name, s.default.clone()).unwrap();
        }
    }
}
