"""Issue 21's sequence, as a new user tried it, from ten start poses: on the node's defaults
(sim mode) a point obstacle at (0.5, 2.0) on `obstacle`, then goal (2.0, 2.5), then
`controller:=apf`, and later `controller:=tprr`.

What must hold in every run: after the switch the goal error never grows by more than
5 cm over the error at the switch: tprr's avoidance is its secondary task, in the primary's
null space; the pipeline takes out of every step the part that moves the tool away from the
goal wherever a step within the limits does not, and brakes where the arm could not brake
later without the error rising (the goal-progress stage's braking room). Whether the node
said "losing ground" (status 21, as status or condition in /diagnostics) is printed. The run ends either at the goal or with a status that says why not (never
"goal reached" or `converged: true` away from the goal). The arm never touches the
obstacle, by our own forward kinematics from /joint_states with the links' thickness. The
test prints every run's figures (error at the switch, worst after it, last) so the share of
runs that lose ground at all can be read off.

The start poses are drawn from a fixed seed within the joint limits, two of them with joints
at their limits, each at least 0.2 m from the obstacle. No timing asserts: each phase is
long enough on a loaded machine for the claims to be about the arm, not the clock.
"""

import math
import random
import time

import pytest
from conftest import Harness, a8
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from sensor_msgs.msg import JointState

OBSTACLE = (0.5, 2.0)
GOAL = (2.0, 2.5)
RUNS = 10
APF_SECONDS = 6.0
TPRR_SECONDS = 10.0
LOST_GROUND = 0.05  # m: the bound on growth after the switch
LINK_RADIUS = 0.025  # m: half the links' thickness (the URDF's collision width / 2)
LIMIT_MARGIN = 0.05  # rad: the node keeps this far inside the position limits
LOSING = "losing ground"  # status 21's text begins so


def set_controller(ros, name):
    value = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=name)
    req = SetParameters.Request(parameters=[Parameter(name="controller", value=value)])
    res = ros.call(SetParameters, "/arm8r/set_parameters", req).results[0]
    assert res.successful, (name, res.reason)


def start_poses(arm, count, seed=21):
    """`count` poses inside the limits, clear of the obstacle; runs 0 and 1 put every other
    joint at a limit (less the node's margin), the rest are uniform inside."""
    rng = random.Random(seed)
    poses = []
    while len(poses) < count:
        q = []
        for i, (lo, hi, _v, _e) in enumerate(arm.limits):
            lo, hi = lo + LIMIT_MARGIN, hi - LIMIT_MARGIN
            if len(poses) < 2 and i % 2 == len(poses):
                q.append(rng.choice((lo, hi)))
            else:
                q.append(rng.uniform(lo, hi))
        if a8.arm_distance(arm.fk(q), OBSTACLE) > 0.2:
            poses.append(q)
    return poses


def stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def goal_error(arm, q):
    x, y = arm.fk(q)[-1]
    return math.hypot(x - GOAL[0], y - GOAL[1])


@pytest.fixture(scope="module")
def arm(arm8r_bin, tmp_path_factory):
    h = Harness(arm8r_bin, tmp_path_factory.mktemp("arm"), args=["node"])
    try:
        return h.arm
    finally:
        h.close()


def run_sequence(arm8r_bin, workdir, q0):
    workdir.mkdir()
    h = Harness(arm8r_bin, workdir, params={"initial_positions": q0})
    try:
        ros = h.ros
        js = ros.subscribe(JointState, "/joint_states")
        diag = ros.subscribe(DiagnosticArray, "/diagnostics")
        ros.wait_until(lambda: js.items, 10, "joint_states")
        ros.publisher(PointStamped, "/obstacle").publish(a8.point_stamped(*OBSTACLE))
        ros.spin(0.3)
        ros.publisher(PointStamped, "/goal").publish(a8.point_stamped(*GOAL))
        set_controller(ros, "apf")
        ros.spin(APF_SECONDS)
        js.clear()
        set_controller(ros, "tprr")
        # The switch takes effect at the node's first tick after the set was accepted: the
        # error there is the baseline (apf's motion while the request was in flight is
        # apf's, not tprr's). Stamps are this host's clock, as time.time().
        switched = time.time()
        diag.clear()
        ros.spin(TPRR_SECONDS)
        phase = [a8.diag_values(m) for m in diag.msgs]
        diag.clear()
        ros.wait_until(lambda: diag.items, 5, "diagnostics")
        after = [m for m in js.msgs if stamp(m) >= switched]
        at_switch = goal_error(h.arm, h.arm.positions(after[0]))
        qs = [h.arm.positions(m) for m in after]
        errors = [goal_error(h.arm, q) for q in qs]
        clearance = min(a8.arm_distance(h.arm.fk(q), OBSTACLE) for q in qs) - LINK_RADIUS
        said_losing = any(
            d and (d[2]["status_code"] == "21" or LOSING in d[2]["conditions"]) for d in phase
        )
        return at_switch, errors, clearance, h.diag(diag), said_losing
    finally:
        rc, _ = h.close()
        assert rc == 0, h.node.stderr()[-3000:]


def test_apf_then_tprr_never_loses_ground_from_ten_poses(arm8r_bin, arm, tmp_path):
    eps = 0.01  # the node's default eps
    outcomes, failures = [], []
    for k, q0 in enumerate(start_poses(arm, RUNS)):
        at_switch, errors, clearance, (level, message, kv), said_losing = run_sequence(
            arm8r_bin, tmp_path / f"run{k}", q0
        )
        worst = max(errors)
        reached = errors[-1] < eps
        outcome = (k, round(at_switch, 4), round(worst, 4), round(errors[-1], 4), said_losing, message)
        outcomes.append(outcome)
        if worst > at_switch + LOST_GROUND:
            failures.append(("lost more than 5 cm after the switch", outcome))
        if clearance <= 0.0:
            failures.append(("touched the obstacle", k, clearance))
        if not reached and (kv["converged"] != "false" or message == "goal reached"):
            failures.append(("converged away from the goal", outcome, kv))
    print("\n".join(map(str, outcomes)))
    assert not failures, failures
