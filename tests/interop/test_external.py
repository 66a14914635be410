"""External mode: the node reads /joint_states from a robot (here rclpy) and commands
Float64MultiArray velocities; a stale state stream makes it command zeros."""

import math
import random
import time

from conftest import FAST, a8
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

NODE_PARAMS = dict(FAST, mode="external", goal=[3.0, 1.0], state_timeout=0.3)
COMMANDS = "/forward_velocity_controller/commands"


class FakeRobot:
    """Integrates the node's commands; publishes JointState (shuffled, with an extra joint)."""

    def __init__(self, ros, arm, q0):
        self.arm, self.q, self.qdot = arm, list(q0), [0.0] * len(q0)
        self.pub = ros.publisher(JointState, "/joint_states")
        ros.node.create_subscription(Float64MultiArray, COMMANDS, self.on_command, 10)
        self.timer = None
        self.ros = ros

    def on_command(self, msg):
        if len(msg.data) == len(self.q):
            self.qdot = list(msg.data)

    def tick(self):
        dt = 0.01
        self.q = [q + v * dt for q, v in zip(self.q, self.qdot)]
        names = self.arm.joint_names + ["gripper"]
        pos = self.q + [0.5]
        order = list(range(len(names)))
        random.shuffle(order)
        m = JointState()
        m.header.stamp = self.ros.node.get_clock().now().to_msg()
        m.name = [names[i] for i in order]
        m.position = [pos[i] for i in order]
        self.pub.publish(m)

    def start(self):
        self.timer = self.ros.node.create_timer(0.01, self.tick)

    def stop(self):
        self.ros.node.destroy_timer(self.timer)
        self.timer = None

    def ee_error(self, goal):
        x, y = self.arm.fk(self.q)[-1]
        return math.hypot(x - goal[0], y - goal[1])


def test_external_mode_end_to_end(arm8r):
    ros = arm8r.ros
    cmd = ros.subscribe(Float64MultiArray, COMMANDS)
    diag = ros.subscribe(DiagnosticArray, "/diagnostics")
    types = dict(ros.node.get_topic_names_and_types())
    assert types.get(COMMANDS) == ["std_msgs/msg/Float64MultiArray"]
    # No state yet: zeros, and the diagnostics say stale.
    ros.wait_until(lambda: len(cmd.items) > 20 and diag.items, 5, "commands and diagnostics")
    assert all(v == 0.0 for m in cmd.msgs for v in m.data)
    level, message, kv = a8.diag_values(diag.last())
    assert level == 2 and kv["status_code"] == "7" and "stale" in message, (level, message)

    q0 = [math.radians(d) for d in (90, 90, -90, 90, -90, 90, -90, 0)]
    robot = FakeRobot(ros, arm8r.arm, q0)
    goal = NODE_PARAMS["goal"]
    e0 = robot.ee_error(goal)
    t0 = time.monotonic()
    robot.start()
    ros.wait_until(lambda: any(any(m.data) for m in cmd.since(t0)), 2, "non-zero commands")
    ros.spin(3.0)
    assert robot.ee_error(goal) < e0 - 1.0, (e0, robot.ee_error(goal))
    assert all(len(m.data) == len(arm8r.arm.joint_names) for m in cmd.msgs)
    assert all(math.isfinite(v) for m in cmd.msgs for v in m.data)
    diag.clear()
    ros.wait_until(lambda: diag.items, 2, "diagnostics")
    assert a8.diag_values(diag.last())[2]["status_code"] != "7"

    robot.stop()
    t_stop = time.monotonic()
    ros.spin(NODE_PARAMS["state_timeout"] + 0.3)
    late = cmd.since(t_stop + NODE_PARAMS["state_timeout"] + 0.1)
    assert late and all(v == 0.0 for m in late for v in m.data), "zeros after the stream stops"
    diag.clear()
    ros.wait_until(lambda: diag.items, 2, "diagnostics")
    level, message, kv = a8.diag_values(diag.last())
    assert level == 2 and kv["status_code"] == "7", (level, message)
    assert "/joint_states" not in {t for t, _ in ros.node.get_publisher_names_and_types_by_node("arm8r", "/")}
