"""The parameters of the hoop graph: declared with descriptors (type, meaning, unit,
range or choices) and checked with a clear error naming the parameter (`ParamSpec`,
`ParameterError`); the parameters of the whole graph and those every node declares; the
default config files.

Parameters are declared without defaults in the code: the values come from the YAML files
under config/ (hoop_graph/config/graph.yaml for the parameters of the whole graph, then
the node package's config/default.yaml), which every node loads before any
``--ros-args --params-file`` or ``-p`` of its command line; so the paper's scenario is the
default and the YAML files are the one place that holds it. The launcher checks the same
specs ROS-free (`check_config`) before it starts anything.
"""

from __future__ import annotations

import contextlib
import importlib.util
import math
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from hoop_core.arm.arm_mode import ArmSetup
from hoop_core.arm.feasibility import ARM_SCENARIOS
from hoop_core.arm.talos import GRASP_NAMES
from hoop_core.params import POLE_DOFS, Params

GRAPH_CONFIG = ("hoop_graph", "graph.yaml")
EXECUTORS = ("events", "single")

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


# Parameters of the whole graph (values in hoop_graph/config/graph.yaml), declared by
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
ALLOWED_PUBLISHERS_SPEC = ParamSpec(
    "allowed_publishers", Parameter.Type.STRING,
    "node names (space separated, plain or fully qualified) allowed to publish on this "
    "node's input topics from outside its graph's namespace; any other such publisher is "
    "foreign (another graph on the same DDS domain) and stops the node")
COMMON_SPECS = (
    ParamSpec("diagnostics_period", Parameter.Type.DOUBLE,
              "wall-clock period of the /diagnostics messages", "s", 0.05, 60.0),
    ParamSpec("startup_timeout", Parameter.Type.DOUBLE,
              "wall time to wait for the expected subscribers at start", "s", 0.1, 3600.0),
    WAIT_SPEC,
    ARM_WAIT_SPEC,
    ParamSpec("executor", Parameter.Type.STRING, "rclpy executor of the node process",
              choices=EXECUTORS),
    ALLOWED_PUBLISHERS_SPEC,
    ParamSpec("idle_gc", Parameter.Type.BOOL,
              "after start-up freeze the objects held and collect garbage between callbacks "
              "only, never inside one (hoop_graph.idle_gc); false: CPython's automatic "
              "collector"),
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


