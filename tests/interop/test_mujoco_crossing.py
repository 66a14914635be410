"""Issue 15 on a physical arm: discs crossing the MuJoCo-simulated arm (launch_scripts/
mujoco_arm.py) while the real node drives it in external mode, once per controller on the
node's defaults (config/external_mujoco.yaml and config/joint_limits.yaml layered on
them, `controller` set per run; a further params file from $ARM8R_EXTRA_PARAMS goes last,
to try settings without editing the test).

What must hold, per run:
- MuJoCo reports no contact between any link and any disc (its own contact list, every
  1 ms physics step), and its own distance from each disc to the nearest link stays above
  zero (mj_geomDistance, every step: a second view of the same, which once caught the
  contact list missing overlaps deeper than 0.1 m from a disc's centre);
- the tool reaches the goal (config/default.yaml's (3, 1), within 10 mm, from the arm's
  own joint_states) within GOAL_WAIT after the last crossing, or if it does not, the
  node's last /diagnostics status is WARN or ERROR: an arm that stays away says so;
- no /diagnostics status at level OK is stamped inside a span in which MuJoCo has a link
  touching a disc (both on this host's wall clock).

The crossings, in sequence in one run (each disc starts when the previous one is gone;
launch_scripts/moving_obstacle.py --line: constant velocity from A to B, then removed).
They were chosen from the geometry of the start pose, the straight start-to-goal path and
the arm's goal region (the arm's nominal motion, measured without discs, swings its
outer links up and right over (0, 3.7) to reach the goal in 12-17 s), not from any
controller's run, and not changed after measuring:

1. "middle links": r 0.3 m (the issue's MuJoCo disc), 0.25 m/s, from (0.5, 4.5) down-left
   to (-2.8, 1.2), starting with the arm. Its line (x - y = -4, 2.8 m from the base) runs
   through joint 5 of the start pose (-2, 2), between the middle links, and across the
   region the outer links sweep on their way to the goal; it meets that sweep head on at
   about 6 s. Avoidable: the goal pose lies wholly on the base's side of the line (1.4 m
   and more from it), so the arm can get its outer links across the line down-left of the
   disc (joint 5 is reached only after 14 s) or hold back until the disc has passed.
2. "tool's path": r 0.15 m, 0.25 m/s, straight down x = 2 from (2, 4.2) to (2, -0.8):
   across the straight start-to-goal line at (2, 1.67), the tool's last metre to the
   goal, and through the goal pose's outer links. The goal (x = 3) is beyond the line:
   the arm must leave it, keep every link at x < 1.8 while the disc passes, and come back.
3. "base region": r 0.25 m, 0.2 m/s, up-right along y = x + 1.2 from (-2, -0.8) to (2, 3.2):
   0.85 m from the base at its closest, across links 1-3 of the start pose and links 2-5
   of the goal pose, where joint 1's acceleration limit (0.31 rad/s²) makes evasion
   slowest. The goal stays reachable on the base's side of the line (it is 2.3 m from it):
   the redundant arm can hold the goal with a pose below the line.
A disc must appear away from the arm (SPAWN_CLEARANCE from every link, else the run says
the test's geometry is wrong, not the node).

No timing asserts beyond generous waits. Each run prints (and writes to crossing.json in
its tmp dir) per crossing: MuJoCo's contacts (events, time, deepest), MuJoCo's and the
node's smallest clearance (the node's from /diagnostics, sampled once a second), and the
final status, goal and run time.
"""

import json
import math
import os
import signal
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml
from conftest import REPO, Harness, a8, await_mujoco_arm, kill_running, start_tool

pytest.importorskip("mujoco")

PARAMS = REPO / "config" / "external_mujoco.yaml"
JOINT_LIMITS = REPO / "config" / "joint_limits.yaml"
SETTINGS = yaml.safe_load(PARAMS.read_text())["arm8r"]["ros__parameters"]
DEFAULTS = yaml.safe_load((REPO / "config" / "default.yaml").read_text())["arm8r"]["ros__parameters"]
GOAL = DEFAULTS["goal"]
EPS = 0.01  # m: "goal reached" (as tests/interop/test_mujoco.py)
LINK_RADIUS = 0.025  # m: half the URDF's 0.05 m link boxes
GOAL_WAIT = 60.0  # s after the last crossing (the arm needs 12-17 s from the start pose)
SPAWN_CLEARANCE = 0.5  # m: 2 s at 0.25 m/s between a disc's appearance and any link
DISC_RATE = 50.0  # Hz: the discs' publication rate
OK, WARN = 0, 1  # diagnostic_msgs/DiagnosticStatus levels
CONTROLLERS = ["tprr", "tprr_sr", "apf", "qp"]


@dataclass(frozen=True)
class Crossing:
    name: str
    a: tuple
    b: tuple
    speed: float  # m/s
    radius: float  # m

    def seconds(self):
        return math.dist(self.a, self.b) / self.speed


CROSSINGS = [
    Crossing("middle links", (0.5, 4.5), (-2.8, 1.2), 0.25, 0.3),
    Crossing("tool's path", (2.0, 4.2), (2.0, -0.8), 0.25, 0.15),
    Crossing("base region", (-2.0, -0.8), (2.0, 3.2), 0.2, 0.25),
]


def stamp(msg):
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def params_files(tmp_path, controller):
    own = tmp_path / "controller.yaml"
    own.write_text(f"arm8r:\n  ros__parameters:\n    controller: {controller}\n")
    files = [PARAMS, JOINT_LIMITS, own]
    extra = os.environ.get("ARM8R_EXTRA_PARAMS")
    if extra:
        assert Path(extra).is_file(), f"ARM8R_EXTRA_PARAMS={extra}: no such file"
        files.append(Path(extra))
    return files


def smallest(seen, key):
    """The smallest finite value of diagnostics key `key` over `seen` (None if none: the
    node writes "none" without obstacles)."""
    values = []
    for _, _, kv in seen:
        try:
            values.append(float(kv.get(key, "none")))
        except ValueError:
            pass
    values = [v for v in values if math.isfinite(v)]
    return min(values) if values else None


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_discs_crossing_the_mujoco_arm_touch_nothing_and_the_goal_is_reached_or_the_status_says_why(
    arm8r_bin, tmp_path, controller
):
    t_begin = time.monotonic()
    files = params_files(tmp_path, controller)
    args = ["node"] + [a for f in files for a in ("--params-file", str(f))]
    h = Harness(arm8r_bin, tmp_path, args=args)
    summary, log = tmp_path / "mujoco.json", tmp_path / "mujoco_arm.log"
    arm = start_tool(h.lease.id, "mujoco_arm", "--summary", summary, log=log)
    disc = None
    runs = []  # per crossing: name, wall-clock window, spawn clearance
    reached_at = None
    try:
        ros = h.ros
        js, cmd, diag = await_mujoco_arm(h, arm, log, SETTINGS["command_topic"], 100)
        cmd.clear()
        t_start = time.time()

        def pose():
            q = h.arm.positions(js.last())
            js.items = js.items[-1:]  # keep memory flat over a long run
            return h.arm.fk(q)

        def error():
            x, y = pose()[-1]
            return math.hypot(x - GOAL[0], y - GOAL[1])

        for k, c in enumerate(CROSSINGS, start=1):
            spawn = a8.arm_distance(pose(), c.a) - c.radius - LINK_RADIUS
            disc_log = tmp_path / f"disc{k}.log"
            disc = start_tool(h.lease.id, "moving_obstacle", "--line", *c.a, *c.b, "--speed", c.speed,
                              "--radius", c.radius, "--id", k, "--rate", DISC_RATE, "--seconds", 0,
                              log=disc_log)
            t0 = time.time()
            ros.wait_until(lambda: disc.poll() is not None, c.seconds() + 30, f"crossing {k} ({c.name}) to end")
            assert disc.returncode == 0, disc_log.read_text()
            runs.append({"crossing": c.name, "t0": t0, "t1": time.time(), "spawn_clearance_m": spawn})
            ros.spin(0.5)  # the DELETE reaches both sides
        t_crossed = time.time()

        def reached():
            return bool(js.items) and error() < EPS

        end = time.monotonic() + GOAL_WAIT
        while time.monotonic() < end and not reached():
            ros.spin(0.05)
        if reached():
            reached_at = time.time()
        ros.spin(1.5)  # one more diagnostics window
        final = h.diag(diag)
        final_error = error() if js.items else math.inf
        arm.send_signal(signal.SIGINT)
        assert arm.wait(60) == 0, log.read_text()
    finally:
        kill_running(arm, disc)
        rc, _ = h.close()
    assert rc == 0, h.node.stderr()[-2000:]
    s = json.loads(summary.read_text())
    contacts = s["contacts"]

    # Per crossing: MuJoCo's figures for its disc, the node's smallest clearance while it
    # was out, the statuses stamped inside MuJoCo's contact spans.
    dt = s["config"]["timestep_s"]
    statuses = [(stamp(m), a8.diag_values(m)) for m in diag.msgs]
    statuses = [(t, v) for t, v in statuses if v is not None]
    dishonest = []
    for k, r in enumerate(runs, start=1):
        key = f"moving/{k}"
        per = contacts["per_obstacle"].get(key, {"events": 0, "steps": 0, "deepest_m": 0.0, "spans_wall": []})
        seen = [v for t, v in statuses if r["t0"] <= t <= r["t1"] + 1.0]
        r.update({
            "mirrored": key in s["obstacles_seen"],
            "node_saw_it": any(int(v[2].get("obstacles", "0")) > 0 for v in seen),
            "contact_events": per["events"],
            "contact_time_s": per["steps"] * dt,  # physics steps with a contact listed
            # first to last contact (MuJoCo lists a deep overlap intermittently: the steps
            # above can be far fewer than the time a link spends inside a disc)
            "contact_first_last_s": [per["first_s"], per["last_s"]] if per["events"] else None,
            "deepest_mm": 1000 * per["deepest_m"],
            "mujoco_min_clearance_m": contacts["min_clearance_m"].get(key),
            "node_min_clearance_m": smallest(seen, "min_clearance"),
            "node_min_swept_clearance_m": smallest(seen, "min_swept_clearance"),
            "statuses": sorted({(v[0], v[2].get("status", v[1])) for v in seen}),
        })
        for a, b in per["spans_wall"]:
            dishonest += [(key, round(t - t_start, 2), v[1]) for t, v in statuses if a <= t <= b and v[0] == OK]
        r["t0"], r["t1"] = round(r["t0"] - t_start, 2), round(r["t1"] - t_start, 2)
    report = {
        "controller": controller,
        "extra_params": os.environ.get("ARM8R_EXTRA_PARAMS"),
        "crossings": runs,
        "contacts": {k: contacts[k] for k in ("events", "time_in_contact_s", "deepest_penetration_m")},
        "goal_reached_s_after_last_crossing": None if reached_at is None else round(reached_at - t_crossed, 2),
        "final_error_m": final_error,
        "final_status": None if final is None else {"level": final[0], "message": final[1],
                                                    "status": final[2].get("status")},
        "ok_statuses_while_touching": dishonest,
        "lost_sim_time_s": s["lost_sim_time_s"],
        "run_time_s": round(time.monotonic() - t_begin, 1),
    }
    (tmp_path / "crossing.json").write_text(json.dumps(report, indent=1))
    print("\n" + json.dumps(report, indent=1))

    # The test's own geometry first: every disc appeared clear of the arm, and both sides
    # had it.
    for r in runs:
        assert r["spawn_clearance_m"] >= SPAWN_CLEARANCE, f"disc appeared on the arm (test geometry): {r}"
        assert r["mirrored"] and r["node_saw_it"], f"disc not seen by MuJoCo or the node: {r}"
    problems = []
    if contacts["events"]:
        problems.append(f"MuJoCo contacts: {report['contacts']}, per crossing "
                        + str([(r["crossing"], r["contact_events"], r["deepest_mm"]) for r in runs]))
    overlaps = [(r["crossing"], r["mujoco_min_clearance_m"]) for r in runs if not r["mujoco_min_clearance_m"] > 0.0]
    if overlaps:
        problems.append(f"MuJoCo's distance from a disc to the nearest link reached zero: {overlaps}")
    if dishonest:
        problems.append(f"status at OK level while MuJoCo had a link touching a disc: {dishonest}")
    if reached_at is None and (final is None or final[0] < WARN):
        problems.append(f"goal not reached within {GOAL_WAIT} s of the last crossing (error "
                        f"{final_error:.3f} m) and the status says {final}")
    if problems and s["lost_sim_time_s"] > 0.5:
        # The simulation gave time up to a stalled host: the arm stood still in MuJoCo
        # while the discs (wall-clock driven) moved on. Still a failure, but say so.
        problems.append(f"note: MuJoCo lost {s['lost_sim_time_s']:.2f} s to stalls of this host")
    assert not problems, "; ".join(problems)
