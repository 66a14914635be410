"""Floods (issue 16 item 4), release build only: a valid goal after floods of invalid goals (NaN) on /goal and
of invalid obstacles on /obstacles, both from another process as fast as it can publish,
must be applied within a bounded time; and the node's (and RustDDS's) log stays bounded.

The goal's arrival is read from the node's own goal marker on /closest_point (published
every 40 ms, and at the first tick after the goal changes), so a latency is "published →
marker at the new goal", within a control period. Figures go to docs/hostile-input.md
("Floods"); `pytest tests/interop/test_floods.py -q -s`."""

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import FAST, a8, kill_running, socket_inodes
from geometry_msgs.msg import PointStamped
from visualization_msgs.msg import MarkerArray

NODE_PARAMS = dict(FAST, goal=[3.0, 1.0])
FLOOD_SECONDS = 12.0
PEER = Path(__file__).parent / "peers" / "flooder.py"
# Flooding processes (each one /goal and one /obstacles writer): one Python process
# publishes ~8k goals + 4k obstacles/s here, two reach the rates (16-20k +
# 8-10k/s); ARM8R_FLOODERS overrides (docs/hostile-input.md has both).
FLOODERS = int(os.environ.get("ARM8R_FLOODERS", "2"))


@pytest.fixture(scope="module")
def arm8r_bin(arm8r_bin):
    """The release node where run_tests.sh built one (ARM8R_RELEASE_BIN), so the figure is
    measured in CI too; else the suite's binary."""
    release = os.environ.get("ARM8R_RELEASE_BIN")
    return Path(release) if release and Path(release).is_file() else arm8r_bin


def udp_drops(pid):
    """Datagrams the kernel dropped on process `pid`'s UDP sockets (receive buffer full),
    from /proc/net/udp's last column."""
    inodes = socket_inodes(pid)
    return sum(int(f[-1]) for line in Path("/proc/net/udp").read_text().splitlines()[1:]
               if (f := line.split())[9] in inodes)


def goal_in(markers):
    for m in markers.markers:
        if m.ns == "goal":
            return (m.pose.position.x, m.pose.position.y)
    return None


def test_a_valid_goal_gets_through_a_flood_of_invalid_goals_and_obstacles(arm8r, arm8r_bin):
    # A debug build cannot take these rates: valid goals are then lost with the flood
    # (measured: 2 of 8 not applied within 5 s); the bound holds for the release build.
    if "/release/" not in str(arm8r_bin):
        pytest.skip("flood figures need the release build (ARM8R_BIN=target/release/arm8r)")
    h = arm8r
    ros = h.ros
    marks = ros.subscribe(MarkerArray, "/closest_point")
    pub = ros.publisher(PointStamped, "/goal")
    peers = [subprocess.Popen([sys.executable, str(PEER), str(h.lease.id), str(FLOOD_SECONDS)],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
             for _ in range(FLOODERS)]
    try:
        start = time.monotonic()
        for peer in peers:
            while (line := peer.stdout.readline()) and line.strip() != "flooding":
                assert time.monotonic() - start < 15, "flooder did not start"
            assert line, "flooder ended before flooding"
        err_before = len(h.node.stderr())
        drops_before = udp_drops(h.node.proc.pid)
        ros.spin(1.0)  # the flood in full swing
        delays = []
        for k in range(8):
            target = (2.0 + 0.25 * k, 2.0 - 0.25 * k)
            msg = a8.point_stamped(*target)
            t0 = time.monotonic()
            pub.publish(msg)
            applied = None
            while time.monotonic() - t0 < 5.0:
                ros.executor.spin_once(timeout_sec=0.005)
                got = [ts for ts, m in marks.items if ts >= t0 and (g := goal_in(m)) is not None
                       and math.dist(g, target) < 1e-9]
                if got:
                    applied = got[0] - t0
                    break
            delays.append(applied)
            ros.spin(0.5)
        outs = [peer.communicate(timeout=FLOOD_SECONDS + 10)[0] for peer in peers]
    finally:
        kill_running(*peers)
    log = h.node.stderr()[err_before:]
    drops = udp_drops(h.node.proc.pid) - drops_before
    sent = [[int(w) for w in o.split() if w.isdigit()][:2] for o in outs]
    goals, obstacles = (sum(x[i] for x in sent) for i in (0, 1))
    print(f"\n{FLOODERS} flooders sent {goals} goals + {obstacles} obstacles in "
          f"{FLOOD_SECONDS:.0f} s ({goals / FLOOD_SECONDS / 1e3:.1f}k + "
          f"{obstacles / FLOOD_SECONDS / 1e3:.1f}k/s); valid goals applied after (ms): "
          f"{[None if d is None else round(d * 1e3) for d in delays]}; "
          f"node log during the flood: {len(log.splitlines())} lines, {len(log)} bytes, "
          f"{sum('rustdds' in l for l in log.splitlines())} from rustdds; "
          f"{drops} datagrams dropped by the kernel (receive buffers full)")
    assert h.node.alive()
    assert all(d is not None for d in delays), delays
    # The bound the issue asks for; the measured figures are printed above.
    assert max(delays) <= 0.2, delays
