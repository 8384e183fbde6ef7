"""``hoop-regression``: replay a run's recorded plant outputs into a fresh hoop_control and
compare its commands with the recorded ones.

    hoop-regression RUN_DIR_OR_BAG [--set NAME=VALUE ...] [--domain-id N] [--json FILE]

The controller (``python -m hoop_control.control_node``) runs as a process with the run's
hoop_control parameters (params.yaml, see hoop_bringup.report.RunSource), changed by
--set (a YAML value, e.g. ``--set controller=paper`` or ``--set z_od=0.25``), on a DDS
domain of its own. Its inputs are the recorded /hoop/contact_state_truth and
/pole/joint_states, republished byte for byte in stamp order with the lockstep handshake:
tick k's states and /clock = t_k (as hoop_sim: the controller refuses inputs far ahead of
its clock), then wait for the command of tick k, then tick k+1 (no timers). (The
estimator truth_samples uses no /hoop/pose_estimate.) The commands are paired with the
recorded /pole/effort_cmd by stamp.

Exit status: 0 if every command is identical (max abs difference 0.0, none missing or
extra), 1 if they differ, 2 on a usage error, bad parameters or an unreadable bag.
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
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from hoop_bringup.bag.errors import BagError
from hoop_bringup.bag.reader import iter_messages, iter_raw
from hoop_bringup.launch import CONTROL, LaunchError, check_parameters, write_params
from hoop_bringup.report import ReportError, RunSource
from hoop_control.msg_conv import (
    CLOCK,
    GRAPH_QOS,
    HOOP_CONTACT_STATE_TRUTH,
    POLE_EFFORT_CMD,
    POLE_JOINT_STATES,
    stamp_ns,
)
from hoop_control.msg_conv import stamp as to_stamp
from hoop_control.node_support import BackgroundNode
from hoop_control.testing import start_node, stop_node

PROG = "hoop-regression"
EXIT_IDENTICAL, EXIT_DIFFERENT, EXIT_ERROR = 0, 1, 2
CONTROL_MODULE = "hoop_control.control_node"
INPUTS = (HOOP_CONTACT_STATE_TRUTH, POLE_JOINT_STATES)  # per tick, the sample first
STARTUP_TIMEOUT_S = 60.0
COMMAND_TIMEOUT_S = 5.0


@dataclass
class RegressionResult:
    """The comparison: ticks fed, commands recorded and replayed, the number compared (same
    stamp in both), their maximum absolute difference, the stamps [ns] missing from the
    replay or extra in it, the first differing stamp, and why feeding stopped early."""

    ticks_fed: int
    recorded: int
    replayed: int
    compared: int
    max_abs_diff: float
    missing: list[int]
    extra: list[int]
    first_difference_ns: int | None
    stopped: str | None

    @property
    def identical(self) -> bool:
        """Every recorded command reproduced exactly, and no other."""
        return self.max_abs_diff == 0.0 and not self.missing and not self.extra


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


def controller_params(source: RunSource, overrides: dict[str, Any]) -> dict[str, Any]:
    """The run's hoop_control parameters with the overrides, checked, and the start-up
    handshake on this replayer alone; raises ReportError."""
    params = copy.deepcopy(source.params)
    params[CONTROL].update(overrides)
    try:
        check_parameters(params)
    except LaunchError as exc:
        raise ReportError(str(exc)) from None
    params[CONTROL]["wait_for_subscribers"] = f"{POLE_EFFORT_CMD}:1"
    return params[CONTROL]


def recorded_ticks(bag: str | Path) -> list[tuple[int, list[tuple[str, bytes]]]]:
    """The recorded controller inputs by stamp [ns], in stamp order: (topic, CDR bytes),
    the hoop sample before the joint state; only the ticks that have a joint state."""
    ticks: dict[int, dict[str, bytes]] = {}
    for raw in iter_raw(bag, INPUTS):
        msg = deserialize_message(raw.data, JointState)
        ticks.setdefault(stamp_ns(msg.header.stamp), {})[raw.topic] = raw.data
    return [(s, [(t, ticks[s][t]) for t in INPUTS if t in ticks[s]])
            for s in sorted(ticks) if POLE_JOINT_STATES in ticks[s]]


class _Replayer(BackgroundNode):
    """The controller's peer: publishes its inputs, collects its commands by stamp."""

    def __init__(self, domain_id: int) -> None:
        super().__init__("hoop_regression", domain_id)
        self.publishers = {t: self.node.create_publisher(JointState, t, GRAPH_QOS)
                           for t in INPUTS}
        self.clock = self.node.create_publisher(Clock, CLOCK, GRAPH_QOS)
        self.commands: dict[int, np.ndarray] = {}
        self._arrived = threading.Condition()
        self._subscription = self.node.create_subscription(
            JointState, POLE_EFFORT_CMD, self._on_command, GRAPH_QOS)

    def _on_command(self, msg: JointState) -> None:
        with self._arrived:
            self.commands[stamp_ns(msg.header.stamp)] = np.array(msg.effort)
            self._arrived.notify_all()

    def matched(self) -> bool:
        """The controller subscribes to our inputs and publishes to us."""
        return (all(p.get_subscription_count()
                    for p in (*self.publishers.values(), self.clock))
                and self._subscription.get_publisher_count() > 0)

    def wait_command(self, stamp: int, timeout: float) -> bool:
        """Wait for the command stamped `stamp` [ns]."""
        with self._arrived:
            return self._arrived.wait_for(lambda: stamp in self.commands, timeout)



def compare(recorded: dict[int, np.ndarray], replayed: dict[int, np.ndarray], ticks_fed: int,
            stopped: str | None) -> RegressionResult:
    """Pair the commands by stamp and compare them."""
    common = sorted(set(recorded) & set(replayed))
    diffs = [float(np.max(np.abs(recorded[s] - replayed[s]))) if recorded[s].shape
             == replayed[s].shape else float("inf") for s in common]
    first = next((s for s, d in zip(common, diffs, strict=True) if d != 0.0), None)
    return RegressionResult(
        ticks_fed=ticks_fed, recorded=len(recorded), replayed=len(replayed),
        compared=len(common), max_abs_diff=max(diffs, default=0.0),
        missing=sorted(set(recorded) - set(replayed)),
        extra=sorted(set(replayed) - set(recorded)), first_difference_ns=first,
        stopped=stopped)


def regression_replay(source: RunSource, overrides: dict[str, Any] | None = None,
                      domain_id: int | None = None,
                      command_timeout: float = COMMAND_TIMEOUT_S) -> RegressionResult:
    """Replay the run into a fresh controller and compare (module docstring). Feeding
    stops when a command does not come within command_timeout [s] (the controller stopped
    or ended; `stopped` says which)."""
    params = controller_params(source, overrides or {})
    ticks = recorded_ticks(source.bag)
    recorded = {stamp_ns(m.message.header.stamp): np.array(m.message.effort)
                for m in iter_messages(source.bag, [POLE_EFFORT_CMD])}
    domain = default_domain_id() if domain_id is None else domain_id
    stopped, fed = None, 0
    with tempfile.TemporaryDirectory(prefix="hoop-regression-") as tmp:
        params_file = Path(tmp) / "params.yaml"
        write_params(params_file, {CONTROL: params})
        replayer = _Replayer(domain)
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
                if not replayer.wait_command(stamp, command_timeout):
                    state = "running" if proc.poll() is None else f"exit code {proc.poll()}"
                    stopped = (f"no command for t = {stamp / 1e9:.3f} s within "
                               f"{command_timeout:g} s (hoop_control {state})")
                    break
        finally:
            code, output = stop_node(proc)
            replayer.close()
    if code not in (0, None) and stopped is not None:
        stopped += f"; its output ends with: {output.strip().splitlines()[-3:]}"
    return compare(recorded, dict(replayer.commands), fed, stopped)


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
    data = {**asdict(result), "identical": result.identical}
    if args.json is not None:
        args.json.write_text(json.dumps(data, indent=2) + "\n")
    print(f"{'identical' if result.identical else 'DIFFERENT'}: {result.compared} commands "
          f"compared of {result.recorded} recorded ({result.replayed} replayed), max abs "
          f"difference {result.max_abs_diff!r}, {len(result.missing)} missing, "
          f"{len(result.extra)} extra")
    if result.stopped:
        print(f"stopped: {result.stopped}")
    return EXIT_IDENTICAL if result.identical else EXIT_DIFFERENT


if __name__ == "__main__":
    sys.exit(main())
