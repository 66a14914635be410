#!/usr/bin/env python3
"""Records the arm8r node for N seconds and saves a PNG: arm poses, end-effector path,
obstacles and goal on the left; clearance to the nearest obstacle over time on the right.

    .venv/bin/python launch_scripts/record_plot.py --seconds 20 --out out/run.png

Reads /robot_description (URDF: link lengths), /joint_states (poses) and /closest_point
(obstacles, influence circles and goal as the node sees them). matplotlib with the Agg
backend: no display needed.
"""

import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import arm8r_common as a8  # noqa: E402

a8.loopback_defaults()
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import rclpy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--out", default="out/arm8r_run.png")
    ap.add_argument("--poses", type=int, default=12, help="arm poses drawn")
    a = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("arm8r_record_plot")
    rec = {"arm": None, "js": [], "markers": []}
    node.create_subscription(String, "/robot_description",
                             lambda m: rec.__setitem__("arm", a8.Arm.from_urdf(m.data)), a8.latched_qos())
    node.create_subscription(JointState, "/joint_states",
                             lambda m: rec["js"].append((time.monotonic(), m)), 50)
    node.create_subscription(MarkerArray, "/closest_point",
                             lambda m: rec["markers"].append((time.monotonic(), m)), 10)
    wait_end = time.monotonic() + 15.0
    try:
        while not rec["js"] and time.monotonic() < wait_end:  # the clock starts with the data
            rclpy.spin_once(node, timeout_sec=0.05)
        end = time.monotonic() + a.seconds
        print(f"recording {a.seconds:.0f} s ...", flush=True)
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
    except KeyboardInterrupt:
        pass
    node.destroy_node()
    rclpy.try_shutdown()
    arm, js = rec["arm"], rec["js"]
    if arm is None or not js:
        print("record_plot: nothing received (is the node running, same ROS_DOMAIN_ID?)", file=sys.stderr)
        return 1

    t0 = js[0][0]
    poses = [(t - t0, arm.fk(arm.positions(m))) for t, m in js]
    # Obstacles per marker message: {id: (x, y, radius)} and the goal.
    obstacle_track = []
    goals = []
    for t, ma in rec["markers"]:
        obs = {}
        for m in ma.markers:
            if m.action != 0:
                continue
            if m.ns == "obstacle":
                r = 0.0 if m.text == "point" else m.scale.x / 2
                obs[m.id] = (m.pose.position.x, m.pose.position.y, r)
            elif m.ns == "goal":
                goals.append((m.pose.position.x, m.pose.position.y))
        obstacle_track.append((t - t0, obs))

    def obstacles_at(t):
        best = None
        for tt, obs in obstacle_track:
            if tt <= t:
                best = obs
        return best or {}

    times, clear = [], []
    for t, pts in poses:
        obs = obstacles_at(t)
        if obs:
            times.append(t)
            clear.append(min(a8.arm_distance(pts, (x, y)) - r for x, y, r in obs.values()))

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 6))
    k = max(1, len(poses) // max(1, a.poses - 1))
    cmap = plt.get_cmap("viridis")
    for i, (t, pts) in enumerate(poses[::k] + [poses[-1]]):
        c = cmap(i / max(1, len(poses[::k])))
        ax.plot([p[0] for p in pts], [p[1] for p in pts], "-o", color=c, ms=2, lw=1, alpha=0.8)
    ax.plot([p[-1][0] for _, p in poses], [p[-1][1] for _, p in poses], "r-", lw=1.5, label="end effector")
    seen = set()
    for _, obs in obstacle_track:
        for ident, (x, y, r) in obs.items():
            if (ident, round(x, 2), round(y, 2)) in seen:
                continue
            seen.add((ident, round(x, 2), round(y, 2)))
            ax.add_patch(plt.Circle((x, y), max(r, 0.03), color="grey", alpha=0.5))
    for m in (rec["markers"][-1][1].markers if rec["markers"] else []):
        if m.ns == "influence" and m.action == 0:
            ax.plot([p.x for p in m.points], [p.y for p in m.points], "k:", lw=0.8)
    if goals:
        gx, gy = zip(*goals)
        ax.plot(gx, gy, "g*", ms=10, label="goal(s)")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"arm8r: {len(poses)} joint states over {poses[-1][0]:.1f} s")
    ax.legend(loc="best")
    if times:
        bx.plot(times, clear, "b-")
        bx.axhline(0.0, color="r", lw=0.8)
        bx.set_title(f"clearance to the nearest obstacle (min {min(clear):.3f} m)")
    else:
        bx.set_title("no obstacles seen")
    bx.set_xlabel("t [s]")
    bx.set_ylabel("clearance [m]")
    bx.grid(True, alpha=0.3)
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    print(f"saved {a.out}" + (f" (min clearance {min(clear):.3f} m)" if clear else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
