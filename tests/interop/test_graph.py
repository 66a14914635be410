"""The default node as rclpy sees it: graph, types, rates, latched description, markers."""

import math
import time

from conftest import a8, finite_everywhere
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

NODE_PARAMS = None  # the embedded default scenario

EXPECTED_TOPICS = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/closest_point": "visualization_msgs/msg/MarkerArray",
    "/robot_description": "std_msgs/msg/String",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/goal": "geometry_msgs/msg/PointStamped",
    "/obstacle": "geometry_msgs/msg/PointStamped",
    "/obstacles": "visualization_msgs/msg/MarkerArray",
}


def test_node_and_topics_in_graph(arm8r):
    ros = arm8r.ros
    ros.wait_until(lambda: "arm8r" in ros.node.get_node_names(), 10, "node arm8r in the graph")
    ros.wait_until(
        lambda: all(t in dict(ros.node.get_topic_names_and_types()) for t in EXPECTED_TOPICS),
        10,
        "all arm8r topics",
    )
    types = dict(ros.node.get_topic_names_and_types())
    for topic, ty in EXPECTED_TOPICS.items():
        assert types[topic] == [ty], (topic, types[topic])
    # Which node owns which endpoint comes from ros_discovery_info, which can trail the
    # plain DDS discovery above by a moment.
    want_pubs = {"/joint_states", "/closest_point", "/robot_description", "/diagnostics"}
    want_subs = {"/goal", "/obstacle", "/obstacles"}

    def owned():
        pubs = {t for t, _ in ros.node.get_publisher_names_and_types_by_node("arm8r", "/")}
        subs = {t for t, _ in ros.node.get_subscriber_names_and_types_by_node("arm8r", "/")}
        return want_pubs <= pubs and want_subs <= subs

    ros.wait_until(owned, 10, "arm8r's publishers and subscriptions listed by node")


def test_joint_states_rate_names_and_values(arm8r):
    ros = arm8r.ros
    js = ros.subscribe(JointState, "/joint_states")
    ros.wait_until(lambda: len(js.items) > 5, 5, "joint_states")
    js.clear()
    ros.spin(2.0)
    times = [t for t, _ in js.items]
    rate = (len(times) - 1) / (times[-1] - times[0])
    assert 50 <= rate <= 150, f"JointState at {rate:.1f} Hz, configured 100 Hz"
    m = js.last()
    assert list(m.name) == arm8r.arm.joint_names
    assert len(m.position) == len(m.velocity) == len(arm8r.arm.joint_names)
    for msg in js.msgs:
        assert not finite_everywhere(msg)
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in js.msgs]
    assert all(b > a for a, b in zip(stamps, stamps[1:])), "stamps must increase"
    assert abs(stamps[-1] - time.time()) < 1.0, "stamps are wall-clock time"


def test_robot_description_reaches_a_late_transient_local_subscriber(arm8r):
    ros = arm8r.ros
    ros.spin(0.5)  # well after the node published it
    late = ros.subscribe(String, "/robot_description", a8.latched_qos())
    ros.wait_until(lambda: late.items, 5, "latched /robot_description")
    text = late.last().data
    assert "<robot" in text and "joint1" in text
    assert a8.Arm.from_urdf(text).joint_names == arm8r.arm.joint_names


def test_diagnostics_at_1hz_with_the_promised_keys(arm8r):
    ros = arm8r.ros
    d = ros.subscribe(DiagnosticArray, "/diagnostics")
    ros.wait_until(lambda: len(d.items) >= 3, 5, "three /diagnostics messages")
    times = [t for t, _ in d.items]
    period = (times[-1] - times[0]) / (len(times) - 1)
    assert 0.7 < period < 1.4, period
    level, message, kv = a8.diag_values(d.last())
    assert level in (0, 1, 2) and message
    for key in (
        "controller",
        "goal",
        "error",
        "min_clearance",
        "converged",
        "rate_achieved_hz",
        "step_time_us_mean",
        "step_time_us_max",
        "sigma_min",
        "status_code",
    ):
        assert key in kv, key
    for v in kv.values():
        assert v.lower() not in ("nan", "inf", "-inf"), kv
    assert 50 <= float(kv["rate_achieved_hz"]) <= 150, kv["rate_achieved_hz"]


def test_closest_point_markers(arm8r):
    ros = arm8r.ros
    mk = ros.subscribe(MarkerArray, "/closest_point")
    ros.wait_until(lambda: len(mk.items) >= 3, 5, "/closest_point")
    m = mk.last()
    ns = {x.ns for x in m.markers}
    assert {"goal", "arm"} <= ns
    for x in m.markers:
        assert x.header.frame_id == "base_link"
        assert not finite_everywhere(x)
    arm_strip = next(x for x in m.markers if x.ns == "arm")
    assert len(arm_strip.points) == len(arm8r.arm.joint_names) + 1
    # Per obstacle: closest point sphere, a line, the body and the influence circle, one id.
    per = {}
    for x in m.markers:
        if x.ns in ("closest_point", "closest_line", "obstacle", "influence") and x.action == 0:
            per.setdefault(x.id, set()).add(x.ns)
    for ident, kinds in per.items():
        assert kinds == {"closest_point", "closest_line", "obstacle", "influence"}, (ident, kinds)
    circle = next((x for x in m.markers if x.ns == "influence"), None)
    if circle is not None:
        assert circle.type == 4 and len(circle.points) > 8
        c = next(x for x in m.markers if x.ns == "obstacle" and x.id == circle.id).pose.position
        r = [math.hypot(p.x - c.x, p.y - c.y) for p in circle.points]
        assert max(r) - min(r) < 1e-9
