"""The real node's parameters as a ROS 2 user meets them: descriptors from the one
declaration, atomic sets checked as a whole, per-parameter sets, /parameter_events, and
start-up layering (the node's defaults, then params files, then -p)."""

import math
import time

import pytest
from conftest import FAST, Harness, a8
from rcl_interfaces.msg import ParameterEvent, ParameterType
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_msgs.msg import Float64MultiArray

NODE_PARAMS = dict(FAST, goal=[3.0, 1.0])


@pytest.fixture(scope="module")
def client(arm8r):
    c = AsyncParameterClient(arm8r.ros.node, "/arm8r")
    end = time.monotonic() + 10
    while not c.wait_for_services(0.2):
        assert time.monotonic() < end, "parameter services of /arm8r"

    def call(future):
        arm8r.ros.wait_until(future.done, 5, "parameter service reply")
        return future.result()

    return c, call


def plain(v):
    return {
        ParameterType.PARAMETER_BOOL: lambda: v.bool_value,
        ParameterType.PARAMETER_INTEGER: lambda: v.integer_value,
        ParameterType.PARAMETER_DOUBLE: lambda: v.double_value,
        ParameterType.PARAMETER_STRING: lambda: v.string_value,
        ParameterType.PARAMETER_DOUBLE_ARRAY: lambda: list(v.double_array_value),
    }[v.type]()


def get(client, *names):
    c, call = client
    return [plain(v) for v in call(c.get_parameters(list(names))).values]


def test_descriptors_say_what_each_parameter_is(client):
    c, call = client
    names = call(c.list_parameters()).result.names
    assert "use_sim_time" in names and "tprr.vmax" in names and len(names) > 30
    # A few at a time, as a client may ask (one call for all: test_dds_limits.py).
    ds = {}
    for i in range(0, len(names), 8):
        ds.update({d.name: d for d in call(c.describe_parameters(list(names[i:i + 8]))).descriptors})
    assert set(ds) == set(names)
    for d in ds.values():
        assert d.description and "missing" not in d.description, d
    rate = ds["rate_hz"]
    assert rate.description == "control rate of the node [Hz]"
    assert rate.type == ParameterType.PARAMETER_DOUBLE and not rate.read_only
    (r,) = rate.floating_point_range
    assert r.from_value == 1.0 and r.to_value == 1000.0 and r.step == 0.0
    assert rate.additional_constraints == "in [1, 1000]"
    # A strict lower bound starts at the first double above it.
    (v,) = ds["tprr.vmax"].floating_point_range
    assert 0.0 < v.from_value < 1e-300 and "> 0" in ds["tprr.vmax"].additional_constraints
    for name in ("urdf", "mode", "command_topic", "initial_positions"):
        assert ds[name].read_only, name
    assert ds["controller"].additional_constraints == "one of: tprr, tprr_sr, apf, qp"
    assert [(i.from_value, i.to_value, i.step) for i in ds["max_steps"].integer_range] == [(1, 1_000_000, 0)]
    assert ds["tprr.vmax"].description.endswith("[m/s]")


def test_atomic_sets_check_the_whole_set(client):
    c, call = client
    before = get(client, "tprr.vmin", "tprr.vmax")
    bad = call(c.set_parameters_atomically([Parameter("tprr.vmin", value=0.4),
                                            Parameter("tprr.vmax", value=0.3)])).result
    assert not bad.successful and "tprr.vmin" in bad.reason, bad
    assert get(client, "tprr.vmin", "tprr.vmax") == before, "nothing applied"
    # vmin 0.8 is above the vmax in force, valid together with vmax 1.0.
    ok = call(c.set_parameters_atomically([Parameter("tprr.vmin", value=0.8),
                                           Parameter("tprr.vmax", value=1.0)])).result
    assert ok.successful, ok.reason
    assert get(client, "tprr.vmin", "tprr.vmax") == [0.8, 1.0]
    res = call(c.set_parameters_atomically([Parameter("tprr.vmin", value=before[0]),
                                            Parameter("tprr.vmax", value=before[1])])).result
    assert res.successful, res.reason


def test_set_parameters_applies_each_on_its_own_and_announces_it(arm8r, client):
    c, call = client
    events = arm8r.ros.subscribe(ParameterEvent, "/parameter_events")
    arm8r.ros.spin(0.5)
    vmax = get(client, "tprr.vmax")[0]
    res = call(c.set_parameters([Parameter("tprr.vmin", value=vmax + 0.1),
                                 Parameter("influence_radius", value=0.31),
                                 Parameter("rate_hz", value=100),  # an integer for a double
                                 Parameter("mode", value="external")])).results
    assert [r.successful for r in res] == [False, True, True, False], [r.reason for r in res]
    assert "read-only" in res[3].reason
    assert all(len(r.reason.encode()) <= 256 for r in res)
    assert get(client, "influence_radius", "rate_hz", "mode") == [0.31, 100.0, "sim"]
    arm8r.ros.wait_until(
        lambda: any(p.name == "influence_radius" for m in events.msgs for p in m.changed_parameters),
        5, "a /parameter_events message for influence_radius")
    ev = next(m for m in events.msgs if any(p.name == "influence_radius" for p in m.changed_parameters))
    assert ev.node == "/arm8r"
    assert call(c.set_parameters([Parameter("influence_radius", value=0.3)])).results[0].successful


def test_use_sim_time_is_declared_and_fixed_after_start_up(client):
    # The loop's time source is chosen at start-up (test_sim_time.py runs on /clock).
    c, call = client
    assert get(client, "use_sim_time") == [False]
    (r,) = call(c.set_parameters([Parameter("use_sim_time", value=True)])).results
    assert not r.successful and "read-only" in r.reason, r.reason
    assert get(client, "use_sim_time") == [False]


def tool_speed(arm, q, qdot, eps=1e-6):
    a = arm.fk(q)[-1]
    b = arm.fk([x + eps * v for x, v in zip(q, qdot)])[-1]
    return math.hypot(b[0] - a[0], b[1] - a[1]) / eps


def test_a_file_with_only_mode_external_keeps_the_node_speeds(arm8r_bin, tmp_path):
    """Layered over config/default.yaml (vmax 0.5 m/s), not the study's 0.05 m/s."""
    f = tmp_path / "ext.yaml"
    f.write_text("/**:\n  ros__parameters:\n    mode: external\n")
    h = Harness(arm8r_bin, tmp_path, args=["node", "--params-file", str(f)])
    try:
        c = AsyncParameterClient(h.ros.node, "/arm8r")
        assert c.wait_for_services(10)
        fut = c.get_parameters(["mode", "tprr.vmax", "eps", "initial_positions"])
        h.ros.wait_until(fut.done, 5, "get_parameters")
        *got, q = [plain(v) for v in fut.result().values]
        assert got == ["external", 0.5, 0.001]
        # A fake robot at the start pose: the commanded tool speed is the node's, ~0.5 m/s.
        from sensor_msgs.msg import JointState

        cmds = h.ros.subscribe(Float64MultiArray, a8.COMMANDS)
        js = h.ros.publisher(JointState, "/joint_states")
        end = time.monotonic() + 3
        while time.monotonic() < end:
            js.publish(JointState(name=h.arm.joint_names, position=q))
            h.ros.spin(0.02)
        moving = [m for m in cmds.msgs if any(abs(v) > 0 for v in m.data)]
        assert moving, "no non-zero command"
        speed = max(tool_speed(h.arm, q, list(m.data)) for m in moving[-20:])
        assert speed > 0.2, f"tool speed {speed:.3f} m/s: the study's profile, not the node's"
    finally:
        rc, _ = h.close()
    assert rc == 0


def test_params_files_and_overrides_layer_as_rcl(arm8r_bin, tmp_path):
    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    a.write_text("/**:\n  ros__parameters:\n    eps: 0.02\n    rate_hz: 40.0\n")
    b.write_text("arm8r:\n  ros__parameters:\n    eps: 0.03\n    controller: apf\n")
    h = Harness(arm8r_bin, tmp_path, args=[
        "node", "--params-file", str(a),
        "--ros-args", "--params-file", str(b), "-p", "rate_hz:=50", "-p", "tprr.vmax:=0.25"])
    try:
        c = AsyncParameterClient(h.ros.node, "/arm8r")
        assert c.wait_for_services(10)
        fut = c.get_parameters(["eps", "rate_hz", "controller", "tprr.vmax", "tprr.vmin"])
        h.ros.wait_until(fut.done, 5, "get_parameters")
        assert [plain(v) for v in fut.result().values] == [0.03, 50.0, "apf", 0.25, 0.01]
    finally:
        rc, _ = h.close()
    assert rc == 0
