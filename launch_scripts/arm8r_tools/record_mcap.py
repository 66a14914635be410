"""Records topics to an MCAP file as `ros2 bag record -s mcap` does, for Foxglove, `ros2 bag`
and the mcap tools: profile "ros2", one ros2msg schema per type (the Jazzy .msg text with
every dependent type appended), CDR messages exactly as received.

    arm8r-record-mcap --out out/run.mcap --duration 10                  # the node's topics
    arm8r-record-mcap --out out/run.mcap joint_states /diagnostics      # chosen ones
    arm8r-record-mcap --info out/run.mcap                               # what a file holds

Topic types come from the ROS graph (a topic is recorded once a publisher of it is
seen). The schema text is built like rosbag2's local message definition source: the
root type's .msg file, then for each dependency (depth first, each once) a line of 80
'=', "MSG: pkg/Type" and its .msg file, read from the packages' share directories.
Channel metadata carries no QoS profiles: `ros2 bag play` falls back to its defaults.
"""

import functools
import os
import re
import sys
import time
from pathlib import Path

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from . import base, cli
from . import common as a8

DEFAULT_TOPICS = [a8.JOINT_STATES, a8.CLOSEST_POINT, a8.DIAGNOSTICS, a8.ROBOT_DESCRIPTION,
                  a8.GOAL, a8.OBSTACLE, a8.OBSTACLES, a8.COMMANDS, a8.ROSOUT]
PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
              "int32", "uint32", "int64", "uint64", "string", "wstring"}
FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
DELIMITER = "=" * 80 + "\n"


def prefixes():
    """Install prefixes holding share/<pkg>: $AMENT_PREFIX_PATH (a sourced ROS install),
    then this Python's prefix (the ROS wheels in a venv put share/ there, with no
    AMENT_PREFIX_PATH set)."""
    return [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p] + [sys.prefix]


def msg_file(pkg_type):
    """The .msg text of 'pkg/Type' or 'pkg/msg/Type'."""
    parts = pkg_type.split("/")
    pkg, name = parts[0], parts[-1]
    sub = parts[1] if len(parts) == 3 else "msg"
    tried = [Path(p) / "share" / pkg / sub / f"{name}.msg" for p in prefixes()]
    for path in tried:
        if path.is_file():
            return path.read_text()
    raise FileNotFoundError(f"no .msg definition for {pkg_type} (looked for {', '.join(map(str, tried))})")


def dependencies(text, package):
    """Field types of a .msg text that are messages, as 'pkg/Type', sorted (as std::set)."""
    deps = set()
    for t in FIELD_TYPE.findall(text):
        if t in PRIMITIVES or t.split("<")[0] in PRIMITIVES:
            continue
        deps.add(t if "/" in t else f"{package}/{t}")
    return sorted(deps)


def message_definition(type_name):
    """The complete ros2msg definition of e.g. 'sensor_msgs/msg/JointState'."""
    seen = set()

    def walk(name):
        text = msg_file(name)
        out = text
        for dep in dependencies(text, name.split("/")[0]):
            if dep not in seen:
                seen.add(dep)
                out += "\n" + DELIMITER + f"MSG: {dep}\n" + walk(dep)
        return out

    return walk(type_name)


def message_class(type_name):
    import importlib

    pkg, sub, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{sub}"), name)


class McapRecorder(base.ToolNode):
    def __init__(self, args):
        from mcap.writer import CompressionType, Writer

        super().__init__("arm8r_record_mcap")
        self.args = args
        self.wanted = [self.resolve_topic_name(t) for t in (args.topics or DEFAULT_TOPICS)]
        self.stream = open(args.out, "wb")
        self.writer = Writer(self.stream, compression=CompressionType.ZSTD)
        self.writer.start(profile="ros2", library="arm8r_tools record_mcap")
        self.schemas, self.channels, self.counts = {}, {}, {}
        self.started = time.monotonic()
        self.create_timer(0.25, self.discover)
        self.discover()

    def discover(self):
        if self.args.duration and time.monotonic() - self.started >= self.args.duration:
            return self.complete(0)
        types = dict(self.get_topic_names_and_types())
        for topic in self.wanted:
            if topic in self.channels or topic not in types:
                continue
            type_name = types[topic][0]
            try:
                self.add_topic(topic, type_name)
            except (FileNotFoundError, ImportError, AttributeError, ValueError) as e:
                self.complain(f"{topic}: cannot record {type_name}: {e}")
                self.channels[topic] = None

    def add_topic(self, topic, type_name):
        if type_name not in self.schemas:
            self.schemas[type_name] = self.writer.register_schema(
                name=type_name, encoding="ros2msg", data=message_definition(type_name).encode())
        cid = self.writer.register_channel(topic=topic, message_encoding="cdr",
                                           schema_id=self.schemas[type_name])
        self.channels[topic] = cid
        self.counts[topic] = 0
        # Latched topics (/robot_description) keep their last message for late joiners:
        # ask for it. Everything else: reliable, volatile, as `ros2 bag record` by default.
        latched = any(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                      for p in self.get_publishers_info_by_topic(topic))
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
        # Two arguments left open (data, info): rclpy passes the message info too.
        self.create_subscription(message_class(type_name), topic, functools.partial(self.write, topic),
                                 qos, raw=True)
        self.say(f"recording {topic} ({type_name})")

    def write(self, topic, data, info):
        now = time.time_ns()
        published = info.get("source_timestamp") or now
        self.writer.add_message(channel_id=self.channels[topic], log_time=now, publish_time=published,
                                sequence=self.counts[topic], data=bytes(data))
        self.counts[topic] += 1

    def finish(self):
        self.writer.finish()
        self.stream.close()
        total = sum(self.counts.values())
        self.say(f"wrote {total} messages on {len(self.counts)} topics to {self.args.out}: "
                 + ", ".join(f"{t} {n}" for t, n in self.counts.items()))
        self.exit_code = 0 if total else 1


def read(path):
    """Yields (topic, schema name, log_time ns, decoded message) from an MCAP file."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            yield channel.topic, schema.name, message.log_time, decoded


def info(path):
    from mcap.exceptions import McapError

    counts = {}
    try:
        for topic, schema, _, _ in read(path):
            counts.setdefault((topic, schema), 0)
            counts[(topic, schema)] += 1
    except (McapError, OSError) as e:
        print(f"arm8r-record-mcap: {path}: {e}", file=sys.stderr)
        return 1
    for (topic, schema), n in sorted(counts.items()):
        print(f"{n:8d}  {topic}  [{schema}]")
    return 0 if counts else 1


def main(argv=None):
    ros_argv, argv = cli.split_ros_args(argv)
    ap = cli.parser(__doc__, prog="arm8r-record-mcap")
    ap.add_argument("topics", nargs="*", help="topics to record (default: the node's topics)")
    ap.add_argument("--out", default="out/arm8r.mcap", help="MCAP file to write")
    ap.add_argument("--duration", type=float, default=0.0, help="stop after this long [s]; 0: at Ctrl-C")
    ap.add_argument("--info", metavar="FILE", help="decode FILE and print message counts per topic")
    args = ap.parse_args(argv)
    if args.info:
        return info(args.info)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    return cli.run(lambda: McapRecorder(args), ros_argv)
