"""The tools' pieces that need no running node: the plot view, MCAP schema texts, the moving
obstacle's path, how a tool's run ends when Ctrl-C lands inside a callback."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from conftest import REPO, a8  # noqa: E402

from arm8r_tools import base, cli, moving_obstacle, plot, record_mcap  # noqa: E402

ARM = a8.Arm.from_urdf((REPO / "urdf" / "arm8r.urdf").read_text())


def test_far_goal_keeps_the_arm_readable_and_points_at_the_goal():
    poses = [ARM.fk([0.1 * k] * 8) for k in range(5)]
    fig, ax = plt.subplots()
    lim = plot.draw_arm_view(ax, ARM, poses, goals=[(20.0, 20.0)])
    limit = ARM.reach * (1 + plot.MARGIN)
    assert all(abs(v) <= limit + 1e-9 for v in lim), lim
    assert ax.get_xlim() == (lim[0], lim[1])
    arrows = [t for t in ax.texts if "goal (20, 20)" in t.get_text()]
    assert len(arrows) == 1, [t.get_text() for t in ax.texts]
    head = arrows[0].xy
    assert not plot.outside(head, lim) and head[0] > 0 and head[1] > 0  # toward (20, 20)
    plt.close(fig)


def test_goal_in_view_is_a_star_not_an_arrow():
    fig, ax = plt.subplots()
    plot.draw_arm_view(ax, ARM, [ARM.fk([0.0] * 8)], goals=[(3.0, 1.0)])
    assert not ax.texts
    assert any(line.get_marker() == "*" for line in ax.lines)
    plt.close(fig)


def test_schema_texts_match_rosbag2_layout():
    js = record_mcap.message_definition("sensor_msgs/msg/JointState")
    assert js.startswith(record_mcap.msg_file("sensor_msgs/msg/JointState"))
    assert "\n" + "=" * 80 + "\nMSG: std_msgs/Header\n" in js
    assert "MSG: builtin_interfaces/Time\n" in js and js.count("MSG: ") == 2
    mk = record_mcap.message_definition("visualization_msgs/msg/MarkerArray")
    # Jazzy's Marker and everything it pulls in, each once.
    for dep in ("visualization_msgs/Marker", "visualization_msgs/UVCoordinate", "visualization_msgs/MeshFile",
                "sensor_msgs/CompressedImage", "geometry_msgs/Pose", "geometry_msgs/Point",
                "geometry_msgs/Quaternion", "geometry_msgs/Vector3", "std_msgs/ColorRGBA", "std_msgs/Header",
                "builtin_interfaces/Duration", "builtin_interfaces/Time"):
        assert mk.count(f"MSG: {dep}\n") == 1, dep


def test_schema_text_encodes_and_decodes_a_jazzy_marker():
    """mcap_ros2 builds a CDR codec from the text; the real rclpy bytes must decode."""
    from mcap_ros2._dynamic import generate_dynamic
    from rclpy.serialization import serialize_message
    from visualization_msgs.msg import MarkerArray

    m = a8.obstacle_marker("ns", 7, 1.5, -2.0, 0.25, kind=a8.CYLINDER)
    m.mesh_file.filename = "x.stl"
    data = serialize_message(MarkerArray(markers=[m]))
    name = "visualization_msgs/msg/MarkerArray"
    decoded = generate_dynamic(name, record_mcap.message_definition(name))[name](data)
    got = decoded.markers[0]
    assert (got.ns, got.id, got.type) == ("ns", 7, a8.CYLINDER)
    assert (got.pose.position.x, got.scale.x, got.mesh_file.filename) == (1.5, 0.5, "x.stl")


def test_moving_obstacle_line_goes_from_a_to_b_at_constant_speed_and_stays_at_b():
    import math

    a, b, v = (-2.0, 1.0), (1.0, 5.0), 0.25  # 5 m: 20 s
    line, duration = moving_obstacle.line_position, moving_obstacle.line_duration
    assert duration(a, b, v) == 20.0 and duration(a, b, 0.0) == math.inf
    assert line(0.0, a, b, v) == a and line(-1.0, a, b, v) == a
    assert line(20.0, a, b, v) == b and line(35.0, a, b, v) == b
    x, y = line(8.0, a, b, v)  # 2 m along
    assert math.isclose(x, -2.0 + 1.2) and math.isclose(y, 1.0 + 1.6)
    samples = [line(0.1 * k, a, b, v) for k in range(201)]
    steps = [math.dist(p, q) for p, q in zip(samples, samples[1:])]
    assert all(math.isclose(d, 0.1 * v, abs_tol=1e-12) for d in steps)  # constant velocity
    assert line(3.0, a, a, v) == a  # no length: already there


def test_moving_obstacle_sweeps_its_amplitude_along_the_direction_and_crosses_the_demo_path():
    import math

    pos = moving_obstacle.position
    c, d, amp, v = (1.0, -2.0), (3.0, 4.0), 0.5, 0.1
    assert pos(0.0, c, d, amp, v) == c
    quarter = math.pi / 2 * amp / v  # the far end
    x, y = pos(quarter, c, d, amp, v)
    assert math.isclose(x, 1.0 + 0.3) and math.isclose(y, -2.0 + 0.4)
    samples = [pos(0.01 * k, c, d, amp, v) for k in range(4000)]
    speeds = [math.dist(a, b) / 0.01 for a, b in zip(samples, samples[1:])]
    assert max(speeds) <= v + 1e-9 and max(speeds) > 0.99 * v
    assert max(math.dist(p, c) for p in samples) <= amp + 1e-12
    # The defaults sit on the straight line from the start tool position to the goal.
    (sx, sy), (gx, gy), (cx, cy) = (-3.0, 5.0), (3.0, 1.0), moving_obstacle.CENTRE
    off_line = abs((gx - sx) * (cy - sy) - (gy - sy) * (cx - sx)) / math.hypot(gx - sx, gy - sy)
    assert off_line < moving_obstacle.RADIUS


class PublishAfterShutdown(base.ToolNode):
    """A tool whose timer callback publishes after the context was shut down in the middle
    of it, as rclpy's Ctrl-C handler does (`shut_down`), or publishes garbage (a fault)."""

    def __init__(self, shut_down):
        from std_msgs.msg import String

        super().__init__("arm8r_test_tool")
        self.shut_down, self.msg = shut_down, String(data="x")
        self.pub = self.create_publisher(String, "arm8r_test_tool", 10)
        self.create_timer(0.01, self.tick)
        self.finished = None

    def tick(self):
        import rclpy

        if self.shut_down:
            rclpy.shutdown()
            self.pub.publish(self.msg)  # fails: the context is invalid
        else:
            self.pub.publish("not a message")  # fails: a bug, context fine

    def finish(self):
        self.finished = self.interrupted


def test_a_callback_cut_off_by_the_ctrl_c_shutdown_is_an_interruption_and_a_fault_is_not(monkeypatch):
    import pytest
    from conftest import DomainLease

    lease = DomainLease()
    try:
        monkeypatch.setenv("ROS_DOMAIN_ID", str(lease.id))
        made = []
        rc = cli.run(lambda: made.append(PublishAfterShutdown(True)) or made[-1], ["t"], timeout=10)
        assert rc == 0 and made[-1].finished is True  # finish() ran, told it was interrupted
        with pytest.raises(TypeError):
            cli.run(lambda: made.append(PublishAfterShutdown(False)) or made[-1], ["t"], timeout=10)
    finally:
        lease.release()
