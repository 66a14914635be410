//! The typed, validated view of the parameter table.

use std::collections::BTreeMap;

use nalgebra::Vector2;

use super::value::ParamValue;
use crate::controller::{Alpha1, ApfConfig, QpConfig, SpeedProfile, SrConfig, TprrConfig};
use crate::error::Error;
use crate::geometry::{ClosestPointMethod, Obstacle};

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
    pub(super) fn from_values(values: &BTreeMap<&'static str, ParamValue>) -> Result<Self, Error> {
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
