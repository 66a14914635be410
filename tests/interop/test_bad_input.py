"""Bad input: warned about on stderr, never a NaN out, the last valid input stays in force;
hostile input (issue 11): sizes and coordinates bounded, the obstacle cap refused past with
a count, node-side limits only tightened, short reasons and log lines."""

import math
import random
import time

from conftest import FAST, a8, finite_everywhere
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import Parameter
from rcl_interfaces.srv import GetParameters, SetParameters
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

NODE_PARAMS = dict(FAST, goal=[3.0, 1.0])
G1 = (2.0, 4.0)


class Watch:
    """Collects every output topic for the whole module."""

    def __init__(self, ros):
        self.js = ros.subscribe(JointState, "/joint_states", 100)
        self.mk = ros.subscribe(MarkerArray, "/closest_point", 100)
        self.diag = ros.subscribe(DiagnosticArray, "/diagnostics", 100)
        self.goal = ros.publisher(PointStamped, "/goal")
        self.obstacle = ros.publisher(PointStamped, "/obstacle")
        self.obstacles = ros.publisher(MarkerArray, "/obstacles")
        self.ros = ros

    def fresh_diag(self):
        self.ros.spin(1.0)
        t = time.monotonic()
        self.ros.wait_until(lambda: self.diag.since(t), 3, "diagnostics")
        return a8.diag_values(self.diag.last())[2]


_watch = {}


def watch(arm8r):
    if "w" not in _watch:
        _watch["w"] = Watch(arm8r.ros)
    return _watch["w"]


def goal_of(kv):
    return tuple(float(v) for v in kv["goal"].split())


def test_nan_inf_and_foreign_frame_goals_are_ignored(arm8r):
    w = watch(arm8r)
    w.goal.publish(a8.point_stamped(*G1))
    w.ros.spin(0.3)
    for bad in (
        a8.point_stamped(float("nan"), 1.0),
        a8.point_stamped(1.0, float("inf")),
        a8.point_stamped(-float("inf"), float("nan")),
        a8.point_stamped(1.0, 1.0, frame="world"),
    ):
        w.goal.publish(bad)
    kv = w.fresh_diag()
    assert goal_of(kv) == G1
    err = arm8r.node.stderr()
    assert "/goal point: coordinates must be finite, got (NaN, 1)" in err, err[-2000:]
    assert "got (1, inf)" in err
    assert "frame_id 'world' is not 'base_link'" in err
    assert int(kv["rejected_inputs"]) >= 4
    w.goal.publish(a8.point_stamped(1e7, 1.0))
    w.goal.publish(a8.point_stamped(1.0, -1.7e308))
    kv = w.fresh_diag()
    assert goal_of(kv) == G1, "coordinates beyond 1e6 m are refused"
    assert "coordinates must be within ±1000000 m, got (1e7, 1e0)" in arm8r.node.stderr()


def test_empty_frame_is_taken_as_base_link(arm8r):
    w = watch(arm8r)
    w.goal.publish(a8.point_stamped(2.5, 3.5, frame=""))
    kv = w.fresh_diag()
    assert goal_of(kv) == (2.5, 3.5)
    assert "empty header.frame_id taken as 'base_link'" in arm8r.node.stderr()
    w.goal.publish(a8.point_stamped(*G1))


def test_bad_point_obstacle_is_ignored(arm8r):
    w = watch(arm8r)
    before = int(w.fresh_diag()["obstacles"])
    w.obstacle.publish(a8.point_stamped(float("nan"), 0.0))
    w.obstacle.publish(a8.point_stamped(0.5, 0.5, frame="map"))
    assert int(w.fresh_diag()["obstacles"]) == before
    assert "/obstacle point: coordinates must be finite" in arm8r.node.stderr()


def test_empty_and_malformed_marker_arrays(arm8r):
    w = watch(arm8r)
    before = int(w.fresh_diag()["obstacles"])
    w.obstacles.publish(MarkerArray())
    cube = a8.obstacle_marker("bad", 1, 5.0, 5.0, 0.1, kind=Marker.CUBE)
    nan = a8.obstacle_marker("bad", 2, float("nan"), 5.0, 0.1)
    neg = a8.obstacle_marker("bad", 3, 5.0, 5.0, -0.1)
    inf_scale = a8.obstacle_marker("bad", 4, 5.0, 5.0, 0.1)
    inf_scale.scale.x = float("inf")
    odd_action = a8.obstacle_marker("bad", 5, 5.0, 5.0, 0.1, action=1)
    foreign = a8.obstacle_marker("bad", 6, 5.0, 5.0, 0.1, frame="odom")
    good = a8.obstacle_marker("good", 1, -6.0, 6.0, 0.1)
    w.obstacles.publish(MarkerArray(markers=[cube, nan, neg, inf_scale, odd_action, foreign, good]))
    kv = w.fresh_diag()
    assert int(kv["obstacles"]) == before + 1, "only the good marker applies"
    err = arm8r.node.stderr()
    assert "empty MarkerArray" in err
    assert "is not SPHERE (2) or CYLINDER (3)" in err
    assert "pose.position: coordinates must be finite" in err
    assert "scale.x: diameter must be finite and >= 0, got -0.2" in err
    assert "action 1 is not ADD/MODIFY" in err
    assert "frame_id 'odom'" in err


def test_flood_of_1000_goals_keeps_the_last_valid_one(arm8r):
    w = watch(arm8r)
    lines_before = arm8r.node.stderr().count("\n")
    rng = random.Random(3)
    last = (-1.5, 3.5)
    for k in range(999):
        if k % 2:
            w.goal.publish(a8.point_stamped(float("nan"), rng.uniform(-1, 1)))
        else:
            w.goal.publish(a8.point_stamped(rng.uniform(-4, 4), rng.uniform(1, 5)))
    w.goal.publish(a8.point_stamped(*last))
    w.goal.publish(a8.point_stamped(float("inf"), 0.0))  # and a bad one after it
    kv = w.fresh_diag()
    assert goal_of(kv) == last
    assert float(kv["rate_achieved_hz"]) > 50
    new_lines = arm8r.node.stderr().count("\n") - lines_before
    assert new_lines < 60, f"warnings must be rate-limited, got {new_lines} lines"


def test_no_nan_or_inf_on_any_topic(arm8r):
    w = watch(arm8r)
    w.ros.spin(0.5)
    assert len(w.js.items) > 100 and len(w.mk.items) > 10 and len(w.diag.items) > 3
    for c in (w.js, w.mk, w.diag):
        for msg in c.msgs:
            bad = finite_everywhere(msg)
            assert not bad, bad
    for msg in w.diag.msgs:
        for kv in msg.status[0].values:
            assert kv.value.lower() not in ("nan", "inf", "-inf"), (kv.key, kv.value)


# ---- hostile input (issue 11) ----

def set_param(ros, name, v):
    from test_params import value

    req = SetParameters.Request(parameters=[Parameter(name=name, value=value(v))])
    return ros.call(SetParameters, "/arm8r/set_parameters", req).results[0]


def get_param(ros, name):
    from test_params import plain

    res = ros.call(GetParameters, "/arm8r/get_parameters", GetParameters.Request(names=[name]))
    return plain(res.values[0])


def test_two_far_point_obstacles_are_refused_and_never_stop_the_arm(arm8r):
    w = watch(arm8r)
    before = int(w.fresh_diag()["obstacles"])
    w.obstacle.publish(a8.point_stamped(1e308, 0.0))
    time.sleep(0.01)
    w.obstacle.publish(a8.point_stamped(-1e308, 0.0))
    w.goal.publish(a8.point_stamped(3.0, -2.0))  # far from every goal before
    kv = w.fresh_diag()
    assert int(kv["obstacles"]) == before
    assert "solver" not in kv.get("status", "").lower(), kv
    last = w.js.items[-20:]
    moving = [m for m in last if any(abs(v) > 1e-6 for v in m[1].velocity)]
    assert moving, ("the arm still moves toward the new goal", kv, [list(m[1].velocity) for m in last[-3:]])
    assert "/obstacle point: coordinates must be within" in arm8r.node.stderr()
    w.goal.publish(a8.point_stamped(*G1))


def test_topic_obstacles_past_the_cap_are_refused_counted_and_block_a_config_set(arm8r):
    w = watch(arm8r)
    kv = w.fresh_diag()
    before, rejected = int(kv["obstacles"]), int(kv["rejected_inputs"])
    many = [a8.obstacle_marker("cap", i, 20.0 + i, 20.0, 0.1) for i in range(70)]
    w.obstacles.publish(MarkerArray(markers=many))
    kv = w.fresh_diag()
    assert int(kv["obstacles"]) == 64
    assert int(kv["rejected_inputs"]) >= rejected + 70 - (64 - before)
    assert "at most 64 obstacles (configured ones included)" in arm8r.node.stderr()
    # With the room taken, configured obstacles are refused; nothing is dropped for them.
    r = set_param(w.ros, "obstacles", [1.0, 1.0, 0.0])
    assert not r.successful and "from the topics" in r.reason, r.reason
    assert int(w.fresh_diag()["obstacles"]) == 64
    w.obstacles.publish(MarkerArray(markers=[a8.obstacle_marker("cap", 0, 0, 0, 0, action=3)]))
    assert int(w.fresh_diag()["obstacles"]) == before


def test_oversized_strings_are_refused_and_logged_short(arm8r):
    w = watch(arm8r)
    w.goal.publish(a8.point_stamped(*G1))
    w.goal.publish(a8.point_stamped(*G1, frame="base_link" + "x" * 1_000_000))
    big = a8.obstacle_marker("n" * 100_000, 1, 5.0, 5.0, 0.1)
    w.obstacles.publish(MarkerArray(markers=[big]))
    kv = w.fresh_diag()
    assert goal_of(kv) == G1
    arm8r.node.wait_log("(1000009 bytes)")
    err = arm8r.node.wait_log("(100000 bytes)")
    assert "longer than 256 bytes" in err and "(1000009 bytes)" in err, err[-2000:]
    assert "(100000 bytes)" in err
    longest = max(len(line) for line in err.splitlines())
    assert longest < 2200, f"a {longest}-byte log line"


def test_a_huge_marker_array_is_capped_with_a_count(arm8r):
    w = watch(arm8r)
    # 4000 markers are 0.96 MB: under the 1 MiB sample cap (docs/dds-limits.md), so the node
    # sees the message and caps it itself; a larger one DDS drops before decoding.
    flood = [a8.obstacle_marker("flood", i, 0, 0, 0, action=2) for i in range(4000)]
    w.obstacles.publish(MarkerArray(markers=flood))
    kv = w.fresh_diag()
    err = arm8r.node.wait_log("4000 markers; at most 1024 per message")
    assert "4000 markers; at most 1024 per message" in err, err[-2000:]
    assert float(kv["rate_achieved_hz"]) > 50


def test_limits_can_only_be_tightened_and_every_gain_has_a_range(arm8r):
    ros = arm8r.ros
    for name, bad, why in [
        ("velocity_limits", False, "velocity_limits"),
        ("position_limits", False, "position_limits"),
        ("velocity_limit", 1e308, "velocity_limit"),
        ("velocity_limit", 2.0, "URDF"),
        ("state_timeout", 1e308, "state_timeout"),
        ("tprr.alpha1", -1.0, "tprr.alpha1"),
        ("tprr.alpha2", -1.0, "tprr.alpha2"),
        ("rate_hz", 1e-9, "rate_hz"),
        ("rate_hz", 5000.0, "rate_hz"),
        ("closest_point_dx", float("nan"), "closest_point_dx"),
        ("closest_point_dx", -1.0, "closest_point_dx"),
        ("obstacles", [float(i) for i in range(65 * 3)], "at most 64"),
        ("goal", [1e7, 0.0], "goal"),
    ]:
        before = get_param(ros, name)
        r = set_param(ros, name, bad)
        assert not r.successful, (name, bad)
        assert why in r.reason, (name, r.reason)
        assert get_param(ros, name) == before, name
    assert set_param(ros, "velocity_limit", 1.0).successful
    assert set_param(ros, "velocity_limit", 0.0).successful
    r = set_param(ros, "controller", "x" * 70_000)
    assert not r.successful and len(r.reason) < 300 and "(70000 bytes)" in r.reason, r.reason[:400]
