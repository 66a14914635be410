"""The control loop's missed ticks with the live view watched and not, in one run: the
release node at `--rate` Hz with `foxglove.port` on, rounds of phases interleaved:
  none    - no WebSocket client (the live view idle: no frame is built),
  client  - a Foxglove client subscribed to every channel, reading,
  stalled - that client plus one subscribed to everything that never reads.
Per /diagnostics window (1 s) it keeps missed_ticks, rate_achieved_hz, tick_time_us_max
and foxglove_dropped; the first window after a change of phase is left out (it straddles
the two). A benchmark, not a test: it prints figures. Run it with launch_scripts/bench_live.sh.
"""

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "launch_scripts"))

from arm8r_tools import common as a8  # noqa: E402
from arm8r_tools.foxglove_ws import FoxgloveClient  # noqa: E402

import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PointStamped  # noqa: E402

TOPICS = ["/scene", "/tf", "/joint_states", "/status", "/arm8r/view", "/robot_description"]
GOALS = [(3.0, 1.0), (-2.0, 4.0)]


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=str(REPO / "target" / "release" / "arm8r"))
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=8.0, help="per phase")
    ap.add_argument("--json", help="write the per-window records here")
    a = ap.parse_args()

    port = free_port()
    work = Path(tempfile.mkdtemp(prefix="arm8r-live-bench-"))
    params = work / "params.yaml"
    params.write_text(f"arm8r:\n  ros__parameters:\n    rate_hz: {a.rate}\n    foxglove.port: {port}\n")
    env = dict(os.environ, RUST_LOG="warn")
    node = subprocess.Popen([a.bin, "node", "--params-file", str(params)], env=env,
                            stdout=subprocess.DEVNULL, stderr=open(work / "node.stderr", "w"))
    rclpy.init()
    ros = rclpy.create_node("arm8r_live_bench")
    windows = []
    ros.create_subscription(DiagnosticArray, "/diagnostics", lambda m: windows.append((time.monotonic(), a8.diag_values(m)[2])), 10)
    goal_pub = ros.create_publisher(PointStamped, "/goal", 10)

    def spin(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(ros, timeout_sec=0.01)

    spin(3.0)  # discovery, first windows
    records = []
    k = 0
    try:
        for r in range(a.rounds):
            for phase in ["none", "client", "stalled"]:
                goal_pub.publish(a8.point_stamped(*GOALS[k % 2]))  # keep the arm moving
                k += 1
                clients = []
                if phase in ("client", "stalled"):
                    c = FoxgloveClient(f"ws://127.0.0.1:{port}")
                    c.wait_channels(TOPICS)
                    c.subscribe(TOPICS)
                    clients.append(c)
                if phase == "stalled":
                    s = FoxgloveClient(f"ws://127.0.0.1:{port}", read=False)
                    ids = {t: ch["id"] for t, ch in clients[0].by_topic().items()}
                    s.ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": i + 1, "channelId": ids[t]} for i, t in enumerate(TOPICS)]}))
                    clients.append(s)
                t0 = time.monotonic()
                spin(a.seconds)
                t1 = time.monotonic()
                got = [kv for (t, kv) in windows if t0 + 1.2 <= t <= t1]
                js = 0.0
                if clients:
                    js = sum(t0 <= arr < t1 for arr, _, _ in clients[0].received("/joint_states")) / (t1 - t0)
                for c in clients:
                    c.close()
                for kv in got:
                    records.append({
                        "round": r, "phase": phase,
                        "missed_ticks": int(kv["missed_ticks"]),
                        "rate_achieved_hz": float(kv["rate_achieved_hz"]),
                        "tick_time_us_max": float(kv["tick_time_us_max"]),
                        "foxglove_dropped": int(kv.get("foxglove_dropped", "0")),
                        "foxglove_clients": int(kv.get("foxglove_clients", "0")),
                        "client_joint_states_hz": round(js, 1),
                    })
                spin(1.5)  # let the clients' disconnection settle before the next phase
    finally:
        ros.destroy_node()
        rclpy.shutdown()
        node.terminate()
        node.wait(5)

    print(f"node at {a.rate:g} Hz, live view on port {port}; {a.rounds} rounds x {a.seconds:g} s per phase")
    print(f"{'phase':8} {'windows':>7} {'missed':>7} {'per window':<40} {'rate Hz':>8} {'tick max us':>11} {'ws js Hz':>8}")
    for phase in ["none", "client", "stalled"]:
        rs = [x for x in records if x["phase"] == phase]
        if not rs:
            continue
        missed = [x["missed_ticks"] for x in rs]
        rate = sum(x["rate_achieved_hz"] for x in rs) / len(rs)
        tmax = max(x["tick_time_us_max"] for x in rs)
        js = sorted({x["client_joint_states_hz"] for x in rs})
        print(f"{phase:8} {len(rs):7} {sum(missed):7} {str(missed):<40} {rate:8.1f} {tmax:11.1f} {str(js):>8}")
    dropped = max((x["foxglove_dropped"] for x in records), default=0)
    print(f"foxglove_dropped at the end: {dropped} frames")
    if a.json:
        Path(a.json).write_text(json.dumps(records, indent=1))


if __name__ == "__main__":
    main()
