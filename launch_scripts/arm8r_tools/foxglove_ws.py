"""A small Foxglove WebSocket protocol client (subprotocol foxglove.sdk.v1) on `websockets`:
what the live view's tests and its bench use to watch the node as the Foxglove app does.

    c = FoxgloveClient("ws://127.0.0.1:8765")
    c.wait_channels(["/joint_states"])
    c.subscribe(["/joint_states"])
    ch = c.advertise("/goal")
    c.publish(ch, {"header": {"frame_id": "base_link"}, "point": {"x": 2.0, "y": 4.0}})

Messages are kept per topic as (arrival time [monotonic s], log time [ns], payload bytes).
Protobuf channels (foxglove.SceneUpdate, ...) decode with `decoder(topic)`.
"""

import base64
import json
import struct
import threading
import time
from collections import defaultdict

from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"


class FoxgloveClient:
    def __init__(self, url, timeout=5.0, read=True):
        """Connects to `url`; with read=False nothing is read after the handshake (a client
        that stalls: its socket fills up)."""
        self.ws = connect(url, subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=timeout)
        self.server_info = json.loads(self.ws.recv(timeout))
        assert self.server_info.get("op") == "serverInfo", self.server_info
        self.channels = {}  # id -> advertised channel
        self.messages = defaultdict(list)  # topic -> [(arrival, log_time, payload)]
        self.errors = []  # status messages from the server
        self._subs = {}  # subscription id -> topic
        self._next_sub = 1
        self._next_chan = 1
        self._lock = threading.Lock()
        self._closed = False
        self._reader = None
        if read:
            self._reader = threading.Thread(target=self._read, daemon=True)
            self._reader.start()

    def _read(self):
        while not self._closed:
            try:
                m = self.ws.recv()
            except Exception:
                return
            now = time.monotonic()
            if isinstance(m, str):
                msg = json.loads(m)
                op = msg.get("op")
                with self._lock:
                    if op == "advertise":
                        for ch in msg["channels"]:
                            self.channels[ch["id"]] = ch
                    elif op == "unadvertise":
                        for cid in msg["channelIds"]:
                            self.channels.pop(cid, None)
                    elif op == "status":
                        self.errors.append(msg)
                continue
            if m[0] == 1:  # message data: u32 subscription id, u64 log time, payload
                sub, log_time = struct.unpack_from("<IQ", m, 1)
                with self._lock:
                    topic = self._subs.get(sub)
                    if topic is not None:
                        self.messages[topic].append((now, log_time, bytes(m[13:])))

    def by_topic(self):
        with self._lock:
            return {ch["topic"]: ch for ch in self.channels.values()}

    def wait_channels(self, topics, timeout=5.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            have = self.by_topic()
            if all(t in have for t in topics):
                return have
            time.sleep(0.02)
        raise AssertionError(f"channels {topics} not advertised; have {sorted(self.by_topic())}")

    def subscribe(self, topics):
        have = self.by_topic()
        subs = []
        with self._lock:
            for t in topics:
                sid = self._next_sub
                self._next_sub += 1
                self._subs[sid] = t
                subs.append({"id": sid, "channelId": have[t]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def advertise(self, topic, encoding="json", schema_name="geometry_msgs/msg/PointStamped"):
        cid = self._next_chan
        self._next_chan += 1
        self.ws.send(json.dumps({"op": "advertise", "channels": [
            {"id": cid, "topic": topic, "encoding": encoding, "schemaName": schema_name}]}))
        return cid

    def publish(self, channel_id, payload):
        if not isinstance(payload, (bytes, bytearray)):
            payload = json.dumps(payload).encode()
        self.ws.send(struct.pack("<BI", 1, channel_id) + bytes(payload))

    def received(self, topic):
        with self._lock:
            return list(self.messages[topic])

    def json(self, topic):
        """The JSON messages of `topic` so far."""
        return [json.loads(p) for _, _, p in self.received(topic)]

    def wait_messages(self, topic, n=1, timeout=5.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            got = self.received(topic)
            if len(got) >= n:
                return got
            time.sleep(0.02)
        raise AssertionError(f"{topic}: {len(self.received(topic))} messages in {timeout} s, wanted {n}")

    def decoder(self, topic):
        """A function bytes -> protobuf message for a protobuf channel (its schema, a
        base64 FileDescriptorSet, loaded into a pool of its own)."""
        from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

        ch = self.by_topic()[topic]
        assert ch["encoding"] == "protobuf", ch["encoding"]
        fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(ch["schema"]))
        pool = descriptor_pool.DescriptorPool()
        pending = list(fds.file)
        while pending:  # dependencies first, whatever order the set lists them in
            left = []
            for f in pending:
                try:
                    pool.Add(f)
                except Exception:
                    left.append(f)
            if len(left) == len(pending):
                raise AssertionError(f"{topic}: schema files do not resolve: {[f.name for f in left]}")
            pending = left
        cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(ch["schemaName"]))
        return cls.FromString

    def close(self):
        self._closed = True
        try:
            self.ws.close()
        except Exception:
            pass
