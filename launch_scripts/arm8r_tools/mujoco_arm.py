"""The arm of urdf/arm8r.urdf simulated in MuJoCo, as the arm a ros2_control user has:
the arm8r node in ``mode: external`` drives it.

    arm8r-mujoco-arm                                  # real time, until Ctrl-C
    arm8r-mujoco-arm --duration 30 --summary out/mujoco.json --plot out/mujoco.png \\
        --render out/mujoco_final.png --video out/mujoco.gif

- subscribes to the velocity command topic (std_msgs/Float64MultiArray, URDF joint order,
  ``--command-topic``, the node's ``command_topic``) and tracks it with one MuJoCo
  velocity actuator per joint (gain kv, torque clamped to the URDF's ``effort``, command
  clamped to its ``velocity`` limit); the last command stays in force: stopping on a stale
  state is the node's job, as with a real forward_velocity_controller;
- publishes ``joint_states`` (sensor_msgs/JointState: position, velocity, effort,
  stamped) at ``--rate`` Hz (500 by default);
- mirrors ``obstacles`` (visualization_msgs/MarkerArray: SPHERE/CYLINDER, ADD/MODIFY,
  DELETE, DELETEALL; radius scale.x/2; keyed by (ns, id)) as mocap bodies that push on
  the arm like rigid objects, and reports MuJoCo's own contacts between arm links and
  obstacles (count, deepest penetration, per obstacle) and its own clearance (the smallest
  distance from each obstacle to the nearest link), with peak joint accelerations (per
  physics step, over 100 ms, and against what the URDF's efforts permit) and torques,
  printed and written as JSON at exit (``--summary``); configured obstacles (the node's ``obstacles`` parameter) and
  ``/obstacle`` points are not mirrored: send obstacles on ``obstacles``;
- reads the node's goal from /diagnostics to report the time to reach it.

``--speed 1`` (default) ties simulated time to wall time; ``--speed 0`` steps as fast as
it can and publishes /clock (for a node with use_sim_time); other values scale time.
docs/mujoco.md says which gains, rates and damping were chosen and why.
"""

import json
import math
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering without a display

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

from . import base, cli  # noqa: E402
from . import common as a8  # noqa: E402

REPO_URDF = os.path.join(os.path.dirname(__file__), "..", "..", "urdf", "arm8r.urdf")
STUDY_START = [math.radians(d) for d in (90, 90, -90, 90, -90, 90, -90, 0)]
MAX_CATCH_UP = 0.1  # s of simulated time made up at once after a late tick; more is lost


class MujocoArm(base.ToolNode):
    def __init__(self, args, sim):
        super().__init__("arm8r_mujoco_arm")
        from . import mujoco_record

        self.args, self.sim = args, sim
        if args.speed == 1.0:  # simulated time runs with the wall clock: contact spans on it too
            sim.judge.clock = time.time
        self.names = [j.name for j in sim.joints]
        self.rec = mujoco_record.Recording(sim, video_fps=args.video_fps if args.video else 0)
        self.js_pub = self.create_publisher(JointState, a8.JOINT_STATES, 10)
        self.clock_pub = self.create_publisher(Clock, "/clock", 10) if args.speed != 1.0 else None
        self.create_subscription(Float64MultiArray, args.command_topic, self.on_command, 10)
        self.create_subscription(MarkerArray, a8.OBSTACLES, self.on_obstacles, 10)
        self.create_subscription(DiagnosticArray, a8.DIAGNOSTICS, self.on_diag, 10)
        self.commands = self.rejected = self.published = self.lost_steps = 0
        self.warned = {}
        self.wall0 = time.monotonic()
        self.steps_per_tick = max(1, round(1.0 / (args.rate * sim.model.opt.timestep)))
        period = 1.0 / args.rate if args.speed == 0 else 1.0 / (args.rate * args.speed)
        self.create_timer(1e-4 if args.speed == 0 else period, self.tick)
        self.say(f"{len(self.names)} joints, kv {', '.join(f'{k:.4g}' for k in sim.kv)} N·m·s/rad, "
                 f"physics {sim.model.opt.timestep * 1e3:g} ms, joint_states at {args.rate:g} Hz; "
                 f"commands on {args.command_topic}")

    # -- inputs ---------------------------------------------------------------------
    def warn_once_a_second(self, what, text):
        now = time.monotonic()
        if now - self.warned.get(what, -10.0) >= 1.0:
            self.warned[what] = now
            self.get_logger().warning(text)

    def on_command(self, msg):
        data = list(msg.data)
        if len(data) != len(self.names) or not all(math.isfinite(v) for v in data):
            self.rejected += 1
            self.warn_once_a_second("cmd", f"{self.args.command_topic}: {len(data)} values (want "
                                    f"{len(self.names)} finite ones); command ignored")
            return
        self.commands += 1
        self.sim.command(data)
        self.rec.command(self.sim.time, data)

    def on_obstacles(self, msg):
        for m in msg.markers:
            key = (m.ns, m.id)
            frame = m.header.frame_id.lstrip("/")
            if frame not in ("", a8.BASE_FRAME):
                self.warn_once_a_second("frame", f"obstacles: frame_id {m.header.frame_id!r} ignored")
                continue
            if m.action == a8.DELETEALL:
                self.sim.remove_obstacles(lambda k, ns=m.ns: ns == "" or k[0] == ns)
            elif m.action == a8.DELETE:
                self.sim.remove_obstacles(lambda k, key=key: k == key)
            elif m.action == a8.ADD and m.type in (a8.SPHERE, a8.CYLINDER):
                x, y, r = m.pose.position.x, m.pose.position.y, m.scale.x / 2
                if not all(math.isfinite(v) for v in (x, y, r)) or r < 0:
                    continue
                if not self.sim.set_obstacle(key, x, y, r, m.type == a8.CYLINDER):
                    self.warn_once_a_second("pool", f"obstacles: more than {self.sim.config.max_obstacles}; "
                                            f"({m.ns}, {m.id}) not mirrored (--max-obstacles)")

    def on_diag(self, msg):
        v = a8.diag_values(msg)
        if v and "goal" in v[2]:
            try:
                goal = tuple(float(x) for x in v[2]["goal"].split())
            except ValueError:
                return
            self.rec.goal(self.sim.time, goal)
            self.sim.set_goal_marker(goal)

    # -- the loop -------------------------------------------------------------------
    def tick(self):
        sim, args = self.sim, self.args
        if args.speed == 0:
            sim.step(self.steps_per_tick)
        else:
            due = int((time.monotonic() - self.wall0) * args.speed / sim.model.opt.timestep)
            behind = due - sim.steps
            cap = int(MAX_CATCH_UP / sim.model.opt.timestep)
            if behind > cap:  # a long stall (a loaded machine): give the time up
                self.lost_steps += behind - cap
                self.wall0 += (behind - cap) * sim.model.opt.timestep / args.speed
                behind = cap
            if behind <= 0:
                return
            sim.step(behind)
        self.publish()
        self.rec.sample()
        if args.duration and sim.time >= args.duration:
            self.complete(0)

    def publish(self):
        sim = self.sim
        m = JointState()
        if self.clock_pub is not None:
            sec = int(sim.time)
            m.header.stamp.sec, m.header.stamp.nanosec = sec, int((sim.time - sec) * 1e9)
            self.clock_pub.publish(Clock(clock=m.header.stamp))
        else:
            m.header.stamp = self.get_clock().now().to_msg()
        m.header.frame_id = ""
        m.name = self.names
        m.position = sim.positions().tolist()
        m.velocity = sim.velocities().tolist()
        m.effort = sim.efforts().tolist()
        self.js_pub.publish(m)
        self.published += 1

    # -- the end --------------------------------------------------------------------
    def finish(self):
        from . import mujoco_record

        wall = time.monotonic() - self.wall0
        s = mujoco_record.summary(self, wall)
        print(mujoco_record.text(s), flush=True)
        a = self.args
        if a.summary:
            os.makedirs(os.path.dirname(os.path.abspath(a.summary)) or ".", exist_ok=True)
            with open(a.summary, "w") as f:
                json.dump(s, f, indent=2)
            self.say(f"summary written to {a.summary}")
        if a.plot:
            mujoco_record.plot(self.rec, a.urdf, a.plot)
            self.say(f"plot saved to {a.plot}")
        if a.render or a.video:
            ok, why = mujoco_record.render(self.rec, a.render, a.video, progress=self.say)
            if ok:
                self.say(f"rendered {' and '.join(p for p in (a.render, a.video) if p)}")
            else:
                self.complain(f"offscreen rendering unavailable ({why}); see --plot for a matplotlib picture")
                if not a.plot:
                    out = os.path.splitext(a.render or a.video)[0] + "_plot.png"
                    mujoco_record.plot(self.rec, a.urdf, out)
                    self.say(f"plot saved to {out} instead")
        self.exit_code = 0


def build_parser():
    ap = cli.parser(__doc__, prog="arm8r-mujoco-arm")
    ap.add_argument("--urdf", default=os.path.normpath(REPO_URDF), help="the arm's URDF")
    ap.add_argument("--rate", type=float, default=500.0, help="joint_states rate [Hz] (default 500)")
    ap.add_argument("--timestep", type=float, default=0.001, help="physics step [s] (default 0.001)")
    ap.add_argument("--kv", type=float, default=None,
                    help="velocity gain of every joint [N·m·s/rad]; default: per joint, "
                         "M_jj(stretched)/tau")
    ap.add_argument("--tau", type=float, default=0.02,
                    help="velocity loop time constant when kv is derived [s] (default 0.02)")
    ap.add_argument("--damping", type=float, default=None,
                    help="joint viscous friction [N·m·s/rad]; default: the URDF's <dynamics>")
    ap.add_argument("--armature", type=float, default=0.0, help="reflected rotor inertia per joint [kg·m²]")
    ap.add_argument("--initial-positions", type=float, nargs="+", default=STUDY_START, metavar="Q",
                    help="start pose [rad], URDF joint order (default: the node's initial_positions)")
    ap.add_argument("--duration", type=float, default=0.0, help="stop after this much simulated time [s]; 0: never")
    ap.add_argument("--speed", type=float, default=1.0,
                    help="simulated seconds per wall second; 0: as fast as possible, with /clock")
    ap.add_argument("--command-topic", default=a8.COMMANDS, help=f"velocity commands (default {a8.COMMANDS})")
    ap.add_argument("--max-obstacles", type=int, default=16, help="obstacle bodies available (default 16)")
    ap.add_argument("--spheres-as-discs", action="store_true",
                    help="mirror SPHERE markers as cylinders, the node's disc model")
    ap.add_argument("--summary", help="write the run's figures (rates, contacts, goal) as JSON here")
    ap.add_argument("--plot", help="save joint traces and arm poses (matplotlib PNG) here")
    ap.add_argument("--render", help="save a MuJoCo rendering of the final state (PNG) here")
    ap.add_argument("--video", help="save a MuJoCo rendering of the run (GIF) here")
    ap.add_argument("--video-fps", type=float, default=10.0, help="frames per simulated second of --video")
    return ap


def main(argv=None):
    ros_argv, argv = cli.split_ros_args(argv)
    args = build_parser().parse_args(argv)
    if args.rate <= 0 or args.timestep <= 0 or args.speed < 0 or args.tau <= 0:
        raise SystemExit("arm8r-mujoco-arm: --rate, --timestep and --tau must be > 0, --speed >= 0")
    from .mujoco_sim import Sim, SimConfig

    config = SimConfig(timestep=args.timestep, tau=args.tau, kv=args.kv, damping=args.damping,
                       armature=args.armature, max_obstacles=args.max_obstacles,
                       spheres_as_discs=args.spheres_as_discs)
    try:
        sim = Sim.load(args.urdf, config, args.initial_positions)
    except (ValueError, OSError) as e:
        raise SystemExit(f"arm8r-mujoco-arm: {e}")
    return cli.run(lambda: MujocoArm(args, sim), ros_argv)
