"""What every node of the hoop graph shares: declared parameters with descriptors and a
clear start-up error, the default config files, the start-up handshake (wait for the
expected subscribers), /diagnostics at a wall-clock period, and the process main loop.

Parameters are declared without defaults in the code: the values come from the YAML files
under config/ (hoop_control/config/graph.yaml for the parameters of the whole graph, then
the node package's config/default.yaml), which every node loads before any
``--ros-args --params-file`` or ``-p`` of its command line; so the paper's scenario is the
default and the YAML files are the one place that holds it.

Exit codes of a node process: 0 normal end (including SIGINT / SIGTERM), 1 run-time
failure (timeout, protocol error, crash), 2 bad parameters.
"""

from __future__ import annotations

import contextlib
import importlib.util
import math
import re
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from itertools import chain
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType, JumpThreshold, TimeJump
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.signals import SignalHandlerOptions

from hoop_control.input_guard import InputGuard
from hoop_control.msg_conv import DIAGNOSTICS, GRAPH_QOS, MessageError
from hoop_core.arm.arm_mode import ArmSetup
from hoop_core.arm.feasibility import ARM_SCENARIOS
from hoop_core.arm.talos import GRASP_NAMES
from hoop_core.params import POLE_DOFS, Params

EXIT_OK, EXIT_FAILURE, EXIT_BAD_PARAMETERS = 0, 1, 2
GRAPH_CONFIG = ("hoop_control", "graph.yaml")
EXECUTORS = ("events", "single")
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

# Diagnostic levels (bytes, as the message field).
OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


class ParameterError(ValueError):
    """A parameter missing, of the wrong type, out of its range or inconsistent."""


# ---- parameters ---------------------------------------------------------------------------
_TYPE_NAMES = {
    Parameter.Type.BOOL: "a boolean",
    Parameter.Type.INTEGER: "an integer",
    Parameter.Type.DOUBLE: "a floating-point number",
    Parameter.Type.STRING: "a string",
}


@dataclass(frozen=True)
class ParamSpec:
    """One declared parameter: type, meaning, unit, range [low, high] or choices."""

    name: str
    type: Parameter.Type
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()

    @property
    def doc(self) -> str:
        """Description with the unit, as in the descriptor."""
        return f"{self.description} [{self.unit}]" if self.unit else self.description

    def allowed(self) -> str:
        """The allowed values in words."""
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.low is not None and self.high is not None:
            return f"[{self.low:g}, {self.high:g}]" + (f" {self.unit}" if self.unit else "")
        return _TYPE_NAMES[self.type]

    def descriptor(self) -> ParameterDescriptor:
        """Read-only descriptor with the range (FloatingPointRange / IntegerRange)."""
        descriptor = ParameterDescriptor(
            name=self.name, type=self.type.value, description=self.doc, read_only=True
        )
        if self.low is not None and self.high is not None:
            if self.type == Parameter.Type.DOUBLE:
                descriptor.floating_point_range = [
                    FloatingPointRange(from_value=float(self.low), to_value=float(self.high))
                ]
            elif self.type == Parameter.Type.INTEGER:
                descriptor.integer_range = [
                    IntegerRange(from_value=int(self.low), to_value=int(self.high), step=1)
                ]
        if self.choices:
            descriptor.additional_constraints = self.allowed()
        return descriptor

    def error(self, problem: str) -> ParameterError:
        """A ParameterError naming this parameter, its meaning and what is allowed."""
        allowed = f"; allowed: {self.allowed()}" if self.choices or self.low is not None else ""
        return ParameterError(f"parameter '{self.name}' ({self.doc}): {problem}{allowed}")

    def not_implemented(self, value: str, instead: str) -> ParameterError:
        """A ParameterError for a documented choice that a later issue implements."""
        return ParameterError(
            f"parameter '{self.name}': {value} is not implemented yet (a later issue); "
            f"use {instead}"
        )

    def check(self, value: Any) -> Any:
        """value, checked (and an integer taken as a double); raises ParameterError."""
        kind = self.type
        if kind == Parameter.Type.DOUBLE and isinstance(value, int) and not isinstance(
            value, bool
        ):
            value = float(value)
        python_type = {
            Parameter.Type.BOOL: bool,
            Parameter.Type.INTEGER: int,
            Parameter.Type.DOUBLE: float,
            Parameter.Type.STRING: str,
        }[kind]
        if not isinstance(value, python_type) or (kind == Parameter.Type.INTEGER and isinstance(
                value, bool)):
            raise self.error(f"got {value!r}, expected {_TYPE_NAMES[kind]}")
        if kind == Parameter.Type.DOUBLE and not math.isfinite(value):
            raise self.error(f"got {value!r}")
        if self.low is not None and self.high is not None and not (
            self.low <= value <= self.high
        ):
            raise self.error(f"{value!r} is out of range")
        if self.choices and value not in self.choices:
            raise self.error(f"got {value!r}")
        return value


def declare_parameters(node: Node, specs: Iterable[ParamSpec]) -> dict[str, Any]:
    """Declare specs on node (values from the parameter overrides) and check them."""
    values: dict[str, Any] = {}
    for spec in specs:
        try:
            value = node.declare_parameter(spec.name, spec.type, spec.descriptor()).value
        except ParameterUninitializedException:
            raise spec.error("not set (no value in the config files or the command line)") from None
        except InvalidParameterTypeException as exc:
            given = re.search(r"to '(.*)' of type '(\w+)'", str(exc))
            got = f"{given.group(1)} ({given.group(2).lower()})" if given else "a value"
            raise spec.error(f"got {got}, expected {_TYPE_NAMES[spec.type]}") from None
        except InvalidParameterValueException as exc:  # out of the descriptor's range
            found = re.search(r"value \((.*?)\) for parameter", str(exc))
            given = found.group(1) if found else "the value"
            raise spec.error(f"{given} is out of range") from None
        values[spec.name] = spec.check(value)
    return values


def check_config(specs: Iterable[ParamSpec], values: dict[str, Any]) -> dict[str, Any]:
    """ROS-free check of a node's parameter values (the launcher's, before any start):
    every spec must have a value; returns the checked values (doubles as floats)."""
    checked = dict(values)
    for spec in specs:
        if spec.name not in values:
            raise spec.error("not set")
        checked[spec.name] = spec.check(values[spec.name])
    return checked


# Parameters of the whole graph (values in hoop_control/config/graph.yaml), declared by
# the nodes that need them.
MODES = ("lockstep", "realtime")
MODE_SPEC = ParamSpec(
    "mode", Parameter.Type.STRING,
    "clock mode: lockstep (the plant waits for each command: deterministic, as fast as the "
    "machine allows) or realtime (ticks paced to the wall clock, late commands held)",
    choices=MODES)
POLE_DOFS_SPEC = ParamSpec("pole_dofs", Parameter.Type.STRING,
                           "pole configuration (SPEC section 1)", choices=tuple(sorted(POLE_DOFS)))
CONTROL_PERIOD_SPEC = ParamSpec("control_period", Parameter.Type.DOUBLE,
                                "control period T (one plant step per tick)", "s", 1e-4, 1.0)
VISION_PERIOD_SPEC = ParamSpec("vision_period", Parameter.Type.DOUBLE,
                               "hoop measurement period T_v (a whole number of control periods)",
                               "s", 1e-4, 10.0)
VISION_LATENCY_SPEC = ParamSpec("vision_latency", Parameter.Type.DOUBLE,
                                "hoop pose estimate latency: from the exposure to its "
                                "publication (the camera estimator waits for it)", "s",
                                0.0, 1.0)
REAL_TIME_FACTOR_SPEC = ParamSpec("real_time_factor", Parameter.Type.DOUBLE,
                                  "realtime mode: sim time per wall time", "", 0.01, 100.0)
PLANTS = ("ideal", "talos_arm")
PLANT_SPEC = ParamSpec("plant", Parameter.Type.STRING,
                       "plant: the ideal pole (u on the pole coordinates), or TALOS's left arm "
                       "holding the pole (joint torques on /arm/effort_cmd, SPEC section 5)",
                       choices=PLANTS)
ARM_SCENARIO_SPEC = ParamSpec("arm_scenario", Parameter.Type.STRING,
                              "plant talos_arm: the arm scenario (hoop, spin, targets, control "
                              "period; hoop_core.arm.feasibility, docs/arm.md)",
                              choices=tuple(ARM_SCENARIOS))
GRASP_SPEC = ParamSpec("grasp", Parameter.Type.STRING,
                       "plant talos_arm: where the hand holds the pole", choices=GRASP_NAMES)
POLE_MASS_SPEC = ParamSpec("pole_mass", Parameter.Type.DOUBLE,
                           "plant talos_arm: the real pole's mass (Table I's m_p is the "
                           "apparent one)", "kg", 0.01, 10.0)
ARM_SPECS = (PLANT_SPEC, ARM_SCENARIO_SPEC, GRASP_SPEC, POLE_MASS_SPEC)


def hoop_params(values: dict[str, Any]) -> Params:
    """The hoop-pole parameters of the run (checked `plant` and `arm_scenario` values):
    Table I, or with plant talos_arm the arm scenario's (its hoop; Table I's apparent
    pole, whose size the real pole shares)."""
    if values["plant"] != "talos_arm":
        return Params.paper()
    return ArmSetup.named(values["arm_scenario"]).scenario.params


def arm_setup(values: dict[str, Any]) -> ArmSetup | None:
    """The arm setup of checked parameter values (ARM_SPECS, and control_period and
    pole_dofs, which must be the scenario's and xy_rxry), None for the ideal plant; raises
    ParameterError."""
    if values["plant"] != "talos_arm":
        return None
    setup = ArmSetup.named(values["arm_scenario"], values["grasp"], values["pole_mass"])
    period = setup.scenario.control_period
    if abs(values["control_period"] - period) > 1e-12:
        raise CONTROL_PERIOD_SPEC.error(
            f"{values['control_period']} s, but arm scenario {setup.scenario.name} runs at "
            f"{period} s (hoop-launch --plant talos_arm sets it)")
    if values["pole_dofs"] != "xy_rxry":
        raise POLE_DOFS_SPEC.error(f"{values['pole_dofs']}: the arm shapes the xy_rxry pole")
    return setup

# Parameters every node declares.
WAIT_SPEC = ParamSpec("wait_for_subscribers", Parameter.Type.STRING,
                      "start-up handshake: 'topic:count' entries (space separated) for this "
                      "node's publishers, each to be matched by at least count subscriptions "
                      "before the node starts its work")
ARM_WAIT_SPEC = ParamSpec("arm_wait_for_subscribers", Parameter.Type.STRING,
                          "plant talos_arm: entries of the start-up handshake replacing or "
                          "adding to wait_for_subscribers (same format)")
COMMON_SPECS = (
    ParamSpec("diagnostics_period", Parameter.Type.DOUBLE,
              "wall-clock period of the /diagnostics messages", "s", 0.05, 60.0),
    ParamSpec("startup_timeout", Parameter.Type.DOUBLE,
              "wall time to wait for the expected subscribers at start", "s", 0.1, 3600.0),
    WAIT_SPEC,
    ARM_WAIT_SPEC,
    ParamSpec("executor", Parameter.Type.STRING, "rclpy executor of the node process",
              choices=EXECUTORS),
)


def parse_subscriber_counts(text: str) -> dict[str, int]:
    """wait_for_subscribers ('topic:count topic:count') -> {topic: count}; raises
    ParameterError."""
    wanted: dict[str, int] = {}
    for entry in text.replace(",", " ").split():
        topic, sep, count = entry.rpartition(":")
        if not sep or not topic.startswith("/") or not count.isdigit():
            raise WAIT_SPEC.error(f"expected 'topic:count' (e.g. /clock:1), got {entry!r}")
        wanted[topic] = int(count)
    return wanted


# ---- config files -------------------------------------------------------------------------
def config_file(package: str, name: str = "default.yaml") -> Path:
    """A package's config/<name>: from its source tree when it runs from there (an
    editable install: always the current file), else the installed share/<package>/config
    (colcon, or the venv's copy)."""
    candidates = []
    spec = importlib.util.find_spec(package)
    if spec is not None and spec.origin is not None:
        source = Path(spec.origin).resolve().parents[1]
        if (source / "package.xml").is_file():
            candidates.append(source / "config" / name)
    with contextlib.suppress(PackageNotFoundError, ValueError):
        candidates.append(Path(get_package_share_directory(package)) / "config" / name)
    for path in candidates:
        if path.is_file():
            return path
    raise FileNotFoundError(
        f"config file {name} of {package} not found (looked in {[str(c) for c in candidates]})"
    )


def default_config_files(package: str) -> list[Path]:
    """The files a node of `package` loads first: the graph's, then its package's."""
    files = [config_file(*GRAPH_CONFIG), config_file(package)]
    return list(dict.fromkeys(files))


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
    (`drop`, hoop_control.input_guard); a jump back of the node's clock (/clock going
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
            if not missing:
                timer.cancel()
                self.get_logger().info("all expected subscribers are up: starting")
                on_ready()
            elif self.steady_ns() > deadline:
                timer.cancel()
                self.fail(
                    f"start-up: after {self.params['startup_timeout']:g} s still missing "
                    f"subscribers: {', '.join(missing)} (are the other nodes running, on the "
                    f"same ROS_DOMAIN_ID?)"
                )

        timer = self.create_timer(_GATE_POLL_S, poll, clock=self.steady_clock)

    # -- diagnostics and the end
    def diagnostic_status(self) -> tuple[bytes, str, dict[str, object]]:
        """(level, message, key values) of this node's status."""
        raise NotImplementedError

    def publish_diagnostics(self) -> None:
        """Publish one DiagnosticArray (stamped with the node clock, i.e. sim time)."""
        level, message, values = self.diagnostic_status()
        values = {**values, **self.inputs.diagnostic_values(),
                  "clock_jumps_back": self.clock_jumps_back}
        if self.inputs.drops_since_last_report() and level == OK:
            level, message = WARN, f"{message}; dropping bad input ({self.inputs.last_dropped})"
        status = DiagnosticStatus(
            level=level, name=self.get_name(), message=message, hardware_id="hoop_sim"
        )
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


def run_node(make_node: Callable[[], GraphNode], package: str,
             argv: Sequence[str] | None = None) -> int:
    """Process main of a node: load the default config, build the node, spin until it ends
    or SIGINT / SIGTERM; returns the exit code."""
    args = list(sys.argv if argv is None else argv)
    files = default_config_files(package)
    ros_args = [args[0], "--ros-args",
                *chain.from_iterable(("--params-file", str(f)) for f in files), "--", *args[1:]]
    rclpy.init(args=ros_args, signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.append(True))
    node = None
    try:
        try:
            node = make_node()
        except ValueError as exc:  # ParameterError, or the core refusing a configuration
            print(f"{package}: error: {exc}", file=sys.stderr, flush=True)
            return EXIT_BAD_PARAMETERS
        executor = make_executor(node.params["executor"])
        executor.add_node(node)
        while node.exit_code is None:
            if stop:
                node.on_stop_signal()
                break
            executor.spin_once(timeout_sec=_SPIN_TIMEOUT_S)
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
    environment's ROS_DOMAIN_ID. rclpy installs no signal handlers: Ctrl-C stays the
    caller's."""

    def __init__(self, name: str, domain_id: int | None) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.context)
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
