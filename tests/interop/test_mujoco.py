"""The node in external mode against the MuJoCo-simulated arm (launch_scripts/mujoco_arm.py),
issue 9.7: with config/external_mujoco.yaml (the safety filter on) layered on the node's
defaults, the arm reaches the goal within ε while a disc moves back and forth across its
path, MuJoCo reports no contact between arm and disc, the joint accelerations MuJoCo
measures stay inside the limits, /joint_states comes at about the configured rate with
increasing stamps, and when the arm's stream stops the node commands zero within
state_timeout.

The acceleration limits asserted are the declared ones (config/joint_limits.yaml, the
limits the node's defaults already carry, layered too), and no step's acceleration goes
beyond what the URDF's efforts permit at its pose and velocity (mujoco_sim's
effort_accel_bound).

No timing asserts: every wait is generous (a shared 2-core machine).
"""

import json
import math
import signal
import time

import pytest
import yaml
from conftest import REPO, Harness, a8, await_mujoco_arm, kill_running, start_tool
from sensor_msgs.msg import JointState

pytest.importorskip("mujoco")

PARAMS = REPO / "config" / "external_mujoco.yaml"
JOINT_LIMITS = REPO / "config" / "joint_limits.yaml"
SETTINGS = yaml.safe_load(PARAMS.read_text())["arm8r"]["ros__parameters"]
DEFAULTS = yaml.safe_load((REPO / "config" / "default.yaml").read_text())["arm8r"]["ros__parameters"]
DECLARED = yaml.safe_load(JOINT_LIMITS.read_text())["/**"]["ros__parameters"]
RATE = 500.0  # mujoco_arm's joint_states rate
EPS = 0.01  # m: "goal reached" (mujoco_arm's GOAL_TOLERANCE too)
GOAL = DEFAULTS["goal"]

# The moving disc: launch_scripts/moving_obstacle.py's defaults, radius 0.15 m, back and
# forth (sinusoidally, 0.08 m/s at most) across the straight line from the start tool
# position (-3, 5) to the goal (3, 1), along the line's normal through (0.5, 2.7).


def ee_error(arm, msg):
    x, y = arm.fk(arm.positions(msg))[-1]
    return math.hypot(x - GOAL[0], y - GOAL[1])


def test_node_drives_the_mujoco_arm_past_a_moving_disc_and_stops_on_a_stale_state(arm8r_bin, tmp_path):
    files = [PARAMS, JOINT_LIMITS]
    args = ["node"] + [a for f in files for a in ("--params-file", str(f))]
    h = Harness(arm8r_bin, tmp_path, args=args)
    summary, log = tmp_path / "mujoco.json", tmp_path / "mujoco_arm.log"
    disc = None
    arm = start_tool(h.lease.id, "mujoco_arm", "--rate", RATE, "--summary", summary,
                     "--plot", tmp_path / "mujoco.png", log=log)
    try:
        ros = h.ros
        js, cmd, diag = await_mujoco_arm(h, arm, log, SETTINGS["command_topic"], 10)

        # The disc moves from now on; the node hears it on its obstacles topic, and
        # mujoco_arm mirrors it into MuJoCo.
        disc = start_tool(h.lease.id, "moving_obstacle", "--seconds", 0, log=tmp_path / "disc.log")
        ros.wait_until(lambda: disc.poll() is not None or (h.diag(diag) or (0, "", {}))[2].get("obstacles") == "1",
                       30, "the disc at the node")
        assert disc.poll() is None, (tmp_path / "disc.log").read_text()

        # joint_states: about the configured rate, JointState with position and velocity,
        # stamped with increasing wall-clock times.
        js.clear()
        ros.spin(3.0)
        times = [t for t, _ in js.items]
        rate = (len(times) - 1) / (times[-1] - times[0])
        # Generous: a loaded 2-core machine (load 10 from other work) gave 343 Hz for 500.
        assert 0.3 * RATE <= rate <= 1.5 * RATE, f"joint_states at {rate:.0f} Hz, configured {RATE:.0f}"
        m = js.last()
        assert list(m.name) == h.arm.joint_names
        assert len(m.position) == len(m.velocity) == len(m.name)
        stamps = [x.header.stamp.sec + 1e-9 * x.header.stamp.nanosec for x in js.msgs]
        assert all(b >= a for a, b in zip(stamps, stamps[1:])) and abs(stamps[-1] - time.time()) < 1.0

        # The goal within EPS (the tool from the arm's own joint_states), the disc moving on.
        errors = []

        def reached():
            if js.items:
                errors.append(ee_error(h.arm, js.last()))
                js.items = js.items[-1:]  # keep memory flat over a long run
            return bool(errors) and errors[-1] < EPS

        try:
            ros.wait_until(reached, 150, f"the tool within {EPS} m of the goal {GOAL}")
        except AssertionError as e:
            raise AssertionError(f"{e} (closest {min(errors, default=math.inf):.3f} m, "
                                 f"last {errors[-1] if errors else math.inf:.3f} m)") from None
        ros.spin(2.0)  # the disc still moving; the arm holds or evades
        disc.send_signal(signal.SIGINT)
        assert disc.wait(30) == 0, (tmp_path / "disc.log").read_text()

        # The arm's stream stops: zeros within state_timeout (the arm zeroes nothing itself).
        arm.send_signal(signal.SIGINT)
        assert arm.wait(60) == 0, log.read_text()
        t_stop = time.monotonic()
        timeout = SETTINGS["state_timeout"]
        ros.spin(timeout + 1.0)
        late = cmd.since(t_stop + timeout + 0.3)
        assert late, "the node keeps commanding"
        assert all(v == 0.0 for x in late for v in x.data), "zeros after the state stream stops"
    finally:
        kill_running(arm, disc)
        rc, _ = h.close()
    assert rc == 0, h.node.stderr()[-2000:]
    s = json.loads(summary.read_text())
    print(json.dumps({k: s[k] for k in ("contacts", "goal", "peak_joint_acceleration_rad_s2",
                                        "peak_joint_acceleration_window_rad_s2",
                                        "peak_acceleration_over_effort_bound", "commands",
                                        "joint_states", "lost_sim_time_s", "sim_time_s")}, indent=1))
    print("declared limits:", [DECLARED["joint_limits"][n]["max_acceleration"] for n in h.arm.joint_names])
    assert s["commands"]["received"] > 100 and s["commands"]["rejected"] == 0, s["commands"]
    # The disc was mirrored into MuJoCo and MuJoCo saw no contact with it, ever.
    assert "moving/1" in s["obstacles_seen"], s["obstacles_seen"]
    assert s["contacts"]["events"] == 0, s["contacts"]
    # In the way: MuJoCo's own distance from the disc to the nearest link came inside the
    # influence region (the avoidance and the safety filter acted), never to zero.
    clearance = s["contacts"]["min_clearance_m"]["moving/1"]
    assert 0.0 < clearance < DEFAULTS["influence_radius"], clearance
    # Reached within EPS in MuJoCo's own tool position too.
    assert s["goal"]["goal"] == GOAL and s["goal"]["min_error_m"] < EPS, s["goal"]
    assert all(e <= lim + 1e-9 for e, lim in zip(s["peak_effort_nm"], s["config"]["effort_limit_nm"]))
    # Over mujoco_arm's 100 ms window: the velocity loop's answer to each command step
    # inside one period is the drive's, not the command's. 1.5 ×: the joints' dynamic
    # coupling reads up to 1.22 × on the light outer joints when every joint reverses at
    # its limit at once (test_mujoco_sim's ramp), and the node's ticks jitter on a
    # loaded machine (two commands in one period).
    declared = [DECLARED["joint_limits"][n]["max_acceleration"] for n in h.arm.joint_names]
    peaks = s["peak_joint_acceleration_window_rad_s2"]
    assert all(p <= 1.5 * a for p, a in zip(peaks, declared)), (peaks, declared)
    # Torque-limited: no step's acceleration beyond what the URDF's efforts allow there
    # (5 % for the implicit integration of the actuators' damping).
    assert s["peak_acceleration_over_effort_bound"] <= 1.05, s["peak_acceleration_over_effort_bound"]
