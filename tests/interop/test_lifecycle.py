"""Start-up and shutdown: the no-argument default moves at once and converges; SIGINT and
SIGTERM end the node within a second and it leaves the graph; bad params files fail."""

import signal
import subprocess
import time

from conftest import EXIT_TIMEOUT, FAST, DomainLease, Harness, a8
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState


def test_no_argument_default_moves_within_a_second_and_converges(arm8r_bin, tmp_path):
    h = Harness(arm8r_bin, tmp_path, args=[])
    try:
        js = h.ros.subscribe(JointState, "/joint_states")
        diag = h.ros.subscribe(DiagnosticArray, "/diagnostics")
        h.ros.wait_until(lambda: js.items, 5, "first joint_states")
        first = js.items[0][0] - h.node.started
        assert first < 2.0, f"first JointState {first:.2f} s after start (incl. discovery)"
        h.ros.spin(1.0)
        moving = [m for m in js.msgs if any(abs(v) > 1e-6 for v in m.velocity)]
        assert moving, "the arm moves within a second"
        q_first, q_last = (h.arm.positions(m) for m in (js.msgs[0], js.last()))
        assert max(abs(a - b) for a, b in zip(q_first, q_last)) > 1e-3
        # The default scenario (config/default.yaml) converges in about 20 s at 100 Hz.
        h.ros.wait_until(
            lambda: diag.items and a8.diag_values(diag.last())[2]["converged"] == "true",
            40,
            "convergence of the default scenario",
        )
        level, message, kv = a8.diag_values(diag.last())
        assert float(kv["error"]) < 0.001 and float(kv["min_clearance"]) > 0.0, kv
    finally:
        rc, dt = h.close()
    assert rc == 0 and dt < EXIT_TIMEOUT, (rc, dt)


def test_sigterm_stops_cleanly_and_leaves_the_graph(arm8r_bin, tmp_path):
    h = Harness(arm8r_bin, tmp_path, params=FAST)
    try:
        ros = h.ros
        ros.wait_until(lambda: "arm8r" in ros.node.get_node_names(), 10, "arm8r in graph")
        rc, dt = h.node.stop(signal.SIGTERM)
        assert rc == 0, h.node.stderr()[-2000:]
        assert dt < EXIT_TIMEOUT, f"{dt:.2f} s to exit on SIGTERM"
        t0 = time.monotonic()
        ros.wait_until(lambda: "arm8r" not in ros.node.get_node_names(), 3, "arm8r gone")
        assert time.monotonic() - t0 < 3.0
        assert "SIGTERM: shutting down" in h.node.stderr()
    finally:
        h.close()


def run_once(binary, args, tmp_path):
    lease = DomainLease()
    try:
        p = subprocess.run(
            [str(binary), *args],
            cwd=tmp_path,
            env={"ROS_DOMAIN_ID": str(lease.id), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                 "ROS_LOCALHOST_ONLY": "1", "PATH": "/usr/bin:/bin"},
            capture_output=True,
            text=True,
            timeout=10,
        )
    finally:
        lease.release()
    return p.returncode, p.stderr


def test_bad_params_files_fail_naming_the_problem(arm8r_bin, tmp_path):
    rc, err = run_once(arm8r_bin, ["node", "--params-file", str(tmp_path / "missing.yaml")], tmp_path)
    assert rc != 0 and "missing.yaml" in err, err
    bad = tmp_path / "bad.yaml"
    bad.write_text("arm8r:\n  ros__parameters:\n    rate_hz: -1.0\n")
    rc, err = run_once(arm8r_bin, ["node", "--params-file", str(bad)], tmp_path)
    assert rc != 0 and "rate_hz" in err, err
    nourdf = tmp_path / "nourdf.yaml"
    nourdf.write_text("arm8r:\n  ros__parameters:\n    urdf: /nonexistent/arm.urdf\n")
    rc, err = run_once(arm8r_bin, ["node", "--params-file", str(nourdf)], tmp_path)
    assert rc != 0 and "/nonexistent/arm.urdf" in err, err


def test_bad_domain_id_is_refused(arm8r_bin, tmp_path):
    p = subprocess.run(
        [str(arm8r_bin)],
        env={"ROS_DOMAIN_ID": "999", "ROS_LOCALHOST_ONLY": "1", "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        timeout=10,
    )
    assert p.returncode != 0 and "ROS_DOMAIN_ID" in p.stderr, p.stderr
