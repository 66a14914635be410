"""The live view (`foxglove.port`) against a real Foxglove WebSocket client (the protocol
on `websockets`, arm8r_tools/foxglove_ws.py): channels and schemas, message rates, the
scene against /joint_states from rclpy, a goal set from the client, a client that stalls."""

import json
import math
import socket
import time
import urllib.request

import pytest
from conftest import FAST, a8
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from arm8r_tools.foxglove_ws import FoxgloveClient


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


PORT = free_port()
OBSTACLE = (1.5, 2.5, 0.2)
NODE_PARAMS = dict(FAST, goal=[3.0, 1.0], obstacles=list(OBSTACLE), **{"foxglove.port": PORT})
URL = f"ws://127.0.0.1:{PORT}"
PROTOBUF = {"/scene": "foxglove.SceneUpdate", "/tf": "foxglove.FrameTransforms"}
JSON = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/status": "arm8r/Status",
    "/arm8r/view": "arm8r/View",
    "/robot_description": "std_msgs/msg/String",
}


@pytest.fixture
def client(arm8r):
    c = FoxgloveClient(URL)
    yield c
    c.close()


def ns(msg):
    """The stamp of a JSON joint state or view [ns]."""
    st = msg["header"]["stamp"] if "header" in msg else msg["stamp"]
    return st["sec"] * 10**9 + st["nsec"]


def diag_kv(arm8r, diag, key, timeout=5.0):
    arm8r.ros.wait_until(lambda: diag.items and key in a8.diag_values(diag.last())[2], timeout, key)
    return a8.diag_values(diag.last())[2]


def test_channels_and_schemas_as_foxglove_sees_them(arm8r, client):
    have = client.wait_channels(list(PROTOBUF) + list(JSON))
    assert "arm8r" == client.server_info["name"]
    assert "clientPublish" in client.server_info["capabilities"]
    assert "json" in client.server_info.get("supportedEncodings", [])
    for topic, name in PROTOBUF.items():
        ch = have[topic]
        assert (ch["encoding"], ch["schemaName"], ch["schemaEncoding"]) == ("protobuf", name, "protobuf")
        client.decoder(topic)  # the schema is a loadable FileDescriptorSet
    for topic, name in JSON.items():
        ch = have[topic]
        assert (ch["encoding"], ch["schemaName"], ch["schemaEncoding"]) == ("json", name, "jsonschema")
        assert json.loads(ch["schema"])["type"] == "object"


def test_rates_and_contents_match_the_ros_side(arm8r, client):
    ros = arm8r.ros
    js = ros.subscribe(JointState, "/joint_states")
    client.wait_channels(list(PROTOBUF) + list(JSON))
    client.subscribe(list(PROTOBUF) + list(JSON))
    ros.wait_until(lambda: len(js.items) > 10, 5, "/joint_states")
    t0 = time.monotonic()
    ros.spin(3.0)
    t1 = time.monotonic()
    rate = {t: sum(t0 <= a < t1 for a, _, _ in client.received(t)) / (t1 - t0) for t in ["/joint_states", "/tf", "/scene", "/arm8r/view", "/status"]}
    # 50 Hz frames, the scene at every other one (loose bounds: a busy machine is slower).
    for t in ["/joint_states", "/tf", "/arm8r/view", "/status"]:
        assert 25 <= rate[t] <= 55, rate
    assert 12 <= rate["/scene"] <= 28 and rate["/scene"] < 0.7 * rate["/tf"], rate

    # The URDF, sent on subscription: the one the node publishes on /robot_description.
    urdf = client.wait_messages("/robot_description", 1)[0][2]
    assert json.loads(urdf)["data"] == arm8r.description.last().data

    # The frames agree with each other and with the kinematics of their joint positions.
    view = client.json("/arm8r/view")[-1]
    jsm = client.json("/joint_states")
    same = next(m for m in reversed(jsm) if ns(m) == ns(view))
    pts = arm8r.arm.fk(same["position"])
    assert len(view["points"]) == len(pts)
    for (x, y), (vx, vy) in zip(pts, view["points"]):
        assert math.hypot(x - vx, y - vy) < 1e-9
    assert same["name"] == list(js.last().name)
    assert view["obstacles"][0]["center"] == [OBSTACLE[0], OBSTACLE[1]]
    assert view["obstacles"][0]["radius"] == OBSTACLE[2]
    assert len(view["closest"]) == 1 and view["closest"][0]["color"].startswith("#")

    # SceneUpdate: a box per link as wide as the URDF's, the obstacle's disc, one clearance line.
    scene = client.decoder("/scene")(client.received("/scene")[-1][2])
    ent = {e.id: e for e in scene.entities}
    assert set(ent) == {"arm", "goal", "obstacles", "clearance"}
    assert len(ent["arm"].cubes) == len(pts) - 1
    assert all(abs(c.size.y - 0.05) < 1e-12 for c in ent["arm"].cubes), "URDF boxes are 0.05 m wide"
    assert len(ent["obstacles"].cylinders) == 1
    assert abs(ent["obstacles"].cylinders[0].size.x - 2 * OBSTACLE[2]) < 1e-12
    assert len(ent["clearance"].lines) == 1

    # FrameTransforms chained base -> tool land on the tool of the kinematics.
    tf = client.decoder("/tf")(client.received("/tf")[-1][2])
    assert len(tf.transforms) >= len(pts) - 1
    frames = {t.parent_frame_id: t for t in tf.transforms}
    x = y = yaw = 0.0
    frame = "base_link"  # the URDF's root
    for _ in range(len(tf.transforms)):
        t = frames.get(frame)
        if t is None:
            break
        c, s = math.cos(yaw), math.sin(yaw)
        x, y = x + c * t.translation.x - s * t.translation.y, y + s * t.translation.x + c * t.translation.y
        yaw += 2 * math.atan2(t.rotation.z, t.rotation.w)
        frame = t.child_frame_id
    stamp = tf.transforms[0].timestamp  # google.protobuf.Timestamp
    tool_q = [m for m in client.json("/joint_states") if ns(m) == stamp.seconds * 10**9 + stamp.nanos]
    assert tool_q, "a joint state with the transforms' stamp"
    tx, ty = arm8r.arm.fk(tool_q[-1]["position"])[-1]
    assert math.hypot(x - tx, y - ty) < 1e-6, ((x, y), (tx, ty))


def test_a_goal_from_the_client_moves_the_arm_and_a_bad_one_is_refused(arm8r, client):
    ros = arm8r.ros
    js = ros.subscribe(JointState, "/joint_states")
    diag = ros.subscribe(DiagnosticArray, "/diagnostics")
    kv = diag_kv(arm8r, diag, "foxglove_clients")
    assert kv["foxglove_clients"] == "1" and kv["foxglove_dropped"].isdigit()
    rejected = int(kv["rejected_inputs"])
    goal_ch = client.advertise("/goal")
    clicked = client.advertise("/clicked_point")
    client.publish(clicked, {"header": {"frame_id": "map"}, "point": {"x": 1.0, "y": 1.0}})
    client.publish(clicked, b"{not json")
    goal = (-2.0, 4.0)
    time.sleep(0.1)
    client.publish(goal_ch, {"header": {"frame_id": "base_link"}, "point": {"x": goal[0], "y": goal[1], "z": 0.0}})

    def err():
        x, y = arm8r.arm.fk(arm8r.arm.positions(js.last()))[-1]
        return math.hypot(x - goal[0], y - goal[1])

    ros.wait_until(lambda: js.items and err() < 3 * FAST["eps"], 30, "the client's goal reached")
    ros.wait_until(lambda: a8.diag_values(diag.last())[2]["goal"].split() == [f"{goal[0]:.6f}", f"{goal[1]:.6f}"], 3, "goal in /diagnostics")
    kv = a8.diag_values(diag.last())[2]
    assert int(kv["rejected_inputs"]) == rejected + 2, "the wrong frame and the bad JSON"
    assert "foxglove /clicked_point" in arm8r.node.stderr()


def test_a_stalled_client_costs_the_others_nothing(arm8r, client):
    ros = arm8r.ros
    js = ros.subscribe(JointState, "/joint_states")
    # A client that subscribes to everything and then never reads: its socket fills up.
    stalled = FoxgloveClient(URL, read=False)
    try:
        # It reads no advertisement: the channel ids come from the other client (one
        # server, the same ids for every client).
        topics = list(client.wait_channels(list(PROTOBUF) + list(JSON)))
        ids = {t: c["id"] for t, c in client.by_topic().items()}
        subs = [{"id": i + 1, "channelId": ids[t]} for i, t in enumerate(topics)]
        stalled.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        client.subscribe(["/joint_states"])
        ros.spin(4.0)
        t0 = time.monotonic()
        ros.spin(3.0)
        ros_rate = len(js.since(t0)) / 3.0
        ws_rate = sum(a >= t0 for a, _, _ in client.received("/joint_states")) / 3.0
        # The node's own rate is 100 Hz and the live frames 50 Hz; generous bounds.
        assert ros_rate > 70, ros_rate
        assert ws_rate > 25, ws_rate
    finally:
        stalled.close()


def test_the_page_and_the_urdf_over_plain_http(arm8r):
    page = urllib.request.urlopen(f"http://127.0.0.1:{PORT}/", timeout=5).read().decode()
    assert "<title>arm8r live view</title>" in page
    assert "http://" not in page.replace("http://www.w3.org", ""), "the page fetches nothing from outside"
    urdf = urllib.request.urlopen(f"http://127.0.0.1:{PORT}/robot.urdf", timeout=5).read().decode()
    assert urdf == arm8r.description.last().data
    with pytest.raises(urllib.error.HTTPError) as e:
        urllib.request.urlopen(f"http://127.0.0.1:{PORT}/nothing", timeout=5)
    assert e.value.code == 404


def test_a_bad_address_or_a_port_in_use_stops_start_up_naming_the_parameter(arm8r_bin, tmp_path):
    from conftest import DomainLease, NodeProcess

    lease = DomainLease()
    try:
        with socket.socket() as busy:
            busy.bind(("127.0.0.1", 0))
            busy.listen()
            cases = [
                ({"foxglove.port": free_port(), "foxglove.address": "localhost"}, "foxglove.address"),
                ({"foxglove.port": busy.getsockname()[1]}, "foxglove.port"),
            ]
            for params, name in cases:
                node = NodeProcess(arm8r_bin, lease.id, tmp_path, params=params)
                rc = node.proc.wait(20)
                err = node.stderr()
                assert rc != 0 and f"'{name}'" in err, (rc, err[-2000:])
    finally:
        lease.release()
