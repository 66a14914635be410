"""Hostile parameter files given the ROS way (issue 16 item 3): `arm8r --ros-args
--params-file F` with F = /dev/zero, a FIFO nobody writes to, a 600 kB YAML alias fan-out
(2.8 GB expanded) and a 5 MB file. Each is refused before the node joins the graph: exit
1, the error names the file and the reason, and the process stays small (peak RSS from
wait4). The time each took is printed (figures in docs/hostile-input.md); a 20 s kill
catches a read that never ends, so the test asserts no timing bound of its own.

`cargo test --test param_files` checks the same files through `arm8r node --params-file`."""

import os
import subprocess
import sys

import pytest
from conftest import DomainLease

LIMIT_MIB = 50


def alias_fan_out():
    lines = ["/**:", "  ros__parameters:", "    a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1]"]
    for k in range(1, 10):
        items = ", ".join([f"*a{k - 1}"] * 12_000)
        lines.append(f"    a{k}: &a{k} [{items}]")
    return "\n".join(lines) + "\n"


# Runs the node and reports (exit code, seconds, peak RSS [KiB]) from wait4. It runs in a
# fresh interpreter: Linux's ru_maxrss of a spawned child starts at its parent's high-water
# mark (carried through exec), and this test process holds rclpy (about 65 MB); a bare
# interpreter holds about 10 MB, so the figure is the node's own unless it is below that.
SPAWN = r"""
import os, sys, time
binary, path, err = sys.argv[1:4]
fd = os.open(err, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
actions = [(os.POSIX_SPAWN_OPEN, 1, "/dev/null", os.O_WRONLY, 0), (os.POSIX_SPAWN_DUP2, fd, 2)]
t0 = time.monotonic()
pid = os.posix_spawn(binary, [binary, "--ros-args", "--params-file", path], os.environ,
                     file_actions=actions)
while True:
    done, status, usage = os.wait4(pid, os.WNOHANG)
    if done:
        break
    if time.monotonic() - t0 > 20.0:  # a read that never ends
        os.kill(pid, 9)
        done, status, usage = os.wait4(pid, 0)
        break
    time.sleep(0.002)
print(os.waitstatus_to_exitcode(status), time.monotonic() - t0, usage.ru_maxrss)
"""


def refuse(binary, path, workdir, domain):
    """Runs the node on `path` (loopback only, its own domain, should it ever start);
    (exit code, stderr, seconds, peak RSS [MiB])."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOCALHOST_ONLY="1", ROS_DISTRO="jazzy")
    err = workdir / "stderr.txt"
    out = subprocess.run([sys.executable, "-c", SPAWN, str(binary), str(path), str(err)],
                         env=env, capture_output=True, text=True, timeout=60, check=True)
    code, took, rss_kib = out.stdout.split()
    return int(code), err.read_text(errors="replace"), float(took), int(rss_kib) / 1024.0


def test_hostile_parameter_files_are_refused_naming_the_file(arm8r_bin, tmp_path):
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    aliases = tmp_path / "aliases.yaml"
    aliases.write_text(alias_fan_out())
    big = tmp_path / "big.yaml"
    big.write_text("/**:\n  ros__parameters:\n    rate_hz: 100.0\n" + "# padding\n" * 510_000)
    cases = [
        ("/dev/zero", "not a regular file"),
        (str(fifo), "not a regular file"),
        (str(aliases), "alias"),
        (str(big), "a parameter file has at most 1048576"),
    ]
    lease = DomainLease()
    try:
        results = [(path, reason, *refuse(arm8r_bin, path, tmp_path, lease.id))
                   for path, reason in cases]
    finally:
        lease.release()
    for path, reason, code, stderr, took, rss in results:
        last = stderr.strip().splitlines()[-1] if stderr.strip() else ""
        print(f"\n{path}: exit {code}, {took * 1e3:.0f} ms, peak RSS {rss:.1f} MiB: {last}")
        assert code == 1, (path, code, stderr[-2000:])
        assert f"{path}: " in stderr and reason in stderr, (path, stderr[-2000:])
        assert rss < LIMIT_MIB, (path, rss)


if __name__ == "__main__":
    pytest.main([__file__, "-q", "-s"])
