"""Issue 15's last check: a disc published coming at the resting arm faster than the arm can
escape (sim mode, the node's defaults; once more with the predictive filter on, a 5 s
horizon). What must
hold: the node says so before the first contact (a WARN or ERROR status transition on
/rosout, stamped before the contact), and never reports OK while a link touches the disc
(no /diagnostics status at level OK stamped inside a contact).

Contact is judged on our side: the arm from /joint_states by our own forward kinematics,
the links' thickness (0.025 m each side) and the disc's radius, against the disc where our
last publication before each joint state's stamp put it (both sides on this host's
clock). The disc's path is a
straight line through the middle of link 4, along its normal, at 4 m/s from 2 m away: the
arm's acceleration limits (0.31–2.5 rad/s²) cannot take a 0.3 m link out of a 0.6 m
disc's way in the half second it has. No timing asserts beyond that order of events.
"""

import bisect
import math
import time

import pytest
from conftest import Harness, a8
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Log
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

RADIUS = 0.3  # m, the disc's
LINK_RADIUS = 0.025  # m
SPEED = 4.0  # m/s
START = 2.0  # m from the link's middle
RATE = 100.0  # Hz, the disc's publication rate
WARN = 30  # rcl_interfaces/Log levels
PREDICTIVE = {"safety_horizon": 5.0, "safety_plan_interval": 0.0}


def stamp(msg):
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def disc_path(arm, q):
    """Start, unit direction of the disc: toward the middle of link 4 along its normal."""
    pts = arm.fk(q)
    (ax, ay), (bx, by) = pts[3], pts[4]
    mx, my = (ax + bx) / 2, (ay + by) / 2
    nx, ny = -(by - ay), bx - ax
    n = math.hypot(nx, ny)
    nx, ny = nx / n, ny / n
    return (mx + START * nx, my + START * ny), (-nx, -ny)


@pytest.mark.parametrize("extra", [{}, PREDICTIVE], ids=["defaults", "predictive"])
def test_a_disc_faster_than_the_arm_is_reported_before_contact_and_never_ok_while_touching(
    arm8r_bin, tmp_path, extra
):
    # The arm at rest from the start: the goal is where its tool starts.
    (tmp_path / "probe").mkdir()
    probe = Harness(arm8r_bin, tmp_path / "probe", args=["node"])
    try:
        js = probe.ros.subscribe(JointState, "/joint_states")
        probe.ros.wait_until(lambda: js.items, 10, "joint_states")
        arm = probe.arm
        q0 = arm.positions(js.msgs[0])
    finally:
        probe.close()
    tool = arm.fk(q0)[-1]
    (tmp_path / "run").mkdir()
    h = Harness(
        arm8r_bin, tmp_path / "run", params=dict({"initial_positions": q0, "goal": list(tool)}, **extra)
    )
    try:
        ros = h.ros
        js = ros.subscribe(JointState, "/joint_states")
        diag = ros.subscribe(DiagnosticArray, "/diagnostics")
        logs = ros.subscribe(Log, "/rosout", a8.latched_qos(depth=1000))
        ros.wait_until(lambda: js.items and diag.items, 10, "joint_states and diagnostics")
        ros.spin(1.0)
        q_rest = arm.positions(js.last())
        start, (dx, dy) = disc_path(arm, q_rest)
        pub = ros.publisher(MarkerArray, "/obstacles")
        js.clear()
        diag.clear()
        t0 = time.time()
        travel = 2 * START / SPEED  # through the arm and out beyond it

        def path(t):
            s = SPEED * min(max(t - t0, 0.0), travel)
            return start[0] + s * dx, start[1] + s * dy

        # The world's disc is the one we published: where the last publication before t
        # put it (so a stall of this process is no head start the node could not see).
        sent = []
        while time.time() - t0 < travel + 0.5:
            now = time.time()
            x, y = path(now)
            msg = MarkerArray(markers=[a8.obstacle_marker("fast", 1, x, y, RADIUS, kind=3)])
            pub.publish(msg)
            sent.append((now, (x, y)))
            ros.spin(1.0 / RATE)
        ros.spin(2.0)

        def centre(t):
            i = bisect.bisect_right([s[0] for s in sent], t) - 1
            return sent[i][1] if i >= 0 else start

        touching = []
        for m in js.msgs:
            t = stamp(m)
            c = a8.arm_distance(arm.fk(arm.positions(m)), centre(t)) - RADIUS - LINK_RADIUS
            if c <= 0.0:
                touching.append(t)
        assert touching, "the disc never reached the arm: the test's geometry is wrong"
        first = touching[0]
        said = [
            m for m in logs.msgs
            if m.level >= WARN and m.msg.startswith("status:")
            and t0 <= m.stamp.sec + 1e-9 * m.stamp.nanosec < first
        ]
        assert said, (
            f"no WARN/ERROR status before the contact at {first - t0:.3f} s: "
            + str([(round(m.stamp.sec + 1e-9 * m.stamp.nanosec - t0, 3), m.level, m.msg) for m in logs.msgs[-10:]])
        )
        # Touching spans: consecutive joint states in contact (one period apart or less).
        spans, begin, last = [], touching[0], touching[0]
        for t in touching[1:]:
            if t - last > 1.5 / 100.0:
                spans.append((begin, last))
                begin = t
            last = t
        spans.append((begin, last))
        for m in diag.msgs:
            t = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
            level, message, _ = a8.diag_values(m)
            inside = any(a <= t <= b for a, b in spans)
            assert not (inside and level == 0), (round(t - t0, 3), message, spans)
        print(
            f"\n{extra or 'defaults'}: first contact {first - t0:.3f} s after the disc set off; "
            f"first report {said[0].stamp.sec + 1e-9 * said[0].stamp.nanosec - t0:.3f} s: {said[0].msg}"
        )
    finally:
        rc, _ = h.close()
        assert rc == 0, h.node.stderr()[-3000:]
