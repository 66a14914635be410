"""The rclpy half of demo.sh: walks the goal around a few waypoints and sweeps a moving
obstacle across the workspace, printing the node's status. Bounded: --seconds.

    arm8r-demo-client --seconds 30
"""

import math
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from visualization_msgs.msg import MarkerArray

from . import base, cli
from . import common as a8

WAYPOINTS = [(3.0, 1.0), (2.0, 4.0), (-2.0, 4.0), (-3.0, 1.5), (1.0, 5.0)]


class DemoClient(base.ToolNode):
    def __init__(self, args):
        super().__init__("arm8r_demo")
        self.args = args
        self.goal = self.create_publisher(PointStamped, a8.GOAL, 10)
        self.obstacles = self.create_publisher(MarkerArray, a8.OBSTACLES, 10)
        self.create_subscription(DiagnosticArray, a8.DIAGNOSTICS, self.on_diag, 10)
        self.diag = None
        self.created = time.monotonic()
        self.t0 = None  # the demo's clock starts once the node listens
        self.waypoint = -1
        self.next_print = 0.0
        self.create_timer(0.05, self.tick)

    def on_diag(self, msg):
        self.diag = a8.diag_values(msg) or self.diag

    def tick(self):
        now = time.monotonic()
        if self.t0 is None:
            listening = self.goal.get_subscription_count() and self.obstacles.get_subscription_count()
            if listening or now - self.created > 10.0:
                self.t0 = now + 0.3  # let the node's side match too
            return
        t = now - self.t0
        if t < 0:
            return
        if t >= self.args.seconds:
            return self.complete(0)
        k = int(t // self.args.hold) % len(WAYPOINTS)
        if k != self.waypoint:
            self.waypoint = k
            self.goal.publish(a8.point_stamped(*WAYPOINTS[k]))
            print(f"[{t:5.1f} s] goal -> {WAYPOINTS[k]}", flush=True)
        # A disc of radius 0.15 m circling at 0.1 rad/s around (0, 3) m, radius 1.5 m.
        ang = 0.1 * t
        self.obstacles.publish(MarkerArray(markers=[
            a8.obstacle_marker("demo", 1, 1.5 * math.cos(ang), 3.0 + 1.5 * math.sin(ang), 0.15)]))
        if t >= self.next_print and self.diag:
            self.next_print += 2.0
            _, msg, kv = self.diag
            print(f"[{t:5.1f} s] {msg}: error {kv.get('error')} m, clearance "
                  f"{kv.get('min_clearance')} m, {kv.get('rate_achieved_hz')} Hz", flush=True)

    def finish(self):
        # Leave the node as we found it: our obstacle removed (unless Ctrl-C already shut
        # the context down, when publishing is no longer possible).
        try:
            self.obstacles.publish(MarkerArray(markers=[
                a8.obstacle_marker("demo", 0, 0, 0, 0, action=a8.DELETEALL)]))
            time.sleep(0.2)
        except Exception as e:  # noqa: BLE001 - rclpy raises several kinds here
            self.complain(f"could not remove the demo obstacle: {e}")


def main(argv=None):
    ros_argv, argv = cli.split_ros_args(argv)
    ap = cli.parser(__doc__, prog="arm8r-demo-client")
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--hold", type=float, default=6.0, help="seconds per waypoint")
    args = ap.parse_args(argv)
    return cli.run(lambda: DemoClient(args), ros_argv)
