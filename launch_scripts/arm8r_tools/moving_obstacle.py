"""Moves one obstacle back and forth along a line, or once along a straight line at constant
speed (--line), through /obstacles (visualization_msgs/MarkerArray), for the node and for
mujoco_arm.py, which mirrors it.

    arm8r-moving-obstacle                                   # the MuJoCo demo's disc, 60 s
    arm8r-moving-obstacle --centre 0.5 2.7 --direction 4 6 --amplitude 0.5 --speed 0.08 \\
        --radius 0.15 --seconds 60
    arm8r-moving-obstacle --line -2 -1 3 4 --speed 0.25     # one crossing, then removed

The obstacle (a CYLINDER, or a SPHERE with --sphere; ns "moving", id --id) is at
centre + A·sin(v·t/A)·d̂ at time t from the start: it sweeps ±A along d̂ with peak
speed v, crossing the centre every π·A/v seconds. Published at --rate Hz; removed
(DELETE) after --seconds (Ctrl-C leaves it where it is). The defaults cross the straight line from the study's start tool
position (−3, 5) to the default goal (3, 1) at (0.5, 2.7), along its normal.

With --line AX AY BX BY the obstacle is at A at the start and moves straight to B at
--speed (constant velocity; --centre, --direction and --amplitude are not used); on
reaching B it is removed (DELETE) and the tool exits, or earlier at --seconds if that is
set and shorter.
"""

import math
import time

from visualization_msgs.msg import MarkerArray

from . import base, cli
from . import common as a8

CENTRE = (0.5, 2.7)
DIRECTION = (4.0, 6.0)
AMPLITUDE = 0.5  # m
SPEED = 0.08  # m/s, peak
RADIUS = 0.15  # m


def position(t, centre=CENTRE, direction=DIRECTION, amplitude=AMPLITUDE, speed=SPEED):
    """Where the obstacle is t seconds after the start."""
    n = math.hypot(*direction)
    s = amplitude * math.sin(speed / amplitude * t) if amplitude > 0 else 0.0
    return centre[0] + s * direction[0] / n, centre[1] + s * direction[1] / n


def line_position(t, a, b, speed):
    """Where an obstacle moving from a to b at constant `speed` is t seconds after the
    start (at b once it has arrived)."""
    length = math.dist(a, b)
    f = min(1.0, speed * max(t, 0.0) / length) if length > 0 else 1.0
    return a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])


def line_duration(a, b, speed):
    """Seconds from a to b at `speed` (inf if it never arrives)."""
    length = math.dist(a, b)
    return length / speed if speed > 0 else (0.0 if length == 0 else math.inf)


class MovingObstacle(base.ToolNode):
    def __init__(self, args):
        super().__init__("arm8r_moving_obstacle")
        self.args = args
        self.pub = self.create_publisher(MarkerArray, args.topic, 10)
        self.kind = a8.SPHERE if args.sphere else a8.CYLINDER
        self.t0 = time.monotonic()
        self.create_timer(1.0 / args.rate, self.tick)
        if args.line:
            ax, ay, bx, by = args.line
            self.say(f"obstacle (moving, {args.id}) r {args.radius:g} m from ({ax:g}, {ay:g}) to "
                     f"({bx:g}, {by:g}) at {args.speed:g} m/s")
        else:
            self.say(f"obstacle (moving, {args.id}) r {args.radius:g} m about ({args.centre[0]:g}, "
                     f"{args.centre[1]:g}), ±{args.amplitude:g} m at up to {args.speed:g} m/s")

    def marker(self, action, x=0.0, y=0.0):
        return a8.obstacle_marker("moving", self.args.id, x, y, self.args.radius, action, kind=self.kind)

    def tick(self):
        t = time.monotonic() - self.t0
        a = self.args
        if a.line:
            start, end = tuple(a.line[:2]), tuple(a.line[2:])
            x, y = line_position(t, start, end, a.speed)
            done = t >= line_duration(start, end, a.speed)
        else:
            x, y = position(t, a.centre, a.direction, a.amplitude, a.speed)
            done = False
        self.pub.publish(MarkerArray(markers=[self.marker(a8.ADD, x, y)]))
        if done or (a.seconds and t >= a.seconds):
            self.complete(0)

    def finish(self):
        if self.interrupted:  # Ctrl-C has shut the context down: nothing can be sent
            return
        self.pub.publish(MarkerArray(markers=[self.marker(a8.DELETE)]))
        time.sleep(0.1)  # let the DELETE leave before the node goes


def build_parser():
    ap = cli.parser(__doc__, prog="arm8r-moving-obstacle")
    ap.add_argument("--centre", type=float, nargs=2, default=CENTRE, metavar=("X", "Y"), help="[m]")
    ap.add_argument("--direction", type=float, nargs=2, default=DIRECTION, metavar=("DX", "DY"))
    ap.add_argument("--amplitude", type=float, default=AMPLITUDE, help="[m] (default 0.5)")
    ap.add_argument("--line", type=float, nargs=4, metavar=("AX", "AY", "BX", "BY"),
                    help="[m] once from A to B at constant --speed, then remove it and exit")
    ap.add_argument("--speed", type=float, default=SPEED,
                    help="peak speed [m/s] (default 0.08); with --line, the constant speed")
    ap.add_argument("--radius", type=float, default=RADIUS, help="body radius [m] (default 0.15)")
    ap.add_argument("--sphere", action="store_true", help="a SPHERE marker instead of a CYLINDER")
    ap.add_argument("--id", type=int, default=1, help="marker id (ns 'moving')")
    ap.add_argument("--rate", type=float, default=20.0, help="updates per second (default 20)")
    ap.add_argument("--seconds", type=float, default=60.0,
                    help="then remove it and exit; 0: never (with --line: at B, or this if sooner)")
    ap.add_argument("--topic", default=a8.OBSTACLES, help="MarkerArray topic (default: obstacles)")
    return ap


def main(argv=None):
    ros_argv, argv = cli.split_ros_args(argv)
    args = build_parser().parse_args(argv)
    if not (args.rate > 0 and args.radius >= 0 and args.amplitude >= 0 and args.speed >= 0
            and math.hypot(*args.direction) > 0):
        raise SystemExit("arm8r-moving-obstacle: --rate > 0, --radius, --amplitude, --speed >= 0 "
                         "and a non-zero --direction")
    if args.line and not (all(math.isfinite(v) for v in args.line) and args.speed > 0):
        raise SystemExit("arm8r-moving-obstacle: --line needs finite coordinates and --speed > 0")
    return cli.run(lambda: MovingObstacle(args), ros_argv)
