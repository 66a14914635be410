//! The parameter table: every tunable of arm8r with the study's values as defaults, read
//! from ROS 2 parameter files and served as ROS 2 parameters by the node.
//!
//! Names are flat and dotted like ROS 2 parameters (`tprr.alpha1`); a YAML file may nest
//! them (`tprr: {alpha1: 10}`). Every change is validated as a whole: [`Params::set`] either
//! takes the new value or leaves everything as it was and says why.

mod markdown;
mod settings;
mod specs;
mod value;
mod yaml;

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::OnceLock;

use crate::error::{quote, Error};

pub use settings::{Mode, NodeSettings, Settings};
pub use value::{Check, ParamSpec, ParamValue};

/// Every parameter's current value, validated as a whole, and its typed view.
///
/// # Examples
/// ```
/// use arm8r::{ControllerKind, ParamValue, Params};
/// let mut p = Params::new();
/// p.set("controller", ParamValue::String("qp".into())).unwrap();
/// assert_eq!(p.settings().pipeline.controller.kind(), ControllerKind::Qp);
/// assert_eq!(p.get("controller"), Some(&ParamValue::String("qp".into())));
/// ```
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
    ///
    /// # Examples
    /// ```
    /// let p = arm8r::Params::new();
    /// assert_eq!(p.settings().pipeline.eps, 0.01);
    /// assert_eq!(p.iter().count(), arm8r::Params::specs().len());
    /// ```
    pub fn new() -> Self {
        let values = Self::specs()
            .iter()
            .map(|s| (s.name, s.default.clone()))
            .collect();
        let settings = Settings::from_values(Self::specs(), &values).expect("defaults are valid");
        Self { values, settings }
    }

    /// The node's embedded default scenario (`config/default.yaml`).
    ///
    /// # Examples
    /// ```
    /// let p = arm8r::Params::node_default();
    /// assert_eq!(p.settings().pipeline.eps, 0.001);
    /// ```
    pub fn node_default() -> Self {
        Self::from_yaml_str(NODE_DEFAULT_YAML, "config/default.yaml")
            .expect("embedded default is valid")
    }

    /// The declared parameters, in a stable order.
    ///
    /// # Examples
    /// ```
    /// let names: Vec<_> = arm8r::Params::specs().iter().map(|s| s.name).collect();
    /// assert!(names.contains(&"tprr.alpha1") && names.contains(&"qp.gain"));
    /// ```
    pub fn specs() -> &'static [ParamSpec] {
        static SPECS: OnceLock<Vec<ParamSpec>> = OnceLock::new();
        SPECS.get_or_init(specs::build_specs)
    }

    /// The declaration of `name`.
    ///
    /// # Examples
    /// ```
    /// let spec = arm8r::Params::spec("mode").unwrap();
    /// assert!(spec.read_only);
    /// assert!(arm8r::Params::spec("no.such").is_none());
    /// ```
    pub fn spec(name: &str) -> Option<&'static ParamSpec> {
        Self::specs().iter().find(|s| s.name == name)
    }

    /// The current value of `name`.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ParamValue, Params};
    /// assert_eq!(Params::new().get("max_steps"), Some(&ParamValue::Integer(5000)));
    /// assert_eq!(Params::new().get("nope"), None);
    /// ```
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
    /// assert_eq!(p.get("apf.alpha"), Some(&ParamValue::Double(0.01)));
    /// let err = p.set("apf.alpha", ParamValue::Double(f64::NAN)).unwrap_err();
    /// assert!(err.to_string().contains("apf.alpha"));
    /// assert_eq!(p.get("apf.alpha"), Some(&ParamValue::Double(0.01)));
    /// ```
    pub fn set(&mut self, name: &str, value: ParamValue) -> Result<(), Error> {
        self.set_many(std::iter::once((name.to_string(), value)))
    }

    /// Sets several parameters at once: all or none.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{Params, ParamValue};
    /// let mut p = Params::new();
    /// let bad = p.set_many([
    ///     ("tprr.vmax".to_string(), ParamValue::Double(0.5)),
    ///     ("tprr.vmin".to_string(), ParamValue::Double(0.6)),
    /// ]);
    /// assert!(bad.unwrap_err().to_string().contains("tprr.vmin"));
    /// assert_eq!(p.get("tprr.vmax"), Some(&ParamValue::Double(0.05)));
    /// ```
    pub fn set_many(
        &mut self,
        changes: impl IntoIterator<Item = (String, ParamValue)>,
    ) -> Result<(), Error> {
        let mut values = self.values.clone();
        for (name, value) in changes {
            let spec = Self::spec(&name)
                .ok_or_else(|| Error::config(quote(&name), "unknown parameter".to_string()))?;
            let type_name = value.type_name();
            let value = value.coerce_to(&spec.default).ok_or_else(|| {
                Error::config(
                    spec.name,
                    format!("expected a {}, got a {type_name}", spec.default.type_name()),
                )
            })?;
            values.insert(spec.name, value);
        }
        let settings = Settings::from_values(Self::specs(), &values)?;
        self.values = values;
        self.settings = settings;
        Ok(())
    }

    /// Reads a ROS 2 parameter file on top of the defaults, as the node reads its
    /// `--params-file` ([`crate::rcl::RclParams`]): every entry that applies to the node
    /// `/arm8r` (`/**`, `/*`, `arm8r`, `/**/arm8r`, ...) in rcl's order, a later value
    /// replacing an earlier one. Errors name the file and the key.
    ///
    /// # Examples
    /// ```
    /// let yaml = "arm8r:\n  ros__parameters:\n    tprr: {vmax: 0.5}\n";
    /// let p = arm8r::Params::from_yaml_str(yaml, "mine.yaml").unwrap();
    /// assert_eq!(p.get("tprr.vmax"), Some(&arm8r::ParamValue::Double(0.5)));
    /// ```
    pub fn from_yaml_str(text: &str, source: &str) -> Result<Self, Error> {
        let mut params = Self::new();
        params.merge_yaml_str(text, source)?;
        Ok(params)
    }

    /// Reads a ROS 2 parameter file from disk on top of the defaults.
    ///
    /// # Examples
    /// ```
    /// let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/seed_apf.yaml");
    /// let p = arm8r::Params::from_yaml_file(&path).unwrap();
    /// assert_eq!(p.settings().pipeline.controller.kind(), arm8r::ControllerKind::Apf);
    /// let e = arm8r::Params::from_yaml_file("no/such.yaml".as_ref()).unwrap_err();
    /// assert!(e.to_string().contains("no/such.yaml"));
    /// ```
    pub fn from_yaml_file(path: &Path) -> Result<Self, Error> {
        let shown = path.display().to_string();
        let text = crate::rcl::param_file::read(path)?;
        Self::from_yaml_str(&text, &shown)
    }

    /// Applies a ROS 2 parameter file's values on top of the current ones: all or none.
    ///
    /// # Examples
    /// ```
    /// let mut p = arm8r::Params::node_default();
    /// let e = p.merge_yaml_str("/**:\n  ros__parameters:\n    dt: -1.0\n", "mine.yaml");
    /// assert!(e.unwrap_err().to_string().starts_with("mine.yaml: parameter 'dt'"));
    /// p.merge_yaml_str("/**:\n  ros__parameters:\n    dt: 0.1\n", "mine.yaml").unwrap();
    /// assert_eq!(p.settings().dt, 0.1);
    /// ```
    pub fn merge_yaml_str(&mut self, text: &str, source: &str) -> Result<(), Error> {
        let flat = yaml::parameters(text, source)?;
        self.set_many(flat).map_err(|e| e.in_file(source))
    }

    /// The parameter table in Markdown, as docs/parameters.md has it: name, type, unit, check,
    /// study default, node default and meaning.
    ///
    /// # Examples
    /// ```
    /// let table = arm8r::Params::markdown_table();
    /// assert!(table.lines().any(|l| l.starts_with("| `eps` | double | m | > 0, ≤ 1 | 0.01 | 0.001 |")));
    /// ```
    pub fn markdown_table() -> String {
        markdown::table()
    }
}

#[cfg(test)]
mod tests;
