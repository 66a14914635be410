"""Faults (issue 16): the node must end in a stopped arm or a dead process, never a moving
one. Each test runs the real binary against real rclpy; the fake arm keeps its last
command, as ros2_control's forward_velocity_controller does, and times everything from
its own side (the arrival of the node's messages in this process).

Figures go to docs/hostile-input.md ("Faults"); reproduce with
`pytest tests/interop/test_faults.py -q -s` (the -s shows the measured lines)."""

import ctypes
import os
import signal
import time

import pytest
from conftest import FAST, Harness
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.srv import GetParameters
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

COMMANDS = "/forward_velocity_controller/commands"
STATE_TIMEOUT = 0.2
RATE_HZ = 100.0
EXTERNAL = dict(FAST, mode="external", goal=[3.0, 1.0], state_timeout=STATE_TIMEOUT, rate_hz=RATE_HZ)
Q0 = [1.5708, 1.5708, -1.5708, 1.5708, -1.5708, 1.5708, -1.5708, 0.0]


class LatchingArm:
    """Integrates the node's last command until another comes (forward_velocity_controller)
    and publishes /joint_states at 100 Hz, stamped `stamp_offset` s before now."""

    def __init__(self, ros, arm):
        self.ros, self.arm = ros, arm
        self.q, self.qdot = list(Q0), [0.0] * len(Q0)
        self.commands = []  # (arrival, data)
        self.stamp_offset = 0.0
        self.sim_now = None  # a callable giving sim time [ns] (use_sim_time), else wall
        self.publishing = True
        self.last_state = None  # when the last state was published
        self.pub = ros.publisher(JointState, "/joint_states")
        ros.node.create_subscription(Float64MultiArray, COMMANDS, self.on_command, 10)
        self.timer = ros.node.create_timer(0.01, self.tick)

    def on_command(self, msg):
        self.commands.append((time.monotonic(), list(msg.data)))
        if len(msg.data) == len(self.q):
            self.qdot = list(msg.data)

    def tick(self):
        self.q = [q + v * 0.01 for q, v in zip(self.q, self.qdot)]
        if not self.publishing:
            return
        m = JointState()
        now = self.sim_now() if self.sim_now else self.ros.node.get_clock().now().nanoseconds
        now -= int(self.stamp_offset * 1e9)
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(now, 1_000_000_000)
        m.name = list(self.arm.joint_names)
        m.position = list(self.q)
        self.pub.publish(m)
        self.last_state = time.monotonic()

    def moving(self):
        return any(v != 0.0 for v in self.qdot)

    def first_zero_after(self, t):
        """Arrival of the first all-zero command at or after `t` after which every
        command is zero, or None."""
        later = [(at, d) for at, d in self.commands if at >= t]
        for i, (at, d) in enumerate(later):
            if all(v == 0.0 for v in d) and all(all(v == 0.0 for v in e) for _, e in later[i:]):
                return at
        return None


def stop_and_continue(proc, pause=0.05):
    """SIGSTOP, `pause` s, SIGCONT (Ctrl-Z, then fg); returns when it was continued."""
    os.kill(proc.pid, signal.SIGSTOP)
    time.sleep(pause)
    os.kill(proc.pid, signal.SIGCONT)
    return time.monotonic()


def resumed_or_exited(h, collector, t_cont, what):
    """Within 1 s `collector` has a message again, or within 2 s the process is gone
    with a non-zero code; returns "resumed" or "exited"."""
    end = time.monotonic() + 2.0
    while time.monotonic() < end:
        h.ros.executor.spin_once(timeout_sec=0.01)
        got = collector.since(t_cont)
        if got and time.monotonic() - t_cont <= 1.0:
            return "resumed"
        if not h.node.alive():
            rc = h.node.proc.returncode
            assert rc != 0, f"exited 0 after a fault:\n{h.node.stderr()[-2000:]}"
            return "exited"
    raise AssertionError(f"{what}: neither resumed within 1 s nor exited within 2 s")


@pytest.fixture
def harness(request, arm8r_bin, tmp_path):
    h = Harness(arm8r_bin, tmp_path, params=request.param)
    yield h
    h.ros.close()
    if h.node.alive():
        h.node.stop()
    h.lease.release()


@pytest.mark.parametrize("harness", [dict(FAST, goal=[3.0, 1.0])], indirect=True)
def test_stop_and_continue_sim_mode(harness):
    h = harness
    js = h.ros.subscribe(JointState, "/joint_states")
    diag = h.ros.subscribe(DiagnosticArray, "/diagnostics")
    h.ros.wait_until(lambda: len(js.items) > 10, 5, "/joint_states")
    gaps = []
    for _ in range(5):
        t_cont = stop_and_continue(h.node.proc)
        outcome = resumed_or_exited(h, js, t_cont, "/joint_states")
        assert outcome == "resumed", h.node.stderr()[-2000:]
        gaps.append(js.since(t_cont) and [ts for ts, _ in js.items if ts >= t_cont][0] - t_cont)
        h.ros.spin(0.3)
    print(f"\nsim mode: /joint_states back {max(gaps) * 1e3:.0f} ms after SIGCONT at worst "
          f"(5 stops): {[round(g * 1e3) for g in gaps]} ms")
    # Everything else lives too: diagnostics and a parameter reply.
    diag.clear()
    h.ros.wait_until(lambda: diag.items, 2.5, "/diagnostics after the stops")
    req = GetParameters.Request(names=["rate_hz"])
    reply = h.ros.call(GetParameters, "/arm8r/get_parameters", req)
    assert len(reply.values) == 1
    assert "poll failed" not in h.node.stderr()


@pytest.mark.parametrize("harness", [EXTERNAL], indirect=True)
def test_stop_and_continue_external_mode(harness):
    h = harness
    arm = LatchingArm(h.ros, h.arm)
    h.ros.wait_until(arm.moving, 5, "the node commanding motion")
    gaps = []
    for _ in range(5):
        t_cont = stop_and_continue(h.node.proc)
        arm.commands.clear()
        end = time.monotonic() + 2.0
        while time.monotonic() < end and not arm.commands and h.node.alive():
            h.ros.executor.spin_once(timeout_sec=0.01)
        if not h.node.alive():
            assert h.node.proc.returncode != 0
            return
        assert arm.commands, "no command within 2 s of SIGCONT"
        gaps.append(arm.commands[0][0] - t_cont)
        assert gaps[-1] <= 1.0
        h.ros.spin(0.3)
    print(f"\nexternal mode: commands back {max(gaps) * 1e3:.0f} ms after SIGCONT at worst "
          f"(5 stops): {[round(g * 1e3) for g in gaps]} ms")
    # The stale-stop net still works after the stops: the states stop, a zero follows.
    assert arm.moving()
    arm.publishing = False
    h.ros.spin(STATE_TIMEOUT + 0.5)
    t_zero = arm.first_zero_after(arm.last_state)
    assert t_zero is not None, arm.commands[-3:]
    delay = t_zero - arm.last_state
    print(f"external mode after the stops: zero {delay * 1e3:.0f} ms after the last state "
          f"(state_timeout {STATE_TIMEOUT * 1e3:.0f} ms, tick {1e3 / RATE_HZ:.0f} ms)")
    assert delay <= STATE_TIMEOUT + 1 / RATE_HZ + 0.05, delay


SLACK = 0.05  # s: rclpy's executor and the transport, on a loaded 2-core machine


@pytest.mark.parametrize("harness", [EXTERNAL], indirect=True)
def test_states_stamped_a_second_ago_bring_the_zero_command(harness):
    """The arm keeps publishing, but its stamps fall 1 s behind (a lagging driver): the
    states are stale on arrival, however often they come."""
    h = harness
    arm = LatchingArm(h.ros, h.arm)
    h.ros.wait_until(arm.moving, 5, "the node commanding motion")
    h.ros.spin(0.3)
    t_switch = time.monotonic()
    arm.stamp_offset = 1.0
    h.ros.spin(STATE_TIMEOUT + 0.5)
    t_zero = arm.first_zero_after(t_switch)
    assert t_zero is not None, arm.commands[-3:]
    delay = t_zero - t_switch
    n_after = sum(1 for at, d in arm.commands if at > t_zero)
    print(f"\nstamps 1 s old: zero {delay * 1e3:.0f} ms after the switch, then {n_after} "
          f"zero commands and no other")
    assert delay <= STATE_TIMEOUT + 1 / RATE_HZ + SLACK, delay
    assert "older than state_timeout" in h.node.stderr()


def clock_msg(ns):
    m = Clock()
    m.clock.sec, m.clock.nanosec = divmod(ns, 1_000_000_000)
    return m


@pytest.mark.parametrize("harness", [dict(EXTERNAL, use_sim_time=True)], indirect=True)
def test_a_paused_clock_brings_the_zero_command_in_wall_time(harness):
    """use_sim_time: /clock at 100 Hz (sim at real time), the arm stamping with sim time;
    then /clock pauses while the arm keeps publishing."""
    h = harness
    sim = {"t": 1_000_000_000_000, "running": True, "last_pub": None}
    pub = h.ros.publisher(Clock, "/clock", qos=QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))

    def tick_clock():
        if sim["running"]:
            sim["t"] += 10_000_000
            pub.publish(clock_msg(sim["t"]))
            sim["last_pub"] = time.monotonic()

    h.ros.node.create_timer(0.01, tick_clock)
    arm = LatchingArm(h.ros, h.arm)
    arm.sim_now = lambda: sim["t"]
    h.ros.wait_until(arm.moving, 8, "the node commanding motion on sim time")
    h.ros.spin(0.5)
    assert arm.moving()
    sim["running"] = False
    h.ros.spin(STATE_TIMEOUT + 0.6)
    t_pause = sim["last_pub"]
    t_zero = arm.first_zero_after(t_pause)
    assert t_zero is not None, arm.commands[-3:]
    delay = t_zero - t_pause
    print(f"\npaused /clock: zero {delay * 1e3:.0f} ms of wall time after the last /clock "
          f"(state_timeout {STATE_TIMEOUT * 1e3:.0f} ms)")
    assert delay <= STATE_TIMEOUT + 1 / RATE_HZ + SLACK, delay
    # The clock resumes: so does the motion.
    sim["running"] = True
    t_resume = time.monotonic()
    h.ros.wait_until(lambda: any(any(d) for at, d in arm.commands if at > t_resume), 2,
                     "motion after /clock resumed")


# ptrace(2): freezing one thread of the node, as a debugger stopped at a breakpoint in
# that thread does. Linux-only; skipped where ptrace is not allowed.
PTRACE_SEIZE, PTRACE_INTERRUPT, PTRACE_DETACH = 0x4206, 0x4207, 17


def thread_ids(pid, prefix):
    out = []
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            name = open(f"/proc/{pid}/task/{tid}/comm").read().strip()
        except OSError:
            continue
        if name.startswith(prefix):
            out.append(int(tid))
    return out


def reap_traced(tid):
    """Takes the traced thread's stop and exit notifications (the tracer must, or the
    dead process's leader cannot be reaped)."""
    try:
        os.waitpid(tid, os.WNOHANG | 0x40000000)  # __WALL
    except ChildProcessError:
        pass


@pytest.mark.parametrize("harness", [EXTERNAL], indirect=True)
def test_a_frozen_dds_event_loop_ends_the_node_with_the_arm_stopped(harness):
    """The watchdog: the participant's event loop thread frozen (nothing is received any
    more, the node is alive but deaf) must end in a dead process, with a non-zero exit,
    within 2 s of the watchdog's deadline (EVENT_LOOP_STUCK, 3 s: the loop wakes at least
    every 2 s on its own)."""
    h = harness
    arm = LatchingArm(h.ros, h.arm)
    h.ros.wait_until(arm.moving, 5, "the node commanding motion")
    libc = ctypes.CDLL(None, use_errno=True)
    libc.ptrace.argtypes = [ctypes.c_long, ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p]
    tids = thread_ids(h.node.proc.pid, "RustDDS Partici")
    assert tids, "no RustDDS event loop thread"
    if libc.ptrace(PTRACE_SEIZE, tids[0], None, None) != 0:
        pytest.skip(f"ptrace not allowed here (errno {ctypes.get_errno()})")
    t_freeze = time.monotonic()
    assert libc.ptrace(PTRACE_INTERRUPT, tids[0], None, None) == 0
    try:
        deadline = t_freeze + 3.0 + 2.0  # the watchdog's 3 s, then 2 s to exit
        while time.monotonic() < deadline and h.node.alive():
            h.ros.executor.spin_once(timeout_sec=0.01)
            reap_traced(tids[0])
        t_exit = time.monotonic()
        assert not h.node.alive(), "alive but deaf 5 s after its DDS event loop froze"
        rc = h.node.proc.returncode
        err = h.node.stderr()
        assert rc != 0, err[-2000:]
        assert "ERROR" in err and "event loop thread is stopped" in err, err[-2000:]
        print(f"\nfrozen event loop: exit {rc} after {(t_exit - t_freeze) * 1e3:.0f} ms; "
              f"the arm's last command {arm.commands[-1][1][:3]}...")
    finally:
        if h.node.alive():
            libc.ptrace(PTRACE_DETACH, tids[0], None, None)


@pytest.mark.parametrize("harness", [dict(FAST)], indirect=True)
def test_describe_with_30k_names_is_refused_at_once_and_the_service_goes_on(harness):
    """Cost amplification: 30,000 names in one describe_parameters (22.8 s before). At
    480 kB the request is over the request topics' 128 KiB (interface::MAX_REQUEST_BYTES,
    docs/dds-limits.md §7): refused before it is reassembled, never answered. Under that
    size the name cap (256) answers empty (as for an unknown name) and warns: 3,000 names
    (48 kB). A normal request follows each."""
    from rcl_interfaces.srv import DescribeParameters

    h = harness
    t0 = time.monotonic()
    reply = h.ros.call(DescribeParameters, "/arm8r/describe_parameters",
                       DescribeParameters.Request(names=["rate_hz"] * 3_000), timeout=10)
    took = time.monotonic() - t0
    print(f"\ndescribe_parameters with 3,000 names: answered empty in {took * 1e3:.0f} ms "
          f"(incl. matching the client)")
    assert len(reply.descriptors) == 0
    assert "3000 names in one request" in h.node.wait_log("3000 names")
    cli = h.ros._clients["/arm8r/describe_parameters"]
    refused = cli.call_async(DescribeParameters.Request(names=["rate_hz"] * 30_000))
    h.ros.spin(2.0)
    assert not refused.done(), "a 480 kB request is refused for its size, never answered"
    reply = h.ros.call(DescribeParameters, "/arm8r/describe_parameters",
                       DescribeParameters.Request(names=["rate_hz", "goal"]))
    assert [d.name for d in reply.descriptors] == ["rate_hz", "goal"]
