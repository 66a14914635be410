"""The README's scripts against the real node: verdicts and exit codes of set_goal.py and
obstacles.py, record_plot.py with a far goal, record_mcap.py read back."""

import math

from conftest import FAST, run_tool

from arm8r_tools import record_mcap

NODE_PARAMS = dict(FAST, goal=[3.0, 1.0])


def test_set_goal_accepted_and_refused(arm8r):
    ok = run_tool(arm8r.lease.id, "set_goal", 2, 4)
    assert ok.returncode == 0, ok.stderr
    assert "accepted" in ok.stdout and "2.000000 4.000000" in ok.stdout, ok.stdout
    bad = run_tool(arm8r.lease.id, "set_goal", 2.5, 3.5, "--frame", "map")
    assert bad.returncode == 2, (bad.returncode, bad.stdout, bad.stderr)
    assert "REFUSED" in bad.stderr and "sent" not in bad.stdout, (bad.stdout, bad.stderr)
    neg = run_tool(arm8r.lease.id, "set_goal", -2, 3.5)  # a negative number is a positional
    assert neg.returncode == 0 and "-2.000000 3.500000" in neg.stdout, (neg.stdout, neg.stderr)


def test_obstacles_readme_syntax_and_refusal(arm8r):
    add = run_tool(arm8r.lease.id, "obstacles", "add", 2, -1, 2, "--radius", 0.3, "--cylinder")
    assert add.returncode == 0, add.stderr
    assert "add cylinder (cli, 2)" in add.stdout and "accepted" in add.stdout, add.stdout
    bad = run_tool(arm8r.lease.id, "obstacles", "add", 3, 5, 5, "--radius", 0.1, "--frame", "odom")
    assert bad.returncode == 2 and "REFUSED" in bad.stderr, (bad.stdout, bad.stderr)
    clear = run_tool(arm8r.lease.id, "obstacles", "clear", "--ns", "cli")
    assert clear.returncode == 0 and "the node has 0 obstacle(s)" in clear.stdout, clear.stdout


def test_no_node_is_exit_code_1():
    from conftest import DomainLease

    lease = DomainLease()
    try:
        p = run_tool(lease.id, "set_goal", 1, 1, "--timeout", 1.0)
    finally:
        lease.release()
    assert p.returncode == 1 and "no subscriber" in p.stderr, (p.returncode, p.stderr)


def test_record_plot_with_a_far_goal_writes_a_png(arm8r, tmp_path):
    assert run_tool(arm8r.lease.id, "set_goal", 20, 20).returncode == 0
    out = tmp_path / "far.png"
    p = run_tool(arm8r.lease.id, "record_plot", "--seconds", 2, "--out", out)
    assert p.returncode == 0, p.stderr
    assert out.stat().st_size > 10_000


def test_record_mcap_reads_back(arm8r, tmp_path):
    assert run_tool(arm8r.lease.id, "set_goal", -2, 3).returncode == 0  # so the arm moves
    out = tmp_path / "run.mcap"
    p = run_tool(arm8r.lease.id, "record_mcap", "joint_states", "closest_point", "robot_description",
                 "--out", out, "--duration", 3)
    assert p.returncode == 0, p.stderr
    msgs = {}
    for topic, schema, log_time, m in record_mcap.read(out):
        msgs.setdefault(topic, []).append((schema, log_time, m))
    assert {"/joint_states", "/closest_point", "/robot_description"} <= set(msgs), set(msgs)
    js = msgs["/joint_states"]
    assert len(js) > 100, len(js)  # 100 Hz for about 3 s, after discovery
    assert {s for s, _, _ in js} == {"sensor_msgs/msg/JointState"}
    names = arm8r.arm.joint_names
    for _, _, m in js:
        assert list(m.name) == names and len(m.position) == len(names)
        assert all(math.isfinite(v) for v in m.position)
    assert [t for _, t, _ in js] == sorted(t for _, t, _ in js)
    # The arm moves toward the goal: the recorded positions change.
    assert max(abs(a - b) for a, b in zip(js[0][2].position, js[-1][2].position)) > 1e-3
    markers = [mk for _, _, m in msgs["/closest_point"] for mk in m.markers]
    assert {"goal", "arm"} <= {mk.ns for mk in markers}
    assert "<robot" in msgs["/robot_description"][0][2].data
