#!/usr/bin/env python3
"""Benchmark (not a test) of the arm8r node's timing as an rclpy subscriber sees it, next to
a bare loop on the same machine in the same run: JointState stamp periods (spread, tail,
longest), missed ticks, goal published -> first reacting JointState, dropped publishes and
the node's CPU use, at each requested rate.

    bash launch_scripts/bench_node.sh                 # builds both, 100 Hz and 1 kHz
    .venv/bin/python benches/node_rate.py --bin target/release/arm8r \\
        --bare target/bare_loop --rates 100 1000 --seconds 5 --rounds 4 --trials 40

The bare loop (benches/bare_loop.c) only sleeps to absolute deadlines with
clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) and stamps each wake-up with the wall
clock, as the node stamps its JointStates: its stamp periods are what this machine gives
any loop, so node/bare is what the node adds. Rounds alternate (bare, node, node, bare, ...)
so that the load of a shared machine falls on both alike; the load average is printed.

Reaction latency is the time from publishing a goal (the arm at rest at the previous one)
to the first /joint_states whose velocity is non-zero, both on the rclpy side's monotonic
clock: it includes DDS both ways, the wait for the next tick, and rclpy's own latency.
"""

import argparse
import json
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


def period_figures(periods_ns, rate):
    """Spread of stamp periods [ns] around the nominal period, in ms."""
    t = 1e9 / rate
    ms = [p * 1e-6 for p in periods_ns]
    return {
        "n": len(ms),
        "sd_ms": statistics.pstdev(ms),
        "dev_p99_ms": pct([abs(p - t * 1e-6) for p in ms], 99),
        "max_ms": max(ms),
    }


def cpu_seconds(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def start_bare(a, rate):
    return subprocess.Popen([a.bare, str(rate), str(a.seconds), str(a.spin_us), str(a.realtime_priority)],
                            stdout=subprocess.PIPE, text=True)


def bare_result(proc):
    out, _ = proc.communicate()
    if proc.returncode != 0:
        raise SystemExit(f"bare loop failed ({proc.returncode})")
    lines = out.split()
    return [int(x) for x in lines[:-2]], int(lines[-1])


def node_round(a, rate, trials, node, executor):
    params = dict(PARAMS, rate_hz=float(rate))
    if a.realtime_priority:
        params["realtime.priority"] = a.realtime_priority
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
        f.write("arm8r:\n  ros__parameters:\n" + "".join(f"    {k}: {json.dumps(v)}\n" for k, v in params.items()))
        pfile = f.name
    env = dict(os.environ, RUST_LOG="warn", ARM8R_SPIN_US=str(a.spin_us))
    err = tempfile.TemporaryFile("w+")
    proc = subprocess.Popen([a.bin, "node", "--params-file", pfile], cwd=REPO, env=env,
                            stdout=subprocess.DEVNULL, stderr=err, text=True)
    js, diags = [], []
    sub = node.create_subscription(JointState, "/joint_states", lambda m: js.append((time.monotonic(), m)), 1000)
    dsub = node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: diags.append(a8.diag_values(m)), 10)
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
        raise SystemExit(f"no /joint_states from {a.bin} (exit {proc.poll()}): {(err.seek(0), err.read())[1][-2000:]}")
    spin(1.5)  # settle (discovery done, the arm near the configured goal)

    # 1. Stamp periods over `seconds`, and the node's CPU use; the bare loop alongside,
    # over the same seconds, so it runs on the machine exactly as loaded as the node's.
    js.clear()
    diags.clear()
    c0, t0, s0 = cpu_seconds(proc.pid), time.monotonic(), sum(os.times()[:2])
    bare = start_bare(a, rate)
    spin(a.seconds)
    c1, t1, s1 = cpu_seconds(proc.pid), time.monotonic(), sum(os.times()[:2])
    res_bare = bare_result(bare)
    stamps = [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for _, m in js]
    periods = [b - s for s, b in zip(stamps, stamps[1:])]
    kv = [d[2] for d in diags if d]
    res = {
        "periods": periods,
        "missed": sum(int(k.get("missed_ticks", 0)) for k in kv),
        "cpu": 100 * (c1 - c0) / (t1 - t0),
        "rclpy_cpu": 100 * (s1 - s0) / (t1 - t0),
        "received_hz": (len(js) - 1) / (js[-1][0] - js[0][0]),
        "bare_periods": res_bare[0],
        "bare_missed": res_bare[1],
    }

    # 2. Goal-to-reaction latency: at rest, send a goal 5 cm away; first moving state.
    reactions = []
    goals = [(3.0, 1.0), (3.05, 1.0)]
    for k in range(trials):
        end = time.monotonic() + 5
        while time.monotonic() < end:
            spin(0.02)
            tail = js[-5:]
            if len(tail) == 5 and all(max(abs(v) for v in m.velocity) == 0.0 for _, m in tail):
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
            for t, m in js[n0:]:
                if t >= t_pub and max(abs(v) for v in m.velocity) > 0.0:
                    hit = t
                    break
        if hit is not None:
            reactions.append(hit - t_pub)
    spin(1.1)  # one more diagnostics window: the dropped count covers the trials too
    res["reactions"] = reactions
    kv = [d[2] for d in diags if d]
    # publish_dropped counts since start: the last value is the run's total.
    res["dropped"] = max((int(k["publish_dropped"]) for k in kv), default=-1)
    node.destroy_subscription(sub)
    node.destroy_subscription(dsub)
    node.destroy_publisher(pub)
    proc.send_signal(signal.SIGINT)
    res["exit_code"] = proc.wait(5)
    os.unlink(pfile)
    return res


def bench_rate(a, rate, node, executor):
    bare_periods, node_periods, reactions, along_periods = [], [], [], []
    bare_missed = node_missed = dropped = along_missed = 0
    cpu, loads, received, rclpy_cpu = [], [], [], []
    per_round = -(-a.trials // a.rounds)
    for r in range(a.rounds):
        order = ("bare", "node") if r % 2 == 0 else ("node", "bare")
        for what in order:
            loads.append(os.getloadavg()[0])
            if what == "bare":
                p, m = bare_result(start_bare(a, rate))
                bare_periods += p
                bare_missed += m
            else:
                res = node_round(a, rate, per_round, node, executor)
                node_periods += res["periods"]
                node_missed += res["missed"]
                along_periods += res["bare_periods"]
                along_missed += res["bare_missed"]
                reactions += res["reactions"]
                dropped += max(res["dropped"], 0)
                cpu.append(res["cpu"])
                rclpy_cpu.append(res["rclpy_cpu"])
                received.append(res["received_hz"])
                if res["exit_code"] != 0:
                    print(f"warning: node exited with {res['exit_code']}", file=sys.stderr)
    n, b = period_figures(node_periods, rate), period_figures(bare_periods, rate)
    al = period_figures(along_periods, rate)
    out = {
        "rate_hz": rate,
        "rounds": a.rounds,
        "seconds_per_round": a.seconds,
        "spin_us": a.spin_us,
        "realtime_priority": a.realtime_priority,
        "load_avg_1min": [min(loads), max(loads)],
        "node": dict(n, missed=node_missed, dropped=dropped, cpu_percent=statistics.mean(cpu),
                     received_hz=statistics.mean(received)),
        "rclpy_cpu_percent": statistics.mean(rclpy_cpu),
        "bare_alongside": dict(al, missed=along_missed),
        "bare_alone": dict(b, missed=bare_missed),
        "sd_ratio_alongside": n["sd_ms"] / al["sd_ms"],
        "sd_ratio_alone": n["sd_ms"] / b["sd_ms"],
    }
    if reactions:
        t = 1e3 / rate
        out["reaction_ms"] = {"n": len(reactions), "p50": statistics.median(reactions) * 1e3,
                              "p99": pct(reactions, 99) * 1e3, "max": max(reactions) * 1e3,
                              "period_ms": t}
    return out


def report(o):
    n, al, b = o["node"], o["bare_alongside"], o["bare_alone"]
    print(f"\n== {o['rate_hz']:g} Hz: {o['rounds']} rounds x {o['seconds_per_round']:g} s; "
          f"load average {o['load_avg_1min'][0]:.2f}-{o['load_avg_1min'][1]:.2f}"
          + (f"; spin {o['spin_us']:g} us" if o["spin_us"] else "")
          + (f"; SCHED_FIFO {o['realtime_priority']}" if o["realtime_priority"] else "") + " ==")
    print("  bare loop alongside: in the same seconds as the node (the machine as loaded as the node's loop);")
    print("  bare loop alone: in rounds of its own, interleaved (no node, no 1 kHz traffic for rclpy)")
    print(f"  {'':26s} {'node':>8s} {'alongside':>10s} {'ratio':>6s} {'alone':>8s} {'ratio':>6s}")
    for key, label in [("sd_ms", "stamp period sd [ms]"), ("dev_p99_ms", "|period - T| p99 [ms]"),
                       ("max_ms", "longest period [ms]")]:
        print(f"  {label:26s} {n[key]:8.4f} {al[key]:10.4f} {n[key] / al[key]:6.2f} {b[key]:8.4f} {n[key] / b[key]:6.2f}")
    print(f"  {'missed ticks':26s} {n['missed']:8d} {al['missed']:10d} {'':6s} {b['missed']:8d}")
    print(f"  {'periods measured':26s} {n['n']:8d} {al['n']:10d} {'':6s} {b['n']:8d}")
    r = o.get("reaction_ms")
    if r:
        t = r["period_ms"]
        print(f"  goal -> first reacting JointState: p50 {r['p50']:.2f} ms, p99 {r['p99']:.2f} ms "
              f"({r['p50'] / t:.2f} / {r['p99'] / t:.2f} periods; max {r['max']:.2f} ms; {r['n']} trials)")
    print(f"  dropped publishes {n['dropped']}; JointState received {n['received_hz']:.1f} Hz; "
          f"node CPU {n['cpu_percent']:.1f} % of a core; the rclpy subscriber's {o['rclpy_cpu_percent']:.0f} %")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(REPO, "target/release/arm8r"))
    ap.add_argument("--bare", default=os.path.join(REPO, "target/bare_loop"), help="benches/bare_loop.c compiled")
    ap.add_argument("--rates", type=float, nargs="+", default=[100, 1000])
    ap.add_argument("--seconds", type=float, default=5, help="of stamps per round, each side")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--trials", type=int, default=40, help="goal trials per rate (over all rounds)")
    ap.add_argument("--spin-us", type=float, default=0, help="busy-wait before each deadline (node and bare)")
    ap.add_argument("--realtime-priority", type=int, default=0, help="SCHED_FIFO for both (0: off)")
    ap.add_argument("--json", help="also write the figures here")
    a = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("arm8r_bench")
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    results = []
    for rate in a.rates:
        o = bench_rate(a, rate, node, executor)
        results.append(o)
        report(o)
    node.destroy_node()
    rclpy.shutdown()
    if a.json:
        with open(a.json, "w") as f:
            json.dump(results, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
