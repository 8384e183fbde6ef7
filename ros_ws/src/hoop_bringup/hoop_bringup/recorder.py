"""``hoop_recorder``: records topics, serialized as received, into a rosbag2 MCAP bag.

Parameters:
    output (string): bag directory to create; default ``hoop_<UTC date-time>`` in the
        working directory (it must not exist, or be empty).
    topics (string[]): topics to record, each ``name`` (a SPEC §6 topic, its type from
        hoop_graph.contract.TOPICS) or ``name:pkg/msg/Type``; default all of §6.
    flush_interval (double, s): wall-time bound on unflushed data (crash safety), 1.0.

Subscriptions are raw (no deserialization) with graph.RECORDER_QOS. A topic's channel is
created on its first message, with the QoS profiles its publishers offer at that moment
(rosbag2 records those too); topics that got no message are listed with count 0.

Times: log time = the message's own stamp for the types that begin with one (a Header,
or rosgraph_msgs/Clock: STAMPED_TYPES), read from the CDR bytes without deserializing;
otherwise receive time on the node's clock, i.e. sim time under ``use_sim_time:=true``
(as ``ros2 bag record --use-sim-time``; messages before the first /clock get log time 0),
wall time otherwise. Receive time alone lags sim time when the recorder falls behind a
lockstep run, which would make ``ros2 bag play`` and Foxglove show wrong timing. Publish
time = the DDS source timestamp (wall). Sequence = the publisher's sequence number (low
32 bits). Two lockstep runs give identical payloads.

SIGINT / SIGTERM stop the node: it takes the messages that have already arrived, then
finishes the bag (summary, metadata.yaml). After a SIGKILL, ``hoop-bag recover`` restores
all but about the last flush_interval.
"""

from __future__ import annotations

import functools
import signal
import struct
import sys
import threading
from collections.abc import Iterator, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import rclpy
from hoop_graph.contract import RECORDER_QOS, TOPICS
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription

from hoop_bringup.bag.errors import BagError
from hoop_bringup.bag.msgdefs import message_definition, normalize_type, type_hash
from hoop_bringup.bag.qos import profile_to_dict
from hoop_bringup.bag.typesupport import message_class
from hoop_bringup.bag.writer import BagWriter

NODE_NAME = "hoop_recorder"
_FLUSH_CHECK_PERIOD_S = 0.25
_SPIN_TIMEOUT_S = 0.1  # how soon a stop signal is seen
_DRAIN_IDLE_S = 0.05
_DRAIN_LIMIT = 1000  # messages taken per callback before other topics get their turn


def parse_topics(entries: Sequence[str]) -> dict[str, str]:
    """``name`` or ``name:pkg/msg/Type`` entries -> {topic: type}; raises ValueError."""
    topics: dict[str, str] = {}
    for entry in entries:
        name, _, type_name = entry.partition(":")
        if not type_name:
            if name not in TOPICS:
                raise ValueError(f"topic {name} is not in SPEC §6; give it as {name}:pkg/msg/Type")
            type_name = TOPICS[name]
        topics[name] = normalize_type(type_name)
    return topics


def default_output() -> Path:
    """``hoop_YYYY_MM_DD-HH_MM_SS`` (UTC) in the working directory, like rosbag2's names."""
    return Path(f"hoop_{datetime.now(tz=UTC):%Y_%m_%d-%H_%M_%S}")



# Types whose serialized form begins with a builtin_interfaces/Time (header.stamp, clock).
STAMPED_TYPES = frozenset({
    "rosgraph_msgs/msg/Clock", "sensor_msgs/msg/JointState", "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped", "geometry_msgs/msg/WrenchStamped",
    "diagnostic_msgs/msg/DiagnosticArray",
})


def stamp_ns_of(type_name: str, data: bytes) -> int | None:
    """The leading stamp [ns] of a CDR message of a STAMPED_TYPES type, else None.

    CDR: a 4-byte encapsulation header (byte 1: 1 little-endian, 0 big-endian), then
    int32 sec and uint32 nanosec.
    """
    if type_name not in STAMPED_TYPES or len(data) < 12:
        return None
    sec, nanosec = struct.unpack("<iI" if data[1] == 1 else ">iI", data[4:12])
    return max(0, sec * 1_000_000_000 + nanosec)


def drain(subscription: Subscription,
          limit: int = _DRAIN_LIMIT) -> Iterator[tuple[bytes, dict[str, Any]]]:
    """The messages queued on a raw subscription, (CDR bytes, message info), at most
    `limit` (then the executor gives the other topics their turn).

    The rclpy executor costs ~0.25 ms per callback (3-4k messages/s on this machine,
    less than the SPEC §6 traffic); taking the queued messages in the callback, as the
    executor itself does (Subscription.handle.take_message), handles >20k messages/s.
    """
    with subscription.handle:
        for _ in range(limit):
            taken = subscription.handle.take_message(subscription.msg_type, True)
            if taken is None:
                return
            yield taken


class Recorder(Node):
    """Records the configured topics into a BagWriter until close()."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        output = self.declare_parameter("output", "").value
        entries = self.declare_parameter("topics", [*TOPICS]).value
        flush_interval = self.declare_parameter("flush_interval", 1.0).value
        self.topics = parse_topics(entries)
        for type_name in set(self.topics.values()):  # fail now, and keep first messages fast
            message_definition(type_name)
            type_hash(type_name)
        self.writer = BagWriter(output or default_output(), flush_interval_s=flush_interval)
        self.received = 0
        self._subscriptions_by_topic: dict[str, Subscription] = {}
        for topic, type_name in self.topics.items():
            self._subscriptions_by_topic[topic] = self.create_subscription(
                message_class(type_name),
                topic,
                functools.partial(self._on_ready, topic),
                RECORDER_QOS,
                raw=True,
            )
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(_FLUSH_CHECK_PERIOD_S, self.writer.flush_if_due, clock=steady)
        self.get_logger().info(f"recording {len(self.topics)} topics into {self.writer.bag_dir}")

    def _on_ready(self, topic: str, data: bytes, info: dict[str, Any]) -> None:
        """Subscription callback: record the message, then the ones queued behind it
        (drain)."""
        self._record(topic, data, info)
        for taken in drain(self._subscriptions_by_topic[topic]):
            self._record(topic, *taken)

    def _record(self, topic: str, data: bytes, info: dict[str, Any]) -> None:
        type_name = self.topics[topic]
        log_time_ns = stamp_ns_of(type_name, data)
        if log_time_ns is None:
            log_time_ns = self.get_clock().now().nanoseconds
        if not self.writer.has_topic(topic):
            offered = [p.qos_profile for p in self.get_publishers_info_by_topic(topic)]
            self.writer.add_topic(topic, type_name, [profile_to_dict(q) for q in offered])
        self.writer.write(
            topic,
            type_name,
            data,
            log_time_ns=log_time_ns,
            publish_time_ns=info["source_timestamp"],
            sequence=info.get("publication_sequence_number") or 0,
        )
        self.received += 1

    def close(self) -> dict[str, int]:
        """Finish the bag (topics without messages are listed with count 0); returns counts."""
        for topic, type_name in self.topics.items():
            if not self.writer.has_topic(topic):
                self.writer.add_topic(topic, type_name)
        self.writer.close()
        return self.writer.message_counts


def spin_until_signal(recorder: Recorder) -> None:
    """Spin until SIGINT or SIGTERM, then until a 50 ms wait brings no more messages."""
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    executor = SingleThreadedExecutor()
    executor.add_node(recorder)
    while not stop.is_set():
        executor.spin_once(timeout_sec=_SPIN_TIMEOUT_S)
    before = -1
    while before != recorder.received:
        before = recorder.received
        executor.spin_once(timeout_sec=_DRAIN_IDLE_S)
    executor.remove_node(recorder)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the recorder (``ros2 run hoop_bringup hoop_recorder --ros-args -p output:=DIR``).

    argv: the whole command line, program name first (default sys.argv).
    Returns 0 after a clean stop, 2 if the parameters are invalid or the bag cannot be made,
    1 if writing the bag failed (a full disk): the error is printed, and what was written
    before stays readable (`hoop_bringup.bag.recover` takes the complete chunks).
    """
    rclpy.init(
        args=list(argv) if argv is not None else sys.argv,
        signal_handler_options=SignalHandlerOptions.NO,
    )
    try:
        recorder = Recorder()
    except (BagError, ValueError) as exc:
        print(f"{NODE_NAME}: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    error = None
    try:
        spin_until_signal(recorder)
    except OSError as exc:  # the bag's disk is full, or gone
        error = exc
    try:
        counts = recorder.close()
    except OSError as exc:
        error = error or exc
        counts = recorder.writer.message_counts
    recorder.get_logger().info(
        f"wrote {sum(counts.values())} messages into {recorder.writer.bag_dir}: "
        + ", ".join(f"{topic} {count}" for topic, count in sorted(counts.items())))
    recorder.destroy_node()
    rclpy.try_shutdown()
    if error is not None:
        print(f"{NODE_NAME}: error: cannot write the bag {recorder.writer.bag_dir}: {error}; "
              f"the messages before are readable (hoop_bringup.bag.recover)",
              file=sys.stderr, flush=True)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
