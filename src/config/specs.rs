//! The declared parameters, one entry each: name, the study's default (which fixes the
//! type), unit, rules, meaning and whether it is fixed after start-up. Everything else
//! (validation, the typed settings, the README table, the node's parameters) reads this.

use super::value::{Check, ParamSpec, ParamValue};
use crate::controller::ControllerKind;
use crate::study::study_start_pose;

use Check::{AtLeast, AtMost, GreaterThan, NonNegative, OneOf, Positive, Range};

/// A run-time settable parameter.
fn p(
    name: &'static str,
    default: ParamValue,
    unit: &'static str,
    checks: &'static [Check],
    description: &'static str,
) -> ParamSpec {
    ParamSpec {
        name,
        default,
        unit,
        checks,
        checked_when: None,
        description,
        read_only: false,
    }
}

impl ParamSpec {
    fn read_only(self) -> Self {
        Self {
            read_only: true,
            ..self
        }
    }

    fn checked_when(self, key: &'static str, value: &'static str) -> Self {
        Self {
            checked_when: Some((key, value)),
            ..self
        }
    }
}

pub(super) fn build_specs() -> Vec<ParamSpec> {
    use ParamValue::{Bool, DoubleArray, Integer};
    let d = ParamValue::Double;
    let s = |v: &str| ParamValue::String(v.to_string());
    vec![
        p(
            "controller",
            s(ControllerKind::Tprr.name()),
            "",
            &[OneOf(&ControllerKind::NAMES)],
            "the controller",
        ),
        p("urdf", s("urdf/arm8r.urdf"), "", &[], "path of the arm's URDF").read_only(),
        p(
            "mode",
            s("sim"),
            "",
            &[OneOf(&["sim", "external"])],
            "sim: integrate q itself; external: command a real arm",
        )
        .read_only(),
        p(
            "rate_hz",
            d(100.0),
            "Hz",
            &[Positive, AtMost(10_000.0)],
            "control rate of the node",
        ),
        p(
            "command_topic",
            s("/forward_velocity_controller/commands"),
            "",
            &[],
            "external mode: Float64MultiArray joint velocity command topic",
        )
        .read_only(),
        p(
            "state_timeout",
            d(0.5),
            "s",
            &[Positive],
            "external mode: joint state older than this is stale",
        ),
        p(
            "dt",
            d(1.0),
            "s",
            &[Positive],
            "simulation time step (the node uses 1/rate_hz)",
        ),
        p(
            "eps",
            d(0.01),
            "m",
            &[Positive],
            "goal tolerance on the end-effector error",
        ),
        p(
            "max_steps",
            Integer(5000),
            "",
            &[AtLeast(1.0)],
            "simulation: steps before giving up",
        ),
        p(
            "initial_positions",
            DoubleArray(study_start_pose()),
            "rad",
            &[],
            "start configuration",
        )
        .read_only(),
        p(
            "goal",
            DoubleArray(vec![3.0, 1.0]),
            "m",
            &[],
            "end-effector goal [x, y] in base_link",
        ),
        p(
            "obstacles",
            DoubleArray(vec![0.9, 1.8, 0.0]),
            "m",
            &[],
            "obstacles as flat triples [x, y, radius, ...], radius ≥ 0; radius 0 is a point",
        ),
        p(
            "influence_radius",
            d(0.3),
            "m",
            &[NonNegative],
            "avoidance acts within this distance of an obstacle's surface",
        ),
        p(
            "closest_point",
            s("exact"),
            "",
            &[OneOf(&["exact", "sampled"])],
            "closest point search: exact, or sampled (the study's sense.m)",
        ),
        p(
            "closest_point_dx",
            d(0.01),
            "m",
            &[Positive],
            "sample spacing of the sampled search",
        )
        .checked_when("closest_point", "sampled"),
        p(
            "velocity_limits",
            Bool(true),
            "",
            &[],
            "scale q̇ uniformly so no joint exceeds its velocity limit",
        ),
        p(
            "velocity_limit",
            d(0.0),
            "rad/s",
            &[NonNegative],
            "velocity limit of every joint; 0 takes the URDF's",
        ),
        p(
            "position_limits",
            Bool(true),
            "",
            &[],
            "keep joints inside their URDF position limits (less the margin)",
        ),
        p(
            "position_limit_margin",
            d(0.05),
            "rad",
            &[NonNegative],
            "distance kept from a joint's position limit",
        ),
        p(
            "tprr.alpha1_mode",
            s("constant"),
            "",
            &[OneOf(&["constant", "distance", "inverse_distance"])],
            "α1: constant, distance (‖x2 − x_obs‖) or inverse_distance",
        ),
        p(
            "tprr.alpha1",
            d(10.0),
            "",
            &[],
            "constant α1: gain of the homogeneous (avoidance) part",
        )
        .checked_when("tprr.alpha1_mode", "constant"),
        p(
            "tprr.alpha2",
            d(1.0),
            "",
            &[],
            "α2: gain of the closest point's escape velocity",
        ),
        p(
            "tprr.eps_p",
            d(0.001),
            "m",
            &[Positive],
            "resolved-rate profile: error scale eps_p",
        ),
        p(
            "tprr.vmin",
            d(0.001),
            "m/s",
            &[NonNegative],
            "resolved-rate profile: minimum speed (at most tprr.vmax)",
        ),
        p(
            "tprr.vmax",
            d(0.05),
            "m/s",
            &[Positive],
            "resolved-rate profile: maximum speed",
        ),
        p(
            "tprr.lambda_p",
            d(50.0),
            "",
            &[GreaterThan(1.0)],
            "resolved-rate profile: full speed while error/eps_p > lambda_p",
        ),
        p(
            "tprr_sr.sigma_threshold",
            d(0.05),
            "",
            &[NonNegative],
            "tprr_sr: damping starts below this singular value; every controller reports being near a singularity below it",
        ),
        p(
            "tprr_sr.lambda_max",
            d(0.05),
            "",
            &[NonNegative],
            "tprr_sr: damping factor at a singularity",
        ),
        p(
            "tprr_sr.critical_clearance",
            d(0.1),
            "m",
            &[NonNegative],
            "tprr_sr: below this clearance avoidance takes priority over the goal; 0 never",
        ),
        p("apf.zeta", d(1.0), "", &[NonNegative], "ζ: attractive gain"),
        p("apf.eta", d(1.0), "", &[NonNegative], "η: repulsive gain"),
        p("apf.alpha", d(0.005), "rad/s", &[Positive], "α: joint speed ‖q̇‖"),
        p(
            "apf.conic_distance",
            d(0.0),
            "m",
            &[NonNegative],
            "d: parabolic well inside, conic outside; 0 is d = ∞ (the study)",
        ),
        p(
            "apf.settle_distance",
            d(0.0),
            "m",
            &[NonNegative],
            "slow down linearly within this goal error; 0 is off (the study)",
        ),
        p(
            "qp.gain",
            d(1.0),
            "1/s",
            &[Positive],
            "qp: end-effector velocity per metre of error",
        ),
        p(
            "qp.max_speed",
            d(0.5),
            "m/s",
            &[Positive],
            "qp: cap of the end-effector speed",
        ),
        p(
            "qp.slack_weight",
            d(1000.0),
            "",
            &[Positive],
            "qp: cost of end-effector task slack relative to joint speed",
        ),
        p(
            "qp.damper_gain",
            d(1.0),
            "1/s",
            &[Positive],
            "qp: approach speed per metre of clearance above the safety distance",
        ),
        p(
            "qp.safety_distance",
            d(0.05),
            "m",
            &[NonNegative],
            "qp: clearance the velocity damper keeps",
        ),
        p(
            "use_sim_time",
            Bool(false),
            "",
            &[],
            "tick on and stamp with /clock (rosgraph_msgs/Clock) instead of the wall clock; no tick before the first /clock",
        )
        .read_only(),
        p(
            "realtime.priority",
            Integer(0),
            "",
            &[Range { min: 0.0, max: 99.0 }],
            "SCHED_FIFO priority of the control thread; 0 is normal scheduling (a warning if refused)",
        )
        .read_only(),
        p(
            "realtime.lock_memory",
            Bool(false),
            "",
            &[],
            "lock the node's memory with mlockall (a warning if refused)",
        )
        .read_only(),
    ]
}
