"""The node in external mode against the MuJoCo-simulated arm (launch_scripts/mujoco_arm.py):
the arm moves toward the goal, /joint_states comes at about the configured rate, and when
the arm's stream stops the node commands zero within state_timeout.

A smoke test; the acceptance test with acceleration limits and a moving obstacle (issue
9.7) comes once the node bounds accelerations."""

import json
import math
import signal
import time

import pytest
import yaml
from conftest import REPO, Harness, a8, start_tool
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from visualization_msgs.msg import MarkerArray

pytest.importorskip("mujoco")

PARAMS = REPO / "tests" / "interop" / "mujoco_external.yaml"
SETTINGS = yaml.safe_load(PARAMS.read_text())["arm8r"]["ros__parameters"]
RATE = 500.0  # mujoco_arm's joint_states rate


def ee_error(arm, msg, goal):
    x, y = arm.fk(arm.positions(msg))[-1]
    return math.hypot(x - goal[0], y - goal[1])


def test_node_drives_the_mujoco_arm_and_stops_on_a_stale_state(arm8r_bin, tmp_path):
    h = Harness(arm8r_bin, tmp_path, args=["node", "--params-file", str(PARAMS)])
    summary = tmp_path / "mujoco.json"
    arm = start_tool(h.lease.id, "mujoco_arm", "--rate", RATE, "--summary", summary,
                     log=tmp_path / "mujoco_arm.log")
    try:
        ros = h.ros
        js = ros.subscribe(JointState, "/joint_states", 1000)
        cmd = ros.subscribe(Float64MultiArray, SETTINGS["command_topic"], 100)
        ros.wait_until(lambda: len(js.items) > 50 or arm.poll() is not None, 30, "MuJoCo joint states")
        assert arm.poll() is None, (tmp_path / "mujoco_arm.log").read_text()
        # An obstacle far from the arm: mirrored into MuJoCo, never touched.
        obstacles = ros.publisher(MarkerArray, "/obstacles")
        obstacles.publish(MarkerArray(markers=[a8.obstacle_marker("far", 1, -6.0, -6.0, 0.2)]))

        goal = SETTINGS["goal"]
        ros.wait_until(lambda: any(any(m.data) for m in cmd.msgs), 10, "non-zero commands")
        e0 = ee_error(h.arm, js.last(), goal)
        js.clear()
        t0 = time.monotonic()
        ros.spin(4.0)
        times = [t for t, _ in js.items]
        rate = (len(times) - 1) / (times[-1] - times[0])
        # Generous: a loaded 2-core machine (load 10 from other work) gave 343 Hz for 500.
        assert 0.4 * RATE <= rate <= 1.5 * RATE, f"joint_states at {rate:.0f} Hz, configured {RATE:.0f}"
        m = js.last()
        assert list(m.name) == h.arm.joint_names
        assert len(m.position) == len(m.velocity) == len(m.effort) == len(m.name)
        stamps = [x.header.stamp.sec + 1e-9 * x.header.stamp.nanosec for x in js.msgs]
        assert all(b >= a for a, b in zip(stamps, stamps[1:])) and abs(stamps[-1] - time.time()) < 1.0
        ros.wait_until(lambda: ee_error(h.arm, js.last(), goal) < e0 - 1.0, 30,
                       f"the tool 1 m closer to the goal than {e0:.2f} m")
        assert time.monotonic() - t0 < 40

        # The arm's stream stops: zeros within state_timeout (the arm zeroes nothing itself).
        arm.send_signal(signal.SIGINT)
        assert arm.wait(20) == 0, (tmp_path / "mujoco_arm.log").read_text()
        t_stop = time.monotonic()
        timeout = SETTINGS["state_timeout"]
        ros.spin(timeout + 0.6)
        late = cmd.since(t_stop + timeout + 0.2)
        assert late, "the node keeps commanding"
        assert all(v == 0.0 for x in late for v in x.data), "zeros after the state stream stops"
    finally:
        if arm.poll() is None:
            arm.kill()
        rc, dt = h.close()
    assert rc == 0, h.node.stderr()[-2000:]
    s = json.loads(summary.read_text())
    assert s["joint_states"]["published"] > 1000 and s["commands"]["received"] > 100, s
    assert s["contacts"]["events"] == 0, s["contacts"]
    assert "far/1" in s["obstacles_seen"], s["obstacles_seen"]
    assert s["goal"]["goal"] == goal and s["goal"]["final_error_m"] < s["goal"]["initial_error_m"] - 1.0
    assert all(e <= lim + 1e-9 for e, lim in zip(s["peak_effort_nm"], s["config"]["effort_limit_nm"]))
