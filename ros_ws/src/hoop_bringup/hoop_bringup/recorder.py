"""``hoop_recorder``: records topics, serialized as received, into a rosbag2 MCAP bag.

Parameters:
    output (string): bag directory to create; default ``hoop_<UTC date-time>`` in the
        working directory (it must not exist, or be empty).
    topics (string[]): topics to record, each ``name`` (a SPEC §6 topic, its type from
        hoop_graph.contract.TOPICS) or ``name:pkg/msg/Type``; default all of §6.
    flush_interval (double, s): wall-time bound on unflushed data (crash safety), 1.0.

Subscriptions are raw (no deserialization) with graph.RECORDER_QOS, and polled: every
POLL_PERIOD_S the recorder takes what is queued on each of them (`Recorder.poll`), with
no executor and no callback per message. The rclpy executor costs about 0.25 ms per
callback: one wake-up per message was 2.8 ms of CPU per 5 ms tick of the SPEC §6 traffic,
more than a time-shared recorder gets on a loaded machine; it fell behind and its DDS
queues (keep last 10000 per topic) filled, +50 MB in 60 s (issue #16). A topic's channel
is created on its first message, with the QoS profiles its publishers offer at that
moment (rosbag2 records those too); topics that got no message are listed with count 0.

Times: log time = the message's own stamp for the types that begin with one (a Header,
or rosgraph_msgs/Clock: STAMPED_TYPES) or whose first element does (a MarkerArray's
first marker: FIRST_ELEMENT_STAMPED_TYPES), read from the CDR bytes without
deserializing; otherwise receive time: sim time under ``use_sim_time:=true`` (the newest
/clock recorded, as ``ros2 bag record --use-sim-time``; 0 before the first), wall time
otherwise. Receive time alone lags sim time when the recorder falls behind a
lockstep run, which would make ``ros2 bag play`` and Foxglove show wrong timing. Publish
time = the DDS source timestamp (wall). Sequence = the publisher's sequence number (low
32 bits). Two lockstep runs give identical payloads.

SIGINT / SIGTERM stop the node: it takes the messages that have already arrived, then
finishes the bag (summary, metadata.yaml). After a SIGKILL, ``hoop-bag recover`` restores
all but about the last flush_interval.
"""

from __future__ import annotations

import signal
import struct
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import rclpy
from hoop_graph.contract import RECORDER_QOS, TOPICS
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription

from hoop_bringup.bag.errors import BagError
from hoop_bringup.bag.msgdefs import message_definition, normalize_type, type_hash
from hoop_bringup.bag.qos import profile_to_dict
from hoop_bringup.bag.typesupport import message_class
from hoop_bringup.bag.writer import BagWriter

NODE_NAME = "hoop_recorder"
POLL_PERIOD_S = 0.01  # the subscriptions are polled at 100 Hz (wall)
_DRAIN_IDLE_S = 0.05
_DRAIN_MAX_S = 2.0  # after the stop signal: the longest drain of what is still coming
_DRAIN_LIMIT = 1000  # messages taken per topic per poll before the other topics' turn
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"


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
# Sequences whose elements begin with a Header: the first element's stamp.
FIRST_ELEMENT_STAMPED_TYPES = frozenset({"visualization_msgs/msg/MarkerArray"})


def stamp_ns_of(type_name: str, data: bytes) -> int | None:
    """The leading stamp [ns] of a CDR message of a STAMPED_TYPES type, else None.

    CDR: a 4-byte encapsulation header (byte 1: 1 little-endian, 0 big-endian), then
    int32 sec and uint32 nanosec.
    A FIRST_ELEMENT_STAMPED_TYPES message: the uint32 length of its sequence, then the
    first element's stamp (None for an empty sequence).
    """
    offset = (4 if type_name in STAMPED_TYPES else
              8 if type_name in FIRST_ELEMENT_STAMPED_TYPES else None)
    if offset is None or len(data) < offset + 8:
        return None
    order = "<" if data[1] == 1 else ">"
    if offset == 8 and not struct.unpack(order + "I", data[4:8])[0]:
        return None
    sec, nanosec = struct.unpack(order + "iI", data[offset:offset + 8])
    return max(0, sec * 1_000_000_000 + nanosec)


def drain(subscription: Subscription,
          limit: int = _DRAIN_LIMIT) -> Iterator[tuple[bytes, dict[str, Any]]]:
    """The messages queued on a raw subscription, (CDR bytes, message info), at most
    `limit` (then the other topics get their turn), taken as the executor itself does
    (Subscription.handle.take_message): >20k messages/s, where one executor callback
    per message gives 3-4k on this machine."""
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
        self._sim_time = self.get_parameter("use_sim_time").value
        self._clock_ns = 0  # the newest /clock recorded (receive time under use_sim_time)
        # /clock first: a poll then gives the unstamped messages of a tick that tick's time.
        order = sorted(self.topics, key=lambda topic: self.topics[topic] != CLOCK_TYPE)
        self._subscriptions_by_topic: dict[str, Subscription] = {
            topic: self.create_subscription(message_class(self.topics[topic]), topic,
                                            _polled, RECORDER_QOS, raw=True)
            for topic in order}
        self.get_logger().info(f"recording {len(self.topics)} topics into {self.writer.bag_dir}")

    def poll(self) -> int:
        """Take and record what is queued on every subscription (at most _DRAIN_LIMIT per
        topic); returns how many messages."""
        before = self.received
        for topic, subscription in self._subscriptions_by_topic.items():
            for taken in drain(subscription):
                self._record(topic, *taken)
        return self.received - before

    def _record(self, topic: str, data: bytes, info: dict[str, Any]) -> None:
        type_name = self.topics[topic]
        log_time_ns = stamp_ns_of(type_name, data)
        if type_name == CLOCK_TYPE and log_time_ns is not None:
            self._clock_ns = max(self._clock_ns, log_time_ns)
        if log_time_ns is None:
            log_time_ns = (self._clock_ns if self._sim_time
                           else self.get_clock().now().nanoseconds)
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


def _polled(*_: object) -> None:
    """The subscriptions' callback, never called: the recorder is in no executor (it
    polls them, `Recorder.poll`)."""


def stop_on_signals() -> threading.Event:
    """An event that SIGINT and SIGTERM set (the ordered stop of the recorder and the
    Foxglove bridge)."""
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    return stop


def drain_after_stop(take: Callable[[float], int]) -> None:
    """After the stop signal: take(wait) what comes within `wait` [s] (returns how many
    messages) until a 50 ms wait brings none, for _DRAIN_MAX_S at most (a publisher that
    does not stop, e.g. one outside the graph, must not hold the stop: the launcher stops
    the graph's nodes first)."""
    deadline = time.monotonic() + _DRAIN_MAX_S
    while time.monotonic() < deadline and take(_DRAIN_IDLE_S):
        pass


def spin_until_signal(recorder: Recorder) -> None:
    """Poll every POLL_PERIOD_S (flushing when due) until SIGINT or SIGTERM, then drain
    (`drain_after_stop`)."""
    stop = stop_on_signals()
    while not stop.is_set():
        started = time.monotonic()
        recorder.poll()
        recorder.writer.flush_if_due()
        stop.wait(max(0.0, POLL_PERIOD_S - (time.monotonic() - started)))

    def take(wait: float) -> int:
        time.sleep(wait)
        return recorder.poll()

    drain_after_stop(take)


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
