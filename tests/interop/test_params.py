"""ROS 2 parameter services from rclpy: list, get, describe, set, refuse, switch controller."""

import time

from conftest import FAST, a8
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
from sensor_msgs.msg import JointState

NODE_PARAMS = dict(FAST, goal=[3.0, 1.0])


def value(v):
    pv = ParameterValue()
    if isinstance(v, bool):
        pv.type, pv.bool_value = ParameterType.PARAMETER_BOOL, v
    elif isinstance(v, int):
        pv.type, pv.integer_value = ParameterType.PARAMETER_INTEGER, v
    elif isinstance(v, float):
        pv.type, pv.double_value = ParameterType.PARAMETER_DOUBLE, v
    elif isinstance(v, str):
        pv.type, pv.string_value = ParameterType.PARAMETER_STRING, v
    else:
        pv.type, pv.double_array_value = ParameterType.PARAMETER_DOUBLE_ARRAY, [float(x) for x in v]
    return pv


def plain(pv):
    return {
        ParameterType.PARAMETER_BOOL: lambda: pv.bool_value,
        ParameterType.PARAMETER_INTEGER: lambda: pv.integer_value,
        ParameterType.PARAMETER_DOUBLE: lambda: pv.double_value,
        ParameterType.PARAMETER_STRING: lambda: pv.string_value,
        ParameterType.PARAMETER_DOUBLE_ARRAY: lambda: list(pv.double_array_value),
    }.get(pv.type, lambda: None)()


def get(ros, *names):
    res = ros.call(GetParameters, "/arm8r/get_parameters", GetParameters.Request(names=list(names)))
    return [plain(v) for v in res.values]


def set_(ros, name, v):
    req = SetParameters.Request(parameters=[Parameter(name=name, value=value(v))])
    return ros.call(SetParameters, "/arm8r/set_parameters", req).results[0]


def test_list_and_get(arm8r):
    res = arm8r.ros.call(ListParameters, "/arm8r/list_parameters", ListParameters.Request())
    names = set(res.result.names)
    for n in (
        "controller",
        "rate_hz",
        "eps",
        "influence_radius",
        "velocity_limit",
        "tprr.alpha1",
        "tprr.vmax",
        "apf.zeta",
        "mode",
        "urdf",
    ):
        assert n in names, n
    assert get(arm8r.ros, "controller", "rate_hz", "eps", "urdf") == [
        "qp",  # config/default.yaml's (README: why qp)
        100.0,
        FAST["eps"],
        "urdf/arm8r.urdf",
    ]


def test_valid_set_applies(arm8r):
    ros = arm8r.ros
    r = set_(ros, "influence_radius", 0.35)
    assert r.successful, r.reason
    assert get(ros, "influence_radius") == [0.35]
    r = set_(ros, "influence_radius", 0.3)
    assert r.successful, r.reason


def test_invalid_sets_are_refused_with_a_reason_and_old_value_kept(arm8r):
    ros = arm8r.ros
    for name, bad, why in [
        ("rate_hz", -5.0, "rate_hz"),
        ("eps", float("nan"), "eps"),
        ("controller", "warp_drive", "controller"),
        ("rate_hz", "fast", "type"),
        ("mode", "external", "read-only"),
        ("tprr.vmin", 5.0, "tprr.vmin"),
    ]:
        before = get(ros, name)
        r = set_(ros, name, bad)
        assert not r.successful, (name, bad)
        assert why in r.reason, (name, r.reason)
        assert get(ros, name) == before, name
    assert "rejected parameter set" in arm8r.node.stderr()


def test_switching_controller_mid_run_does_not_jump(arm8r):
    ros = arm8r.ros
    js = ros.subscribe(JointState, "/joint_states")
    diag = ros.subscribe(DiagnosticArray, "/diagnostics")
    goal = ros.publisher(PointStamped, "/goal")
    goal.publish(a8.point_stamped(-2.0, 3.0))  # a long way: the arm is moving when we switch
    ros.spin(1.0)
    for name in ("apf", "tprr_sr", "qp", "tprr"):
        r = set_(ros, "controller", name)
        assert r.successful, r.reason
        ros.spin(0.7)
    diag.clear()
    ros.wait_until(lambda: diag.items, 3, "diagnostics")
    assert a8.diag_values(diag.last())[2]["controller"] == "tprr"
    qs = [arm8r.arm.positions(m) for m in js.msgs]
    vlim = max(l[2] for l in arm8r.arm.limits)
    dt = 1.0 / 100.0
    steps = [max(abs(b - a) for a, b in zip(q0, q1)) for q0, q1 in zip(qs, qs[1:])]
    assert max(steps) < vlim * dt * 1.5, max(steps)
    assert max(steps) > 0.0, "the arm was moving"


def test_rate_change_at_run_time(arm8r):
    ros = arm8r.ros
    r = set_(ros, "rate_hz", 200.0)
    assert r.successful, r.reason
    js = ros.subscribe(JointState, "/joint_states")
    ros.spin(0.5)
    js.clear()
    ros.spin(1.5)
    t = [ts for ts, _ in js.items]
    rate = (len(t) - 1) / (t[-1] - t[0])
    assert 100 <= rate <= 300, rate
    assert set_(ros, "rate_hz", 100.0).successful
