#!/usr/bin/env python3
"""Sends the arm8r node a new end-effector goal on /goal (geometry_msgs/PointStamped).

    .venv/bin/python launch_scripts/set_goal.py 3.0 1.0
    .venv/bin/python launch_scripts/set_goal.py -- -2.0 3.5      # negative x
    .venv/bin/python launch_scripts/set_goal.py 2 4 --frame ""   # empty frame = base_link

Same ROS_DOMAIN_ID as the node; DDS stays on loopback unless the environment says otherwise.
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import arm8r_common as a8  # noqa: E402

a8.loopback_defaults()
from geometry_msgs.msg import PointStamped  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("x", type=float)
    ap.add_argument("y", type=float)
    ap.add_argument("--frame", default=a8.BASE_FRAME)
    ap.add_argument("--timeout", type=float, default=5.0, help="wait this long for the node [s]")
    a = ap.parse_args()
    rc = a8.publish_once("arm8r_set_goal", PointStamped, "/goal",
                         a8.point_stamped(a.x, a.y, a.frame), timeout=a.timeout)
    if rc == 0:
        print(f"goal ({a.x}, {a.y}) sent")
    return rc


if __name__ == "__main__":
    sys.exit(main())
