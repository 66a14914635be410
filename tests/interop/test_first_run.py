"""The README's "First run", command by command, as written there.

The three shell blocks under "## First run" in README.md are read from the file (not from a
copy here) and run as a user would run them in three terminals: the node, then the Python
side and the monitor, then a new goal. What a user is told to expect is asserted: the
monitor shows "goal reached" for the default scenario, set_goal.py exits 0, and the monitor
shows the arm at the new goal with "goal reached" again.

The blocks run in this checkout, on a domain id of their own, with DDS on loopback (the
blocks say so themselves). `cargo run --release` builds if it must; run_tests.sh builds the
release binary before the interop suite so this test does not wait on a compile.
"""

import os
import re
import signal
import subprocess
import threading
import time

import pytest

from conftest import REPO, DomainLease

BUILD_WAIT = 1200.0  # s: a cold `cargo run --release` on 2 cores compiles ~10 min
REACH_WAIT = 60.0  # s: the default scenario reaches its goal in ~20 s


def first_run_blocks():
    """The ```sh blocks of README.md's "## First run" section, in order."""
    text = (REPO / "README.md").read_text()
    m = re.search(r"^## First run\n(.*?)(?=^## )", text, re.S | re.M)
    assert m, 'README.md has no "## First run" section'
    blocks = re.findall(r"^```sh\n(.*?)^```", m.group(1), re.S | re.M)
    assert len(blocks) == 3, f"expected three terminals' blocks, found {len(blocks)}"
    return blocks


class Terminal:
    """One shell block running in the background, its output collected line by line."""

    def __init__(self, block, env):
        self.lines = []
        self.proc = subprocess.Popen(
            ["bash", "-euo", "pipefail", "-c", block],
            cwd=REPO,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def wait_for(self, predicate, timeout, start=0):
        """The first line from `start` on that satisfies `predicate`, within `timeout`."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for line in self.lines[start:]:
                if predicate(line):
                    return line
            if self.proc.poll() is not None and not self._reader.is_alive():
                break
            time.sleep(0.1)
        return None

    def stop(self, sig=signal.SIGINT, timeout=10.0):
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self._reader.join(2.0)
        return self.proc.returncode

    def text(self):
        return "\n".join(self.lines[-40:])


def monitor_row(line):
    """(error, status) of a monitor line `rate  error   status / controller / ...`."""
    m = re.match(r"^\s*([0-9.]+)\s+([0-9.]+)\s+(.*)$", line)
    if not m:
        return None
    return float(m.group(2)), m.group(3).split(" / ")[0]


def at_goal(line):
    row = monitor_row(line)
    return row is not None and row[1] == "goal reached" and row[0] < 0.01


def test_the_readmes_first_run_works_as_written():
    node_block, monitor_block, goal_block = first_run_blocks()
    assert "cargo run --release" in node_block
    lease = DomainLease()
    env = dict(os.environ, ROS_DOMAIN_ID=str(lease.id))
    # A user's shell has none of the suite's confinement variables but what the blocks set.
    env.pop("ROS_LOCALHOST_ONLY", None)
    env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
    node = Terminal(node_block, env)
    monitor = goal = None
    try:
        # Terminal 1 is up when the node says it started (after any build).
        started = node.wait_for(lambda l: "node /arm8r up" in l, BUILD_WAIT)
        assert started, f"the node did not start:\n{node.text()}"
        assert "loopback only" in started, started
        monitor = Terminal(monitor_block, env)
        reached = monitor.wait_for(at_goal, REACH_WAIT)
        assert reached, f"the monitor never showed 'goal reached':\n{monitor.text()}"
        mark = len(monitor.lines)
        goal = subprocess.run(
            ["bash", "-euo", "pipefail", "-c", goal_block],
            cwd=REPO,
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert goal.returncode == 0, f"set_goal.py: {goal.stdout}{goal.stderr}"
        # The error first jumps to the new goal's distance, then the arm arrives.
        moved = monitor.wait_for(
            lambda l: (r := monitor_row(l)) is not None and r[0] > 0.1, 10.0, mark
        )
        assert moved, f"the monitor never saw the new goal:\n{monitor.text()}"
        arrived = monitor.wait_for(at_goal, REACH_WAIT, monitor.lines.index(moved))
        assert arrived, f"the arm did not reach (2, 2.5):\n{monitor.text()}"
    finally:
        if monitor:
            monitor.stop()
        code = node.stop()
        lease.release()
    # Ctrl-C ends the node cleanly (cargo passes its exit status on).
    assert code == 0, f"the node exited {code}:\n{node.text()}"


@pytest.mark.parametrize("block", [0, 1, 2])
def test_every_terminal_keeps_dds_on_this_machine(block):
    assert first_run_blocks()[block].startswith("export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST\n")
