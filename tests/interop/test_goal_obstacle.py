"""Goals and obstacles from rclpy: reached, avoided, markers keep up."""

import math
import time

from conftest import FAST, a8
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

NODE_PARAMS = dict(FAST, goal=[3.0, 1.0])
GOAL = (2.0, 4.0)
GOAL2 = (4.0, 2.0)


def ee_error(arm8r, js, goal):
    q = arm8r.arm.positions(js.last())
    x, y = arm8r.arm.fk(q)[-1]
    return math.hypot(x - goal[0], y - goal[1])


def test_goal_from_rclpy_is_reached(arm8r):
    ros = arm8r.ros
    js = ros.subscribe(JointState, "/joint_states")
    diag = ros.subscribe(DiagnosticArray, "/diagnostics")
    pub = ros.publisher(PointStamped, "/goal")
    pub.publish(a8.point_stamped(*GOAL))
    eps = FAST["eps"]
    ros.wait_until(lambda: js.items and ee_error(arm8r, js, GOAL) < 3 * eps, 20, "goal reached")
    # The diagnostics (1 Hz) catch up and say converged; the arm holds there.
    ros.wait_until(
        lambda: diag.items and a8.diag_values(diag.last())[2]["converged"] == "true",
        5,
        "diagnostics: converged",
    )
    ros.spin(0.5)
    assert ee_error(arm8r, js, GOAL) < 3 * eps
    assert max(abs(v) for v in js.last().velocity) < 1e-6, "holds still at the goal"
    level, message, kv = a8.diag_values(diag.last())
    assert kv["goal"].split() == [f"{GOAL[0]:.6f}", f"{GOAL[1]:.6f}"]
    assert kv["converged"] == "true" and float(kv["error"]) < eps, kv
    assert kv["status"] == "goal reached" and level == 0


def test_point_obstacle_is_avoided_and_marker_moves_away(arm8r):
    ros = arm8r.ros
    js = ros.subscribe(JointState, "/joint_states")
    mk = ros.subscribe(MarkerArray, "/closest_point")
    ros.wait_until(lambda: js.items and mk.items, 5, "joint_states and markers")
    # An obstacle 0.15 m beside the middle of link 4, well inside the 0.3 m influence.
    pts = arm8r.arm.fk(arm8r.arm.positions(js.last()))
    (ax, ay), (bx, by) = pts[3], pts[4]
    mx, my = (ax + bx) / 2, (ay + by) / 2
    nx, ny = -(by - ay), bx - ax
    norm = math.hypot(nx, ny)
    obs = (mx + 0.15 * nx / norm, my + 0.15 * ny / norm)
    start = a8.arm_distance(pts, obs)
    ee_error_start = ee_error(arm8r, js, GOAL2)
    assert 0.1 < start < 0.2, start
    pub = ros.publisher(PointStamped, "/obstacle")
    goal_pub = ros.publisher(PointStamped, "/goal")
    t0 = time.monotonic()
    pub.publish(a8.point_stamped(*obs))
    # TPRR escapes at the task's speed (alpha2 * v): resting at a goal it barely moves, so
    # send it on to another goal past the obstacle.
    goal_pub.publish(a8.point_stamped(*GOAL2))
    ros.spin(5.0)
    clearances = [a8.arm_distance(arm8r.arm.fk(arm8r.arm.positions(m)), obs) for m in js.since(t0)]
    assert min(clearances) > 0.0, "the arm touched the obstacle"
    assert clearances[-1] > start + 0.05, (start, clearances[-1])

    def cp_distance(msg):
        for m in msg.markers:
            if m.ns == "closest_point" and m.action == 0:
                line = next(x for x in msg.markers if x.ns == "closest_line" and x.id == m.id)
                o = line.points[1]
                if math.hypot(o.x - obs[0], o.y - obs[1]) < 1e-9:
                    p = m.pose.position
                    return math.hypot(p.x - obs[0], p.y - obs[1])
        return None

    seen = [d for d in (cp_distance(m) for m in mk.since(t0)) if d is not None]
    assert len(seen) > 10, "closest point marker for the new obstacle"
    assert seen[-1] > seen[0] + 0.05, (seen[0], seen[-1])
    assert ee_error(arm8r, js, GOAL2) < ee_error_start - 0.5


def test_marker_array_obstacles_add_modify_delete(arm8r):
    ros = arm8r.ros
    diag = ros.subscribe(DiagnosticArray, "/diagnostics")
    mk = ros.subscribe(MarkerArray, "/closest_point")
    pub = ros.publisher(MarkerArray, "/obstacles")

    def count():
        ros.spin(1.2)
        diag.clear()
        ros.wait_until(lambda: diag.items, 3, "diagnostics")
        return int(a8.diag_values(diag.last())[2]["obstacles"])

    base = count()  # the /obstacle one from the previous test
    far = [(-6.0, -6.0), (6.0, -6.0)]
    arr = MarkerArray()
    arr.markers = [
        a8.obstacle_marker("test", 1, *far[0], 0.2),
        a8.obstacle_marker("test", 2, *far[1], 0.1, kind=3),
    ]
    pub.publish(arr)
    assert count() == base + 2
    bodies = [m for m in mk.last().markers if m.ns == "obstacle" and m.action == 0]
    radii = sorted(round(m.scale.x / 2, 6) for m in bodies if m.pose.position.y == -6.0)
    assert radii == [0.1, 0.2]
    ids = {m.id for m in bodies if m.pose.position.y == -6.0}
    # MODIFY moves, keeping the marker id
    arr.markers = [a8.obstacle_marker("test", 1, -5.0, -6.0, 0.2)]
    pub.publish(arr)
    assert count() == base + 2
    moved = [m for m in mk.last().markers if m.ns == "obstacle" and m.pose.position.x == -5.0]
    assert len(moved) == 1 and moved[0].id in ids
    # DELETE one: a DELETE marker for its id goes out
    mk.clear()
    arr.markers = [a8.obstacle_marker("test", 1, 0, 0, 0, action=2)]
    pub.publish(arr)
    assert count() == base + 1
    deletes = {(m.ns, m.id) for msg in mk.msgs for m in msg.markers if m.action == 2}
    assert ("closest_point", moved[0].id) in deletes and ("influence", moved[0].id) in deletes
    # DELETEALL of namespace "test" leaves the others
    arr.markers = [a8.obstacle_marker("test", 0, 0, 0, 0, action=3)]
    pub.publish(arr)
    assert count() == base
