//! The declared parameters, one entry each: name, the study's default (which fixes the
//! type), unit, rules, meaning and whether it is fixed after start-up. Everything else
//! (validation, the typed settings, the parameter table in docs/parameters.md, the node's parameters) reads this.

use super::value::{Check, ParamSpec, ParamValue};
use crate::arm::study_start_pose;
use crate::controller::ControllerKind;
use crate::tracking::WORKSPACE_BOUND;

use Check::{AtLeast, AtMost, GreaterThan, OneOf, Positive, Range};

/// Every coordinate [m] or angle [rad] taken from outside keeps within ±[`WORKSPACE_BOUND`].
const IN_WORKSPACE: Check = Range {
    min: -WORKSPACE_BOUND,
    max: WORKSPACE_BOUND,
};

/// `[0, max]` (a macro, so the rule stays a constant the table can borrow for ever).
macro_rules! up_to {
    ($max:expr) => {
        Range {
            min: 0.0,
            max: $max,
        }
    };
}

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
}

pub(super) fn build_specs() -> Vec<ParamSpec> {
    use ParamValue::{Bool, DoubleArray, Integer};
    let d = ParamValue::Double;
    let s = |v: &str| ParamValue::String(v.to_string());
    let mut specs = vec![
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
            // ros2_control's update rates are whole Hz from 1; 1 kHz is the usual ceiling
            // of its hardware loops, and tokio's timer has a 1 ms grain, so faster ticks
            // would only come in bursts (docs/hostile-input.md).
            &[Range {
                min: 1.0,
                max: 1000.0,
            }],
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
            // Bounded above: the stale stop is the safety net when the arm's state
            // stream stops, so it cannot be pushed out of reach.
            &[Range {
                min: 0.001,
                max: 1.0,
            }],
            "external mode: joint state older than this is stale",
        ),
        p(
            "dt",
            d(1.0),
            "s",
            &[Positive, AtMost(10.0)],
            "simulation time step (the node uses 1/rate_hz)",
        ),
        p(
            "eps",
            d(0.01),
            "m",
            &[Positive, AtMost(1.0)],
            "goal tolerance on the end-effector error",
        ),
        p(
            "max_steps",
            Integer(5000),
            "",
            // A run keeps a record per step: a million is tens of MB.
            &[AtLeast(1.0), AtMost(1_000_000.0)],
            "simulation: steps before giving up",
        ),
        p(
            "initial_positions",
            DoubleArray(study_start_pose()),
            "rad",
            &[IN_WORKSPACE],
            "start configuration; the node refuses one outside the joint limits",
        )
        .read_only(),
        p(
            "goal",
            DoubleArray(vec![3.0, 1.0]),
            "m",
            &[IN_WORKSPACE],
            "end-effector goal [x, y] in base_link",
        ),
        p(
            "obstacles",
            DoubleArray(vec![0.9, 1.8, 0.0]),
            "m",
            &[IN_WORKSPACE],
            "obstacles as flat triples [x, y, radius, ...], radius ≥ 0; radius 0 is a point; at most 64, shared with the topics' obstacles",
        ),
        p(
            "influence_radius",
            d(0.3),
            "m",
            &[up_to!(WORKSPACE_BOUND)],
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
            // Checked whatever the method; the node also bounds the samples per
            // obstacle by the arm's length.
            &[Range {
                min: 1e-4,
                max: 10.0,
            }],
            "sample spacing of the sampled search; the node refuses more than 4096 samples per obstacle",
        ),
        p(
            "velocity_limits",
            Bool(true),
            "",
            &[],
            "scale q̇ uniformly so no joint exceeds its velocity limit; the node refuses false (only the offline simulator may switch it off)",
        ),
        p(
            "velocity_limit",
            d(0.0),
            "rad/s",
            &[up_to!(100.0)],
            "velocity limit of every joint; 0 takes the URDF's; the node refuses one above the URDF's",
        ),
        p(
            "position_limits",
            Bool(true),
            "",
            &[],
            "keep joints inside their URDF position limits (less the margin); the node refuses false",
        ),
        p(
            "position_limit_margin",
            d(0.05),
            "rad",
            // Wider than any useful margin (tests tighten ±π joints to ±1.94 with 1.2).
            &[up_to!(3.0)],
            "distance kept from a joint's position limit",
        ),
        p(
            "acceleration_limit",
            d(0.0),
            "rad/s²",
            &[up_to!(1000.0)],
            "acceleration limit of every joint not in joint_limits: q̇ changes by at most this·dt per step, and joints and links leave room to brake; 0 is none (the study)",
        ),
        p(
            "joint_limit_hysteresis",
            Bool(false),
            "",
            &[],
            "a joint held at its position limit stays held while near it unless the controller moves it away at 10 % of its velocity limit or more; false decides afresh each step (the study)",
        ),
        p(
            "stuck_window",
            d(0.0),
            "s",
            &[up_to!(600.0)],
            "report stuck (WARN) when the goal error made no progress (1 % of it, at least 1 mm) over this window while the joints moved; 0 is off (the study)",
        ),
        p(
            "max_link_speed",
            d(0.0),
            "m/s",
            &[up_to!(100.0)],
            "speed no point of the arm may exceed: q̇ is scaled uniformly (the avoidance motion with the rest); 0 is none (the study)",
        ),
    ];
    specs.extend(joint_limit_specs());
    specs.extend(vec![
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
            &[up_to!(1000.0)],
            "constant α1: gain of the homogeneous (avoidance) part",
        ),
        p(
            "tprr.alpha2",
            d(1.0),
            "",
            &[up_to!(1000.0)],
            "α2: gain of the closest point's escape velocity",
        ),
        p(
            "tprr.eps_p",
            d(0.001),
            "m",
            &[Positive, AtMost(1.0)],
            "resolved-rate profile: error scale eps_p",
        ),
        p(
            "tprr.vmin",
            d(0.001),
            "m/s",
            &[up_to!(10.0)],
            "resolved-rate profile: minimum speed (at most tprr.vmax)",
        ),
        p(
            "tprr.vmax",
            d(0.05),
            "m/s",
            &[Positive, AtMost(10.0)],
            "resolved-rate profile: maximum speed",
        ),
        p(
            "tprr.lambda_p",
            d(50.0),
            "",
            &[GreaterThan(1.0), AtMost(1e6)],
            "resolved-rate profile: full speed while error/eps_p > lambda_p",
        ),
        p(
            "tprr.influence_blend",
            d(0.0),
            "m",
            &[up_to!(10.0)],
            "tprr, tprr_sr: the avoidance task's gain rises smoothly from 0 at the influence distance to full this far inside it; 0 is on at once (the study)",
        ),
        p(
            "tprr_sr.sigma_threshold",
            d(0.05),
            "",
            &[up_to!(10.0)],
            "tprr_sr: damping starts below this singular value; every controller reports being near a singularity below it",
        ),
        p(
            "tprr_sr.lambda_max",
            d(0.05),
            "",
            &[up_to!(10.0)],
            "tprr_sr: damping factor at a singularity",
        ),
        p(
            "tprr_sr.critical_clearance",
            d(0.1),
            "m",
            &[up_to!(10.0)],
            "tprr_sr: below this clearance avoidance takes priority over the goal; 0 never",
        ),
        p("apf.zeta", d(1.0), "", &[up_to!(1000.0)], "ζ: attractive gain"),
        p("apf.eta", d(1.0), "", &[up_to!(1000.0)], "η: repulsive gain"),
        p(
            "apf.alpha",
            d(0.005),
            "rad/s",
            &[Positive, AtMost(100.0)],
            "α: joint speed ‖q̇‖",
        ),
        p(
            "apf.conic_distance",
            d(0.0),
            "m",
            &[up_to!(1000.0)],
            "d: parabolic well inside, conic outside; 0 is d = ∞ (the study)",
        ),
        p(
            "apf.settle_distance",
            d(0.0),
            "m",
            &[up_to!(1000.0)],
            "slow down linearly within this goal error; 0 is off (the study)",
        ),
        p(
            "qp.gain",
            d(1.0),
            "1/s",
            &[Positive, AtMost(1000.0)],
            "qp: end-effector velocity per metre of error",
        ),
        p(
            "qp.max_speed",
            d(0.5),
            "m/s",
            &[Positive, AtMost(100.0)],
            "qp: cap of the end-effector speed",
        ),
        p(
            "qp.slack_weight",
            d(1000.0),
            "",
            &[Positive, AtMost(1e9)],
            "qp: cost of end-effector task slack relative to joint speed",
        ),
        p(
            "qp.damper_gain",
            d(1.0),
            "1/s",
            &[Positive, AtMost(1000.0)],
            "qp: approach speed per metre of clearance above the safety distance",
        ),
        p(
            "qp.safety_distance",
            d(0.05),
            "m",
            &[up_to!(10.0)],
            "qp: clearance the velocity damper keeps",
        ),
        p(
            "link_radius",
            d(0.0),
            "m",
            &[Range {
                min: -1.0,
                max: 1.0,
            }],
            "half-thickness of every link: all clearances are to the links' surface; -1 takes the URDF's collision geometry (half its boxes' width), 0 is the study's zero-width links",
        ),
        p(
            "safety_filter",
            Bool(false),
            "",
            &[],
            "safety filter under every controller: the closest q̇ that keeps every link safety_distance from every obstacle, certified over the whole step",
        ),
        p(
            "safety_distance",
            d(0.05),
            "m",
            &[up_to!(10.0)],
            "safety filter: clearance every link keeps from every obstacle",
        ),
        p(
            "safety_gain",
            d(1.0),
            "1/s",
            &[Positive, AtMost(1000.0)],
            "safety filter: barrier gain γ, a link approaches at most γ·(clearance − safety_distance)",
        ),
        p(
            "safety_step_fraction",
            d(0.5),
            "",
            &[Positive, AtMost(1.0)],
            "safety filter: one step closes at most this share of the clearance above safety_distance (γ·dt is capped at it)",
        ),
        p(
            "safety_horizon",
            d(0.0),
            "s",
            &[up_to!(60.0)],
            "predictive safety filter: longest certified backup (braking, then a retreat to rest); a command is sent only if such a backup follows it, else the committed backup's next step; 0 turns the prediction off",
        ),
        p(
            "safety_prediction_growth",
            d(0.0),
            "m/s",
            &[up_to!(10.0)],
            "predictive safety filter: every predicted obstacle's radius grows by this per second ahead and per second of the estimate's age",
        ),
        p(
            "safety_tracking_margin",
            d(0.0),
            "m",
            &[up_to!(1.0)],
            "predictive safety filter: added to every predicted radius for the difference between commanded and measured motion (external mode)",
        ),
        p(
            "safety_plan_interval",
            d(1.0),
            "s",
            &[up_to!(60.0)],
            "predictive safety filter: where no retreat of its short list is certified, search a backup plan (holds and rest-to-rest moves to a library of poses, resting clear of every predicted path) at most once per this interval; the search runs in the control step and allocates; 0 turns it off",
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
        p(
            "foxglove.port",
            Integer(0),
            "",
            &[Range { min: 0.0, max: 65535.0 }],
            "TCP port of the live view (Foxglove WebSocket server and its own page, docs/live-view.md); 0 is off",
        )
        .read_only(),
        p(
            "foxglove.address",
            s("127.0.0.1"),
            "",
            &[],
            "address the live view listens on (loopback unless changed)",
        )
        .read_only(),
    ]);
    specs
}

/// The joints a parameter file's `joint_limits` section may name: those of
/// `urdf/arm8r.urdf` (and of [`crate::generate_urdf`] and [`crate::ArmModel::uniform`] arms
/// of up to 8 joints).
pub(super) const LIMITED_JOINTS: [&str; 8] = [
    "joint1", "joint2", "joint3", "joint4", "joint5", "joint6", "joint7", "joint8",
];

/// `joint_limits.<joint>.{has_acceleration_limits, max_acceleration}` for every joint of
/// [`LIMITED_JOINTS`], in the layout of MoveIt's and ros2_control's joint_limits.yaml.
fn joint_limit_specs() -> Vec<ParamSpec> {
    // The names must live as long as the table: built from literals, one pair per joint.
    macro_rules! pair {
        ($($j:literal),*) => {
            vec![$(
                p(
                    concat!("joint_limits.", $j, ".has_acceleration_limits"),
                    ParamValue::Bool(false),
                    "",
                    &[],
                    concat!("whether ", $j, " has its own acceleration limit (else acceleration_limit applies)"),
                ),
                p(
                    concat!("joint_limits.", $j, ".max_acceleration"),
                    ParamValue::Double(0.0),
                    "rad/s²",
                    &[up_to!(1000.0)],
                    concat!($j, "'s acceleration limit, > 0 when has_acceleration_limits"),
                ),
            )*]
        };
    }
    let specs =
        pair!("joint1", "joint2", "joint3", "joint4", "joint5", "joint6", "joint7", "joint8");
    debug_assert_eq!(specs.len(), 2 * LIMITED_JOINTS.len());
    specs
}
