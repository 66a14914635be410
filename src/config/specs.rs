//! The declared parameters: names, types, the study's defaults and what they mean.

use super::value::{ParamSpec, ParamValue};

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

pub(super) fn build_specs() -> Vec<ParamSpec> {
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
