"""What every node of the hoop graph shares: the node base (declared parameters, graph
publishers with the contract's QoS, the start-up handshake that waits for the expected
subscribers, bad input dropped and counted, /diagnostics at a wall-clock period), the
process main loop, and a background node for tools and tests.

Exit codes of a node process: 0 normal end (including SIGINT / SIGTERM), 1 run-time
failure (timeout, protocol error, crash), 2 bad parameters.
"""

from __future__ import annotations

import math
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from itertools import chain
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType, JumpThreshold, TimeJump
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.signals import SignalHandlerOptions

from hoop_graph.contract import DIAGNOSTICS, GRAPH_QOS
from hoop_graph.idle_gc import IdleCollector
from hoop_graph.input_guard import InputGuard
from hoop_graph.msg_conv import MessageError
from hoop_graph.params import (
    COMMON_SPECS,
    WAIT_SPEC,
    ParamSpec,
    declare_parameters,
    default_config_files,
    parse_subscriber_counts,
)

EXIT_OK, EXIT_FAILURE, EXIT_BAD_PARAMETERS = 0, 1, 2
_GATE_POLL_S = 0.02
# Nodes that watch the graph without being part of it (hoop_bringup.foxglove_bridge's):
# never counted in the start-up handshake.
OBSERVER_NODES = frozenset({"hoop_foxglove"})
_SPIN_TIMEOUT_S = 0.1
_ACK_TIMEOUT_S = 20.0  # a reliable subscriber starved by CPU load may need long
_FAILED_ACK_TIMEOUT_S = 2.0  # after a failure: a dead peer never acknowledges
# Interrupted (SIGINT / SIGTERM: Ctrl-C, or the launcher stopping the graph after a node
# died): a dead peer's readers stay matched until its DDS lease ends (about 20 s), so do
# not wait for them long; the recorder, alive, acknowledges within this.
_INTERRUPTED_ACK_TIMEOUT_S = 3.0

# What DDS reports for an endpoint whose node it has not yet been told of.
_UNKNOWN_NAMESPACE = "_NODE_NAMESPACE_UNKNOWN_"

# Diagnostic levels (bytes, as the message field).
OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


# ---- statistics ---------------------------------------------------------------------------
class Histogram:
    """Durations [ns] counted in fixed bins: O(1) per sample, percentiles at any time
    (to the bin width; values outside [low, high) go to the end bins)."""

    def __init__(self, low_ns: int, high_ns: int, bin_ns: int) -> None:
        self._low, self._bin = low_ns, bin_ns
        self.counts = np.zeros((high_ns - low_ns) // bin_ns, dtype=np.int64)
        self.total = 0

    def add(self, value_ns: int) -> None:
        """Count one sample."""
        index = min(max((value_ns - self._low) // self._bin, 0), self.counts.size - 1)
        self.counts[index] += 1
        self.total += 1

    def percentiles_ms(self, levels: Sequence[float]) -> list[float]:
        """Percentiles [ms] (bin centres; nan without samples)."""
        if not self.total:
            return [math.nan] * len(levels)
        cumulative = np.cumsum(self.counts)
        ranks = np.ceil(np.asarray(levels) / 100.0 * self.total).clip(1, self.total)
        bins = np.searchsorted(cumulative, ranks)
        return [float(self._low + (b + 0.5) * self._bin) * 1e-6 for b in bins]


def format_value(value: object) -> str:
    """A diagnostics value as text: floats with 6 significant digits."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


# ---- the node base class ------------------------------------------------------------------
class GraphNode(Node):
    """Node base: declared parameters, graph publishers, start-up handshake, diagnostics.

    Subclasses implement diagnostic_status() and may override on_stop_signal().
    exit_code is None while the node runs; setting it ends the process main loop.
    Parameters are read-only once declared: a change at run time is refused (the node's
    settings are derived from them at start). Bad input messages are dropped and counted
    (`drop`, hoop_graph.input_guard); a jump back of the node's clock (/clock going
    back, as when a bag loops) is logged and counted; both are in every diagnostics.
    """

    def __init__(self, name: str, specs: Sequence[ParamSpec]) -> None:
        super().__init__(name)
        self.params = declare_parameters(self, [*COMMON_SPECS, *specs])
        self._wanted_subscribers = parse_subscriber_counts(self.params["wait_for_subscribers"])
        self._arm_subscribers = parse_subscriber_counts(self.params["arm_wait_for_subscribers"])
        self.exit_code: int | None = None
        self.error_message = ""
        self.steady_clock = Clock(clock_type=ClockType.STEADY_TIME)
        self._graph_publishers: dict[str, Publisher] = {}
        self._diagnostics = self.graph_publisher(DiagnosticArray, DIAGNOSTICS)
        self.inputs = InputGuard(self.get_logger().warning)
        self.idle_gc = IdleCollector()  # started by run_node once the node is built
        self.clock_jumps_back = 0
        self._jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1),
                          on_clock_change=False),
            post_callback=self._on_clock_jump)
        self.create_timer(
            self.params["diagnostics_period"], self.publish_diagnostics, clock=self.steady_clock
        )

    # -- topics
    def graph_publisher(self, msg_type: type, topic: str) -> Publisher:
        """A publisher with the graph QoS, known to the start-up handshake."""
        publisher = self.create_publisher(msg_type, topic, GRAPH_QOS)
        self._graph_publishers[topic] = publisher
        return publisher

    def graph_subscription(self, msg_type: type, topic: str, callback: Callable[[Any], None]):
        """A subscription with the graph QoS."""
        return self.create_subscription(msg_type, topic, callback, GRAPH_QOS)

    def steady_ns(self) -> int:
        """Wall (steady) time [ns]."""
        return self.steady_clock.now().nanoseconds

    def clock_ns(self) -> int:
        """The node's clock (sim time under use_sim_time) [ns]."""
        return self.get_clock().now().nanoseconds

    # -- bad input
    def drop(self, topic: str, error: MessageError) -> None:
        """Drop a message of topic that failed its checks: counted, logged, never used."""
        self.inputs.drop(topic, error)

    def _on_clock_jump(self, jump: TimeJump) -> None:
        self.clock_jumps_back += 1
        self.get_logger().warning(
            f"clock jumped back by {-jump.delta.nanoseconds * 1e-9:.6f} s (a bag looping? a "
            f"restarted plant?): older stamps are dropped as out of order")

    # -- start-up handshake
    def use_arm_handshake(self) -> None:
        """Plant talos_arm: arm_wait_for_subscribers' entries replace or add to those of
        wait_for_subscribers (call before start_when_subscribed)."""
        self._wanted_subscribers.update(self._arm_subscribers)

    def handshake_subscription_count(self, topic: str) -> int:
        """The matched subscriptions of our publisher on topic, less those of OBSERVER_NODES
        on the graph: a viewer (the Foxglove bridge subscribes while a client watches) is
        not a consumer the graph waits for, and must not stand in for the recorder."""
        observers = sum(info.node_name in OBSERVER_NODES
                        for info in self.get_subscriptions_info_by_topic(topic))
        return self._graph_publishers[topic].get_subscription_count() - observers

    def start_when_subscribed(self, on_ready: Callable[[], None]) -> None:
        """Call on_ready once every publisher named in wait_for_subscribers has its count of
        matched subscriptions (handshake_subscription_count: viewers not counted); fail
        after startup_timeout."""
        unknown = sorted(set(self._wanted_subscribers) - set(self._graph_publishers))
        if unknown:
            raise WAIT_SPEC.error(
                f"{unknown} not published by {self.get_name()} "
                f"(it publishes {sorted(self._graph_publishers)})"
            )
        deadline = self.steady_ns() + round(self.params["startup_timeout"] * 1e9)
        timer = None

        def poll() -> None:
            missing = [
                f"{topic} has {have} of {want}"
                for topic, want in self._wanted_subscribers.items()
                if (have := self.handshake_subscription_count(topic)) < want
            ]
            if not missing and self.check_foreign_publishers():
                timer.cancel()
                self.get_logger().info("all expected subscribers are up: starting")
                on_ready()
            elif self.exit_code is None and self.steady_ns() > deadline:
                timer.cancel()
                if missing:
                    self.fail(
                        f"start-up: after {self.params['startup_timeout']:g} s still missing "
                        f"subscribers: {', '.join(missing)} (are the other nodes running, on "
                        f"the same ROS_DOMAIN_ID?)")
                else:
                    self.fail(f"start-up: after {self.params['startup_timeout']:g} s DDS has "
                              f"still not named every publisher on our input topics")

        timer = self.create_timer(_GATE_POLL_S, poll, clock=self.steady_clock)

    # -- diagnostics and the end
    def diagnostic_status(self) -> tuple[bytes, str, dict[str, object]]:
        """(level, message, key values) of this node's status."""
        raise NotImplementedError

    def foreign_publishers(self) -> tuple[list[str], int]:
        """The publishers on this node's subscribed topics that are not of its graph: a
        node in another namespace than this node's (hoop-launch runs each graph in a
        namespace of its own) and not named in allowed_publishers, as text; and how many
        publishers DDS has not yet named (their node's announcement comes after the
        endpoint's: judged at a later check)."""
        mine = self.get_namespace()
        allowed = set(self.params["allowed_publishers"].split())
        found, unnamed = [], 0
        for topic in sorted({s.topic_name for s in self.subscriptions}):
            for info in self.get_publishers_info_by_topic(topic):
                ns = info.node_namespace
                if ns == _UNKNOWN_NAMESPACE:
                    unnamed += 1
                    continue
                full = f"{ns.rstrip('/')}/{info.node_name}"
                if ns == mine or info.node_name in allowed or full in allowed:
                    continue
                gid = "".join(f"{b:02x}" for b in info.endpoint_gid[:16])
                found.append(f"{full} on {topic} (gid {gid})")
        return found, unnamed

    def graph_node_name(self, name: str) -> str:
        """The fully qualified name of the graph's node `name` (in our namespace): what
        its /diagnostics status carries as hardware_id."""
        return f"{self.get_namespace().rstrip('/')}/{name}"

    def check_foreign_publishers(self) -> bool:
        """Fail (naming them) if a foreign publisher is on one of our topics; True if
        every publisher on them is known to be of this graph."""
        if self.exit_code is not None:
            return False
        found, unnamed = self.foreign_publishers()
        if found:
            domain = self.context.get_domain_id()
            self.fail(f"foreign publisher(s) not of this graph (namespace "
                      f"{self.get_namespace()}): {'; '.join(found)}. Another graph on DDS "
                      f"domain {domain}? Give each its own (hoop-launch does by default; "
                      f"--domain-id), or name a deliberate peer in allowed_publishers")
        return not found and not unnamed

    def publish_diagnostics(self) -> None:
        """Publish one DiagnosticArray (stamped with the node clock, i.e. sim time); first
        look for foreign publishers on our topics (`check_foreign_publishers`)."""
        if self.exit_code is None:
            self.check_foreign_publishers()
        level, message, values = self.diagnostic_status()
        values = {**values, **self.inputs.diagnostic_values(), **self.idle_gc.values(),
                  "clock_jumps_back": self.clock_jumps_back}
        if self.inputs.drops_since_last_report() and level == OK:
            level, message = WARN, f"{message}; dropping bad input ({self.inputs.last_dropped})"
        status = DiagnosticStatus(level=level, name=self.get_name(), message=message,
                                  hardware_id=self.get_fully_qualified_name())
        status.values = [KeyValue(key=k, value=format_value(v)) for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(array)

    def fail(self, message: str) -> None:
        """Log the error, report it, and end the process with exit code 1."""
        self.get_logger().error(message)
        self.error_message = message
        self.exit_code = EXIT_FAILURE

    def on_stop_signal(self) -> None:
        """SIGINT / SIGTERM: end normally (subclasses record why)."""
        self.exit_code = EXIT_OK

    def wait_for_acks(self, timeout: float = _ACK_TIMEOUT_S) -> None:
        """Wait (bounded) until every reliable subscriber has acknowledged our messages: the
        recorder may still need retransmissions, which end with this process. Topics still
        unacknowledged at the deadline are logged."""
        deadline = time.monotonic() + timeout
        unacked = []
        for topic, publisher in self._graph_publishers.items():
            remaining = max(0.0, deadline - time.monotonic())
            if not publisher.wait_for_all_acked(Duration(nanoseconds=round(remaining * 1e9))):
                unacked.append(topic)
        if unacked:
            self.get_logger().warning(
                f"not acknowledged by every subscriber after {timeout:.0f} s: "
                f"{', '.join(map(str, unacked))} (the bag may miss their last messages)")


def make_executor(kind: str) -> Executor:
    """The EventsExecutor (default; callback chaining with low latency) or the classic
    SingleThreadedExecutor."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    return SingleThreadedExecutor()


class _StartUpInterrupted(Exception):
    """A stop signal while the node was being built."""


def run_node(make_node: Callable[[], GraphNode], package: str,
             argv: Sequence[str] | None = None) -> int:
    """Process main of a node: load the default config, build the node, spin until it ends
    or SIGINT / SIGTERM; returns the exit code. A stop signal while the node is being
    built ends the process at once (exit 0), not after the build."""
    args = list(sys.argv if argv is None else argv)
    files = default_config_files(package)
    ros_args = [args[0], "--ros-args",
                *chain.from_iterable(("--params-file", str(f)) for f in files), "--", *args[1:]]
    rclpy.init(args=ros_args, signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    node = None

    def on_signal(*_: object) -> None:
        stop.append(True)
        if node is None:  # still building (a model, a controller design: seconds)
            raise _StartUpInterrupted

    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, on_signal)
    try:
        try:
            node = make_node()
        except ValueError as exc:  # ParameterError, or the core refusing a configuration
            print(f"{package}: error: {exc}", file=sys.stderr, flush=True)
            return EXIT_BAD_PARAMETERS
        except _StartUpInterrupted:  # a stop signal ends the start-up at once
            return EXIT_OK
        executor = make_executor(node.params["executor"])
        executor.add_node(node)
        if node.params["idle_gc"]:
            node.idle_gc.start()
        while node.exit_code is None:
            if stop:
                node.on_stop_signal()
                break
            executor.spin_once(timeout_sec=_SPIN_TIMEOUT_S)
            node.idle_gc.collect()  # between callbacks: never inside a tick
        node.idle_gc.stop()
        node.publish_diagnostics()
        # Unsubscribe first: our readers unmatch at once, so the peers' own acknowledgement
        # waits do not hang on a node that reads no more (until its DDS lease ends).
        for subscription in list(node.subscriptions):
            node.destroy_subscription(subscription)
        if stop:
            node.wait_for_acks(_INTERRUPTED_ACK_TIMEOUT_S)
        else:
            node.wait_for_acks(_ACK_TIMEOUT_S if node.exit_code == EXIT_OK
                               else _FAILED_ACK_TIMEOUT_S)
        return node.exit_code
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


class BackgroundNode:
    """A node in its own context, spun by an executor in a daemon thread (for tools and
    tests that talk to a graph from the outside); `close()` stops it. domain_id None: the
    environment's ROS_DOMAIN_ID; namespace: the node's (a graph's, to be of it). rclpy
    installs no signal handlers: Ctrl-C stays the caller's."""

    def __init__(self, name: str, domain_id: int | None, namespace: str | None = None) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.context, namespace=namespace)
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            self._executor.spin()
        except ExternalShutdownException:
            return

    def close(self) -> None:
        """Stop spinning and shut the context down."""
        self._executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(timeout=2.0)

