//! The parameter table: every tunable of arm8r with the study's values as defaults, read
//! from ROS 2 parameter files and served as ROS 2 parameters by the node.
//!
//! Names are flat and dotted like ROS 2 parameters (`tprr.alpha1`); a YAML file may nest
//! them (`tprr: {alpha1: 10}`). Every change is validated as a whole: [`Params::set`] either
//! takes the new value or leaves everything as it was and says why.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::OnceLock;

use nalgebra::Vector2;

use crate::controller::{Alpha1, ApfConfig, QpConfig, SpeedProfile, SrConfig, TprrConfig};
use crate::error::Error;
use crate::geometry::{ClosestPointMethod, Obstacle};

/// A parameter value, with the types ROS 2 parameters use here.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// `bool`
    Bool(bool),
    /// `integer`
    Integer(i64),
    /// `double`
    Double(f64),
    /// `string`
    String(String),
    /// `double_array`
    DoubleArray(Vec<f64>),
}

impl ParamValue {
    /// The ROS 2 type name of this value.
    pub fn type_name(&self) -> &'static str {
        match self {
            ParamValue::Bool(_) => "bool",
            ParamValue::Integer(_) => "integer",
            ParamValue::Double(_) => "double",
            ParamValue::String(_) => "string",
            ParamValue::DoubleArray(_) => "double_array",
        }
    }

    /// Converts `self` to the type of `like`, where ROS users would expect it to work
    /// (an integer for a double, an integer array for a double array).
    fn coerce_to(self, like: &ParamValue) -> Option<ParamValue> {
        match (like, self) {
            (ParamValue::Double(_), ParamValue::Integer(i)) => Some(ParamValue::Double(i as f64)),
            (ParamValue::Bool(_), v @ ParamValue::Bool(_))
            | (ParamValue::Integer(_), v @ ParamValue::Integer(_))
            | (ParamValue::Double(_), v @ ParamValue::Double(_))
            | (ParamValue::String(_), v @ ParamValue::String(_))
            | (ParamValue::DoubleArray(_), v @ ParamValue::DoubleArray(_)) => Some(v),
            _ => None,
        }
    }
}

impl std::fmt::Display for ParamValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ParamValue::Bool(b) => write!(f, "{b}"),
            ParamValue::Integer(i) => write!(f, "{i}"),
            ParamValue::Double(d) => write!(f, "{d}"),
            ParamValue::String(s) => write!(f, "{s:?}"),
            ParamValue::DoubleArray(a) => write!(f, "{a:?}"),
        }
    }
}

/// One declared parameter.
#[derive(Debug, Clone)]
pub struct ParamSpec {
    /// Dotted name.
    pub name: &'static str,
    /// Default value (the study's, where it has one).
    pub default: ParamValue,
    /// What it means, with its unit.
    pub description: &'static str,
    /// Only read at start-up (changing it at run time is refused).
    pub read_only: bool,
}

fn spec(name: &'static str, default: ParamValue, description: &'static str) -> ParamSpec {
    ParamSpec {
        name,
        default,
        description,
        read_only: false,
    }
}

fn read_only(name: &'static str, default: ParamValue, description: &'static str) -> ParamSpec {
    ParamSpec {
        read_only: true,
        ..spec(name, default, description)
    }
}

/// The study's start pose q0 = [90 90 −90 90 −90 90 −90 0]°, in radians.
pub fn study_start_pose() -> Vec<f64> {
    [90.0f64, 90.0, -90.0, 90.0, -90.0, 90.0, -90.0, 0.0]
        .iter()
        .map(|d| d.to_radians())
        .collect()
}

fn build_specs() -> Vec<ParamSpec> {
    use ParamValue::{Bool, DoubleArray, Integer, String as Str};
    let d = ParamValue::Double;
    let s = |v: &str| Str(v.to_string());
    vec![
        spec(
            "controller",
            s("tprr"),
            "controller: tprr, tprr_sr, apf or qp",
        ),
        read_only("urdf", s("urdf/arm8r.urdf"), "path of the arm's URDF"),
        read_only(
            "mode",
            s("sim"),
            "sim: integrate q itself; external: command a real arm",
        ),
        spec("rate_hz", d(100.0), "control rate of the node [Hz]"),
        read_only(
            "command_topic",
            s("/forward_velocity_controller/commands"),
            "external mode: Float64MultiArray joint velocity command topic",
        ),
        spec(
            "state_timeout",
            d(0.5),
            "external mode: joint state older than this is stale [s]",
        ),
        spec(
            "dt",
            d(1.0),
            "simulation time step [s] (the node uses 1/rate_hz)",
        ),
        spec(
            "eps",
            d(0.01),
            "goal tolerance on the end-effector error [m]",
        ),
        spec(
            "max_steps",
            Integer(5000),
            "simulation: steps before giving up",
        ),
        read_only(
            "initial_positions",
            DoubleArray(study_start_pose()),
            "start configuration [rad]",
        ),
        spec(
            "goal",
            DoubleArray(vec![3.0, 1.0]),
            "end-effector goal [x, y] in base_link [m]",
        ),
        spec(
            "obstacles",
            DoubleArray(vec![0.9, 1.8, 0.0]),
            "obstacles as flat triples [x, y, radius, ...]; radius 0 is a point [m]",
        ),
        spec(
            "influence_radius",
            d(0.3),
            "avoidance acts within this distance of an obstacle's surface [m]",
        ),
        spec(
            "closest_point",
            s("exact"),
            "closest point search: exact, or sampled (the study's sense.m)",
        ),
        spec(
            "closest_point_dx",
            d(0.01),
            "sample spacing of the sampled search [m]",
        ),
        spec(
            "velocity_limits",
            Bool(true),
            "scale q̇ uniformly so no joint exceeds its velocity limit",
        ),
        spec(
            "velocity_limit",
            d(0.0),
            "velocity limit of every joint [rad/s]; 0 takes the URDF's",
        ),
        spec(
            "position_limits",
            Bool(true),
            "keep joints inside their URDF position limits (less the margin)",
        ),
        spec(
            "position_limit_margin",
            d(0.05),
            "distance kept from a joint's position limit [rad]",
        ),
        spec(
            "tprr.alpha1_mode",
            s("constant"),
            "α1: constant, distance (‖x2 − x_obs‖) or inverse_distance",
        ),
        spec(
            "tprr.alpha1",
            d(10.0),
            "constant α1: gain of the homogeneous (avoidance) part",
        ),
        spec(
            "tprr.alpha2",
            d(1.0),
            "α2: gain of the closest point's escape velocity",
        ),
        spec(
            "tprr.eps_p",
            d(0.001),
            "resolved-rate profile: error scale eps_p [m]",
        ),
        spec(
            "tprr.vmin",
            d(0.001),
            "resolved-rate profile: minimum speed [m/s]",
        ),
        spec(
            "tprr.vmax",
            d(0.05),
            "resolved-rate profile: maximum speed [m/s]",
        ),
        spec(
            "tprr.lambda_p",
            d(50.0),
            "resolved-rate profile: full speed while error/eps_p > lambda_p",
        ),
        spec(
            "tprr_sr.sigma_threshold",
            d(0.05),
            "tprr_sr: damping starts below this singular value",
        ),
        spec(
            "tprr_sr.lambda_max",
            d(0.05),
            "tprr_sr: damping factor at a singularity",
        ),
        spec(
            "tprr_sr.critical_clearance",
            d(0.1),
            "tprr_sr: below this clearance avoidance takes priority over the goal [m]; 0 never",
        ),
        spec("apf.zeta", d(1.0), "ζ: attractive gain"),
        spec("apf.eta", d(1.0), "η: repulsive gain"),
        spec("apf.alpha", d(0.005), "α: joint speed ‖q̇‖ [rad/s]"),
        spec(
            "apf.conic_distance",
            d(0.0),
            "d: parabolic well inside, conic outside [m]; 0 is d = ∞ (the study)",
        ),
        spec(
            "apf.settle_distance",
            d(0.0),
            "slow down linearly within this goal error [m]; 0 is off (the study)",
        ),
        spec(
            "qp.gain",
            d(1.0),
            "qp: end-effector velocity per metre of error [1/s]",
        ),
        spec(
            "qp.max_speed",
            d(0.5),
            "qp: cap of the end-effector speed [m/s]",
        ),
        spec(
            "qp.slack_weight",
            d(1000.0),
            "qp: cost of end-effector task slack relative to joint speed",
        ),
        spec(
            "qp.damper_gain",
            d(1.0),
            "qp: approach speed per metre of clearance above the safety distance [1/s]",
        ),
        spec(
            "qp.safety_distance",
            d(0.05),
            "qp: clearance the velocity damper keeps [m]",
        ),
    ]
}

/// How the node drives the arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// The node integrates q̇ itself and publishes `/joint_states`.
    Sim,
    /// The node reads `/joint_states` and publishes velocity commands.
    External,
}

/// Node-only settings.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeSettings {
    /// sim or external.
    pub mode: Mode,
    /// Control rate [Hz].
    pub rate_hz: f64,
    /// URDF path.
    pub urdf: String,
    /// External mode: velocity command topic.
    pub command_topic: String,
    /// External mode: stale-state timeout [s].
    pub state_timeout: f64,
}

/// The typed, validated view of [`Params`].
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Controller name.
    pub controller: String,
    /// Simulation step [s].
    pub dt: f64,
    /// Goal tolerance [m].
    pub eps: f64,
    /// Simulation step budget.
    pub max_steps: usize,
    /// Start configuration [rad].
    pub initial_positions: Vec<f64>,
    /// End-effector goal [m].
    pub goal: Vector2<f64>,
    /// Obstacles (each with `influence_radius`).
    pub obstacles: Vec<Obstacle>,
    /// ρ0 [m].
    pub influence_radius: f64,
    /// Closest point search.
    pub closest_point: ClosestPointMethod,
    /// Velocity-limit stage on.
    pub velocity_limits: bool,
    /// Override of every joint's velocity limit.
    pub velocity_limit: Option<f64>,
    /// Joint position-limit stage on.
    pub position_limits: bool,
    /// Margin kept from the position limits [rad].
    pub position_limit_margin: f64,
    /// TPRR gains.
    pub tprr: TprrConfig,
    /// Singularity-robust damping of tprr_sr.
    pub sr: SrConfig,
    /// APF gains.
    pub apf: ApfConfig,
    /// QP gains.
    pub qp: QpConfig,
    /// Node settings.
    pub node: NodeSettings,
}

/// Every parameter, each with its current value.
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
pub const NODE_DEFAULT_YAML: &str = include_str!("../config/default.yaml");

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
        SPECS.get_or_init(build_specs)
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
        let doc: serde_yaml::Value =
            serde_yaml::from_str(text).map_err(|e| Error::file(source, e))?;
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
    v: &serde_yaml::Value,
    out: &mut Vec<(String, ParamValue)>,
) -> Result<(), Error> {
    use serde_yaml::Value as Y;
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

/// Reads typed values out of the table, checking each as it goes.
struct Reader<'a>(&'a BTreeMap<&'static str, ParamValue>);

impl Reader<'_> {
    fn double(&self, k: &'static str) -> Result<f64, Error> {
        match self.0.get(k) {
            Some(ParamValue::Double(v)) if v.is_finite() => Ok(*v),
            Some(ParamValue::Double(v)) => {
                Err(Error::config(k, format!("must be finite, got {v}")))
            }
            _ => Err(Error::config(k, "missing")),
        }
    }
    fn positive(&self, k: &'static str) -> Result<f64, Error> {
        let v = self.double(k)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(Error::config(k, format!("must be > 0, got {v}")))
        }
    }
    fn non_negative(&self, k: &'static str) -> Result<f64, Error> {
        let v = self.double(k)?;
        if v >= 0.0 {
            Ok(v)
        } else {
            Err(Error::config(k, format!("must be ≥ 0, got {v}")))
        }
    }
    fn string(&self, k: &'static str, allowed: &[&str]) -> Result<String, Error> {
        match self.0.get(k) {
            Some(ParamValue::String(s)) if allowed.is_empty() || allowed.contains(&s.as_str()) => {
                Ok(s.clone())
            }
            Some(ParamValue::String(s)) => Err(Error::config(
                k,
                format!("'{s}' is not one of: {}", allowed.join(", ")),
            )),
            _ => Err(Error::config(k, "missing")),
        }
    }
    fn boolean(&self, k: &'static str) -> Result<bool, Error> {
        match self.0.get(k) {
            Some(ParamValue::Bool(b)) => Ok(*b),
            _ => Err(Error::config(k, "missing")),
        }
    }
    fn integer(&self, k: &'static str) -> Result<i64, Error> {
        match self.0.get(k) {
            Some(ParamValue::Integer(i)) => Ok(*i),
            _ => Err(Error::config(k, "missing")),
        }
    }
    fn array(&self, k: &'static str) -> Result<Vec<f64>, Error> {
        match self.0.get(k) {
            Some(ParamValue::DoubleArray(a)) => {
                if let Some((i, v)) = a.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                    return Err(Error::config(
                        k,
                        format!("element {i} must be finite, got {v}"),
                    ));
                }
                Ok(a.clone())
            }
            _ => Err(Error::config(k, "missing")),
        }
    }
}

/// The controller names the pipeline knows.
pub const CONTROLLERS: &[&str] = &["tprr", "tprr_sr", "apf", "qp"];

impl Settings {
    fn from_values(values: &BTreeMap<&'static str, ParamValue>) -> Result<Self, Error> {
        let r = Reader(values);
        let goal = r.array("goal")?;
        if goal.len() != 2 {
            return Err(Error::config(
                "goal",
                format!("expected [x, y], got {} numbers", goal.len()),
            ));
        }
        let influence_radius = r.non_negative("influence_radius")?;
        let flat = r.array("obstacles")?;
        if flat.len() % 3 != 0 {
            return Err(Error::config(
                "obstacles",
                format!(
                    "expected triples [x, y, radius, ...], got {} numbers",
                    flat.len()
                ),
            ));
        }
        let mut obstacles = Vec::with_capacity(flat.len() / 3);
        for (i, t) in flat.chunks(3).enumerate() {
            if t[2] < 0.0 {
                return Err(Error::config(
                    "obstacles",
                    format!("obstacle {i}: radius must be ≥ 0, got {}", t[2]),
                ));
            }
            obstacles.push(Obstacle::disc(t[0], t[1], t[2], influence_radius));
        }
        let closest_point = match r.string("closest_point", &["exact", "sampled"])?.as_str() {
            "sampled" => ClosestPointMethod::Sampled {
                dx: r.positive("closest_point_dx")?,
            },
            _ => ClosestPointMethod::Exact,
        };
        let alpha1 = match r
            .string(
                "tprr.alpha1_mode",
                &["constant", "distance", "inverse_distance"],
            )?
            .as_str()
        {
            "distance" => Alpha1::Distance,
            "inverse_distance" => Alpha1::InverseDistance,
            _ => Alpha1::Constant(r.double("tprr.alpha1")?),
        };
        let speed = SpeedProfile {
            eps_p: r.positive("tprr.eps_p")?,
            vmin: r.non_negative("tprr.vmin")?,
            vmax: r.positive("tprr.vmax")?,
            lambda_p: r.double("tprr.lambda_p")?,
        };
        if speed.lambda_p <= 1.0 {
            return Err(Error::config(
                "tprr.lambda_p",
                format!("must be > 1, got {}", speed.lambda_p),
            ));
        }
        if speed.vmin > speed.vmax {
            return Err(Error::config(
                "tprr.vmin",
                format!(
                    "must not exceed tprr.vmax ({}), got {}",
                    speed.vmax, speed.vmin
                ),
            ));
        }
        let max_steps = r.integer("max_steps")?;
        if max_steps < 1 {
            return Err(Error::config(
                "max_steps",
                format!("must be ≥ 1, got {max_steps}"),
            ));
        }
        let velocity_limit = r.non_negative("velocity_limit")?;
        let rate_hz = r.positive("rate_hz")?;
        if rate_hz > 10_000.0 {
            return Err(Error::config(
                "rate_hz",
                format!("must be ≤ 10000, got {rate_hz}"),
            ));
        }
        Ok(Settings {
            controller: r.string("controller", CONTROLLERS)?,
            dt: r.positive("dt")?,
            eps: r.positive("eps")?,
            max_steps: max_steps as usize,
            initial_positions: r.array("initial_positions")?,
            goal: Vector2::new(goal[0], goal[1]),
            obstacles,
            influence_radius,
            closest_point,
            velocity_limits: r.boolean("velocity_limits")?,
            velocity_limit: (velocity_limit > 0.0).then_some(velocity_limit),
            position_limits: r.boolean("position_limits")?,
            position_limit_margin: r.non_negative("position_limit_margin")?,
            tprr: TprrConfig {
                alpha1,
                alpha2: r.double("tprr.alpha2")?,
                speed,
            },
            sr: SrConfig {
                sigma_threshold: r.non_negative("tprr_sr.sigma_threshold")?,
                lambda_max: r.non_negative("tprr_sr.lambda_max")?,
                critical_clearance: r.non_negative("tprr_sr.critical_clearance")?,
            },
            apf: ApfConfig {
                zeta: r.non_negative("apf.zeta")?,
                eta: r.non_negative("apf.eta")?,
                alpha: r.positive("apf.alpha")?,
                conic_distance: {
                    let d = r.non_negative("apf.conic_distance")?;
                    if d == 0.0 {
                        f64::INFINITY
                    } else {
                        d
                    }
                },
                settle_distance: r.non_negative("apf.settle_distance")?,
            },
            qp: QpConfig {
                gain: r.positive("qp.gain")?,
                max_speed: r.positive("qp.max_speed")?,
                slack_weight: r.positive("qp.slack_weight")?,
                damper_gain: r.positive("qp.damper_gain")?,
                safety_distance: r.non_negative("qp.safety_distance")?,
            },
            node: NodeSettings {
                mode: match r.string("mode", &["sim", "external"])?.as_str() {
                    "external" => Mode::External,
                    _ => Mode::Sim,
                },
                rate_hz,
                urdf: r.string("urdf", &[])?,
                command_topic: r.string("command_topic", &[])?,
                state_timeout: r.positive("state_timeout")?,
            },
        })
    }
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
