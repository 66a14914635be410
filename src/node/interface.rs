//! What the node declares on the ROS graph, in one place: every topic's name (as the node
//! asks for it, before rcl's resolution), message type, QoS, direction and the modes it
//! exists in. [`super::ros`] creates its publishers and subscriptions from these
//! declarations, and [`markdown_table`] renders them for README.md (a test keeps the two
//! equal), so the README cannot drift from what the node really does.
//!
//! Names without a leading `/` are relative: they resolve in the node's namespace
//! (`goal` is `/left/goal` under `__ns:=/left`) and can be remapped. `/diagnostics` is
//! absolute, as diagnostic_aggregator expects; so are `/rosout` and `/parameter_events`.

use std::time::Duration;

use ros2_client::qos::{Durability, History, QosProfile, Reliability, WhenFull};
use ros2_client::ros2::{policy, QosPolicies, QosPolicyBuilder};

use crate::rcl::rosout::ROSOUT_QOS;
use crate::Mode;

/// Service QoS: reliable, volatile, depth 10 (rcl's `rmw_qos_profile_services_default`),
/// and ros2-client's own parameter servers' wait of 100 ms for a full send window. The
/// request topics keep at most this many requests (`param_server::request_topic`): a
/// flood of large requests pins 10 of them per service, not RustDDS's default 64.
pub const SERVICE_QOS: QosProfile = QosProfile::publisher_default()
    .reliability_reliable(WhenFull::DEFAULT)
    .history(History::KeepLast { depth: 10 });

/// `/parameter_events` QoS: rclpy's `qos_profile_parameter_events` (reliable, volatile)
/// with depth 64; a full window drops the event rather than stalling the services.
pub const EVENTS_QOS: QosProfile = QosProfile::publisher_default()
    .reliability_reliable(WhenFull::Fail)
    .history(History::KeepLast { depth: 64 });

/// Reliable, never blocking the caller: a full send window fails the write instead.
pub const OUT_QOS: QosProfile = QosProfile::publisher_default()
    .reliability_reliable(WhenFull::Fail)
    .history(History::KeepLast { depth: 10 });
/// Like robot_state_publisher's /robot_description: reliable, transient local, depth 1.
pub const LATCHED_QOS: QosProfile = OUT_QOS
    .durability(Durability::TransientLocal)
    .history(History::KeepLast { depth: 1 });
/// Commands in (goals, obstacles): reliable depth 10, as rclpy publishes by default.
pub const IN_QOS: QosProfile = OUT_QOS;
/// Sensor data in (joint states, external mode): best effort, which also hears reliable
/// publishers.
pub const STATE_IN_QOS: QosProfile =
    QosProfile::subscription_default().history(History::KeepLast { depth: 10 });

/// The largest sample the node's DDS participant accepts, on any topic or service: a
/// larger one is refused before it is reassembled (RustDDS keeps every received sample
/// in a per-topic cache, docs/dds-limits.md). The node's inputs are far smaller (a goal
/// is ~100 bytes, 64 obstacle markers ~20 kB, a parameter request a few kB).
pub const MAX_SAMPLE_BYTES: usize = 1 << 20;

/// The largest parameter-service request the node accepts (serialized): the request
/// topics refuse a larger one before RustDDS caches or reassembles it (vendored patch 6,
/// docs/dds-limits.md §7), so a request flood pins at most [`SERVICE_QOS`]'s depth (+1)
/// × 128 KiB per service. A real request is far smaller: describing all ~60 parameters is
/// ~2 kB, and 256 names (the request cap, `param_services::MAX_NAMES`) of 500 bytes
/// each still fit, as does a 70 kB string value, which then gets its refusal's reason. A
/// larger request gets no reply (the client times out) and a `rustdds::oversized`
/// warning (1st, 2nd, 4th, … per service).
pub const MAX_REQUEST_BYTES: usize = 128 << 10;

/// The RustDDS QoS of the topic behind a subscription: `q` with resource limits equal
/// to its history depth. Without them RustDDS keeps up to 64 samples of a topic in its
/// cache whatever the depth, after they were read (docs/dds-limits.md); with them an
/// input topic holds at most `depth` (+1 while one is added) samples of at most
/// [`MAX_SAMPLE_BYTES`] each.
///
/// # Examples
/// ```
/// use arm8r::node::interface::{input_policies, IN_QOS};
/// let limits = input_policies(&IN_QOS).resource_limits().unwrap();
/// assert_eq!((limits.max_samples, limits.max_samples_per_instance), (10, 10));
/// ```
pub fn input_policies(q: &QosProfile) -> QosPolicies {
    let depth = match q.history {
        History::KeepLast { depth } => i32::try_from(depth).unwrap_or(i32::MAX),
        // Never used for an input; the same 64 RustDDS would keep.
        History::KeepAll => 64,
    };
    QosPolicies::from(q).modify_by(
        &QosPolicyBuilder::new()
            .resource_limits(policy::ResourceLimits {
                max_samples: depth,
                max_instances: 1,
                max_samples_per_instance: depth,
            })
            .build(),
    )
}

/// Which way a topic goes, seen from the node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// The node subscribes.
    In,
    /// The node publishes.
    Out,
}

/// In which modes a topic exists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Modes {
    /// Always.
    Both,
    /// Only with `mode: sim`.
    Sim,
    /// Only with `mode: external`.
    External,
}

impl Modes {
    /// Whether the topic exists in `mode`.
    pub fn includes(self, mode: Mode) -> bool {
        matches!(
            (self, mode),
            (Modes::Both, _) | (Modes::Sim, Mode::Sim) | (Modes::External, Mode::External)
        )
    }
}

/// Where a topic's name comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TopicName {
    /// A fixed name (relative or absolute).
    Fixed(&'static str),
    /// The value of this (read-only) string parameter.
    Parameter(&'static str),
}

/// One topic the node publishes or subscribes.
#[derive(Debug, Clone, PartialEq)]
pub struct Topic {
    /// Its name before resolution.
    pub name: TopicName,
    /// Message package (`geometry_msgs`).
    pub package: &'static str,
    /// Message type (`PointStamped`).
    pub message: &'static str,
    /// QoS the node uses for it.
    pub qos: QosProfile,
    /// In or out.
    pub direction: Direction,
    /// Modes it exists in.
    pub modes: Modes,
    /// What it carries, for the README.
    pub notes: &'static str,
}

impl Topic {
    /// `package/msg/Message`, as `ros2 topic list -t` shows it.
    pub fn type_name(&self) -> String {
        format!("{}/msg/{}", self.package, self.message)
    }
}

const fn topic(
    name: &'static str,
    (package, message): (&'static str, &'static str),
    qos: QosProfile,
    direction: Direction,
    modes: Modes,
    notes: &'static str,
) -> Topic {
    Topic {
        name: TopicName::Fixed(name),
        package,
        message,
        qos,
        direction,
        modes,
        notes,
    }
}

const POINT: (&str, &str) = ("geometry_msgs", "PointStamped");
const POSE: (&str, &str) = ("geometry_msgs", "PoseStamped");
const MARKERS: (&str, &str) = ("visualization_msgs", "MarkerArray");
const JOINT_STATE: (&str, &str) = ("sensor_msgs", "JointState");

use Direction::{In, Out};

/// Sim mode's joint states.
pub const JOINT_STATES_OUT: Topic = topic(
    "joint_states",
    JOINT_STATE,
    OUT_QOS,
    Out,
    Modes::Sim,
    "every tick: joint names, position, velocity, stamp",
);
/// External mode's joint states from the arm.
pub const JOINT_STATES_IN: Topic = topic(
    "joint_states",
    JOINT_STATE,
    STATE_IN_QOS,
    In,
    Modes::External,
    "matched by name, any order, extra joints ignored, a joint listed twice refused; aged from `header.stamp` (read as this host's clock, or `/clock` with `use_sim_time`; an old stamp is a stale state), from arrival only when zero, ahead, or over a day off",
);
/// External mode's velocity commands.
pub const COMMANDS: Topic = Topic {
    name: TopicName::Parameter("command_topic"),
    ..topic(
        "",
        ("std_msgs", "Float64MultiArray"),
        OUT_QOS,
        Out,
        Modes::External,
        "joint velocities in URDF order every tick; zeros while the state is stale (older \
         than `state_timeout`) or missing, and at shutdown",
    )
};
/// The end-effector goal.
pub const GOAL: Topic = topic(
    "goal",
    POINT,
    IN_QOS,
    In,
    Modes::Both,
    "end-effector goal; z ignored",
);
/// RViz's "2D Goal Pose" tool.
pub const GOAL_POSE: Topic = topic(
    "goal_pose",
    POSE,
    IN_QOS,
    In,
    Modes::Both,
    "the same goal from RViz's 2D Goal Pose tool: the position, orientation and z ignored",
);
/// RViz's "Publish Point" tool.
pub const CLICKED_POINT: Topic = topic(
    "clicked_point",
    POINT,
    IN_QOS,
    In,
    Modes::Both,
    "the same goal from RViz's Publish Point tool",
);
/// The point obstacle.
pub const OBSTACLE: Topic = topic(
    "obstacle",
    POINT,
    IN_QOS,
    In,
    Modes::Both,
    "one point obstacle with the configured `influence_radius`, moved by each message",
);
/// Obstacles as markers.
pub const OBSTACLES: Topic = topic(
    "obstacles",
    MARKERS,
    IN_QOS,
    In,
    Modes::Both,
    "several obstacles keyed by (ns, id): SPHERE or CYLINDER, ADD/MODIFY adds or moves, \
     radius = scale.x/2; DELETE removes (ns, id); DELETEALL removes the ns (every \
     obstacle when ns is empty)",
);
/// The closest points and the scene, for RViz.
pub const CLOSEST_POINT: Topic = topic(
    "closest_point",
    MARKERS,
    OUT_QOS,
    Out,
    Modes::Both,
    "≤ 25 Hz; per obstacle: a sphere at the arm's closest point (red inside the influence \
     region), a line to the obstacle, its body and its influence circle; the goal and the \
     arm; stable ns/ids; DELETE markers when an obstacle goes",
);
/// The URDF, latched.
pub const ROBOT_DESCRIPTION: Topic = topic(
    "robot_description",
    ("std_msgs", "String"),
    LATCHED_QOS,
    Out,
    Modes::Both,
    "once: the URDF in use; late subscribers get it (as from robot_state_publisher)",
);
/// The status, global as diagnostic_aggregator expects.
pub const DIAGNOSTICS: Topic = topic(
    "/diagnostics",
    ("diagnostic_msgs", "DiagnosticArray"),
    OUT_QOS,
    Out,
    Modes::Both,
    "1 Hz: status `arm8r: controller` with `hardware_id` the node's fully-qualified name, \
     host, pid and a participant tag (`/left/arm8r@host:4242:1a2b3c4d`: unique for two \
     nodes of one name), level and message from the status code; KeyValues listed below",
);

/// Every topic, in the README's order.
pub const TOPICS: [Topic; 11] = [
    JOINT_STATES_OUT,
    JOINT_STATES_IN,
    COMMANDS,
    GOAL,
    GOAL_POSE,
    CLICKED_POINT,
    OBSTACLE,
    OBSTACLES,
    CLOSEST_POINT,
    ROBOT_DESCRIPTION,
    DIAGNOSTICS,
];

pub use crate::rcl::param_server::PARAMETER_SERVICES;

/// A QoS profile in words ("reliable, transient local, depth 1").
///
/// # Examples
/// ```
/// use arm8r::node::interface::{qos_text, LATCHED_QOS, STATE_IN_QOS};
/// assert_eq!(qos_text(&LATCHED_QOS), "reliable, transient local, depth 1");
/// assert_eq!(qos_text(&STATE_IN_QOS), "best effort, depth 10");
/// ```
pub fn qos_text(q: &QosProfile) -> String {
    let mut parts = vec![match q.reliability {
        Reliability::BestEffort => "best effort".to_string(),
        Reliability::Reliable { .. } => "reliable".to_string(),
    }];
    if q.durability == Durability::TransientLocal {
        parts.push("transient local".into());
    }
    parts.push(match q.history {
        History::KeepLast { depth } => format!("depth {depth}"),
        History::KeepAll => "keep all".into(),
    });
    if let Some(life) = q.lifespan {
        parts.push(format!("lifespan {}", seconds(life)));
    }
    parts.join(", ")
}

fn seconds(d: Duration) -> String {
    format!("{} s", d.as_secs_f64())
}

fn direction_text(t: &Topic) -> &'static str {
    match (t.direction, t.modes) {
        (In, Modes::Both) => "in",
        (Out, Modes::Both) => "out",
        (In, Modes::Sim) => "in (sim mode)",
        (Out, Modes::Sim) => "out (sim mode)",
        (In, Modes::External) => "in (external mode)",
        (Out, Modes::External) => "out (external mode)",
    }
}

/// The README's interface table: every topic, the parameter services, `/parameter_events`
/// and `/rosout`, with types and QoS as the node declares them; a topic named by a
/// parameter shows the parameter's default beside it. `cargo run --example
/// interface_table` prints it.
///
/// # Examples
/// ```
/// let table = arm8r::node::interface::markdown_table();
/// assert!(table.contains("| `goal_pose` | geometry_msgs/msg/PoseStamped | reliable, depth 10 | in |"));
/// ```
pub fn markdown_table() -> String {
    let mut out = String::from(
        "| topic | type | QoS | direction | notes |\n| --- | --- | --- | --- | --- |\n",
    );
    for t in &TOPICS {
        let mut qos = qos_text(&t.qos);
        if t.qos.reliability == Reliability::BestEffort && t.direction == In {
            qos.push_str(" (hears reliable publishers too)");
        }
        let name = match t.name {
            TopicName::Fixed(n) => format!("`{n}`"),
            TopicName::Parameter(p) => match crate::Params::spec(p).map(|s| &s.default) {
                Some(crate::ParamValue::String(d)) => format!("`{p}` (`{d}`)"),
                _ => format!("`{p}`"),
            },
        };
        out.push_str(&format!(
            "| {name} | {} | {qos} | {} | {} |\n",
            t.type_name(),
            direction_text(t),
            t.notes
        ));
    }
    let services: Vec<String> = PARAMETER_SERVICES
        .iter()
        .map(|s| format!("`~/{s}`"))
        .collect();
    out.push_str(&format!(
        "| {} | rcl_interfaces/srv/… | {} | both | every parameter below, with its \
         descriptor (description and unit, read-only, range, constraints); \
         `set_parameters` applies each parameter on its own, \
         `set_parameters_atomically` all or none |\n",
        services.join(", "),
        qos_text(&SERVICE_QOS)
    ));
    out.push_str(&format!(
        "| `/parameter_events` | rcl_interfaces/msg/ParameterEvent | {} | out | every \
         parameter at start-up as new, then each accepted change |\n",
        qos_text(&EVENTS_QOS)
    ));
    out.push_str(&format!(
        "| `/rosout` | rcl_interfaces/msg/Log | {} | out | the node's log records (info \
         and above, or `--log-level`): logger name, level, message, file, function, line |\n",
        qos_text(&ROSOUT_QOS)
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_is_in_the_table_once_per_mode() {
        let table = markdown_table();
        for t in &TOPICS {
            assert!(table.contains(&t.type_name()), "{t:?}");
        }
        assert!(table.contains("`command_topic` (`/forward_velocity_controller/commands`)"));
        assert!(table.contains("`~/set_parameters_atomically`"));
        assert_eq!(
            table.matches("| `joint_states` |").count(),
            2,
            "in and out rows"
        );
        assert!(JOINT_STATES_OUT.modes.includes(Mode::Sim));
        assert!(!JOINT_STATES_OUT.modes.includes(Mode::External));
        assert!(GOAL.modes.includes(Mode::External));
    }

    #[test]
    fn qos_words() {
        assert_eq!(qos_text(&OUT_QOS), "reliable, depth 10");
        assert_eq!(
            qos_text(&ROSOUT_QOS),
            "reliable, transient local, depth 64, lifespan 10 s"
        );
    }
}
