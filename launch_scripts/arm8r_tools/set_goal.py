"""Sends the arm8r node a new end-effector goal on /goal (geometry_msgs/PointStamped) and
reports whether the node took it.

    arm8r-set-goal 3.0 1.0
    arm8r-set-goal -2.0 3.5                # negative numbers are positionals
    arm8r-set-goal 2 4 --frame ""          # empty frame = base_link
    arm8r-set-goal 2 4 --frame map         # refused by the node: exit code 2

Exit code 0: accepted (the node's /diagnostics show no new rejected input and no warning
on /rosout names the topic); 1: no node listens; 2: the node refused it. Same
ROS_DOMAIN_ID as the node; DDS stays on loopback unless the environment says otherwise.
"""

from geometry_msgs.msg import PointStamped

from . import base, cli
from . import common as a8


class SetGoal(base.SendAndConfirm):
    def __init__(self, args):
        super().__init__("arm8r_set_goal", PointStamped, args.topic,
                         a8.point_stamped(args.x, args.y, args.frame),
                         timeout=args.timeout, confirm=not args.no_confirm)
        self.goal = (args.x, args.y)

    def describe(self):
        return f"goal ({self.goal[0]:g}, {self.goal[1]:g})"

    def accepted(self, kv):
        return f": the node's goal is ({kv['goal']})" if "goal" in kv else ""


def build_parser():
    ap = cli.parser(__doc__, prog="arm8r-set-goal")
    ap.add_argument("x", type=float, help="goal x in base_link [m]")
    ap.add_argument("y", type=float, help="goal y in base_link [m]")
    ap.add_argument("--frame", default=a8.BASE_FRAME, help="header.frame_id (default base_link)")
    ap.add_argument("--topic", default=a8.GOAL, help="goal topic (default: goal, in the tool's namespace)")
    ap.add_argument("--timeout", type=float, default=5.0, help="wait this long for the node [s]")
    ap.add_argument("--no-confirm", action="store_true",
                    help="publish and exit without waiting for the node's verdict")
    return ap


def main(argv=None):
    ros_argv, argv = cli.split_ros_args(argv)
    args = build_parser().parse_args(argv)
    return cli.run(lambda: SetGoal(args), ros_argv)
