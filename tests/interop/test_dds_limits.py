"""The node's DDS limits against real rclpy peers (docs/dds-limits.md): a
describe_parameters of every parameter in one reply (fragmented), large samples refused
and input topics holding a bounded number of samples (RSS from /proc), loopback-only
sockets when the environment asks for loopback, and a warning when a second node of the
same name joins the domain."""

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from conftest import FAST, REPO, DomainLease, Harness, NodeProcess, a8, socket_inodes
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import Log
from rclpy.parameter_client import AsyncParameterClient
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

NODE_PARAMS = dict(FAST, goal=[3.0, 1.0])
MIB = 1 << 20
MAX_SAMPLE = 1 * MIB  # interface::MAX_SAMPLE_BYTES
INPUT_DEPTH = 10  # interface::IN_QOS: an input topic's cache holds at most this (+1)
# Samples a reliable reader cannot take yet (one before them lost, being repaired) are
# kept beyond that, up to RustDDS's MAX_WITHHELD_BYTES_PER_TOPIC (+ the one crossing it).
WITHHELD = 16 * MIB
# What the node may grow by besides: allocator arenas, thread stacks, receive buffers
# (measured 4-7 MiB with nothing retained).
SLACK = 12 * MIB


def topic_bound(size):
    """Most an input topic can add for samples of `size` bytes: its cache (depth + 1),
    the withheld allowance, one sample being reassembled and one being decoded."""
    return (INPUT_DEPTH + 1) * size + WITHHELD + size + 2 * size + SLACK


@pytest.fixture(scope="module")
def node(arm8r_bin, tmp_path_factory):
    """The node with RustDDS's size refusals logged (the suite's RUST_LOG hides them)."""
    old = os.environ.get("ARM8R_TEST_LOG")
    os.environ["ARM8R_TEST_LOG"] = "info,rustdds=error,rustdds::oversized=warn,ros2_client=error"
    try:
        h = Harness(arm8r_bin, tmp_path_factory.mktemp("dds"), params=NODE_PARAMS)
    finally:
        if old is None:
            del os.environ["ARM8R_TEST_LOG"]
        else:
            os.environ["ARM8R_TEST_LOG"] = old
    h.diagnostics = h.ros.subscribe(DiagnosticArray, "/diagnostics", 10)
    h.joint_states = h.ros.subscribe(JointState, "/joint_states", 100)
    h.goal = h.ros.publisher(PointStamped, "/goal")
    yield h
    rc, _ = h.close()
    assert rc == 0, h.node.stderr()[-3000:]


def status_kb(pid, key):
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1])
    raise KeyError(key)


def rss(pid):
    return status_kb(pid, "VmRSS") * 1024


def goal_in_force(h):
    t = time.monotonic()
    h.ros.wait_until(lambda: h.diagnostics.since(t), 3, "diagnostics")
    kv = h.diag(h.diagnostics)[2]
    return tuple(float(v) for v in kv["goal"].split())


def flood(h, pub, make, count):
    """Publishes `count` messages from `make(i)`; returns the peak RSS seen meanwhile."""
    peak = rss(h.node.proc.pid)
    for i in range(count):
        pub.publish(make(i))
        h.ros.spin(0.03)
        peak = max(peak, rss(h.node.proc.pid))
    end = time.monotonic() + 1.5  # let the node take what is on its way
    while time.monotonic() < end:
        h.ros.spin(0.05)
        peak = max(peak, rss(h.node.proc.pid))
    return peak


def test_describe_of_every_parameter_answers_in_one_reply(node):
    """A reply of ~5 kB goes out in DATA_FRAGs with the request's identity as inline QoS
    (vendor/rustdds, patch 1); before the fix it never arrived and the client's later
    replies on that service stalled behind it."""
    c = AsyncParameterClient(node.ros.node, "/arm8r")
    end = time.monotonic() + 10
    while not c.wait_for_services(0.2):
        assert time.monotonic() < end, "parameter services of /arm8r"

    def call(future):
        node.ros.wait_until(future.done, 5, "parameter service reply")
        return future.result()

    names = list(call(c.list_parameters()).result.names)
    assert len(names) > 30
    reply = call(c.describe_parameters(names))
    assert len(serialize_message(reply)) > 4000, "a reply that must be fragmented"
    assert [d.name for d in reply.descriptors] == names
    assert all(d.description for d in reply.descriptors)
    again = call(c.describe_parameters(names))  # the same client is still answered
    assert [d.name for d in again.descriptors] == names


def test_oversized_goals_are_refused_and_memory_stays_flat(node):
    """30 goals with a 10 MB frame_id: refused before reassembly (MAX_SAMPLE), so the node
    grows by less than one input topic's bound; before the fix it kept every one of them
    (RustDDS's 64-sample topic cache: ~300 MB here). The loop keeps ticking and a valid
    goal from the same (reliable) publisher right after is applied."""
    pid = node.node.proc.pid
    node.ros.spin(1.0)
    before = rss(pid)
    big = "x" * (10 * 1000 * 1000)

    def make(i):
        m = a8.point_stamped(1.0, 1.0)
        m.header.frame_id = big + str(i)
        return m

    peak = flood(node, node.goal, make, 30)
    bound = topic_bound(MAX_SAMPLE)
    print(f"30 x 10 MB goals: RSS {before / MIB:.0f} -> peak {peak / MIB:.0f} MiB")
    assert peak - before < bound, f"RSS grew {(peak - before) / MIB:.0f} MiB"
    node.goal.publish(a8.point_stamped(2.0, 4.0))
    node.ros.wait_until(lambda: goal_in_force(node) == (2.0, 4.0), 5, "the valid goal")
    t = time.monotonic()
    node.ros.spin(1.0)
    kv = node.diag(node.diagnostics)[2]
    ticking = {k: kv[k] for k in ("rate_achieved_hz", "missed_ticks", "tick_time_us_max",
                                  "publish_us_max", "publish_dropped")}
    print(f"then in 1 s: {len(node.joint_states.since(t))} joint states; {ticking}")
    assert len(node.joint_states.since(t)) > 50, f"the loop stopped ticking: {ticking}"
    err = node.node.stderr()
    assert "Refused a 10000" in err and "rt/goal" in err, err[-2000:]


def test_an_input_topic_holds_at_most_its_depth(node):
    """80 goals of 0.95 MB each (under the size cap): the goal topic's cache keeps at most
    INPUT_DEPTH (+1) of them, not RustDDS's default 64 (~61 MB)."""
    pid = node.node.proc.pid
    node.ros.spin(1.0)
    before = rss(pid)
    size = 950 * 1000

    def make(i):
        # A frame other than the base frame: decoded, then refused and counted.
        m = a8.point_stamped(1.0, 1.0)
        m.header.frame_id = f"{i:06d}" + "y" * size
        return m

    peak = flood(node, node.goal, make, 80)
    bound = topic_bound(size)
    print(f"80 x 0.95 MB goals: RSS {before / MIB:.0f} -> peak {peak / MIB:.0f} MiB")
    assert peak - before < bound, f"RSS grew {(peak - before) / MIB:.0f} MiB"
    node.goal.publish(a8.point_stamped(2.5, 3.5))
    node.ros.wait_until(lambda: goal_in_force(node) == (2.5, 3.5), 5, "the valid goal")


SERVICE_DEPTH = 10  # interface::SERVICE_QOS: a request topic keeps at most this (+1)
MAX_REQUEST = 128 << 10  # interface::MAX_REQUEST_BYTES: larger requests are refused
OVER_IDLE = 50 * MIB  # the bound: service memory within 50 MB of the idle RSS


@pytest.mark.parametrize("flooded", [1, 6])
def test_parameter_service_request_floods_are_bounded(node, flooded):
    """Issue 16 item 5: 80 requests of ~0.95 MB (237 names of 4000 bytes, under the
    256-name cap) to each of `flooded` parameter services, sent without waiting for the
    replies. The request topics refuse samples over MAX_REQUEST before RustDDS caches or
    reassembles them (vendored patch 6), and keep SERVICE_DEPTH (+1) requests (patch 5),
    not RustDDS's default 64 (the issue: ~390 MB for six; +79 MiB over idle with only
    the depth bound). The services answer normally afterwards, a request just under the
    limit included."""
    from rcl_interfaces.msg import Parameter
    from rcl_interfaces.srv import (DescribeParameters, GetParameters, GetParameterTypes,
                                    ListParameters, SetParameters, SetParametersAtomically)

    pid = node.node.proc.pid
    names = ["n" * 4000] * 237
    params = [Parameter(name=n) for n in names]
    services = [
        (DescribeParameters, "describe_parameters", DescribeParameters.Request(names=names)),
        (GetParameters, "get_parameters", GetParameters.Request(names=names)),
        (GetParameterTypes, "get_parameter_types", GetParameterTypes.Request(names=names)),
        (ListParameters, "list_parameters", ListParameters.Request(prefixes=names)),
        (SetParameters, "set_parameters", SetParameters.Request(parameters=params)),
        (SetParametersAtomically, "set_parameters_atomically",
         SetParametersAtomically.Request(parameters=params)),
    ][:flooded]
    size = len(serialize_message(services[0][2]))
    assert 900_000 < size < MAX_SAMPLE, size
    clients = []
    for srv, name, req in services:
        cli = node.ros.node.create_client(srv, f"/arm8r/{name}")
        node.ros.wait_until(cli.service_is_ready, 10, f"/arm8r/{name}")
        clients.append((cli, req))
    node.ros.spin(1.0)
    before = rss(pid)
    peak, t0, futures = before, time.monotonic(), []
    for i in range(80):
        for cli, req in clients:
            futures.append(cli.call_async(req))
            node.ros.spin(0.005)
            peak = max(peak, rss(pid))
    end = time.monotonic() + 5  # let the node take what is on its way
    while time.monotonic() < end:
        node.ros.spin(0.05)
        peak = max(peak, rss(pid))
    answered = sum(f.done() for f in futures)
    # Per flooded topic: its cache, one sample being decoded, one crossing the withheld
    # limit, one more in flight, each at most MAX_REQUEST; the allocator's slack.
    bound = flooded * (SERVICE_DEPTH + 1 + 3) * MAX_REQUEST + SLACK
    print(f"\n{len(futures)} requests of {size / 1e6:.2f} MB in {end - 5 - t0:.1f} s "
          f"({answered} answered): RSS {before / MIB:.0f} -> peak {peak / MIB:.0f} MiB "
          f"(+{(peak - before) / MIB:.1f}; bound {bound / MIB:.0f}), "
          f"after {rss(pid) / MIB:.0f} MiB")
    assert peak - before < min(bound, OVER_IDLE), f"RSS grew {(peak - before) / MIB:.0f} MiB"
    assert answered == 0, "requests over MAX_REQUEST are refused, never answered"
    err = node.node.stderr()
    for _, name, _ in services:
        assert f"-byte sample on topic \"rq/arm8r/{name}Request\"" in err, err[-2000:]
    reply = node.ros.call(DescribeParameters, "/arm8r/describe_parameters",
                          DescribeParameters.Request(names=["rate_hz"]))
    assert [d.name for d in reply.descriptors] == ["rate_hz"]
    # Just under the limit: answered (one refusal per unknown name).
    near = SetParameters.Request(parameters=[Parameter(name="m" * 4250)] * 30)
    assert MAX_REQUEST - 2000 < len(serialize_message(near)) < MAX_REQUEST
    reply = node.ros.call(SetParameters, "/arm8r/set_parameters", near)
    assert [r.successful for r in reply.results] == [False] * 30
    for cli, _ in clients:
        node.ros.node.destroy_client(cli)


def udp_sockets(pid):
    """Local (address, port) of every UDP socket process `pid` holds (/proc/net/udp)."""
    inodes = socket_inodes(pid)
    found = []
    for line in Path("/proc/net/udp").read_text().splitlines()[1:]:
        f = line.split()
        if f[9] in inodes:
            hexaddr, hexport = f[1].split(":")
            addr = ".".join(str(int(hexaddr[i:i + 2], 16)) for i in (6, 4, 2, 0))
            found.append((addr, int(hexport, 16)))
    return found


def sockets_of_a_node(binary, env):
    """Starts the node on a domain of its own with `env` (only these discovery
    variables), returns its UDP sockets once its participant is up, and stops it."""
    lease = DomainLease()
    domain = lease.id
    clean = {k: v for k, v in os.environ.items()
             if k not in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOCALHOST_ONLY")}
    clean.update(env, ROS_DOMAIN_ID=str(domain), ROS_DISTRO="jazzy")
    p = subprocess.Popen([str(binary), "node"], cwd=REPO, env=clean,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        end = time.monotonic() + 10
        socks = []
        while time.monotonic() < end and len(socks) < 5:
            time.sleep(0.2)
            socks = udp_sockets(p.pid)
        return socks
    finally:
        p.send_signal(signal.SIGINT)
        p.wait(5)
        lease.release()


@pytest.mark.parametrize("env", [
    {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"},
    {"ROS_LOCALHOST_ONLY": "1"},
])
def test_loopback_only_sockets_bind_no_wildcard(arm8r_bin, env):
    """Asked for loopback, every socket of the participant is bound to 127.0.0.1 (the
    multicast listeners to their group): nothing reaches it from another address."""
    socks = sockets_of_a_node(arm8r_bin, env)
    assert len(socks) >= 5, socks
    assert {a for a, _ in socks} <= {"127.0.0.1", "239.255.0.1"}, socks


def test_other_ranges_still_bind_every_interface(arm8r_bin):
    """The contrast: without a loopback setting RustDDS binds the wildcard as before."""
    socks = sockets_of_a_node(arm8r_bin, {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"})
    assert ("0.0.0.0" in {a for a, _ in socks}), socks


def test_a_second_node_of_the_same_name_is_warned_about(node, arm8r_bin, tmp_path):
    """Last in the module: a second /arm8r on the domain. Both warn (stderr and /rosout),
    and their /diagnostics statuses carry different hardware_ids, each the name first."""
    logs = node.ros.subscribe(Log, "/rosout", a8.latched_qos(depth=100))
    diag = node.ros.subscribe(DiagnosticArray, "/diagnostics")
    twin = NodeProcess(arm8r_bin, node.lease.id, tmp_path, params=NODE_PARAMS)
    try:
        pids = {node.node.proc.pid, twin.proc.pid}

        def hardware_ids():
            # By pid: /diagnostics is global, and other tests' nodes may share the domain.
            return {st.hardware_id for m in diag.msgs for st in m.status
                    if st.name == a8.STATUS_NAME and st.hardware_id.count(":") == 2
                    and int(st.hardware_id.split(":")[1]) in pids}

        node.ros.wait_until(lambda: len(hardware_ids()) >= 2, 15, "both nodes' diagnostics")
        ids = hardware_ids()
        assert len(ids) == 2, ids
        for hw in ids:
            name, _, where = hw.partition("@")
            host, pid, tag = where.split(":")
            assert name == "/arm8r" and host and len(tag) == 8, hw
        assert len({hw.split(":")[2] for hw in ids}) == 2, ids

        def warned():
            return [m for m in logs.msgs if m.level == 40 and "another node named /arm8r" in m.msg]

        node.ros.wait_until(warned, 15, "the duplicate-name warning on /rosout")
        assert "another node named /arm8r" in node.node.stderr()
        end = time.monotonic() + 5
        while "another node named /arm8r" not in twin.stderr() and time.monotonic() < end:
            node.ros.spin(0.1)
        assert "another node named /arm8r" in twin.stderr(), twin.stderr()[-2000:]
        assert node.node.stderr().count("another node named /arm8r") == 1, "warned once"
    finally:
        rc, _ = twin.stop()
    assert rc == 0
