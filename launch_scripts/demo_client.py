#!/usr/bin/env python3
"""The rclpy half of demo.sh: walks the goal around a few waypoints and sweeps a moving
obstacle across the workspace, printing the node's status. Bounded: --seconds.

    .venv/bin/python launch_scripts/demo_client.py --seconds 30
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
from geometry_msgs.msg import PointStamped  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

WAYPOINTS = [(3.0, 1.0), (2.0, 4.0), (-2.0, 4.0), (-3.0, 1.5), (1.0, 5.0)]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--hold", type=float, default=6.0, help="seconds per waypoint")
    a = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("arm8r_demo")
    goal = node.create_publisher(PointStamped, "/goal", 10)
    obstacles = node.create_publisher(MarkerArray, "/obstacles", 10)
    last = {}
    node.create_subscription(DiagnosticArray, "/diagnostics",
                             lambda m: last.__setitem__("d", a8.diag_values(m)), 10)
    end = time.monotonic() + 10
    while (goal.get_subscription_count() == 0 or obstacles.get_subscription_count() == 0) and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    rclpy.spin_once(node, timeout_sec=0.3)
    t0 = time.monotonic()
    wp = -1
    next_print = t0
    try:
        while time.monotonic() - t0 < a.seconds:
            t = time.monotonic() - t0
            k = int(t // a.hold) % len(WAYPOINTS)
            if k != wp:
                wp = k
                goal.publish(a8.point_stamped(*WAYPOINTS[k]))
                print(f"[{t:5.1f} s] goal -> {WAYPOINTS[k]}", flush=True)
            # A disc of radius 0.15 m circling at 0.1 rad/s around (0, 3) m, radius 1.5 m.
            ang = 0.1 * t
            obstacles.publish(MarkerArray(markers=[
                a8.obstacle_marker("demo", 1, 1.5 * math.cos(ang), 3.0 + 1.5 * math.sin(ang), 0.15)]))
            rclpy.spin_once(node, timeout_sec=0.05)
            if time.monotonic() >= next_print and "d" in last and last["d"]:
                next_print += 2.0
                level, msg, kv = last["d"]
                print(f"[{t:5.1f} s] {msg}: error {kv.get('error')} m, clearance "
                      f"{kv.get('min_clearance')} m, {kv.get('rate_achieved_hz')} Hz", flush=True)
    except KeyboardInterrupt:
        pass
    # Leave the node as we found it: our obstacle removed.
    obstacles.publish(MarkerArray(markers=[a8.obstacle_marker("demo", 0, 0, 0, 0, action=3)]))
    rclpy.spin_once(node, timeout_sec=0.2)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
