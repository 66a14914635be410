"""What every arm8r tool and the interop tests share: the arm read from its URDF, planar
geometry, the node's names and message helpers.

    from arm8r_tools import common as a8
    a8.loopback_defaults()          # before rclpy creates a context
    arm = a8.Arm.from_urdf(text)    # joint names, link lengths, limits
    pts = arm.fk(q)                 # joint and tool positions in base_link

Nothing here imports rclpy at module level, so the geometry is usable (and testable)
without ROS.
"""

import math
import os
import xml.etree.ElementTree as ET

NODE = "arm8r"
BASE_FRAME = "base_link"
STATUS_NAME = "arm8r: controller"

# Topic names as the node uses them. Relative names resolve in the tool's namespace (the
# root unless `--ros-args -r __ns:=/arm1` says otherwise), as the node's do (run it with
# the same `__ns`); /diagnostics and /rosout are global by ROS convention.
GOAL = "goal"
OBSTACLE = "obstacle"
OBSTACLES = "obstacles"
JOINT_STATES = "joint_states"
CLOSEST_POINT = "closest_point"
ROBOT_DESCRIPTION = "robot_description"
DIAGNOSTICS = "/diagnostics"
ROSOUT = "/rosout"
COMMANDS = "/forward_velocity_controller/commands"

# visualization_msgs/Marker constants (the node reads SPHERE and CYLINDER).
SPHERE, CYLINDER = 2, 3
ADD, DELETE, DELETEALL = 0, 2, 3


def loopback_defaults(domain_id=None):
    """Keeps DDS on 127.0.0.1 unless the caller's environment says otherwise."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DISTRO", "jazzy")
    os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    if domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(domain_id)


class Arm:
    """A planar serial arm read from the node's URDF (revolute joints about +z)."""

    def __init__(self, joint_names, lengths, limits):
        self.joint_names = joint_names
        self.lengths = lengths
        self.limits = limits  # (lower, upper, velocity, effort) per joint

    @classmethod
    def from_urdf(cls, text):
        root = ET.fromstring(text)
        joints = root.findall("joint")
        by_parent = {j.find("parent").get("link"): j for j in joints}
        children = {j.find("child").get("link") for j in joints}
        link = next(l.get("name") for l in root.findall("link") if l.get("name") not in children)
        chain = []
        while link in by_parent:
            j = by_parent[link]
            chain.append(j)
            link = j.find("child").get("link")
        names, offsets, limits = [], [], []
        for j in chain:
            o = j.find("origin")
            xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
            offsets.append(math.hypot(xyz[0], xyz[1]))
            if j.get("type") in ("revolute", "continuous"):
                names.append(j.get("name"))
                lim = j.find("limit")
                limits.append(
                    (
                        float(lim.get("lower", -math.pi)) if lim is not None else -math.pi,
                        float(lim.get("upper", math.pi)) if lim is not None else math.pi,
                        float(lim.get("velocity", 1.0)) if lim is not None else 1.0,
                        float(lim.get("effort", 0.0)) if lim is not None else 0.0,
                    )
                )
        # Link i runs from joint i to the next joint (or the tool): the next origin offset.
        lengths = offsets[1 : len(names) + 1]
        if not names or len(lengths) != len(names):
            raise ValueError("URDF is not a planar serial chain ending in a tool frame")
        return cls(names, lengths, limits)

    @property
    def reach(self):
        return sum(self.lengths)

    def fk(self, q):
        """Joint 1 (origin) .. joint N, then the tool: N+1 (x, y) points."""
        pts = [(0.0, 0.0)]
        a = x = y = 0.0
        for qi, li in zip(q, self.lengths):
            a += qi
            x += li * math.cos(a)
            y += li * math.sin(a)
            pts.append((x, y))
        return pts

    def positions(self, msg):
        """Joint positions in URDF order from a JointState (matched by name)."""
        index = {n: i for i, n in enumerate(msg.name)}
        return [msg.position[index[n]] for n in self.joint_names]


def segment_distance(p, a, b):
    ax, ay = a
    bx, by = b
    px, py = p
    dx, dy = bx - ax, by - ay
    l2 = dx * dx + dy * dy
    t = 0.0 if l2 == 0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / l2))
    return math.hypot(ax + t * dx - px, ay + t * dy - py)


def arm_distance(points, p):
    """Distance from point p to the arm drawn by its FK points."""
    return min(segment_distance(p, points[i], points[i + 1]) for i in range(len(points) - 1))


def diag_values(msg):
    """The arm8r status of a DiagnosticArray as (level, message, {key: value}) or None."""
    for st in msg.status:
        if st.name == STATUS_NAME:
            level = st.level if isinstance(st.level, int) else ord(st.level)
            return level, st.message, {kv.key: kv.value for kv in st.values}
    return None


def latched_qos(depth=1):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


def point_stamped(x, y, frame=BASE_FRAME):
    from geometry_msgs.msg import PointStamped

    m = PointStamped()
    m.header.frame_id = frame
    m.point.x = float(x)
    m.point.y = float(y)
    return m


def obstacle_marker(ns, mid, x, y, radius, action=0, frame=BASE_FRAME, kind=2):
    """A SPHERE (kind=2) or CYLINDER (3) obstacle marker of body `radius`."""
    from visualization_msgs.msg import Marker

    m = Marker()
    m.header.frame_id = frame
    m.ns = ns
    m.id = int(mid)
    m.type = kind
    m.action = action
    m.pose.position.x = float(x)
    m.pose.position.y = float(y)
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = float(2 * radius)
    m.color.r = m.color.a = 1.0
    return m
