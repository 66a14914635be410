"""Fixtures for the arm8r interop suite: the real node binary against real rclpy.

Run (from the repository root):

    bash launch_scripts/setup_python.sh
    .venv/bin/python -m pytest tests/interop -q

The node binary is `$ARM8R_BIN` if set (e.g. `target/release/arm8r`), else
`cargo build --bin arm8r` is run once and `arm8r` is used from `$CARGO_TARGET_DIR`
(or `target/`): the same binary and `arm8r node` command a user runs.

Every node process gets its own ROS_DOMAIN_ID in 1..100 (leased with a lock file under
/tmp so concurrent runs on one machine do not meet) and both sides keep DDS on loopback
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, ROS_LOCALHOST_ONLY=1). Teardown stops the node
with SIGINT and asserts that it exits 0 within a second.
"""

import fcntl
import itertools
import json
import math
import os
import signal
import sys
import subprocess
import time
from pathlib import Path

import pytest

from arm8r_tools import common as a8  # from launch_scripts/ (pytest.ini: pythonpath)

REPO = Path(__file__).resolve().parents[2]

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_LOCALHOST_ONLY"] = "1"
os.environ["ROS_DISTRO"] = "jazzy"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")

import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from std_msgs.msg import String  # noqa: E402

EXIT_TIMEOUT = 1.0  # s: SIGINT/SIGTERM must end the node within this

# A quick scenario for tests: no configured obstacle, TPRR at a brisk speed profile.
FAST = {
    "eps": 0.01,
    "obstacles": [],
    "tprr.vmax": 1.0,
    "tprr.vmin": 0.01,
    "tprr.eps_p": 0.01,
    "tprr.lambda_p": 20.0,
}


@pytest.fixture(scope="session")
def arm8r_bin():
    env_bin = os.environ.get("ARM8R_BIN")
    if env_bin:
        path = Path(env_bin)
    else:
        subprocess.run(
            ["cargo", "build", "--quiet", "--bin", "arm8r"], cwd=REPO, check=True
        )
        target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
        path = target / "debug" / "arm8r"
    assert path.is_file(), f"node binary {path} not found"
    return path


def socket_inodes(pid):
    """The inodes of the sockets process `pid` holds (its /proc fd links), as the
    /proc/net tables name them."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    return inodes


class DomainLease:
    """A ROS_DOMAIN_ID in 1..100 nobody else on this machine holds (flock on /tmp)."""

    def __init__(self):
        start = os.getpid() % 100
        for k in range(100):
            did = 1 + (start + k) % 100
            f = open(f"/tmp/arm8r-test-domain-{did}.lock", "w")
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                f.close()
                continue
            self.id, self._file = did, f
            return
        raise RuntimeError("no free ROS domain id")

    def release(self):
        fcntl.flock(self._file, fcntl.LOCK_UN)
        self._file.close()


def params_yaml(params):
    """A ROS 2 params file for node arm8r (JSON values are valid YAML flow values)."""
    lines = ["arm8r:", "  ros__parameters:"]
    for k, v in params.items():
        lines.append(f"    {k}: {json.dumps(v)}")
    return "\n".join(lines) + "\n"


class NodeProcess:
    """The real arm8r binary with its own domain id and loopback-only DDS."""

    # Files are named per instance: two nodes on one domain may share a work directory.
    _instances = itertools.count()

    def __init__(self, binary, domain, workdir, params=None, args=None):
        self.domain = domain
        tag = f"{domain}-{next(NodeProcess._instances)}"
        self.stderr_path = Path(workdir) / f"arm8r-{tag}.stderr"
        cmd = [str(binary)]
        if args is not None:
            cmd += args
        elif params is not None:
            pfile = Path(workdir) / f"params-{tag}.yaml"
            pfile.write_text(params_yaml(params))
            cmd += ["node", "--params-file", str(pfile)]
        env = dict(os.environ)
        env.update(
            ROS_DOMAIN_ID=str(domain),
            ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
            ROS_LOCALHOST_ONLY="1",
            ROS_DISTRO="jazzy",
            RUST_LOG=os.environ.get("ARM8R_TEST_LOG", "info,rustdds=error,ros2_client=error"),
        )
        self._err = open(self.stderr_path, "w")
        self.started = time.monotonic()
        self.proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=self._err)

    def stderr(self):
        if not self._err.closed:
            self._err.flush()
        return self.stderr_path.read_text(errors="replace")

    def wait_log(self, text, timeout=5.0):
        """The log once it holds `text` (or as it is at `timeout`): a large message is
        decoded after a diagnostics tick that was already on its way."""
        end = time.monotonic() + timeout
        while text not in (err := self.stderr()) and time.monotonic() < end:
            time.sleep(0.05)
        return err

    def alive(self):
        return self.proc.poll() is None

    def stop(self, sig=signal.SIGINT, timeout=5.0):
        """Sends `sig`; returns (exit code, seconds to exit)."""
        if self.proc.poll() is not None:
            return self.proc.returncode, 0.0
        t0 = time.monotonic()
        self.proc.send_signal(sig)
        try:
            rc = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            rc = self.proc.wait()
        self._err.close()
        return rc, time.monotonic() - t0


class Collector:
    """Messages of one topic with their monotonic arrival times."""

    def __init__(self):
        self.items = []

    def __call__(self, msg):
        self.items.append((time.monotonic(), msg))

    @property
    def msgs(self):
        return [m for _, m in self.items]

    def last(self):
        return self.items[-1][1] if self.items else None

    def since(self, t):
        return [m for (ts, m) in self.items if ts >= t]

    def clear(self):
        self.items = []


class Ros:
    """An rclpy context, node and executor on one domain."""

    def __init__(self, domain, name="arm8r_test"):
        self.ctx = rclpy.context.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node(name, context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)

    def spin(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.01, max(0.0, end - time.monotonic())))

    def wait_until(self, pred, timeout, what="condition"):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred():
                return
            self.executor.spin_once(timeout_sec=0.01)
        assert pred(), f"timed out after {timeout} s waiting for {what}"

    def subscribe(self, msg_type, topic, qos=10):
        c = Collector()
        self.node.create_subscription(msg_type, topic, c, qos)
        return c

    def publisher(self, msg_type, topic, qos=10, wait=True):
        pub = self.node.create_publisher(msg_type, topic, qos)
        if wait:
            self.wait_until(lambda: pub.get_subscription_count() > 0, 10, f"{topic} subscriber")
            # Our side matched; give the node's reader a moment to match us too.
            self.spin(0.3)
        return pub

    def call(self, srv_type, name, request, timeout=5.0):
        """Calls a service (clients are kept: matching a new one takes a while)."""
        if not hasattr(self, "_clients"):
            self._clients = {}
        cli = self._clients.get(name)
        if cli is None:
            cli = self._clients[name] = self.node.create_client(srv_type, name)
            end = time.monotonic() + timeout
            while not cli.service_is_ready() and time.monotonic() < end:
                self.executor.spin_once(timeout_sec=0.01)
            assert cli.service_is_ready(), f"service {name} not available"
        fut = cli.call_async(request)
        self.wait_until(fut.done, timeout, f"reply from {name}")
        return fut.result()


class Harness:
    """A running node, an rclpy side on its domain and the arm read from /robot_description."""

    def __init__(self, binary, workdir, params=None, args=None):
        self.lease = DomainLease()
        self.node = NodeProcess(binary, self.lease.id, workdir, params=params, args=args)
        self.ros = Ros(self.lease.id)
        self.description = self.ros.subscribe(String, "/robot_description", a8.latched_qos())
        self.ros.wait_until(
            lambda: self.description.items or not self.node.alive(), 15, "/robot_description"
        )
        assert self.node.alive(), "node exited:\n" + self.node.stderr()
        self.arm = a8.Arm.from_urdf(self.description.last().data)

    def diag(self, collector):
        """The arm8r status of the last DiagnosticArray in `collector` or None."""
        m = collector.last()
        return a8.diag_values(m) if m is not None else None

    def close(self, sig=signal.SIGINT):
        self.ros.close()
        rc, dt = self.node.stop(sig)
        self.lease.release()
        return rc, dt


@pytest.fixture(scope="module")
def arm8r(request, arm8r_bin, tmp_path_factory):
    """One node per test module, on the module's NODE_PARAMS (None: embedded default)."""
    params = getattr(request.module, "NODE_PARAMS", None)
    h = Harness(arm8r_bin, tmp_path_factory.mktemp("arm8r"), params=params)
    yield h
    rc, dt = h.close()
    assert rc == 0, f"node exited with {rc}:\n{h.node.stderr()[-3000:]}"
    assert dt < EXIT_TIMEOUT, f"node took {dt:.2f} s to exit on SIGINT"


def finite_everywhere(msg, path="msg"):
    """Paths of every non-finite float inside a ROS message (empty if none)."""
    bad = []
    if isinstance(msg, float):
        if not math.isfinite(msg):
            bad.append(path)
    elif hasattr(msg, "get_fields_and_field_types"):
        for f in msg.get_fields_and_field_types():
            bad += finite_everywhere(getattr(msg, f), f"{path}.{f}")
    elif isinstance(msg, (list, tuple)) or type(msg).__name__ == "array":
        for i, v in enumerate(msg):
            bad += finite_everywhere(v, f"{path}[{i}]")
            if len(bad) > 5:
                break
    elif hasattr(msg, "dtype"):  # numpy arrays
        for i, v in enumerate(msg.tolist()):
            bad += finite_everywhere(float(v), f"{path}[{i}]")
    return bad


def run_tool(domain, tool, *args, timeout=60.0):
    """Runs launch_scripts/<tool>.py (the README's entry point) on `domain`; returns the
    CompletedProcess (text stdout/stderr)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOCALHOST_ONLY="1", ROS_DISTRO="jazzy")
    return subprocess.run([sys.executable, str(REPO / "launch_scripts" / f"{tool}.py"), *map(str, args)],
                          cwd=REPO, env=env, capture_output=True, text=True, timeout=timeout)


def start_tool(domain, tool, *args, log=None):
    """Starts launch_scripts/<tool>.py on `domain` in the background (stdout+stderr to `log`)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOCALHOST_ONLY="1", ROS_DISTRO="jazzy")
    out = open(log, "w") if log else subprocess.DEVNULL
    return subprocess.Popen([sys.executable, str(REPO / "launch_scripts" / f"{tool}.py"), *map(str, args)],
                            cwd=REPO, env=env, stdout=out, stderr=subprocess.STDOUT)


def kill_running(*procs):
    """Kills each of `procs` (subprocess.Popen, or None where one never started) that is
    still running: a test's clean-up whatever way it ended."""
    for p in procs:
        if p is not None and p.poll() is None:
            p.kill()


def await_mujoco_arm(h, arm, log, command_topic, diag_depth):
    """Subscribes to what a run against mujoco_arm watches (/joint_states, the node's
    commands on `command_topic`, /diagnostics) and waits until the simulated arm streams
    joint states (`arm` still running, else its `log`) and the node commands it."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    ros = h.ros
    js = ros.subscribe(JointState, "/joint_states", 1000)
    cmd = ros.subscribe(Float64MultiArray, command_topic, 100)
    diag = ros.subscribe(DiagnosticArray, "/diagnostics", diag_depth)
    ros.wait_until(lambda: len(js.items) > 50 or arm.poll() is not None, 60, "MuJoCo joint states")
    assert arm.poll() is None, log.read_text()
    ros.wait_until(lambda: cmd.items, 30, "commands from the node")
    return js, cmd, diag
