//! What a [`Pipeline`](super::Pipeline) is built from: the controller with its gains and
//! the options of the sensing and guarding stages, typed. The parameter table (`config/`)
//! builds one from its values; a library user may write one directly.

use std::fmt;
use std::str::FromStr;

use super::{ApfConfig, QpConfig, SafetyConfig, SrConfig, TprrConfig};
use crate::error::Error;
use crate::geometry::ClosestPointMethod;

/// The controllers, by the name each is selected by.
///
/// # Examples
/// ```
/// use arm8r::ControllerKind;
/// let kind: ControllerKind = "tprr_sr".parse().unwrap();
/// assert_eq!(kind, ControllerKind::TprrSr);
/// assert_eq!(kind.name(), "tprr_sr");
/// assert_eq!(ControllerKind::NAMES, ["tprr", "tprr_sr", "apf", "qp"]);
/// let err = "pid".parse::<ControllerKind>().unwrap_err().to_string();
/// assert!(err.contains("pid") && err.contains("tprr_sr"));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ControllerKind {
    /// Task-priority redundancy resolution, as the study.
    Tprr,
    /// TPRR with singularity-robust damping and an avoidance-first margin.
    TprrSr,
    /// Artificial potential field.
    Apf,
    /// Reactive quadratic program.
    Qp,
}

impl ControllerKind {
    /// Every controller, in the order the names are listed.
    pub const ALL: [ControllerKind; 4] = [Self::Tprr, Self::TprrSr, Self::Apf, Self::Qp];

    /// Every controller's name, in the order of [`ControllerKind::ALL`].
    pub const NAMES: [&'static str; 4] = [
        Self::Tprr.name(),
        Self::TprrSr.name(),
        Self::Apf.name(),
        Self::Qp.name(),
    ];

    /// The name it is selected by (the `controller` parameter).
    pub const fn name(self) -> &'static str {
        match self {
            Self::Tprr => "tprr",
            Self::TprrSr => "tprr_sr",
            Self::Apf => "apf",
            Self::Qp => "qp",
        }
    }
}

impl fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ControllerKind {
    type Err = Error;

    /// Parses a name; an unknown one is an error for the `controller` parameter that
    /// lists the known ones.
    fn from_str(s: &str) -> Result<Self, Error> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                Error::config(
                    "controller",
                    format!("'{s}' is not one of: {}", Self::NAMES.join(", ")),
                )
            })
    }
}

impl serde::Serialize for ControllerKind {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// The controller to run, with its gains.
///
/// # Examples
/// ```
/// use arm8r::{ApfConfig, ControllerConfig, ControllerKind};
/// let c = ControllerConfig::Apf(ApfConfig::default());
/// assert_eq!(c.kind(), ControllerKind::Apf);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ControllerConfig {
    /// `tprr`.
    Tprr(TprrConfig),
    /// `tprr_sr`: TPRR's gains and the damping.
    TprrSr(TprrConfig, SrConfig),
    /// `apf`.
    Apf(ApfConfig),
    /// `qp`.
    Qp(QpConfig),
}

impl ControllerConfig {
    /// Which controller this configures.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ControllerConfig, ControllerKind, SrConfig, TprrConfig};
    /// let sr = SrConfig { sigma_threshold: 0.05, lambda_max: 0.05, critical_clearance: 0.1 };
    /// let c = ControllerConfig::TprrSr(TprrConfig::default(), sr);
    /// assert_eq!(c.kind(), ControllerKind::TprrSr);
    /// ```
    pub fn kind(&self) -> ControllerKind {
        match self {
            Self::Tprr(_) => ControllerKind::Tprr,
            Self::TprrSr(..) => ControllerKind::TprrSr,
            Self::Apf(_) => ControllerKind::Apf,
            Self::Qp(_) => ControllerKind::Qp,
        }
    }
}

/// Where each joint's velocity limit comes from.
///
/// # Examples
/// ```
/// use arm8r::{ParamValue, Params, VelocityLimits};
/// let mut p = Params::new();
/// assert_eq!(p.settings().pipeline.velocity_limits, VelocityLimits::Arm);
/// p.set("velocity_limit", ParamValue::Double(0.5)).unwrap();
/// assert_eq!(p.settings().pipeline.velocity_limits, VelocityLimits::Uniform(0.5));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VelocityLimits {
    /// No velocity-limit stage.
    Off,
    /// The arm model's (the URDF's) limit of each joint.
    Arm,
    /// The same limit for every joint [rad/s], > 0.
    Uniform(f64),
}

/// Each joint's maximum acceleration [rad/s²]: the acceleration stage bounds every change
/// of q̇ from the last command by `a·dt`, and the position-limit stage and the safety
/// filter leave room to brake at that rate.
///
/// # Examples
/// ```
/// use arm8r::{AccelerationLimits, ArmModel};
/// let arm = ArmModel::uniform(3, 1.0, 1.5).unwrap();
/// assert_eq!(AccelerationLimits::OFF.resolve(&arm).unwrap(), None);
/// let limits = AccelerationLimits {
///     default: Some(2.0),
///     joints: vec![("joint3".into(), 5.0)],
/// };
/// assert_eq!(limits.resolve(&arm).unwrap(), Some(vec![2.0, 2.0, 5.0]));
/// let only_one = AccelerationLimits { default: None, ..limits };
/// assert_eq!(only_one.resolve(&arm).unwrap(), Some(vec![f64::INFINITY, f64::INFINITY, 5.0]));
/// // A joint this arm does not have is skipped (the defaults name all eight).
/// let beyond = AccelerationLimits { default: Some(2.0), joints: vec![("joint9".into(), 1.0)] };
/// assert_eq!(beyond.resolve(&arm).unwrap(), Some(vec![2.0; 3]));
/// let bad = AccelerationLimits { default: None, joints: vec![("joint1".into(), -1.0)] };
/// assert!(bad.resolve(&arm).unwrap_err().to_string().contains("joint_limits.joint1"));
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AccelerationLimits {
    /// The limit of every joint not in `joints` (`None`: unlimited) [rad/s²], > 0.
    pub default: Option<f64>,
    /// Per-joint limits by joint name (the `joint_limits` section) [rad/s²], > 0.
    pub joints: Vec<(String, f64)>,
}

impl AccelerationLimits {
    /// No acceleration limit (the study's).
    pub const OFF: AccelerationLimits = AccelerationLimits {
        default: None,
        joints: Vec::new(),
    };

    /// Each joint's limit on `arm` (∞ where a joint has none), or `None` if no joint has
    /// one (the stage is off).
    ///
    /// # Errors
    /// A limit that is not finite and > 0, naming the `joint_limits` (or
    /// `acceleration_limit`) field. An entry for a joint the arm does not have is skipped,
    /// as MoveIt skips joint_limits entries outside the model: the declarations name
    /// `joint1..joint8` only (a misspelt joint is an unknown parameter), and the node's
    /// defaults, written for the 8-joint arm, must also start a shorter one.
    pub fn resolve(&self, arm: &crate::arm::ArmModel) -> Result<Option<Vec<f64>>, Error> {
        let valid = |a: f64| a.is_finite() && a > 0.0;
        if let Some(a) = self.default.filter(|a| !valid(*a)) {
            return Err(Error::config(
                "acceleration_limit",
                format!("must be finite and > 0, got {a}"),
            ));
        }
        if self.default.is_none() && self.joints.is_empty() {
            return Ok(None);
        }
        let mut out = vec![self.default.unwrap_or(f64::INFINITY); arm.dof()];
        for (name, a) in &self.joints {
            let field = format!("joint_limits.{name}.max_acceleration");
            if !valid(*a) {
                return Err(Error::config(
                    crate::error::quote(&field),
                    format!("must be finite and > 0, got {a}"),
                ));
            }
            if let Some(i) = arm.joint_names.iter().position(|n| n == name) {
                out[i] = *a;
            }
        }
        Ok(Some(out))
    }
}

/// Where the links' half-thickness comes from.
///
/// # Examples
/// ```
/// use arm8r::{ArmModel, LinkRadius};
/// let arm = ArmModel::default_arm();
/// assert_eq!(LinkRadius::Arm.resolve(&arm), 0.025); // the URDF's 0.05 m boxes
/// assert_eq!(LinkRadius::Fixed(0.0).resolve(&arm), 0.0); // the study's zero-width links
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LinkRadius {
    /// The arm model's, from the URDF's collision geometry ([`ArmModel::link_radius`](crate::ArmModel::link_radius)).
    Arm,
    /// This radius for every link [m], ≥ 0.
    Fixed(f64),
}

impl LinkRadius {
    /// The radius for `arm` [m].
    pub fn resolve(self, arm: &crate::arm::ArmModel) -> f64 {
        match self {
            Self::Arm => arm.link_radius,
            Self::Fixed(r) => r,
        }
    }
}

/// Everything a [`Pipeline`](super::Pipeline) is built from.
///
/// # Examples
/// ```
/// use arm8r::{
///     AccelerationLimits, ClosestPointMethod, ControllerConfig, LinkRadius, PipelineConfig, QpConfig, SafetyConfig,
///     VelocityLimits,
/// };
/// let config = PipelineConfig {
///     controller: ControllerConfig::Qp(QpConfig::default()),
///     closest_point: ClosestPointMethod::Exact,
///     eps: 0.01,
///     velocity_limits: VelocityLimits::Arm,
///     position_limit_margin: Some(0.05),
///     singular_threshold: 0.05,
///     hold_at_goal: false,
///     link_radius: LinkRadius::Arm,
///     safety_filter: Some(SafetyConfig::default()),
///     acceleration_limits: AccelerationLimits { default: Some(2.0), joints: vec![] },
///     max_link_speed: Some(1.0),
///     stuck_window: Some(3.0),
///     joint_limit_hysteresis: true,
/// };
/// assert_eq!(config.controller.kind().name(), "qp");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PipelineConfig {
    /// The controller and its gains.
    pub controller: ControllerConfig,
    /// How the closest point of the arm to each obstacle is found.
    pub closest_point: ClosestPointMethod,
    /// Goal tolerance on the end-effector error [m]: within it the step reports
    /// `GoalReached` (and holds still if `hold_at_goal`).
    pub eps: f64,
    /// The velocity-limit stage: q̇ is scaled uniformly so no joint exceeds its limit.
    pub velocity_limits: VelocityLimits,
    /// The position-limit stage: `Some(margin)` keeps every joint `margin` [rad] inside
    /// the arm's position limits; `None` turns the stage off.
    pub position_limit_margin: Option<f64>,
    /// σ_min below which a step reports `NearSingularity`.
    pub singular_threshold: f64,
    /// Command zero velocity while the goal is within ε and no obstacle is in range,
    /// instead of letting the controller keep correcting (the node holds the arm this way;
    /// the simulator stops instead).
    pub hold_at_goal: bool,
    /// The links' half-thickness: every clearance the pipeline senses, reports and
    /// certifies is to the links' surface (the capsule of this radius around each segment).
    pub link_radius: LinkRadius,
    /// The safety filter under the controller (`None`: off). Off or on, every commanded
    /// step's swept clearance is certified and reported.
    pub safety_filter: Option<SafetyConfig>,
    /// The acceleration stage, and the braking room the position limits and the safety
    /// filter leave ([`AccelerationLimits::OFF`]: none, as the study).
    pub acceleration_limits: AccelerationLimits,
    /// The link-speed stage: `Some(v)` scales q̇ uniformly so no point of the arm moves
    /// faster than `v` [m/s]; `None` turns it off.
    pub max_link_speed: Option<f64>,
    /// The stuck watch: `Some(window)` reports `Stuck` when the goal error made no
    /// progress over `window` seconds while the joints moved; `None` turns it off.
    pub stuck_window: Option<f64>,
    /// A joint locked at its position limit stays locked while near it unless the
    /// controller moves it away with some speed (no hold/release alternation); off, each
    /// step decides afresh (the study).
    pub joint_limit_hysteresis: bool,
}
