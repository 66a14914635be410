"""launch/arm8r.launch.py: the command line launch_ros builds from it, and a node run
with exactly that command line.

launch and launch_ros are not on the Python package registry, so the launch file's
`command_line()` rebuilds launch_ros's assembly (launch_ros/actions/node.py, Jazzy):
executable, `arguments`, `--ros-args` + `ros_arguments`, `--ros-args -r __node:= -r
__ns:=`, `--params-file`s, `-r` remaps. The live test runs `param_services_demo`, which
parses rcl's command line with the node's own code (src/node/ros_args.rs, names.rs,
params_layering.rs), so it shows that command line lands as launch means it to.
"""

import importlib.util
import os
import subprocess
import time

import pytest
from conftest import REPO, DomainLease, Ros, a8
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rclpy.parameter_client import AsyncParameterClient

spec = importlib.util.spec_from_file_location("arm8r_launch", REPO / "launch" / "arm8r.launch.py")
launch = importlib.util.module_from_spec(spec)
spec.loader.exec_module(launch)


def test_defaults_give_the_plain_node():
    assert launch.command_line("/opt/ws/install/arm8r/lib/arm8r/arm8r", {}) == [
        "/opt/ws/install/arm8r/lib/arm8r/arm8r",
        "node",
        "--ros-args", "--log-level", "info", "-p", "use_sim_time:=false",
        "--ros-args", "-r", "__node:=arm8r", "-r", "__ns:=/",
    ]


def test_namespace_params_file_and_remaps(tmp_path):
    params = tmp_path / "left.yaml"
    params.write_text("/**:\n  ros__parameters:\n    rate_hz: 50.0\n")
    args = {
        "namespace": "left",
        "params_file": str(params),
        "goal_topic": "/shared/goal",
        "joint_states_topic": "js",
        "remappings": "closest_point:=~/closest, robot_description:=/robot_description",
        "use_sim_time": "true",
        "log_level": "debug",
    }
    assert launch.command_line("arm8r", args) == [
        "arm8r", "node",
        "--ros-args", "--log-level", "debug", "-p", "use_sim_time:=true",
        "--ros-args", "-r", "__node:=arm8r", "-r", "__ns:=/left",
        "--params-file", str(params),
        "-r", "goal:=/shared/goal",
        "-r", "joint_states:=js",
        "-r", "closest_point:=~/closest",
        "-r", "robot_description:=/robot_description",
    ]
    # An enclosing PushRosNamespace prefixes a relative namespace, not an absolute one.
    assert "__ns:=/lab/left" in launch.command_line("arm8r", args, base_namespace="/lab")
    args["namespace"] = "/left"
    assert "__ns:=/left" in launch.command_line("arm8r", args, base_namespace="/lab")


def test_missing_params_file_is_skipped_and_bad_rules_refused():
    cmd = launch.command_line("arm8r", {"params_file": "/nonexistent.yaml"})
    assert "--params-file" not in cmd
    with pytest.raises(ValueError, match="oops"):
        launch.node_kwargs({"remappings": "oops"})


def test_every_launch_argument_is_declared_with_a_default():
    kw = launch.node_kwargs({})
    assert kw["package"] == "arm8r" and kw["executable"] == "arm8r"
    assert set(launch.ARGUMENTS) >= {"namespace", "params_file", "use_sim_time", "log_level"}
    assert {f"{t}_topic" for t in launch.TOPICS} <= set(launch.ARGUMENTS)


def test_the_command_line_lands_in_the_node(arm8r_bin, tmp_path):
    """The real node run with exactly launch_ros's argv: name, namespace, params file (a
    key matching the node in any namespace), remaps, -p use_sim_time and --log-level."""
    params = tmp_path / "p.yaml"
    params.write_text(
        "/**/left_arm:\n  ros__parameters:\n    controller: apf\n    rate_hz: 50.0\n"
        "    obstacles: []\n"
    )
    args = {"namespace": "lab", "node_name": "left_arm", "params_file": str(params),
            "goal_topic": "/shared/goal", "closest_point_topic": "~/closest",
            "log_level": "warn"}
    cmd = launch.command_line(arm8r_bin, args)
    lease = DomainLease()
    env = dict(os.environ, ROS_DOMAIN_ID=str(lease.id))
    err = open(tmp_path / "node.stderr", "w+")
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=err)
    ros = Ros(lease.id, name="launch_probe")
    try:
        client = AsyncParameterClient(ros.node, "/lab/left_arm")
        end = time.monotonic() + 15
        while not client.wait_for_services(0.2):
            assert proc.poll() is None, open(err.name).read()
            assert time.monotonic() < end, "no services under /lab/left_arm"
        fut = client.get_parameters(["controller", "rate_hz", "use_sim_time"])
        ros.wait_until(fut.done, 5, "get_parameters")
        vals = fut.result().values
        assert (vals[0].string_value, vals[1].double_value, vals[2].bool_value) == ("apf", 50.0, False)
        ros.wait_until(
            lambda: ("left_arm", "/lab") in ros.node.get_node_names_and_namespaces(),
            10,
            "node left_arm in /lab",
        )
        want = {"/lab/joint_states", "/shared/goal", "/lab/left_arm/closest", "/lab/obstacles"}
        ros.wait_until(lambda: want <= {t for t, _ in ros.node.get_topic_names_and_types()}, 10,
                       f"topics {want}")
        # The remapped goal topic reaches the node.
        diag = ros.subscribe(DiagnosticArray, "/diagnostics")
        goal = ros.publisher(PointStamped, "/shared/goal")
        goal.publish(a8.point_stamped(-1.5, 2.5))

        def goal_of_left_arm():
            for m in diag.msgs:
                for st in m.status:
                    if st.hardware_id.split("@")[0] == "/lab/left_arm":
                        yield dict((kv.key, kv.value) for kv in st.values)["goal"]

        ros.wait_until(lambda: "-1.500000 2.500000" in list(goal_of_left_arm()), 5,
                       "the goal from /shared/goal")
    finally:
        ros.close()
        proc.send_signal(2)
        assert proc.wait(5) == 0
        lease.release()
    # --log-level warn: the start-up info line is not on stderr.
    assert "up: domain" not in open(err.name).read()
