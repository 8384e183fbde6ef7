"""``hoop_foxglove``: the graph's topics served live over the Foxglove WebSocket protocol.

Parameters:
    host (string): address to listen on; default 127.0.0.1 (this machine only). Give
        0.0.0.0 to serve every interface (anyone who can reach the port sees the data).
    port (int): TCP port; default 8765 (Foxglove's default connection string); 0 picks
        a free port (the one chosen is printed).
    topics (string[]): topics to serve, as the recorder's (``name`` of SPEC §6 or
        ``name:pkg/msg/Type``); default all of §6.

The server is the ``foxglove-sdk`` one (``foxglove.start_server``, protocol subprotocol
``foxglove.sdk.v1``). Every topic is advertised at start as a channel with its ROS 2
schema (schema encoding ``ros2msg``, the same text as the bag's: hoop_bringup.bag.msgdefs)
and message encoding ``cdr``: the payloads are the CDR bytes as received, never
deserialized. A topic gets its ROS subscription only while at least one client is
subscribed to its channel (as ROS's foxglove_bridge does): with no viewer connected the
bridge reads nothing but /clock (its sim-time source); its subscriptions
never count in the graph's start-up handshake (node_support.OBSERVER_NODES). They
are best effort, keep last BRIDGE_DEPTH: a reliable writer never waits for a best-effort
reader, so a slow viewer loses samples instead of slowing the loop.

Times: log time = the message's sim time: its leading stamp, a MarkerArray's first
marker's stamp (the recorder's, hoop_bringup.recorder.stamp_ns_of), else the
node's clock (sim time under use_sim_time), so that the app's timeline is sim time.
With use_sim_time the server also has the Time capability and broadcasts the node's sim
time (its /clock) every TIME_PERIOD_S of wall time: the app's current time is the graph's.

Printed on stdout when it listens: ``foxglove: ws://HOST:PORT``. SIGINT / SIGTERM stop
it, once it has forwarded what had arrived. Exit 0 after a clean stop, 2 on bad
parameters or when the port cannot be bound.
"""

from __future__ import annotations

import functools
import sys
import threading
from collections.abc import Sequence
from typing import Any

import foxglove
import rclpy
from foxglove.websocket import Capability, ChannelView, Client
from hoop_graph.contract import TOPICS
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription

from hoop_bringup.bag.errors import BagError
from hoop_bringup.bag.msgdefs import message_definition
from hoop_bringup.bag.typesupport import message_class
from hoop_bringup.recorder import (
    drain,
    drain_after_stop,
    parse_topics,
    stamp_ns_of,
    stop_on_signals,
)

NODE_NAME = "hoop_foxglove"
PARAMETERS = ("use_sim_time", "host", "port", "topics")
DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
BRIDGE_DEPTH = 100
BRIDGE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=BRIDGE_DEPTH,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
TIME_PERIOD_S = 0.05
_SPIN_TIMEOUT_S = 0.1  # how soon a stop signal is seen


def ros2_schema(type_name: str) -> foxglove.Schema:
    """The Foxglove schema of a ROS 2 message type: its ``ros2msg`` definition, as in the
    bag's MCAP schema records; raises BagError if the type is not installed."""
    return foxglove.Schema(name=type_name, encoding="ros2msg",
                           data=message_definition(type_name).encode())


class FoxgloveBridge(Node):
    """Serves the configured topics on a Foxglove WebSocket server until close()."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        host = self.declare_parameter("host", DEFAULT_HOST).value
        port = self.declare_parameter("port", DEFAULT_PORT).value
        self.topics = parse_topics(self.declare_parameter("topics", [*TOPICS]).value)
        if not 0 <= port <= 65535:
            raise ValueError(f"port must lie in [0, 65535], got {port}")
        self._serve_time = bool(self.get_parameter("use_sim_time").value)
        self._sink_context = foxglove.Context()
        self._fg_channels = {
            topic: foxglove.Channel(topic, schema=ros2_schema(type_name),
                                    message_encoding="cdr", context=self._sink_context)
            for topic, type_name in self.topics.items()
        }
        for type_name in set(self.topics.values()):  # fail now, not in a callback
            message_class(type_name)
        self.forwarded = 0
        # Foxglove clients subscribed per topic (written on the server's threads, read
        # here); the ROS subscriptions follow them in the executor's thread.
        self._viewers_lock = threading.Lock()
        self._viewers: dict[str, set[int]] = {topic: set() for topic in self.topics}
        self._bridged: dict[str, Subscription] = {}
        self._viewers_changed = self.create_guard_condition(self._update_subscriptions)
        try:
            self.server = foxglove.start_server(
                name=NODE_NAME, host=host, port=port, context=self._sink_context,
                server_listener=self,
                capabilities=[Capability.Time] if self._serve_time else [],
            )
        except RuntimeError as exc:
            raise ValueError(f"cannot serve on {host}:{port}: {exc}") from None
        self.url = f"ws://{host}:{self.server.port}"
        self._time_ns = -1
        if self._serve_time:
            self.create_timer(TIME_PERIOD_S, self._broadcast_time,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _broadcast_time(self) -> None:
        """Tell the clients the node's sim time, when it has moved."""
        now = self.get_clock().now().nanoseconds
        if now != self._time_ns:
            self._time_ns = now
            self.server.broadcast_time(now)

    # -- foxglove.websocket.ServerListener (called on the server's threads)
    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        """A client subscribed to a channel: make sure its topic is subscribed."""
        self._set_client(channel.topic, client.id, True)

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        """A client unsubscribed (or left): drop the topic's subscription if it was the
        last one."""
        self._set_client(channel.topic, client.id, False)

    def _set_client(self, topic: str, client_id: int, subscribed: bool) -> None:
        with self._viewers_lock:
            clients = self._viewers.get(topic)
            if clients is None:
                return
            if subscribed:
                clients.add(client_id)
            else:
                clients.discard(client_id)
        self._viewers_changed.trigger()

    # -- ROS side (the executor's thread)
    def _update_subscriptions(self) -> None:
        """Create / destroy the ROS subscriptions to match the clients' subscriptions."""
        with self._viewers_lock:
            wanted = {topic for topic, clients in self._viewers.items() if clients}
        for topic in sorted(wanted - set(self._bridged)):
            self._bridged[topic] = self.create_subscription(
                message_class(self.topics[topic]), topic,
                functools.partial(self._on_ready, topic), BRIDGE_QOS, raw=True)
            self.get_logger().info(f"subscribed to {topic}")
        for topic in sorted(set(self._bridged) - wanted):
            self.destroy_subscription(self._bridged.pop(topic))
            self.get_logger().info(f"unsubscribed from {topic}")

    def _on_ready(self, topic: str, data: bytes, _info: dict[str, Any]) -> None:
        """Forward the message, then those queued behind it (hoop_bringup.recorder.drain)."""
        self._forward(topic, data)
        subscription = self._bridged.get(topic)
        if subscription is not None:
            for data, _ in drain(subscription):
                self._forward(topic, data)

    def _forward(self, topic: str, data: bytes) -> None:
        type_name = self.topics[topic]
        log_time_ns = stamp_ns_of(type_name, data)
        if log_time_ns is None:
            log_time_ns = self.get_clock().now().nanoseconds
        self._fg_channels[topic].log(data, log_time=log_time_ns)
        self.forwarded += 1

    def close(self) -> None:
        """Stop the server (clients are disconnected)."""
        self.server.stop()


def main(argv: Sequence[str] | None = None) -> int:
    """Run the bridge (``python -m hoop_bringup.foxglove_bridge --ros-args -p port:=8765``).

    argv: the whole command line, program name first (default sys.argv). Returns 0 after
    a clean stop, 2 if the parameters are invalid or the server cannot start.
    """
    rclpy.init(args=list(argv) if argv is not None else sys.argv,
               signal_handler_options=SignalHandlerOptions.NO)
    try:
        bridge = FoxgloveBridge()
    except (BagError, ValueError) as exc:
        print(f"{NODE_NAME}: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    print(f"foxglove: {bridge.url}", flush=True)
    stop = stop_on_signals()
    executor = SingleThreadedExecutor()
    executor.add_node(bridge)

    def take(wait: float) -> int:
        before = bridge.forwarded
        executor.spin_once(timeout_sec=wait)
        return bridge.forwarded - before

    try:
        while not stop.is_set():
            executor.spin_once(timeout_sec=_SPIN_TIMEOUT_S)
        drain_after_stop(take)  # what has arrived, for 2 s at most
    finally:
        bridge.close()
        bridge.get_logger().info(f"forwarded {bridge.forwarded} messages")
        executor.remove_node(bridge)
        bridge.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
