#!/usr/bin/env python3
"""Benchmark (not a test) of the arm8r node as an rclpy subscriber sees it: achieved
JointState rate, inter-arrival jitter, stamp-to-callback latency, goal-to-reaction
latency, and the node's own loop figures and CPU use, at each requested rate.

    bash launch_scripts/bench_node.sh                 # builds release, 100 Hz and 1 kHz
    .venv/bin/python benches/node_rate.py --bin target/release/arm8r \\
        --rates 100 1000 --seconds 10 --trials 20

Jitter is the spread of the arrival intervals around the period (std and p99 of
|interval − period|); reaction latency is the time from publishing a goal (the arm at rest
at the previous one) to the first /joint_states whose velocity is non-zero, both measured
on the rclpy side's monotonic clock.
"""

import argparse
import json
import math
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(REPO, "launch_scripts"))
from arm8r_tools import common as a8  # noqa: E402

a8.loopback_defaults(domain_id=os.environ.get("ROS_DOMAIN_ID", 1 + os.getpid() % 100))
import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PointStamped  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

PARAMS = {
    "eps": 0.01,
    "obstacles": [],
    "goal": [3.0, 1.0],
    "tprr.vmax": 1.0,
    "tprr.vmin": 0.01,
    "tprr.eps_p": 0.01,
    "tprr.lambda_p": 20.0,
}


def pct(xs, p):
    s = sorted(xs)
    return s[min(len(s) - 1, int(round(p / 100 * (len(s) - 1))))]


def cpu_seconds(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def bench(binary, rate, seconds, trials, node, executor):
    params = dict(PARAMS, rate_hz=float(rate))
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
        f.write("arm8r:\n  ros__parameters:\n" + "".join(f"    {k}: {json.dumps(v)}\n" for k, v in params.items()))
        pfile = f.name
    env = dict(os.environ, RUST_LOG="warn")
    err = tempfile.TemporaryFile("w+")
    proc = subprocess.Popen([binary, "node", "--params-file", pfile], cwd=REPO, env=env,
                            stdout=subprocess.DEVNULL, stderr=err, text=True)
    js, diags = [], []
    sub = node.create_subscription(JointState, "/joint_states",
                                   lambda m: js.append((time.monotonic(), time.time(), m)), 1000)
    dsub = node.create_subscription(DiagnosticArray, "/diagnostics",
                                    lambda m: diags.append(a8.diag_values(m)), 10)
    pub = node.create_publisher(PointStamped, "/goal", 10)

    def spin(sec):
        end = time.monotonic() + sec
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.001)

    end = time.monotonic() + 15
    while (not js or pub.get_subscription_count() == 0) and time.monotonic() < end:
        spin(0.05)
    if not js:
        proc.kill()
        raise SystemExit(f"no /joint_states from {binary} (exit {proc.poll()}): {(err.seek(0), err.read())[1][-2000:]}")
    spin(2.0)  # settle (and reach the configured goal's neighbourhood)

    # 1. Rate, jitter, latency over `seconds`, and the node's CPU use.
    js.clear()
    diags.clear()
    c0, t0 = cpu_seconds(proc.pid), time.monotonic()
    spin(seconds)
    c1, t1 = cpu_seconds(proc.pid), time.monotonic()
    arrivals = [a for a, _, _ in js]
    period = 1.0 / rate
    intervals = [b - a for a, b in zip(arrivals, arrivals[1:])]
    dev = [abs(i - period) for i in intervals]
    lat = [w - (m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec) for _, w, m in js]
    node_kv = [d[2] for d in diags if d]
    res = {
        "rate_hz": rate,
        "received_hz": (len(arrivals) - 1) / (arrivals[-1] - arrivals[0]),
        "interval_std_ms": statistics.pstdev(intervals) * 1e3,
        "jitter_p99_ms": pct(dev, 99) * 1e3,
        "interval_max_ms": max(intervals) * 1e3,
        "latency_median_ms": statistics.median(lat) * 1e3,
        "latency_p99_ms": pct(lat, 99) * 1e3,
        "node_rate_hz": statistics.mean(float(k["rate_achieved_hz"]) for k in node_kv) if node_kv else float("nan"),
        "node_step_us_mean": statistics.mean(float(k["step_time_us_mean"]) for k in node_kv) if node_kv else float("nan"),
        "node_tick_us_max": max(float(k["tick_time_us_max"]) for k in node_kv) if node_kv else float("nan"),
        "node_publish_us_max": max(float(k.get("publish_us_max", "nan")) for k in node_kv) if node_kv else float("nan"),
        "node_dropped": sum(int(k["publish_dropped"]) for k in node_kv),
        "node_missed_ticks": sum(int(k.get("missed_ticks", 0)) for k in node_kv),
        "load_avg_1min": os.getloadavg()[0],
        "node_cpu_percent": 100 * (c1 - c0) / (t1 - t0),
    }

    # 2. Goal-to-reaction latency: at rest, send a goal 5 cm away; first moving state.
    reactions = []
    goals = [(3.0, 1.0), (3.05, 1.0)]
    for k in range(trials):
        # wait for rest: the last 5 states with zero velocity
        end = time.monotonic() + 5
        while time.monotonic() < end:
            spin(0.02)
            tail = js[-5:]
            if len(tail) == 5 and all(max(abs(v) for v in m.velocity) == 0.0 for _, _, m in tail):
                break
        else:
            continue
        n0 = len(js)
        t_pub = time.monotonic()
        pub.publish(a8.point_stamped(*goals[(k + 1) % 2]))
        end = t_pub + 2
        hit = None
        while hit is None and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.0005)
            for a, _, m in js[n0:]:
                if a >= t_pub and max(abs(v) for v in m.velocity) > 0.0:
                    hit = a
                    break
        if hit is not None:
            reactions.append(hit - t_pub)
    if reactions:
        res["reaction_median_ms"] = statistics.median(reactions) * 1e3
        res["reaction_p99_ms"] = pct(reactions, 99) * 1e3
        res["reaction_max_ms"] = max(reactions) * 1e3
        res["reaction_trials"] = len(reactions)
    node.destroy_subscription(sub)
    node.destroy_subscription(dsub)
    node.destroy_publisher(pub)
    proc.send_signal(signal.SIGINT)
    t_stop = time.monotonic()
    rc = proc.wait(5)
    res["exit_code"], res["exit_s"] = rc, time.monotonic() - t_stop
    os.unlink(pfile)
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(REPO, "target/release/arm8r"))
    ap.add_argument("--rates", type=float, nargs="+", default=[100, 1000])
    ap.add_argument("--seconds", type=float, default=10)
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--json", help="also write the figures here")
    a = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("arm8r_bench")
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    results = []
    for r in a.rates:
        res = bench(a.bin, r, a.seconds, a.trials, node, executor)
        results.append(res)
        print(f"\n== {r:g} Hz ({a.seconds:g} s, {res.get('reaction_trials', 0)} goal trials) ==")
        for k, v in res.items():
            print(f"  {k:20s} {v:.3f}" if isinstance(v, float) else f"  {k:20s} {v}")
    node.destroy_node()
    rclpy.shutdown()
    if a.json:
        with open(a.json, "w") as f:
            json.dump(results, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
