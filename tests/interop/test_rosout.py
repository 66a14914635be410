"""/rosout: the node's log records as rcl_interfaces/Log (name, level, file, function,
line) besides stderr, and the tools' refusal verdict read from it; RViz-style goals."""

import time

from conftest import FAST, a8, run_tool
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, PoseStamped
from rcl_interfaces.msg import Log

NODE_PARAMS = dict(FAST, goal=[3.0, 1.0])


def rosout(arm8r):
    if not hasattr(arm8r, "rosout"):
        arm8r.rosout = arm8r.ros.subscribe(Log, "/rosout", a8.latched_qos(depth=100))
        arm8r.ros.spin(0.5)
    return arm8r.rosout


def test_a_refused_goal_is_a_warning_on_rosout(arm8r):
    logs = rosout(arm8r)
    goal = arm8r.ros.publisher(PointStamped, "/goal")
    sent = time.time()
    goal.publish(a8.point_stamped(2.0, 2.0, "map"))

    def refusal():
        return [m for m in logs.msgs if m.level == 30 and "/goal" in m.msg and "'map'" in m.msg]

    arm8r.ros.wait_until(refusal, 5, "the refusal on /rosout")
    log = refusal()[0]
    assert log.name == "arm8r"
    assert log.file.endswith(".rs") and log.line > 0, (log.file, log.line)
    assert log.function.startswith("arm8r::node"), log.function
    assert abs(log.stamp.sec + 1e-9 * log.stamp.nanosec - sent) < 5.0
    # The same record went to stderr.
    assert "frame_id 'map'" in arm8r.node.stderr()


def test_start_up_records_reach_a_late_subscriber(arm8r):
    """/rosout is transient local (as rcl's): the start-up line is there for a late joiner."""
    logs = rosout(arm8r)
    arm8r.ros.wait_until(lambda: any("up: domain" in m.msg for m in logs.msgs), 5,
                         "the node's start-up record")
    up = next(m for m in logs.msgs if "up: domain" in m.msg)
    assert up.level == 20 and "/arm8r" in up.msg


def test_set_goal_reads_the_refusal_from_rosout(arm8r):
    """The verdict quotes the node's own warning, which only /rosout carries (the
    diagnostics path would say 'rejected_inputs went from')."""
    bad = run_tool(arm8r.lease.id, "set_goal", 1.5, 2.5, "--frame", "odom")
    assert bad.returncode == 2, (bad.stdout, bad.stderr)
    assert "REFUSED" in bad.stderr and "frame_id 'odom'" in bad.stderr, bad.stderr
    bad = run_tool(arm8r.lease.id, "obstacles", "add", 4, 1, 1, "--radius", 0.2, "--frame", "odom")
    assert bad.returncode == 2 and "frame_id 'odom'" in bad.stderr, (bad.stdout, bad.stderr)


def goal_kv(arm8r, diag):
    v = arm8r.diag(diag)
    return [float(x) for x in v[2]["goal"].split()] if v else None


def test_rviz_goal_pose_and_clicked_point_set_the_goal(arm8r):
    ros = arm8r.ros
    diag = ros.subscribe(DiagnosticArray, "/diagnostics")
    pose = ros.publisher(PoseStamped, "/goal_pose")
    msg = PoseStamped()
    msg.header.frame_id = "base_link"
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = 2.5, 1.5, 9.0
    msg.pose.orientation.z, msg.pose.orientation.w = 0.7071, 0.7071  # ignored
    pose.publish(msg)
    ros.wait_until(lambda: goal_kv(arm8r, diag) == [2.5, 1.5], 4, "goal from /goal_pose")
    clicked = ros.publisher(PointStamped, "/clicked_point")
    clicked.publish(a8.point_stamped(-1.0, 2.0, ""))  # empty frame: base_link
    ros.wait_until(lambda: goal_kv(arm8r, diag) == [-1.0, 2.0], 4, "goal from /clicked_point")
    # Same frame rules: a foreign frame is refused and the goal stays.
    msg.header.frame_id = "map"
    msg.pose.position.x = 0.5
    pose.publish(msg)
    logs = rosout(arm8r)
    ros.wait_until(lambda: any("/goal_pose" in m.msg and "'map'" in m.msg for m in logs.msgs), 4,
                   "the /goal_pose refusal")
    diag.clear()
    ros.wait_until(lambda: diag.items, 3, "diagnostics")
    assert goal_kv(arm8r, diag) == [-1.0, 2.0]
