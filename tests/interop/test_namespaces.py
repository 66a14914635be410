"""Two arms on one domain, in namespaces /left and /right (`--ros-args -r __ns:=...`):
their topics and services are their own, a goal to /left/goal moves only the left arm,
and /diagnostics (global) tells them apart by hardware_id."""

import math

import pytest
from conftest import REPO, DomainLease, NodeProcess, Ros, a8
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rcl_interfaces.srv import GetParameters
from sensor_msgs.msg import JointState
from std_msgs.msg import String


@pytest.fixture(scope="module")
def two_arms(arm8r_bin, tmp_path_factory):
    work = tmp_path_factory.mktemp("ns")
    lease = DomainLease()
    # The goal is where the tool starts, so an arm holds still until it gets a new goal.
    arm = a8.Arm.from_urdf((REPO / "urdf" / "arm8r.urdf").read_text())
    q0 = [0.3] * len(arm.joint_names)
    tool = arm.fk(q0)[-1]
    params = work / "still.yaml"
    params.write_text(
        "/**:\n  ros__parameters:\n    obstacles: []\n    eps: 0.01\n"
        f"    initial_positions: {q0}\n    goal: [{tool[0]!r}, {tool[1]!r}]\n"
        "    tprr:\n      vmax: 1.0\n      eps_p: 0.01\n      lambda_p: 20.0\n"
    )
    nodes = {
        ns: NodeProcess(arm8r_bin, lease.id, work,
                        args=["node", "--params-file", str(params), "--ros-args", "-r", f"__ns:=/{ns}"])
        for ns in ("left", "right")
    }
    ros = None
    try:
        # The rclpy side joins once both participants exist: when Fast DDS is already on
        # the domain as two RustDDS participants start together, one of them can stay
        # unmatched for good (docs/dds-limits.md, "Two nodes starting beside a running peer").
        for ns, n in nodes.items():
            err = n.wait_log(f"node /{ns}/arm8r up", timeout=30)
            assert f"node /{ns}/arm8r up" in err and n.alive(), err[-2000:]
        ros = Ros(lease.id, name="ns_probe")
        for ns, n in nodes.items():
            desc = ros.subscribe(String, f"/{ns}/robot_description", a8.latched_qos())
            ros.wait_until(lambda: desc.items or not n.alive(), 15, f"/{ns}/robot_description")
            assert n.alive(), n.stderr()
        yield ros, nodes, arm
    finally:
        # Also when start-up fails: a node left running would join the next test's domain.
        if ros is not None:
            ros.close()
        codes = {ns: n.stop()[0] for ns, n in nodes.items()}
        lease.release()
    for ns, rc in codes.items():
        assert rc == 0, nodes[ns].stderr()[-2000:]


def test_each_node_has_its_own_names(two_arms):
    ros, _, _ = two_arms
    ros.wait_until(
        lambda: {("arm8r", "/left"), ("arm8r", "/right")} <= set(ros.node.get_node_names_and_namespaces()),
        10, "both nodes in the graph")
    want = {f"/{ns}/{t}" for ns in ("left", "right")
            for t in ("joint_states", "goal", "goal_pose", "clicked_point", "obstacle", "obstacles",
                      "closest_point", "robot_description")} | {"/diagnostics", "/rosout", "/parameter_events"}
    ros.wait_until(lambda: want <= {t for t, _ in ros.node.get_topic_names_and_types()}, 10,
                   "namespaced topics")
    topics = {t for t, _ in ros.node.get_topic_names_and_types()}
    assert "/goal" not in topics and "/joint_states" not in topics, topics
    res = ros.call(GetParameters, "/left/arm8r/get_parameters", GetParameters.Request(names=["eps"]))
    assert [v.double_value for v in res.values] == [0.01]


def positions(collector, arm):
    return [arm.positions(m) for m in collector.msgs]


def test_a_goal_in_one_namespace_moves_only_that_arm(two_arms):
    ros, _, arm = two_arms
    js = {ns: ros.subscribe(JointState, f"/{ns}/joint_states") for ns in ("left", "right")}
    diag = ros.subscribe(DiagnosticArray, "/diagnostics")
    ros.wait_until(lambda: all(len(c.items) > 10 for c in js.values()), 5, "both joint_states")
    goal = ros.publisher(PointStamped, "/left/goal")
    for c in js.values():
        c.clear()
    goal.publish(a8.point_stamped(-2.0, 3.0))
    ros.spin(3.0)  # within its acceleration limits the arm gathers speed over seconds
    moved = {}
    for ns, c in js.items():
        qs = positions(c, arm)
        assert len(qs) > 50, (ns, len(qs))
        moved[ns] = max(abs(a - b) for a, b in zip(qs[0], qs[-1]))
    assert moved["left"] > 0.05, moved
    assert moved["right"] < 1e-6, moved
    # /diagnostics is shared: the status of each arm carries its fully-qualified name
    # (hardware_id: name@host:pid:tag).
    def goals():
        out = {}
        for m in diag.msgs:
            for st in m.status:
                if st.name == a8.STATUS_NAME:
                    out[st.hardware_id.split("@")[0]] = dict((kv.key, kv.value) for kv in st.values)["goal"]
        return out
    ros.wait_until(lambda: {"/left/arm8r", "/right/arm8r"} <= set(goals()) and
                   goals()["/left/arm8r"].startswith("-2.0"), 5, "both statuses")
    left = [float(v) for v in goals()["/left/arm8r"].split()]
    right = [float(v) for v in goals()["/right/arm8r"].split()]
    assert left == [-2.0, 3.0] and right != left
    assert math.isfinite(right[0])
