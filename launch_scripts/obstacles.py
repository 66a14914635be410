#!/usr/bin/env python3
"""Adds, moves and removes arm8r obstacles through /obstacles (visualization_msgs/MarkerArray).

    .venv/bin/python launch_scripts/obstacles.py add 1 0.9 1.8 --radius 0.1   # ns "cli", id 1
    .venv/bin/python launch_scripts/obstacles.py move 1 1.2 1.6               # same id: moves
    .venv/bin/python launch_scripts/obstacles.py remove 1
    .venv/bin/python launch_scripts/obstacles.py clear                        # ns "cli" only
    .venv/bin/python launch_scripts/obstacles.py clear --all                  # every obstacle,
                                                                              # configured ones too
    .venv/bin/python launch_scripts/obstacles.py remove 0 --ns config         # the configured one

Obstacles are keyed by (ns, id); radius is the body radius (scale.x / 2); every obstacle
repels within the node's influence_radius parameter of its surface.
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import arm8r_common as a8  # noqa: E402

a8.loopback_defaults()
from visualization_msgs.msg import MarkerArray  # noqa: E402

ADD, DELETE, DELETEALL = 0, 2, 3


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ns", default="cli", help="marker namespace (default: cli)")
    ap.add_argument("--cylinder", action="store_true", help="send a CYLINDER instead of a SPHERE")
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("add", "move"):
        p = sub.add_parser(name, help=f"{name} an obstacle")
        p.add_argument("id", type=int)
        p.add_argument("x", type=float)
        p.add_argument("y", type=float)
        p.add_argument("--radius", type=float, default=0.0, help="body radius [m] (0: a point)")
    p = sub.add_parser("remove", help="remove one obstacle")
    p.add_argument("id", type=int)
    p = sub.add_parser("clear", help="remove every obstacle of --ns")
    p.add_argument("--all", action="store_true", help="every obstacle of every namespace")
    a = ap.parse_args()

    kind = 3 if a.cylinder else 2
    if a.cmd in ("add", "move"):
        m = a8.obstacle_marker(a.ns, a.id, a.x, a.y, a.radius, ADD, kind=kind)
    elif a.cmd == "remove":
        m = a8.obstacle_marker(a.ns, a.id, 0, 0, 0, DELETE)
    else:
        m = a8.obstacle_marker("" if a.all else a.ns, 0, 0, 0, 0, DELETEALL)

    rc = a8.publish_once("arm8r_obstacles", MarkerArray, "/obstacles", MarkerArray(markers=[m]))
    if rc == 0:
        print(f"{a.cmd} sent")
    return rc


if __name__ == "__main__":
    sys.exit(main())
