"""Live view of the arm8r node: /joint_states rate, goal error, clearance and status.

    arm8r-monitor                 # until Ctrl-C
    arm8r-monitor --duration 10   # ten seconds

One line a second: the JointState rate rclpy measures, the end-effector error computed
from /joint_states with the URDF from /robot_description, and what /diagnostics says
(status, controller, min clearance, the node's own rate and step time).
"""

import math
import time

from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from . import base, cli
from . import common as a8

HEADER = "   rate Hz   ee error m   status / controller / clearance / node rate / step µs"


class Monitor(base.ToolNode):
    def __init__(self, args):
        super().__init__("arm8r_monitor")
        self.arm = self.js = self.diag = None
        self.count = 0
        self.create_subscription(String, a8.ROBOT_DESCRIPTION, self.on_description, a8.latched_qos())
        self.create_subscription(JointState, a8.JOINT_STATES, self.on_joint_state, 10)
        self.create_subscription(DiagnosticArray, a8.DIAGNOSTICS, self.on_diag, 10)
        self.started = self.last = time.monotonic()
        self.duration = args.duration
        print(HEADER, flush=True)
        self.create_timer(1.0, self.report)

    def on_description(self, msg):
        self.arm = a8.Arm.from_urdf(msg.data)

    def on_joint_state(self, msg):
        self.js = msg
        self.count += 1

    def on_diag(self, msg):
        self.diag = a8.diag_values(msg) or self.diag

    def report(self):
        now = time.monotonic()
        rate = self.count / (now - self.last)
        self.count, self.last = 0, now
        print(f"{rate:9.1f}  {self.ee_error()}   {self.status()}", flush=True)
        if self.duration and now - self.started >= self.duration:
            self.complete(0)

    def ee_error(self):
        goal = None
        if self.diag:
            try:
                goal = [float(x) for x in self.diag[2]["goal"].split()]
            except (KeyError, ValueError):
                goal = None
        if not (self.arm and self.js and goal):
            return "      -    "
        try:
            x, y = self.arm.fk(self.arm.positions(self.js))[-1]
        except KeyError:  # a JointState without our joints (another robot)
            return "      ?    "
        return f"{math.hypot(x - goal[0], y - goal[1]):11.4f}"

    def status(self):
        if not self.diag:
            return "(no /diagnostics yet)"
        _, msg, kv = self.diag
        return (f"{msg} / {kv.get('controller')} / {kv.get('min_clearance')} / "
                f"{kv.get('rate_achieved_hz')} / {kv.get('step_time_us_mean')}")


def main(argv=None):
    ros_argv, argv = cli.split_ros_args(argv)
    ap = cli.parser(__doc__, prog="arm8r-monitor")
    ap.add_argument("--duration", type=float, default=0.0, help="stop after this long [s]; 0: never")
    args = ap.parse_args(argv)
    return cli.run(lambda: Monitor(args), ros_argv)
