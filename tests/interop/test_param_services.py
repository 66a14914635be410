"""arm8r's own parameter services (src/node/param_services.rs) against real rclpy.

The example binary `param_services_demo` serves the six rcl_interfaces services over a
small table (gain 0..10, vmin <= vmax checked together, integer rate_hz 1..1000,
read-only mode) with rcl's command line: it runs under `-r __ns:=/demo` with a `-p`
override, so the services must appear under /demo/param_demo.
"""

import os
import subprocess
import time
from pathlib import Path

import pytest
import rclpy
from conftest import REPO, DomainLease, Ros
from rcl_interfaces.msg import Log, ParameterEvent, ParameterType
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

NODE = "/demo/param_demo"


@pytest.fixture(scope="module")
def demo_bin():
    subprocess.run(
        ["cargo", "build", "--quiet", "--example", "param_services_demo"], cwd=REPO, check=True
    )
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    path = target / "debug" / "examples" / "param_services_demo"
    assert path.is_file(), path
    return path


@pytest.fixture(scope="module")
def demo(demo_bin, tmp_path_factory):
    lease = DomainLease()
    err = open(tmp_path_factory.mktemp("demo") / "demo.stderr", "w+")
    env = dict(os.environ, ROS_DOMAIN_ID=str(lease.id))
    proc = subprocess.Popen(
        [str(demo_bin), "--ros-args", "-r", "__ns:=/demo", "-p", "gain:=2.5"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=err,
    )
    ros = Ros(lease.id, name="param_probe")
    events = ros.subscribe(ParameterEvent, "/parameter_events")
    ros.rosout = ros.subscribe(Log, "/rosout")
    client = AsyncParameterClient(ros.node, NODE)
    ready = False
    end = time.monotonic() + 15
    while not ready and time.monotonic() < end and proc.poll() is None:
        ready = client.wait_for_services(0.2)
    if not ready:
        err.seek(0)
        pytest.fail("demo services not up:\n" + err.read())

    def call(future):
        ros.wait_until(future.done, 5, "parameter service reply")
        return future.result()

    yield ros, client, call, events
    ros.close()
    proc.send_signal(2)
    assert proc.wait(5) == 0
    lease.release()


def values(pvs):
    out = []
    for v in pvs:
        out.append(
            {
                ParameterType.PARAMETER_DOUBLE: v.double_value,
                ParameterType.PARAMETER_INTEGER: v.integer_value,
                ParameterType.PARAMETER_STRING: v.string_value,
            }.get(v.type)
        )
    return out


def test_services_live_under_the_remapped_node_name(demo):
    ros, _, _, _ = demo
    names = dict(ros.node.get_service_names_and_types())
    for srv, ty in [
        ("describe_parameters", "DescribeParameters"),
        ("get_parameters", "GetParameters"),
        ("get_parameter_types", "GetParameterTypes"),
        ("list_parameters", "ListParameters"),
        ("set_parameters", "SetParameters"),
        ("set_parameters_atomically", "SetParametersAtomically"),
    ]:
        assert names.get(f"{NODE}/{srv}") == [f"rcl_interfaces/srv/{ty}"], (srv, names)


def test_list_get_and_types(demo):
    _, client, call, _ = demo
    listed = call(client.list_parameters()).result.names
    assert sorted(listed) == ["gain", "label", "mode", "rate_hz", "use_sim_time", "vmax", "vmin"]
    # -p gain:=2.5 layered over the demo's default 1.0
    assert values(call(client.get_parameters(["gain", "rate_hz", "mode"])).values) == [
        2.5,
        100,
        "sim",
    ]
    types = call(client.get_parameter_types(["gain", "rate_hz", "mode"])).types
    assert list(types) == [
        ParameterType.PARAMETER_DOUBLE,
        ParameterType.PARAMETER_INTEGER,
        ParameterType.PARAMETER_STRING,
    ]
    # An unknown name empties the answer, as rclpy's own services do.
    assert list(call(client.get_parameters(["gain", "nope"])).values) == []


def test_describe_gives_description_read_only_and_range(demo):
    _, client, call, _ = demo
    gain, mode, rate = call(client.describe_parameters(["gain", "mode", "rate_hz"])).descriptors
    assert (gain.name, gain.type) == ("gain", ParameterType.PARAMETER_DOUBLE)
    assert gain.description == "controller gain [1/s]"
    assert not gain.read_only
    assert [(r.from_value, r.to_value) for r in gain.floating_point_range] == [(0.0, 10.0)]
    assert list(gain.integer_range) == []
    assert mode.read_only
    assert mode.additional_constraints == "one of: sim, external"
    assert [(r.from_value, r.to_value, r.step) for r in rate.integer_range] == [(1, 1000, 1)]


def test_set_reports_each_parameter(demo):
    ros, client, call, events = demo
    events.clear()
    res = call(
        client.set_parameters(
            [
                Parameter("gain", value=3.0),
                Parameter("gain", value=30.0),
                Parameter("mode", value="external"),
                Parameter("label", value=7),
            ]
        )
    ).results
    assert [r.successful for r in res] == [True, False, False, False]
    assert "gain" in res[1].reason and "range" in res[1].reason
    assert "read-only" in res[2].reason
    assert values(call(client.get_parameters(["gain", "mode", "label"])).values) == [
        3.0,
        "sim",
        "demo",
    ]
    # The refusals were logged, and the log records reached /rosout (src/node/rosout.rs).
    warned = lambda: [m for m in ros.rosout.msgs if "read-only" in m.msg]  # noqa: E731
    ros.wait_until(warned, 5, "the read-only refusal on /rosout")
    log = warned()[0]
    assert (log.level, log.name) == (30, "demo.param_demo")
    assert log.function == "param_services_demo" and log.file.endswith("param_services_demo.rs")
    assert log.line > 0 and log.stamp.sec > 0
    ros.wait_until(lambda: events.items, 5, "a parameter event")
    ev = events.last()
    assert ev.node == NODE
    assert [(p.name, p.value.double_value) for p in ev.changed_parameters] == [("gain", 3.0)]


def test_atomic_sets_are_all_or_nothing(demo):
    _, client, call, _ = demo
    (gain_before,) = values(call(client.get_parameters(["gain"])).values)
    # Valid only together: vmin 0.8 exceeds the old vmax 0.5.
    one_by_one = call(
        client.set_parameters([Parameter("vmin", value=0.8), Parameter("vmax", value=1.0)])
    ).results
    assert [r.successful for r in one_by_one] == [False, True]
    call(client.set_parameters([Parameter("vmax", value=0.5)]))
    ok = call(
        client.set_parameters_atomically(
            [Parameter("vmin", value=0.8), Parameter("vmax", value=1.0)]
        )
    ).result
    assert ok.successful, ok.reason
    bad = call(
        client.set_parameters_atomically(
            [Parameter("gain", value=4.0), Parameter("vmin", value=2.0)]
        )
    ).result
    assert not bad.successful
    assert "vmin" in bad.reason
    assert values(call(client.get_parameters(["gain", "vmin", "vmax"])).values) == [
        gain_before,
        0.8,
        1.0,
    ]


def test_huge_refusals_come_back_short_and_the_client_keeps_working(demo):
    _, client, call, _ = demo
    (gain_before,) = values(call(client.get_parameters(["gain"])).values)
    huge = "x" * 70_000
    res = call(client.set_parameters([Parameter("gain", value=huge)])).results
    assert not res[0].successful
    assert 0 < len(res[0].reason.encode()) <= 256
    res = call(client.set_parameters([Parameter(huge[:5000], value=1.0)])).results
    assert not res[0].successful and len(res[0].reason.encode()) <= 256
    assert values(call(client.get_parameters(["gain"])).values) == [gain_before]
