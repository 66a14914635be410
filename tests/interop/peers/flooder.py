"""A hostile peer for test_floods.py: publishes NaN goals on /goal and point-obstacle
MarkerArrays with NaN positions on /obstacles as fast as it can for `seconds`, then
prints how many of each it sent. Usage: flooder.py DOMAIN SECONDS"""

import sys
import time

import rclpy
from geometry_msgs.msg import PointStamped
from visualization_msgs.msg import Marker, MarkerArray


def main():
    domain, seconds = int(sys.argv[1]), float(sys.argv[2])
    rclpy.init(domain_id=domain)
    node = rclpy.create_node("flooder")
    goals = node.create_publisher(PointStamped, "/goal", 10)
    obstacles = node.create_publisher(MarkerArray, "/obstacles", 10)
    end = time.monotonic() + 10
    while time.monotonic() < end and not (goals.get_subscription_count() and obstacles.get_subscription_count()):
        rclpy.spin_once(node, timeout_sec=0.05)
    bad = PointStamped()
    bad.header.frame_id = "base_link"
    bad.point.x = float("nan")
    m = Marker()
    m.header.frame_id = "base_link"
    m.ns, m.id, m.type, m.action = "flood", 1, Marker.SPHERE, Marker.ADD
    m.pose.position.x = float("nan")
    m.scale.x = m.scale.y = m.scale.z = 0.2
    arr = MarkerArray(markers=[m])
    print("flooding", flush=True)
    n_goal = n_obs = 0
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        for _ in range(2):
            goals.publish(bad)
            n_goal += 1
        obstacles.publish(arr)
        n_obs += 1
    print(f"sent {n_goal} goals {n_obs} obstacles in {seconds} s", flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
