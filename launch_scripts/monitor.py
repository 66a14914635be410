#!/usr/bin/env python3
"""Live view of the arm8r node: /joint_states rate, goal error, clearance and status.

    .venv/bin/python launch_scripts/monitor.py                 # until Ctrl-C
    .venv/bin/python launch_scripts/monitor.py --duration 10   # ten seconds

One line a second: the JointState rate rclpy measures, the end-effector error computed
from /joint_states with the URDF from /robot_description, and what /diagnostics says
(status, controller, min clearance, the node's own rate and step time).
"""

import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import arm8r_common as a8  # noqa: E402

a8.loopback_defaults()
import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=0.0, help="stop after this long [s]; 0: never")
    a = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("arm8r_monitor")
    state = {"arm": None, "js": None, "count": 0, "diag": None}

    def on_desc(m):
        state["arm"] = a8.Arm.from_urdf(m.data)

    def on_js(m):
        state["js"] = m
        state["count"] += 1

    def on_diag(m):
        v = a8.diag_values(m)
        if v:
            state["diag"] = v

    node.create_subscription(String, "/robot_description", on_desc, a8.latched_qos())
    node.create_subscription(JointState, "/joint_states", on_js, 10)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    t_start = last = time.monotonic()
    print("   rate Hz   ee error m   status / controller / clearance / node rate / step µs")
    try:
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.05)
            now = time.monotonic()
            if now - last >= 1.0:
                rate = state["count"] / (now - last)
                state["count"] = 0
                last = now
                err = "      -"
                goal = None
                if state["diag"]:
                    kv = state["diag"][2]
                    try:
                        goal = [float(x) for x in kv["goal"].split()]
                    except (KeyError, ValueError):
                        goal = None
                if state["arm"] and state["js"] and goal:
                    x, y = state["arm"].fk(state["arm"].positions(state["js"]))[-1]
                    err = f"{math.hypot(x - goal[0], y - goal[1]):11.4f}"
                if state["diag"]:
                    level, msg, kv = state["diag"]
                    tail = (f"{msg} / {kv.get('controller')} / {kv.get('min_clearance')} / "
                            f"{kv.get('rate_achieved_hz')} / {kv.get('step_time_us_mean')}")
                else:
                    tail = "(no /diagnostics yet)"
                print(f"{rate:9.1f}  {err}   {tail}", flush=True)
            if a.duration and now - t_start > a.duration:
                break
    except KeyboardInterrupt:
        pass
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
