"""Adds, moves and removes arm8r obstacles through /obstacles (visualization_msgs/MarkerArray)
and reports whether the node took the change.

    arm8r-obstacles add 1 0.9 1.8 --radius 0.1          # ns "cli", id 1, a SPHERE
    arm8r-obstacles add 2 -1 2 --radius 0.3 --cylinder  # a CYLINDER
    arm8r-obstacles move 1 1.2 1.6                      # same (ns, id): moves
    arm8r-obstacles remove 1
    arm8r-obstacles clear                               # ns "cli" only
    arm8r-obstacles clear --all                         # every obstacle, configured ones too
    arm8r-obstacles remove 0 --ns config                # the configured one

Options go after the subcommand. Obstacles are keyed by (ns, id); radius is the body
radius (scale.x / 2); every obstacle repels within the node's influence_radius of its
surface. Exit code 0: accepted; 1: no node listens; 2: the node refused the marker.
"""

import argparse

from visualization_msgs.msg import MarkerArray

from . import base, cli
from . import common as a8


class EditObstacles(base.SendAndConfirm):
    def __init__(self, args, marker):
        super().__init__("arm8r_obstacles", MarkerArray, args.topic, MarkerArray(markers=[marker]),
                         timeout=args.timeout, confirm=not args.no_confirm)
        self.args = args

    def describe(self):
        a = self.args
        if a.cmd in ("add", "move"):
            kind = "cylinder" if a.cylinder else "sphere"
            return f"{a.cmd} {kind} ({a.ns}, {a.id}) at ({a.x:g}, {a.y:g}) radius {a.radius:g}"
        if a.cmd == "remove":
            return f"remove ({a.ns}, {a.id})"
        return "clear every obstacle" if a.all else f"clear namespace {a.ns!r}"

    def accepted(self, kv):
        return f": the node has {kv['obstacles']} obstacle(s)" if "obstacles" in kv else ""


def build_parser():
    common = argparse.ArgumentParser(add_help=False)  # options every subcommand takes
    common.add_argument("--ns", default="cli", help="marker namespace (default: cli)")
    common.add_argument("--frame", default=a8.BASE_FRAME, help="header.frame_id (default base_link)")
    common.add_argument("--topic", default=a8.OBSTACLES, help="MarkerArray topic (default: obstacles)")
    common.add_argument("--timeout", type=float, default=5.0, help="wait this long for the node [s]")
    common.add_argument("--no-confirm", action="store_true",
                        help="publish and exit without waiting for the node's verdict")
    ap = cli.parser(__doc__, prog="arm8r-obstacles")
    sub = ap.add_subparsers(dest="cmd", required=True, metavar="{add,move,remove,clear}")
    for name in ("add", "move"):
        p = sub.add_parser(name, parents=[common], help=f"{name} an obstacle")
        p.add_argument("id", type=int)
        p.add_argument("x", type=float)
        p.add_argument("y", type=float)
        p.add_argument("--radius", type=float, default=0.0, help="body radius [m] (0: a point)")
        p.add_argument("--cylinder", action="store_true", help="a CYLINDER instead of a SPHERE")
    p = sub.add_parser("remove", parents=[common], help="remove one obstacle")
    p.add_argument("id", type=int)
    p = sub.add_parser("clear", parents=[common], help="remove every obstacle of --ns")
    p.add_argument("--all", action="store_true", help="every obstacle of every namespace")
    return ap


def marker_for(a):
    if a.cmd in ("add", "move"):
        kind = a8.CYLINDER if a.cylinder else a8.SPHERE
        return a8.obstacle_marker(a.ns, a.id, a.x, a.y, a.radius, a8.ADD, frame=a.frame, kind=kind)
    if a.cmd == "remove":
        return a8.obstacle_marker(a.ns, a.id, 0, 0, 0, a8.DELETE, frame=a.frame)
    return a8.obstacle_marker("" if a.all else a.ns, 0, 0, 0, 0, a8.DELETEALL, frame=a.frame)


def main(argv=None):
    ros_argv, argv = cli.split_ros_args(argv)
    args = build_parser().parse_args(argv)
    return cli.run(lambda: EditObstacles(args, marker_for(args)), ros_argv)
