"""``hoop-regression``: replay a run's recorded plant and camera outputs into a fresh
hoop_control and compare its commands with the recorded ones.

    hoop-regression RUN_DIR_OR_BAG [--set NAME=VALUE ...] [--domain-id N] [--json FILE]

The controller (``python -m hoop_control.control_node``) runs as a process with the run's
hoop_control parameters (params.yaml, see hoop_bringup.report.RunSource), changed by
--set (a YAML value, e.g. ``--set controller=paper`` or ``--set z_od=0.25``), on a DDS
domain of its own. Its inputs are the recorded messages of every topic it reads in that
configuration (estimator and plant after --set), republished byte for byte:

- /pole/joint_states (the pole's coordinates, or on ``plant: talos_arm`` TALOS's 7 arm
  joints);
- ``estimator: truth_samples``: /hoop/contact_state_truth; ``camera``: /hoop/pose_estimate
  (hoop_vision_emu's PnP poses and "no estimate" frames, stamped with the exposure);
- ``plant: talos_arm``: /pole/wrist_wrench.

Lockstep handshake, as the graph: per tick k (the stamps of the recorded joint states,
in order) the F/T reading, the joint state and the hoop sample stamped t_k (hoop_sim's
order), then the frames due at t_k (exposed at t_k - latency_ticks T, latency_ticks =
ceil(vision_latency / T): hoop_vision_emu publishes a frame on the first state at or
after exposure + latency, and the controller waits for exactly these), then /clock = t_k
(the controller refuses inputs far ahead of its clock); then wait for tick k's command
(on the arm: /pole/effort_cmd and /arm/effort_cmd), then tick k+1 (no timers). The
commands are paired with the recorded /pole/effort_cmd (and /arm/effort_cmd) by stamp;
each topic is reported.

Not replayable (exit 2, saying why): a run in mode realtime (its commands depend on when
its inputs arrived, by the wall clock), a bag without a topic the configuration reads
(or with another message type), and --set of a parameter the controller shares with
another node (plant, arm_scenario, control_period, vision_latency, ...: the recorded
inputs are that graph's; hoop_bringup.launch.check_parameters names it).

Exit status: 0 if every command is identical (max abs difference 0.0, none missing or
extra, on every command topic), 1 if they differ, 2 on a usage error, bad parameters, a
configuration it cannot replay or an unreadable bag.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from geometry_msgs.msg import PoseWithCovarianceStamped, WrenchStamped
from hoop_graph.contract import (
    ARM_EFFORT_CMD,
    CLOCK,
    GRAPH_QOS,
    HOOP_CONTACT_STATE_TRUTH,
    HOOP_POSE_ESTIMATE,
    POLE_EFFORT_CMD,
    POLE_JOINT_STATES,
    POLE_WRIST_WRENCH,
)
from hoop_graph.msg_conv import stamp as to_stamp
from hoop_graph.msg_conv import stamp_ns
from hoop_graph.node import BackgroundNode
from hoop_graph.testing import start_node, stop_node
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from hoop_bringup.bag.errors import BagError
from hoop_bringup.bag.reader import iter_messages, iter_raw
from hoop_bringup.bag.typesupport import message_class
from hoop_bringup.launch import CONTROL, LaunchError, check_parameters, write_params
from hoop_bringup.report import ReportError, RunSource
from hoop_control.control_node import ControlSettings
from hoop_core.estimation.camera_estimator import latency_ticks

PROG = "hoop-regression"
EXIT_IDENTICAL, EXIT_DIFFERENT, EXIT_ERROR = 0, 1, 2
CONTROL_MODULE = "hoop_control.control_node"
# Every input hoop_control may read, in the order the graph publishes them per tick
# (hoop_sim: the F/T reading, the joints, the hoop truth; then hoop_vision_emu's frames).
INPUT_TYPES: dict[str, type] = {
    POLE_WRIST_WRENCH: WrenchStamped,
    POLE_JOINT_STATES: JointState,
    HOOP_CONTACT_STATE_TRUTH: JointState,
    HOOP_POSE_ESTIMATE: PoseWithCovarianceStamped,
}
ESTIMATOR_INPUTS = {"truth_samples": HOOP_CONTACT_STATE_TRUTH, "camera": HOOP_POSE_ESTIMATE}
STARTUP_TIMEOUT_S = 60.0
COMMAND_TIMEOUT_S = 5.0

Tick = tuple[int, list[tuple[str, bytes]]]  # stamp [ns], (topic, CDR bytes) in feeding order


@dataclass(frozen=True)
class ReplayPlan:
    """What a controller configuration reads and writes: its input topics (per-tick
    order), its command topics, the control period T [ns] and the ticks from a frame's
    exposure to the tick it is due at (camera; 0 without frames)."""

    inputs: tuple[str, ...]
    commands: tuple[str, ...]
    period_ns: int
    frame_delay_ticks: int

    @classmethod
    def of(cls, settings: ControlSettings) -> ReplayPlan:
        """The plan of checked hoop_control settings; raises ReportError for a
        configuration hoop-regression cannot replay (module docstring)."""
        if settings.mode != "lockstep":
            raise ReportError(
                f"mode {settings.mode}: the commands of a {settings.mode} run depend on when "
                f"its inputs arrived (wall clock); {PROG} replays lockstep runs only")
        hoop = ESTIMATOR_INPUTS.get(settings.estimator)
        if hoop is None:
            raise ReportError(f"estimator {settings.estimator!r}: {PROG} does not know its "
                              f"inputs (it replays {sorted(ESTIMATOR_INPUTS)})")
        arm = settings.arm is not None
        read = {POLE_JOINT_STATES, hoop} | ({POLE_WRIST_WRENCH} if arm else set())
        delay = (latency_ticks(settings.latency, settings.control_period)
                 if hoop == HOOP_POSE_ESTIMATE else 0)
        return cls(inputs=tuple(t for t in INPUT_TYPES if t in read),
                   commands=(POLE_EFFORT_CMD, ARM_EFFORT_CMD) if arm else (POLE_EFFORT_CMD,),
                   period_ns=settings.period_ns, frame_delay_ticks=delay)


@dataclass
class Comparison:
    """The commands of one topic: recorded and replayed, the number compared (same stamp
    in both), their maximum absolute difference, the stamps [ns] missing from the replay
    or extra in it, the first differing stamp."""

    recorded: int
    replayed: int
    compared: int
    max_abs_diff: float
    missing: list[int]
    extra: list[int]
    first_difference_ns: int | None

    @property
    def identical(self) -> bool:
        """Every recorded command reproduced exactly, and no other."""
        return self.max_abs_diff == 0.0 and not self.missing and not self.extra


@dataclass
class RegressionResult:
    """The replay: ticks fed, the input topics replayed (per-tick order), the comparison
    of each command topic and why feeding stopped early."""

    ticks_fed: int
    inputs: list[str]
    commands: dict[str, Comparison]
    stopped: str | None

    @property
    def identical(self) -> bool:
        """Every command topic identical."""
        return all(c.identical for c in self.commands.values())

    def as_dict(self) -> dict[str, Any]:
        """For --json: the fields, with `identical` overall and per command topic."""
        data = asdict(self)
        for topic, comparison in self.commands.items():
            data["commands"][topic]["identical"] = comparison.identical
        return {"identical": self.identical, **data}


def default_domain_id() -> int:
    """A DDS domain for the replay, apart from the graph's and the tests' (1..199)."""
    return 200 + os.getpid() % 32


def parse_overrides(items: Sequence[str]) -> dict[str, Any]:
    """NAME=VALUE items (VALUE as YAML) as a dict; raises ReportError."""
    overrides = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise ReportError(f"--set expects NAME=VALUE, got {item!r}")
        overrides[name] = yaml.safe_load(value)
    return overrides


def controller_params(source: RunSource, overrides: dict[str, Any]
                      ) -> tuple[dict[str, Any], ReplayPlan]:
    """The run's hoop_control parameters with the overrides, checked (with every other
    node's: shared parameters must stay equal), the start-up handshake on this replayer
    alone, and the replay plan of that configuration; raises ReportError."""
    params = copy.deepcopy(source.params)
    params[CONTROL].update(overrides)
    try:
        settings = check_parameters(params)[CONTROL]
    except LaunchError as exc:
        raise ReportError(str(exc)) from None
    plan = ReplayPlan.of(settings)
    params[CONTROL]["wait_for_subscribers"] = f"{POLE_EFFORT_CMD}:1"
    if ARM_EFFORT_CMD in plan.commands:
        params[CONTROL]["arm_wait_for_subscribers"] = f"{ARM_EFFORT_CMD}:1"
    return params[CONTROL], plan


def recorded_ticks(bag: str | Path, plan: ReplayPlan) -> list[Tick]:
    """The recorded inputs of the plan by tick, in stamp order, each tick's in the
    plan's order (a topic's messages in the bag's order): a frame at the tick it is due
    (exposure + frame_delay_ticks), the others at their stamp; only the ticks that have
    a joint state. Raises ReportError for an input missing from the bag or recorded with
    another message type."""
    ticks: dict[int, dict[str, list[bytes]]] = {}
    delay_ns = plan.frame_delay_ticks * plan.period_ns
    for raw in iter_raw(bag, plan.inputs):
        cls = INPUT_TYPES[raw.topic]
        if message_class(raw.type_name) is not cls:
            raise ReportError(f"{raw.topic} is recorded as {raw.type_name}; hoop_control "
                              f"reads {cls.__module__.split('.')[0]}/msg/{cls.__name__}")
        t_ns = stamp_ns(deserialize_message(raw.data, cls).header.stamp)
        due_ns = t_ns + delay_ns if raw.topic == HOOP_POSE_ESTIMATE else t_ns
        ticks.setdefault(due_ns, {}).setdefault(raw.topic, []).append(raw.data)
    present = {topic for inputs in ticks.values() for topic in inputs}
    absent = [t for t in plan.inputs if t not in present]
    if absent:
        raise ReportError(f"the bag has no {', '.join(absent)}, which hoop_control reads in "
                          f"this configuration (inputs {', '.join(plan.inputs)})")
    return [(s, [(t, data) for t in plan.inputs for data in ticks[s].get(t, ())])
            for s in sorted(ticks) if POLE_JOINT_STATES in ticks[s]]


class _Replayer(BackgroundNode):
    """The controller's peer: publishes its inputs, collects its commands by topic and
    stamp."""

    def __init__(self, domain_id: int, plan: ReplayPlan) -> None:
        super().__init__("hoop_regression", domain_id)
        self.publishers = {t: self.node.create_publisher(INPUT_TYPES[t], t, GRAPH_QOS)
                           for t in plan.inputs}
        self.clock = self.node.create_publisher(Clock, CLOCK, GRAPH_QOS)
        self.commands: dict[str, dict[int, np.ndarray]] = {t: {} for t in plan.commands}
        self._arrived = threading.Condition()
        self._subscriptions = [
            self.node.create_subscription(
                JointState, topic, lambda msg, topic=topic: self._on_command(topic, msg),
                GRAPH_QOS)
            for topic in plan.commands]

    def _on_command(self, topic: str, msg: JointState) -> None:
        with self._arrived:
            self.commands[topic][stamp_ns(msg.header.stamp)] = np.array(msg.effort)
            self._arrived.notify_all()

    def matched(self) -> bool:
        """The controller subscribes to our inputs and publishes to us."""
        return (all(p.get_subscription_count()
                    for p in (*self.publishers.values(), self.clock))
                and all(s.get_publisher_count() for s in self._subscriptions))

    def wait_command(self, stamp: int, timeout: float) -> list[str]:
        """Wait for the commands stamped `stamp` [ns] on every command topic; the topics
        still without one."""
        with self._arrived:
            self._arrived.wait_for(
                lambda: all(stamp in c for c in self.commands.values()), timeout)
            return [t for t, c in self.commands.items() if stamp not in c]


def compare(recorded: dict[int, np.ndarray], replayed: dict[int, np.ndarray]) -> Comparison:
    """Pair the commands of one topic by stamp and compare them."""
    common = sorted(set(recorded) & set(replayed))
    diffs = [float(np.max(np.abs(recorded[s] - replayed[s]))) if recorded[s].shape
             == replayed[s].shape else float("inf") for s in common]
    first = next((s for s, d in zip(common, diffs, strict=True) if d != 0.0), None)
    return Comparison(
        recorded=len(recorded), replayed=len(replayed), compared=len(common),
        max_abs_diff=max(diffs, default=0.0), missing=sorted(set(recorded) - set(replayed)),
        extra=sorted(set(replayed) - set(recorded)), first_difference_ns=first)


def regression_replay(source: RunSource, overrides: dict[str, Any] | None = None,
                      domain_id: int | None = None,
                      command_timeout: float = COMMAND_TIMEOUT_S) -> RegressionResult:
    """Replay the run into a fresh controller and compare (module docstring). Feeding
    stops when a tick's commands do not come within command_timeout [s] (the controller
    stopped or ended; `stopped` says which)."""
    params, plan = controller_params(source, overrides or {})
    ticks = recorded_ticks(source.bag, plan)
    recorded: dict[str, dict[int, np.ndarray]] = {t: {} for t in plan.commands}
    for m in iter_messages(source.bag, plan.commands):
        recorded[m.topic][stamp_ns(m.message.header.stamp)] = np.array(m.message.effort)
    domain = default_domain_id() if domain_id is None else domain_id
    stopped, fed = None, 0
    with tempfile.TemporaryDirectory(prefix="hoop-regression-") as tmp:
        params_file = Path(tmp) / "params.yaml"
        write_params(params_file, {CONTROL: params})
        replayer = _Replayer(domain, plan)
        proc = start_node(CONTROL_MODULE, params_file, domain)
        try:
            deadline = time.monotonic() + STARTUP_TIMEOUT_S
            while not replayer.matched():
                if proc.poll() is not None or time.monotonic() > deadline:
                    raise ReportError(f"hoop_control did not start: {stop_node(proc)[1]}")
                time.sleep(0.02)
            for stamp, inputs in ticks:
                for topic, data in inputs:
                    replayer.publishers[topic].publish(data)
                replayer.clock.publish(Clock(clock=to_stamp(stamp)))
                fed += 1
                missing = replayer.wait_command(stamp, command_timeout)
                if missing:
                    state = "running" if proc.poll() is None else f"exit code {proc.poll()}"
                    stopped = (f"no {', '.join(missing)} for t = {stamp / 1e9:.3f} s within "
                               f"{command_timeout:g} s (hoop_control {state})")
                    break
        finally:
            code, output = stop_node(proc)
            replayer.close()
    if code not in (0, None) and stopped is not None:
        stopped += f"; its output ends with: {output.strip().splitlines()[-3:]}"
    return RegressionResult(
        ticks_fed=fed, inputs=list(plan.inputs),
        commands={t: compare(recorded[t], replayer.commands[t]) for t in plan.commands},
        stopped=stopped)


def build_parser() -> argparse.ArgumentParser:
    """The command line (module docstring)."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run", help="run folder of hoop-launch, bag directory or .mcap file")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override a hoop_control parameter (YAML value); repeatable")
    parser.add_argument("--domain-id", type=int, help="DDS domain of the replay")
    parser.add_argument("--json", type=Path, help="also write the result as JSON here")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of hoop-regression; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        result = regression_replay(RunSource.locate(args.run), parse_overrides(args.set),
                                   args.domain_id)
    except (BagError, ReportError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    if args.json is not None:
        args.json.write_text(json.dumps(result.as_dict(), indent=2) + "\n")
    print(f"replayed {result.ticks_fed} ticks of {', '.join(result.inputs)}")
    for topic, c in result.commands.items():
        print(f"{topic}: {'identical' if c.identical else 'DIFFERENT'}: {c.compared} "
              f"commands compared of {c.recorded} recorded ({c.replayed} replayed), max abs "
              f"difference {c.max_abs_diff!r}, {len(c.missing)} missing, {len(c.extra)} extra")
    if result.stopped:
        print(f"stopped: {result.stopped}")
    return EXIT_IDENTICAL if result.identical else EXIT_DIFFERENT


if __name__ == "__main__":
    sys.exit(main())
