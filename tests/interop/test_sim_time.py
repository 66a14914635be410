"""Sim time: with use_sim_time the node ticks on /clock (rosgraph_msgs/Clock) from an rclpy
publisher, as a controller under Gazebo or MuJoCo does: no tick before the first /clock,
JointState stamped with sim time, one tick per period of sim time, none once /clock stops."""

from conftest import FAST
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

RATE_HZ = 50.0
NODE_PARAMS = dict(FAST, use_sim_time=True, rate_hz=RATE_HZ, goal=[3.0, 1.0])

T0 = 1_000_000_000_000  # sim time of the first /clock [ns]: 1000 s
SIM_STEP = 2_000_000  # sim time per /clock message [ns]
WALL_STEP = 0.01  # wall time between /clock messages [s]: sim runs at 0.2x real time
MESSAGES = 300
PERIOD = int(1e9 / RATE_HZ)


def clock_msg(ns):
    m = Clock()
    m.clock.sec, m.clock.nanosec = divmod(ns, 1_000_000_000)
    return m


def stamp_ns(m):
    return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec


def test_the_node_ticks_on_sim_time(arm8r):
    ros = arm8r.ros
    js = ros.subscribe(JointState, "/joint_states", qos=100)
    # As a simulator publishes it (rclcpp's ClockQoS is best effort too).
    pub = ros.publisher(Clock, "/clock", qos=QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))

    # No /clock yet: no tick, however long we wait on the wall clock.
    ros.spin(1.5)
    assert not js.items, f"{len(js.items)} JointStates before the first /clock"

    published = []
    for k in range(MESSAGES):
        t = T0 + k * SIM_STEP
        pub.publish(clock_msg(t))
        published.append(t)
        ros.spin(WALL_STEP)
    ros.spin(0.3)  # the last JointStates in flight
    stamps = [stamp_ns(m) for m in js.msgs]
    assert stamps, "no JointState while /clock ran"

    # Every stamp is a sim time the node heard, never the wall clock.
    assert set(stamps) <= set(published), sorted(set(stamps) - set(published))[:5]
    # One tick per period of sim time: here every 10th /clock, so exactly on the grid.
    sim_span = published[-1] - published[0]
    expected = sim_span // PERIOD + 1
    assert expected * 0.9 <= len(stamps) <= expected, (len(stamps), expected)
    assert stamps[0] == T0, "the first /clock ticks at once"
    gaps = {b - a for a, b in zip(stamps, stamps[1:])}
    assert all(g > 0 and g % PERIOD == 0 for g in gaps), sorted(gaps)
    # 3 s of wall time at 50 Hz would be ~150 ticks: the count followed sim time.
    assert len(stamps) < 0.5 * MESSAGES * WALL_STEP * RATE_HZ

    # /clock stops: the ticks stop with it.
    n = len(js.items)
    ros.spin(1.0)
    assert len(js.items) == n, f"{len(js.items) - n} ticks without /clock"
