"""Launch the arm8r node (launch_ros API, ROS 2 Jazzy).

    ros2 launch arm8r arm8r.launch.py namespace:=left params_file:=/path/left.yaml \\
        goal_topic:=/shared/goal use_sim_time:=true log_level:=debug

Arguments (all optional):
    namespace          the node's namespace ('' = the root namespace)
    node_name          the node's name (arm8r)
    params_file        a ROS 2 params file layered over the node's own defaults
                       (`/**:` or the node's name → `ros__parameters:`); '' for none
    use_sim_time       true: stamp and tick on /clock
    log_level          debug, info, warn, error or fatal
    <topic>_topic      remaps one of the node's topics (goal, goal_pose, clicked_point,
                       obstacle, obstacles, joint_states, closest_point,
                       robot_description); '' keeps the name
    remappings         more rules, comma-separated: "from:=to,from2:=to2"

launch and launch_ros are not on the Python package registry, so this file is not
exercised here; `command_line()` below rebuilds the exact command line launch_ros turns
this description into (launch_ros/actions/node.py, Jazzy), and the tests run the node
with it. It is pure Python and needs neither launch nor ROS.
"""

import os

try:  # only needed when launch itself loads this file
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node
except ImportError:  # pragma: no cover - the tests import this file without launch
    LaunchDescription = None

PACKAGE = "arm8r"
EXECUTABLE = "arm8r"

TOPICS = (
    "goal",
    "goal_pose",
    "clicked_point",
    "obstacle",
    "obstacles",
    "joint_states",
    "closest_point",
    "robot_description",
)

# Launch argument → (default, description).
ARGUMENTS = {
    "namespace": ("", "the node's namespace ('' = root)"),
    "node_name": ("arm8r", "the node's name"),
    "params_file": ("", "a ROS 2 params file over the node's defaults ('' = none)"),
    "use_sim_time": ("false", "true: stamp and tick on /clock"),
    "log_level": ("info", "debug, info, warn, error or fatal"),
    "remappings": ("", 'more remap rules, comma-separated: "from:=to,from2:=to2"'),
    **{f"{t}_topic": ("", f"remap the node's '{t}' topic ('' = keep)") for t in TOPICS},
}


def node_kwargs(args):
    """The keyword arguments of the launch_ros `Node` action for launch argument values
    `args` (a dict of strings, missing keys taking their defaults)."""
    a = {k: args.get(k, default) for k, (default, _) in ARGUMENTS.items()}
    remaps = [(t, a[f"{t}_topic"]) for t in TOPICS if a[f"{t}_topic"]]
    for rule in filter(None, (r.strip() for r in a["remappings"].split(","))):
        src, sep, dst = rule.partition(":=")
        if not sep or not src or not dst:
            raise ValueError(f"remappings: '{rule}' is not 'from:=to'")
        remaps.append((src, dst))
    return dict(
        package=PACKAGE,
        executable=EXECUTABLE,
        name=a["node_name"],
        namespace=a["namespace"],
        arguments=["node"],
        ros_arguments=["--log-level", a["log_level"], "-p", f"use_sim_time:={a['use_sim_time']}"],
        parameters=[a["params_file"]] if a["params_file"] else [],
        remappings=remaps,
        output="screen",
    )


def _prefix_namespace(base, ns):
    """launch_ros.utilities.prefix_namespace."""
    if base is None and ns is None:
        return None
    if ns is None:
        combined = base
    elif not base or ns.startswith("/"):
        combined = ns
    else:
        combined = ("" if base == "/" else base) + "/" + ns
    return combined if combined == "/" else combined.rstrip("/")


def command_line(executable, args, base_namespace=None, isfile=os.path.isfile):
    """The argv launch_ros runs for `node_kwargs(args)`: `executable` (what
    `ExecutableInPackage` finds, `<prefix>/lib/arm8r/arm8r`), then the `arguments`, then
    `--ros-args` with the `ros_arguments`, then `--ros-args -r __node:=NAME -r __ns:=NS`,
    the params files (`--params-file`; one that is not a file is skipped, as launch_ros
    does, with a warning), and the remaps. `base_namespace` is an enclosing
    `PushRosNamespace`."""
    kw = node_kwargs(args)
    cmd = [str(executable)] + kw["arguments"]
    if kw["ros_arguments"]:
        cmd += ["--ros-args"] + kw["ros_arguments"]
    cmd += ["--ros-args"]
    if kw["name"] is not None:
        cmd += ["-r", f"__node:={kw['name']}"]
    ns = _prefix_namespace(base_namespace, kw["namespace"])
    if ns is not None:
        ns = ns if ns.startswith("/") else "/" + ns
        cmd += ["-r", f"__ns:={ns}"]
    for path in kw["parameters"]:
        if isfile(path):
            cmd += ["--params-file", str(path)]
    for src, dst in kw["remappings"]:
        cmd += ["-r", f"{src}:={dst}"]
    return cmd


def _setup(context):
    values = {k: LaunchConfiguration(k).perform(context) for k in ARGUMENTS}
    return [Node(**node_kwargs(values))]


def generate_launch_description():
    return LaunchDescription(
        [
            DeclareLaunchArgument(k, default_value=default, description=doc)
            for k, (default, doc) in ARGUMENTS.items()
        ]
        + [OpaqueFunction(function=_setup)]
    )
