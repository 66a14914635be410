"""Two (or `--namespaces ...`) arm8r nodes start together beside an rclpy (Fast DDS) participant that is already
on the domain: how often does the rclpy side never see one of them?

Not a test: a measurement (docs/dds-limits.md, section 10). Each run takes a fresh domain
state: it starts the rclpy participant, waits `--peer-first` seconds, starts /left and
/right (`--stagger` seconds apart; with `--nodes-first` the rclpy side starts only once
both nodes are up), and waits up to `--wait` seconds for each node's
latched /NS/robot_description. It prints one line a run (seconds from the nodes' start to
each description, or "never") and the count of runs in which some node was never seen.

    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_LOCALHOST_ONLY=1 \\
      .venv/bin/python tests/interop/peers/discovery_race.py --binary target/debug/arm8r \\
      --runs 20 --peer-first 0.2
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from conftest import REPO, DomainLease, NodeProcess, Ros, a8  # noqa: E402
from std_msgs.msg import String  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--binary", default=str(REPO / "target" / "debug" / "arm8r"))
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--peer-first", type=float, default=0.2,
                    help="seconds the rclpy participant exists before the nodes start")
    ap.add_argument("--namespaces", nargs="+", default=["left", "right"],
                    help="one node per namespace, all started together")
    ap.add_argument("--nodes-first", action="store_true",
                    help="start the rclpy participant only once both nodes log that they are up "
                         "(what tests/interop/test_namespaces.py does)")
    ap.add_argument("--stagger", type=float, default=0.0, help="seconds between the two nodes' starts")
    ap.add_argument("--wait", type=float, default=30.0, help="seconds to wait for each description")
    args = ap.parse_args()

    arm = a8.Arm.from_urdf((REPO / "urdf" / "arm8r.urdf").read_text())
    q0 = [0.3] * len(arm.joint_names)
    tool = arm.fk(q0)[-1]
    work = Path(tempfile.mkdtemp(prefix="arm8r-race-"))
    params = work / "still.yaml"
    params.write_text(
        "/**:\n  ros__parameters:\n    obstacles: []\n"
        f"    initial_positions: {q0}\n    goal: [{tool[0]!r}, {tool[1]!r}]\n"
    )
    missed = 0
    for run in range(args.runs):
        lease = DomainLease()
        if not args.nodes_first:
            ros = Ros(lease.id, name="race_probe")
            time.sleep(args.peer_first)
        nodes = {}
        for ns in args.namespaces:
            nodes[ns] = NodeProcess(Path(args.binary), lease.id, work,
                                    args=["node", "--params-file", str(params),
                                          "--ros-args", "-r", f"__ns:=/{ns}"])
            time.sleep(args.stagger)
        t0 = time.monotonic()
        if args.nodes_first:
            for ns, n in nodes.items():
                n.wait_log(f"node /{ns}/arm8r up", timeout=args.wait)
            ros = Ros(lease.id, name="race_probe")
        seen = {}
        for ns, n in nodes.items():
            desc = ros.subscribe(String, f"/{ns}/robot_description", a8.latched_qos())
            end = t0 + args.wait
            while not desc.items and n.alive() and time.monotonic() < end:
                ros.executor.spin_once(timeout_sec=0.01)
            seen[ns] = f"{time.monotonic() - t0:.2f} s" if desc.items else "never"
        ros.close()
        for n in nodes.values():
            n.stop()
        lease.release()
        missed += "never" in seen.values()
        print(f"run {run}: domain {lease.id}, " + ", ".join(f"/{k} {v}" for k, v in seen.items()),
              flush=True)
    order = "nodes first" if args.nodes_first else f"peer first {args.peer_first:g} s"
    print(f"{missed} of {args.runs} runs: a node never seen within {args.wait:g} s "
          f"({order}, stagger {args.stagger:g} s)")


if __name__ == "__main__":
    main()
