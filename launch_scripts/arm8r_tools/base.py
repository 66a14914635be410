"""Building blocks of the tools' nodes: a ``Node`` that knows when it is done, and
``SendAndConfirm``, which publishes one message to the arm8r node and finds out whether
the node took it.

The node refuses bad input with a warning naming the topic and counts it in the
``rejected_inputs`` KeyValue of ``/diagnostics`` (1 Hz); later it also publishes the
warning on ``/rosout``. ``SendAndConfirm`` listens to both, so it works either way:

1. wait until the node's subscription has matched our publisher (rclpy drops messages
   sent before that) and until one ``/diagnostics`` message gives the count before;
2. publish, then wait for a ``/rosout`` warning naming the topic, or for a
   ``/diagnostics`` message sent after the node had time to handle ours;
3. verdict: refused if such a warning came or ``rejected_inputs`` grew, else accepted.
"""

import time

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Log
from rclpy.node import Node
from rclpy.task import Future

from . import common as a8

WARN = 30  # rcl_interfaces/Log level (DEBUG 10, INFO 20, WARN 30, ERROR 40, FATAL 50)
HANDLING = 0.2  # s: a /diagnostics message this long after ours counts our message in


class ToolNode(Node):
    """A node that completes ``self.done`` with its exit code when its work is over."""

    def __init__(self, name):
        super().__init__(name)
        self.done = Future()
        self.exit_code = 0
        self.interrupted = False

    def complete(self, code=0):
        if not self.done.done():
            self.exit_code = code
            self.done.set_result(code)

    def say(self, text):
        print(f"{self.get_name()}: {text}", flush=True)

    def complain(self, text):
        import sys

        print(f"{self.get_name()}: {text}", file=sys.stderr, flush=True)


class SendAndConfirm(ToolNode):
    """Publishes ``msg`` on ``topic`` once the node listens, then reports the verdict.

    Subclasses give ``describe()`` (what was sent) and may override ``accepted(kv)``
    (what to say when the node took it). Exit code 0: accepted (or sent and not
    confirmable, with ``--no-confirm`` or without ``/diagnostics``); 1: nobody listens;
    2: the node refused the message.
    """

    def __init__(self, name, msg_type, topic, msg, timeout=5.0, confirm=True, confirm_timeout=3.5):
        super().__init__(name)
        self.topic, self.msg = topic, msg
        self.pub = self.create_publisher(msg_type, topic, 10)
        self.confirm = confirm
        self.started = time.monotonic()
        self.match_deadline = self.started + timeout
        self.confirm_timeout = confirm_timeout
        self.baseline = None  # rejected_inputs before our message
        self.sent_at = None  # monotonic time of our publish
        self.sent_stamp_ns = None  # ROS time of our publish (for /rosout stamps)
        self.refusal = None
        self.after = None  # the node's KeyValues after handling our message
        self.matched_at = None
        if confirm:
            self.create_subscription(DiagnosticArray, a8.DIAGNOSTICS, self.on_diag, 10)
            self.create_subscription(Log, a8.ROSOUT, self.on_log, 100)
        self.timer = self.create_timer(0.05, self.tick)

    def resolved_topic(self):
        return self.pub.topic_name

    def on_diag(self, msg):
        v = a8.diag_values(msg)
        if v is None:
            return
        kv = v[2]
        if self.sent_at is None:
            self.baseline = kv
        elif time.monotonic() >= self.sent_at + HANDLING and self.after is None:
            self.after = kv

    def on_log(self, msg):
        if self.sent_stamp_ns is None or msg.level < WARN or msg.name == self.get_name():
            return
        stamp = msg.stamp.sec * 1_000_000_000 + msg.stamp.nanosec
        topic = self.resolved_topic()
        # The node names the topic as it subscribed it, resolved ("/goal point ..."): the
        # bare word would also match its status lines ("goal out of reach", WARN).
        if stamp >= self.sent_stamp_ns - 50_000_000 and topic in msg.msg:
            self.refusal = self.refusal or msg.msg

    def tick(self):
        now = time.monotonic()
        if self.sent_at is None:
            if self.pub.get_subscription_count() == 0:
                if now > self.match_deadline:
                    self.complain(f"no subscriber on {self.resolved_topic()} (is the node running, "
                                  "same ROS_DOMAIN_ID and discovery settings?)")
                    self.complete(1)
                return
            if self.matched_at is None:
                self.matched_at = now
            # Let the node's side match too, and (when confirming) catch one /diagnostics
            # message for the count before ours; it comes at 1 Hz.
            ready = now - self.matched_at >= 0.3
            if self.confirm and self.baseline is None and now - self.matched_at < 1.6:
                ready = False
            if ready:
                self.sent_stamp_ns = self.get_clock().now().nanoseconds
                self.sent_at = now
                self.pub.publish(self.msg)
            return
        if self.refusal is not None:
            return self.refused(self.refusal)
        if not self.confirm:
            if now - self.sent_at > 0.3:  # keep the writer alive until the message is out
                self.say(f"{self.describe()} sent (not confirmed: --no-confirm)")
                self.complete(0)
            return
        if self.after is not None:
            # A /rosout warning may trail the diagnostics a little: give it a moment.
            if now - self.sent_at < HANDLING + 0.3:
                return
            before = int(self.baseline["rejected_inputs"]) if self.baseline else None
            after = int(self.after.get("rejected_inputs", 0))
            if before is not None and after > before:
                return self.refused(f"rejected_inputs went from {before} to {after}")
            self.say(f"{self.describe()} accepted{self.accepted(self.after)}")
            return self.complete(0)
        if now - self.sent_at > self.confirm_timeout:
            self.say(f"{self.describe()} sent (not confirmed: no /diagnostics from the node)")
            self.complete(0)

    def refused(self, why):
        self.complain(f"{self.describe()} REFUSED by the node: {why}")
        self.complete(2)

    def describe(self):
        return "message"

    def accepted(self, kv):
        return ""
