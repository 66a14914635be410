"""Records the arm8r node for N seconds and saves a PNG: arm poses, end-effector path,
obstacles and goal on the left; clearance to the nearest obstacle over time on the right.

    arm8r-record-plot --seconds 20 --out out/run.png

Reads /robot_description (URDF: link lengths), /joint_states (poses) and /closest_point
(obstacles, influence circles and goal as the node sees them). The arm view is clipped
to the arm's reach plus a margin; a goal outside it is an arrow at the edge.
"""

import os
import time

from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from . import base, cli, plot
from . import common as a8


class Recorder(base.ToolNode):
    """Collects the node's output for `seconds` from its first JointState."""

    def __init__(self, args):
        super().__init__("arm8r_record_plot")
        self.args = args
        self.arm = None
        self.js, self.markers = [], []
        self.create_subscription(String, a8.ROBOT_DESCRIPTION, self.on_description, a8.latched_qos())
        self.create_subscription(JointState, a8.JOINT_STATES, self.on_joint_state, 50)
        self.create_subscription(MarkerArray, a8.CLOSEST_POINT, self.on_markers, 10)
        self.created = time.monotonic()
        self.first = None
        self.create_timer(0.1, self.tick)

    def on_description(self, msg):
        self.arm = a8.Arm.from_urdf(msg.data)

    def on_joint_state(self, msg):
        now = time.monotonic()
        if self.first is None:
            self.first = now
            print(f"recording {self.args.seconds:g} s ...", flush=True)
        self.js.append((now, msg))

    def on_markers(self, msg):
        self.markers.append((time.monotonic(), msg))

    def tick(self):
        now = time.monotonic()
        if self.first is None and now - self.created > self.args.wait:
            self.complete(1)  # nothing came: finish() says so
        elif self.first is not None and now - self.first >= self.args.seconds:
            self.complete(0)

    def finish(self):
        if self.arm is None or not self.js:
            self.complain("nothing received (is the node running, same ROS_DOMAIN_ID?)")
            self.exit_code = 1
            return
        try:
            samples = [(t, self.arm.positions(m)) for t, m in self.js]
        except KeyError as e:
            self.complain(f"/joint_states lacks joint {e} of the URDF")
            self.exit_code = 1
            return
        clear = save_figure(self.arm, samples, self.markers, self.args.out, self.args.poses)
        self.say(f"saved {self.args.out}" + (f" (min clearance {min(clear):.3f} m)" if clear else ""))
        self.exit_code = 0


def marker_track(markers, t0):
    """From /closest_point MarkerArrays: [(t, {id: (x, y, r)})], the goals seen, and the
    influence circles of the last message."""
    track, goals = [], []
    for t, ma in markers:
        obs = {}
        for m in ma.markers:
            if m.action != a8.ADD:
                continue
            if m.ns == "obstacle":
                r = 0.0 if m.text == "point" else m.scale.x / 2
                obs[m.id] = (m.pose.position.x, m.pose.position.y, r)
            elif m.ns == "goal":
                goals.append((m.pose.position.x, m.pose.position.y))
        track.append((t - t0, obs))
    influence = []
    if markers:
        influence = [[(p.x, p.y) for p in m.points] for m in markers[-1][1].markers
                     if m.ns == "influence" and m.action == a8.ADD]
    return track, goals, influence


def save_figure(arm, samples, markers, out, npose=12):
    """Draws and saves the run; returns the clearance series (empty without obstacles)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t0 = samples[0][0]
    samples = [(t - t0, q) for t, q in samples]
    track, goals, influence = marker_track(markers, t0)

    def obstacles_at(t):
        best = {}
        for tt, obs in track:
            if tt <= t:
                best = obs
        return list(best.values())

    seen = {}
    for _, obs in track:
        for ident, (x, y, r) in obs.items():
            seen[(ident, round(x, 2), round(y, 2))] = (x, y, r)
    times, clear = plot.clearance_series(arm, samples, obstacles_at)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 6))
    plot.draw_arm_view(ax, arm, [arm.fk(q) for _, q in samples], list(seen.values()), goals, influence,
                       npose=npose, title=f"arm8r: {len(samples)} joint states over {samples[-1][0]:.1f} s")
    if times:
        bx.plot(times, clear, "b-")
        bx.axhline(0.0, color="r", lw=0.8)
        bx.set_title(f"clearance to the nearest obstacle (min {min(clear):.3f} m)")
    else:
        bx.set_title("no obstacles seen")
    bx.set_xlabel("t [s]")
    bx.set_ylabel("clearance [m]")
    bx.grid(True, alpha=0.3)
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return clear


def main(argv=None):
    ros_argv, argv = cli.split_ros_args(argv)
    ap = cli.parser(__doc__, prog="arm8r-record-plot")
    ap.add_argument("--seconds", type=float, default=10.0, help="record this long [s]")
    ap.add_argument("--out", default="out/arm8r_run.png")
    ap.add_argument("--poses", type=int, default=12, help="arm poses drawn")
    ap.add_argument("--wait", type=float, default=15.0, help="give up after this long without data [s]")
    args = ap.parse_args(argv)
    return cli.run(lambda: Recorder(args), ros_argv)
