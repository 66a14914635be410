//! The typed, validated view of the parameter table.

use std::collections::BTreeMap;

use nalgebra::Vector2;

use super::value::{ParamSpec, ParamValue};
use crate::controller::{
    AccelerationLimits, Alpha1, ApfConfig, ControllerConfig, ControllerKind, LinkRadius,
    PipelineConfig, QpConfig, SafetyConfig, SpeedProfile, SrConfig, TprrConfig, VelocityLimits,
};
use crate::error::Error;
use crate::geometry::{ClosestPointMethod, Obstacle, MAX_OBSTACLES};

/// How the node drives the arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// The node integrates q̇ itself and publishes `/joint_states`.
    Sim,
    /// The node reads `/joint_states` and publishes velocity commands.
    External,
}

/// Node-only settings: they never reach the pipeline.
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
    /// Tick on and stamp with `/clock` instead of the wall clock.
    pub use_sim_time: bool,
    /// `SCHED_FIFO` priority of the control thread (0: normal scheduling).
    pub realtime_priority: i64,
    /// Lock the process's memory (`mlockall`).
    pub lock_memory: bool,
    /// TCP port of the live view (0: off).
    pub foxglove_port: u16,
    /// Address the live view listens on.
    pub foxglove_address: String,
}

/// The typed, validated view of [`Params`](super::Params).
///
/// # Examples
/// ```
/// use arm8r::{ControllerKind, Mode, Params};
/// let s = Params::new().settings().clone();
/// assert_eq!(s.pipeline.controller.kind(), ControllerKind::Tprr);
/// assert_eq!(s.pipeline.eps, 0.01);
/// assert_eq!(s.initial_positions.len(), 8);
/// assert_eq!(s.node.mode, Mode::Sim);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// What the control pipeline is built from (controller, gains, ε, limit stages).
    pub pipeline: PipelineConfig,
    /// Simulation step [s].
    pub dt: f64,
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
    /// Node settings.
    pub node: NodeSettings,
}

/// Typed reads of a table whose values already have their declared types.
struct Values<'a>(&'a BTreeMap<&'static str, ParamValue>);

impl Values<'_> {
    fn get(&self, k: &'static str) -> Result<&ParamValue, Error> {
        self.0.get(k).ok_or_else(|| Error::config(k, "missing"))
    }
    fn double(&self, k: &'static str) -> Result<f64, Error> {
        match self.get(k)? {
            ParamValue::Double(v) => Ok(*v),
            _ => Err(Error::config(k, "expected a double")),
        }
    }
    fn integer(&self, k: &'static str) -> Result<i64, Error> {
        match self.get(k)? {
            ParamValue::Integer(i) => Ok(*i),
            _ => Err(Error::config(k, "expected an integer")),
        }
    }
    fn boolean(&self, k: &'static str) -> Result<bool, Error> {
        match self.get(k)? {
            ParamValue::Bool(b) => Ok(*b),
            _ => Err(Error::config(k, "expected a bool")),
        }
    }
    fn string(&self, k: &'static str) -> Result<&str, Error> {
        match self.get(k)? {
            ParamValue::String(s) => Ok(s),
            _ => Err(Error::config(k, "expected a string")),
        }
    }
    fn array(&self, k: &'static str) -> Result<&[f64], Error> {
        match self.get(k)? {
            ParamValue::DoubleArray(a) => Ok(a),
            _ => Err(Error::config(k, "expected a double_array")),
        }
    }
}

/// Every parameter's own rules, from its declaration.
fn validate_each(specs: &[ParamSpec], v: &Values<'_>) -> Result<(), Error> {
    for spec in specs {
        spec.validate(v.get(spec.name)?)?;
    }
    Ok(())
}

/// The rules that tie parameters together or look inside an array.
fn validate_across(v: &Values<'_>) -> Result<(), Error> {
    let goal = v.array("goal")?;
    if goal.len() != 2 {
        return Err(Error::config(
            "goal",
            format!("expected [x, y], got {} numbers", goal.len()),
        ));
    }
    let flat = v.array("obstacles")?;
    if flat.len() % 3 != 0 {
        return Err(Error::config(
            "obstacles",
            format!(
                "expected triples [x, y, radius, ...], got {} numbers",
                flat.len()
            ),
        ));
    }
    if flat.len() / 3 > MAX_OBSTACLES {
        // The pipeline's buffers hold this many; the node's topics fill what is left.
        return Err(Error::config(
            "obstacles",
            format!(
                "at most {MAX_OBSTACLES} obstacles (shared with the topics' ones), got {}",
                flat.len() / 3
            ),
        ));
    }
    if let Some((i, t)) = flat.chunks(3).enumerate().find(|(_, t)| t[2] < 0.0) {
        return Err(Error::config(
            "obstacles",
            format!("obstacle {i}: radius must be ≥ 0, got {}", t[2]),
        ));
    }
    let (vmin, vmax) = (v.double("tprr.vmin")?, v.double("tprr.vmax")?);
    if vmin > vmax {
        return Err(Error::config(
            "tprr.vmin",
            format!("must not exceed tprr.vmax ({vmax}), got {vmin}"),
        ));
    }
    for joint in super::specs::LIMITED_JOINTS {
        let (has, max) = joint_limit_names(joint);
        if v.boolean(has)? && v.double(max)? <= 0.0 {
            return Err(Error::config(
                max,
                format!("must be > 0 with {has} true, got {}", v.double(max)?),
            ));
        }
    }
    let link_radius = v.double("link_radius")?;
    if link_radius < 0.0 && link_radius != -1.0 {
        return Err(Error::config(
            "link_radius",
            format!("must be ≥ 0, or -1 for the URDF's, got {link_radius}"),
        ));
    }
    Ok(())
}

/// The declared names of `joint`'s `has_acceleration_limits` and `max_acceleration`.
fn joint_limit_names(joint: &str) -> (&'static str, &'static str) {
    let find = |field: &str| {
        let name = format!("joint_limits.{joint}.{field}");
        super::Params::spec(&name)
            .map(|s| s.name)
            .expect("every limited joint is declared")
    };
    (find("has_acceleration_limits"), find("max_acceleration"))
}

/// The acceleration limits the table gives: `acceleration_limit` for every joint (0: none),
/// overridden by each `joint_limits.<joint>` with `has_acceleration_limits`.
fn acceleration_limits(v: &Values<'_>) -> Result<AccelerationLimits, Error> {
    let default = v.double("acceleration_limit")?;
    let mut joints = Vec::new();
    for joint in super::specs::LIMITED_JOINTS {
        let (has, max) = joint_limit_names(joint);
        if v.boolean(has)? {
            joints.push((joint.to_string(), v.double(max)?));
        }
    }
    Ok(AccelerationLimits {
        default: (default > 0.0).then_some(default),
        joints,
    })
}

/// The controller the table selects, with its gains.
fn controller(v: &Values<'_>) -> Result<ControllerConfig, Error> {
    let tprr = TprrConfig {
        alpha1: match v.string("tprr.alpha1_mode")? {
            "distance" => Alpha1::Distance,
            "inverse_distance" => Alpha1::InverseDistance,
            _ => Alpha1::Constant(v.double("tprr.alpha1")?),
        },
        alpha2: v.double("tprr.alpha2")?,
        speed: SpeedProfile {
            eps_p: v.double("tprr.eps_p")?,
            vmin: v.double("tprr.vmin")?,
            vmax: v.double("tprr.vmax")?,
            lambda_p: v.double("tprr.lambda_p")?,
        },
        influence_blend: v.double("tprr.influence_blend")?,
    };
    Ok(match v.string("controller")?.parse::<ControllerKind>()? {
        ControllerKind::Tprr => ControllerConfig::Tprr(tprr),
        ControllerKind::TprrSr => ControllerConfig::TprrSr(
            tprr,
            SrConfig {
                sigma_threshold: v.double("tprr_sr.sigma_threshold")?,
                lambda_max: v.double("tprr_sr.lambda_max")?,
                critical_clearance: v.double("tprr_sr.critical_clearance")?,
            },
        ),
        ControllerKind::Apf => ControllerConfig::Apf(ApfConfig {
            zeta: v.double("apf.zeta")?,
            eta: v.double("apf.eta")?,
            alpha: v.double("apf.alpha")?,
            conic_distance: {
                // 0 stands for the study's pure parabolic well.
                let d = v.double("apf.conic_distance")?;
                if d == 0.0 {
                    f64::INFINITY
                } else {
                    d
                }
            },
            settle_distance: v.double("apf.settle_distance")?,
        }),
        ControllerKind::Qp => ControllerConfig::Qp(QpConfig {
            gain: v.double("qp.gain")?,
            max_speed: v.double("qp.max_speed")?,
            slack_weight: v.double("qp.slack_weight")?,
            damper_gain: v.double("qp.damper_gain")?,
            safety_distance: v.double("qp.safety_distance")?,
        }),
    })
}

/// The pipeline the table describes.
fn pipeline(v: &Values<'_>) -> Result<PipelineConfig, Error> {
    let velocity_limit = v.double("velocity_limit")?;
    Ok(PipelineConfig {
        controller: controller(v)?,
        closest_point: match v.string("closest_point")? {
            "sampled" => ClosestPointMethod::Sampled {
                dx: v.double("closest_point_dx")?,
            },
            _ => ClosestPointMethod::Exact,
        },
        eps: v.double("eps")?,
        velocity_limits: if !v.boolean("velocity_limits")? {
            VelocityLimits::Off
        } else if velocity_limit > 0.0 {
            VelocityLimits::Uniform(velocity_limit)
        } else {
            VelocityLimits::Arm
        },
        position_limit_margin: v
            .boolean("position_limits")?
            .then_some(v.double("position_limit_margin")?),
        singular_threshold: v.double("tprr_sr.sigma_threshold")?,
        hold_at_goal: false,
        link_radius: match v.double("link_radius")? {
            r if r < 0.0 => LinkRadius::Arm,
            r => LinkRadius::Fixed(r),
        },
        acceleration_limits: acceleration_limits(v)?,
        max_link_speed: Some(v.double("max_link_speed")?).filter(|s| *s > 0.0),
        stuck_window: Some(v.double("stuck_window")?).filter(|s| *s > 0.0),
        joint_limit_hysteresis: v.boolean("joint_limit_hysteresis")?,
        safety_filter: if v.boolean("safety_filter")? {
            Some(SafetyConfig {
                safety_distance: v.double("safety_distance")?,
                gain: v.double("safety_gain")?,
                step_fraction: v.double("safety_step_fraction")?,
                horizon: v.double("safety_horizon")?,
                prediction_growth: v.double("safety_prediction_growth")?,
                tracking_margin: v.double("safety_tracking_margin")?,
                plan_interval: v.double("safety_plan_interval")?,
            })
        } else {
            None
        },
    })
}

impl Settings {
    /// Validates `values` (each parameter by its declaration, then the cross-parameter
    /// rules) and reads them typed.
    pub(super) fn from_values(
        specs: &[ParamSpec],
        values: &BTreeMap<&'static str, ParamValue>,
    ) -> Result<Self, Error> {
        let v = Values(values);
        validate_each(specs, &v)?;
        validate_across(&v)?;
        let goal = v.array("goal")?;
        let influence_radius = v.double("influence_radius")?;
        let obstacles = v
            .array("obstacles")?
            .chunks(3)
            .map(|t| Obstacle::disc(t[0], t[1], t[2], influence_radius))
            .collect();
        Ok(Settings {
            pipeline: pipeline(&v)?,
            dt: v.double("dt")?,
            max_steps: v.integer("max_steps")? as usize,
            initial_positions: v.array("initial_positions")?.to_vec(),
            goal: Vector2::new(goal[0], goal[1]),
            obstacles,
            influence_radius,
            node: NodeSettings {
                mode: match v.string("mode")? {
                    "external" => Mode::External,
                    _ => Mode::Sim,
                },
                rate_hz: v.double("rate_hz")?,
                urdf: v.string("urdf")?.to_string(),
                command_topic: v.string("command_topic")?.to_string(),
                state_timeout: v.double("state_timeout")?,
                use_sim_time: v.boolean("use_sim_time")?,
                realtime_priority: v.integer("realtime.priority")?,
                lock_memory: v.boolean("realtime.lock_memory")?,
                foxglove_port: v.integer("foxglove.port")? as u16,
                foxglove_address: v.string("foxglove.address")?.to_string(),
            },
        })
    }
}
