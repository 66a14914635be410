"""The default scenario never touches, for every controller, judged from outside.

One node per controller on the embedded default scenario (the study's arm, start pose,
goal (3, 1) and point obstacle (0.9, 1.8); the safety filter on, the URDF's link thickness),
`controller` the only parameter changed. The test computes the clearance itself from
`/joint_states` and the URDF the node publishes: each link is the capsule of half its
collision box's width around its segment, and consecutive joint states are interpolated
(linearly in q, as the node integrates) so a link cannot cross the point between two
messages unseen. The node's own `/diagnostics` must agree: `min_swept_clearance` > 0 and
never level ERROR.
"""

import math
import time
import xml.etree.ElementTree as ET

import pytest
from conftest import Harness, a8
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState

OBSTACLE = (0.9, 1.8)  # config/default.yaml: a point obstacle
GOAL = (3.0, 1.0)
SUBSTEPS = 10  # interpolated poses between two joint states
BUDGET = 40.0  # s: every controller reaches the goal in about 16-20 s of node time


def link_radius(urdf):
    """Half the largest in-plane width of any link's collision geometry (as the node reads it)."""
    widths = [0.0]
    for col in ET.fromstring(urdf).iter("collision"):
        box = col.find("geometry/box")
        if box is not None:
            widths.append(float(box.get("size").split()[1]))
        for tag in ("cylinder", "sphere", "capsule"):
            g = col.find(f"geometry/{tag}")
            if g is not None:
                widths.append(2.0 * float(g.get("radius")))
    return max(widths) / 2.0


def clearances(arm, radius, states):
    """Surface clearance to the obstacle at every joint state and SUBSTEPS between each pair."""
    qs = [arm.positions(m) for m in states]
    out = []
    for a, b in zip(qs, qs[1:]):
        for k in range(SUBSTEPS):
            t = k / SUBSTEPS
            q = [x + (y - x) * t for x, y in zip(a, b)]
            out.append(a8.arm_distance(arm.fk(q), OBSTACLE) - radius)
    out.append(a8.arm_distance(arm.fk(qs[-1]), OBSTACLE) - radius)
    return out


@pytest.mark.parametrize("controller", ["tprr", "tprr_sr", "apf", "qp"])
def test_default_scenario_keeps_clear_of_the_obstacle(arm8r_bin, tmp_path, controller):
    h = Harness(arm8r_bin, tmp_path, params={"controller": controller})
    try:
        ros = h.ros
        radius = link_radius(h.description.last().data)
        assert radius == pytest.approx(0.025), "the URDF's 0.05 m boxes"
        js = ros.subscribe(JointState, "/joint_states")
        diag = ros.subscribe(DiagnosticArray, "/diagnostics")

        def error():
            x, y = h.arm.fk(h.arm.positions(js.last()))[-1]
            return math.hypot(x - GOAL[0], y - GOAL[1])

        t0 = time.monotonic()
        ros.wait_until(lambda: js.items and error() < 0.002, BUDGET, f"{controller}: goal reached")
        ros.wait_until(lambda: len(diag.items) >= 2, 3, "diagnostics")
        states = js.msgs
        assert len(states) > 100
        clear = clearances(h.arm, radius, states)
        # The arm passes the obstacle on its way (the avoidance region is 0.3 m).
        assert min(clear) > 0.0, f"{controller}: min clearance {min(clear):.4f} m"
        assert min(clear) < 0.3, f"{controller} never came near: {min(clear):.4f} m"
        for level, _, kv in (a8.diag_values(m) for m in diag.msgs):
            assert level < 2, kv
            assert float(kv["min_swept_clearance"]) > 0.0, kv
            assert kv["controller"] == controller
        print(f"{controller}: {time.monotonic() - t0:.1f} s, min clearance {min(clear):.4f} m")
    finally:
        rc, _ = h.close()
        assert rc == 0, h.node.stderr()[-3000:]
