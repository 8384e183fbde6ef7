"""The sweep specification (SPEC §9): load a YAML file, validate it before any trial runs.

A spec names the plant (`ideal` | `talos_arm`), the physics (`model` | `mujoco`, the
latter on the ideal pole only), the hoop estimator (`truth_samples` | `camera`), the sim
time per trial [s], the number of trials, the seed, the values `fixed` for every trial,
the distributions drawn per trial (`vary`: `uniform: [lo, hi]`, `normal: [mean, std]`,
`choice: [values]`), the criteria (`capture`: SPEC §8; `vision`: the hoop objectives of
SPEC §7.5 used by the camera study, `hoop_core.sweep.criteria`), optionally the hoop law
(`law`, `LAWS`: `capture`, the working law with the capture strategy of docs/capture.md;
`working`, the working law alone (SPEC §7, `hoop-offline`'s default); `paper`, the printed
law; default `capture` for the capture criteria, else `working`; the arm runs its own
capture strategy `ARM_CAPTURE` only), optionally `basin: [a, b]`, the two varied names
of the report's basin picture, and `cold_start: true` (estimator camera only: the
estimator is handed nothing, the pole held at its start pose until the estimate is good,
`hoop_core.control.cold_start`; default false: on the arm the camera estimator is handed
the start's hoop state, on the ideal pole u = 0 until its first estimate).

Names (`NAMES`, `is_known_name`): the initial-state names of `hoop-offline --init`
(`hoop_core.scenario.state_names` of the xy_rxry model); the camera's `pixel_noise` [px],
`latency` [s], `drop_rate`, and the burst losses `burst_mean` [s], `burst_fraction`,
`blackout_start` [s], `blackout_duration` [s] (`hoop_core.vision.sensor.CameraConfig`,
`hoop_core.vision.occlusion`); `late_command_rate`
(fraction of ticks whose command comes late, `hoop_core.sweep.late`); `plant.<name>`, a
physical parameter of the plant only (`PLANT_NAMES`: `m_h` [kg], `l_h` [m], `r_h` [m],
`pole_mass` [kg]: the ideal plant's apparent pole m_p, the arm's real pole; `friction`:
the contact's friction coefficient, on the model plants the bound on |F_t| / F_n of the
capture verdict, in MuJoCo the contact's sliding friction); the controller keeps the
nominal values.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from hoop_core.estimation.loop_estimators import ESTIMATORS
from hoop_core.model import HoopPoleModel
from hoop_core.params import Params
from hoop_core.scenario import state_names
from hoop_core.sweep.criteria import CRITERIA
from hoop_core.vision.sensor import CameraConfig

PLANTS = ("ideal", "talos_arm")
PHYSICS = ("model", "mujoco")
CAMERA_NAMES = ("pixel_noise", "latency", "drop_rate", "burst_mean", "burst_fraction",
                "blackout_start", "blackout_duration")
LATE_NAME = "late_command_rate"
PLANT_NAMES = ("m_h", "l_h", "r_h", "pole_mass", "friction")
KINDS = ("uniform", "normal", "choice")
LAWS = ("capture", "working", "paper")
KEYS = ("name", "plant", "physics", "estimator", "duration", "trials", "seed", "fixed",
        "vary", "criteria", "law", "basin", "cold_start")
REQUIRED = ("name", "plant", "duration", "trials", "seed", "criteria")


def init_names() -> tuple[str, ...]:
    """The initial-state names of `hoop-offline --init` on the xy_rxry model (both plants
    use it: the arm's pole is read as the model's pole by forward kinematics)."""
    return state_names(HoopPoleModel(Params.paper(), "xy_rxry"))


def names() -> tuple[str, ...]:
    """Every name a spec may fix or vary (module docstring)."""
    return (*init_names(), *CAMERA_NAMES, LATE_NAME, *(f"plant.{n}" for n in PLANT_NAMES))


def _number(value: object, what: str) -> float:
    """A finite real number (bool refused), as float; ValueError naming `what`."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
            value):
        raise ValueError(f"{what} must be a finite number, got {value!r}")
    return float(value)


def check_value(name: str, value: float) -> None:
    """ValueError unless `value` is admissible for `name` (initial states: finite, the
    model's domain is checked per trial; camera: what `CameraConfig.emulator` accepts;
    rates in [0, 1]; plant parameters positive and what `Params` accepts)."""
    if name in CAMERA_NAMES:
        try:
            camera = CameraConfig(**{name: value})
            camera.emulator(Params.paper())
            camera.occlusion()
        except ValueError as error:
            raise ValueError(f"{name} = {value}: {error}") from None
    elif name == LATE_NAME:
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"{name} must lie in [0, 1], got {value}")
    elif name.startswith("plant."):
        key = name.removeprefix("plant.")
        if not value > 0.0:
            raise ValueError(f"{name} must be positive, got {value}")
        if key in ("m_h", "l_h", "r_h"):
            try:
                Params.paper().with_changes(**{key: value})
            except ValueError as error:
                raise ValueError(f"{name} = {value}: {error}") from None


@dataclass(frozen=True)
class Distribution:
    """A per-trial distribution: kind `uniform` (args lo < hi), `normal` (mean, std > 0)
    or `choice` (one or more values, drawn with equal probability)."""

    kind: str
    args: tuple[float, ...]

    @classmethod
    def parse(cls, name: str, text: object) -> Distribution:
        """From the spec's `{kind: [args]}`; ValueError naming `name` when malformed."""
        if not isinstance(text, Mapping) or len(text) != 1:
            raise ValueError(f"vary.{name} must be one of {{uniform: [lo, hi]}}, "
                             f"{{normal: [mean, std]}}, {{choice: [values]}}; got {text!r}")
        ((kind, args),) = text.items()
        if kind not in KINDS:
            raise ValueError(f"vary.{name}: unknown distribution {kind!r}; expected one of "
                             f"{', '.join(KINDS)}")
        if not isinstance(args, (list, tuple)):
            raise ValueError(f"vary.{name}.{kind} must be a list, got {args!r}")
        values = tuple(_number(v, f"vary.{name}.{kind}[{i}]") for i, v in enumerate(args))
        if kind in ("uniform", "normal") and len(values) != 2:
            raise ValueError(f"vary.{name}.{kind} takes two numbers, got {len(values)}")
        if kind == "uniform" and not values[0] < values[1]:
            raise ValueError(f"vary.{name}.uniform: empty or inverted range [{values[0]}, "
                             f"{values[1]}] (need lo < hi)")
        if kind == "normal" and not values[1] > 0.0:
            raise ValueError(f"vary.{name}.normal: std must be positive, got {values[1]}")
        if kind == "choice" and not values:
            raise ValueError(f"vary.{name}.choice: empty list of values")
        return cls(kind, values)

    def draw(self, rng: np.random.Generator) -> float:
        """One value from `rng`."""
        if self.kind == "uniform":
            return float(rng.uniform(*self.args))
        if self.kind == "normal":
            return float(rng.normal(*self.args))
        return float(self.args[int(rng.integers(len(self.args)))])

    def checked_values(self) -> tuple[float, ...]:
        """The values validated before the trials: uniform's ends, normal's mean (its
        tails may still leave a name's range: such a trial is recorded with the error),
        every choice."""
        return self.args[:1] if self.kind == "normal" else self.args


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep spec (module docstring); `load_spec` / `parse_spec` build it."""

    name: str
    plant: str
    duration: float
    trials: int
    seed: int
    criteria: str
    law: str
    physics: str = "model"
    estimator: str = "truth_samples"
    fixed: dict[str, float] = field(default_factory=dict)
    vary: dict[str, Distribution] = field(default_factory=dict)
    basin: tuple[str, str] | None = None
    cold_start: bool = False

    def with_trials(self, trials: int) -> SweepSpec:
        """The same spec with another number of trials (positive integer)."""
        return parse_spec({**self.as_dict(), "trials": trials})

    def as_dict(self) -> dict[str, object]:
        """The spec as plain data (YAML / JSON ready; `parse_spec` reads it back)."""
        data = dataclasses.asdict(self)
        data["vary"] = {name: {d.kind: list(d.args)} for name, d in self.vary.items()}
        data["basin"] = None if self.basin is None else list(self.basin)
        return data

    @property
    def value_names(self) -> tuple[str, ...]:
        """The names fixed or drawn, sorted (the draw order and the table's columns)."""
        return tuple(sorted((*self.fixed, *self.vary)))


def _choice(data: Mapping, key: str, options: tuple[str, ...], default: str | None) -> str:
    value = data.get(key, default)
    if value not in options:
        raise ValueError(f"{key} must be one of {', '.join(options)}; got {value!r}")
    return value


def _integer(value: object, what: str, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise ValueError(f"{what} must be an integer >= {least}, got {value!r}")
    return value


def parse_spec(data: object) -> SweepSpec:
    """The spec from parsed YAML; ValueError with the reason on anything malformed
    (unknown keys or names, wrong types, bad distributions, empty ranges)."""
    if not isinstance(data, Mapping):
        raise ValueError(f"a sweep spec is a mapping of {', '.join(KEYS)}; got "
                         f"{type(data).__name__}")
    unknown = [key for key in data if key not in KEYS]
    if unknown:
        raise ValueError(f"unknown spec key(s) {', '.join(map(repr, unknown))}; known: "
                         f"{', '.join(KEYS)}")
    missing = [key for key in REQUIRED if key not in data]
    if missing:
        raise ValueError(f"spec lacks {', '.join(missing)}")
    if not isinstance(data["name"], str):
        raise ValueError(f"name must be text, got {data['name']!r}")
    plant = _choice(data, "plant", PLANTS, None)
    physics = _choice(data, "physics", PHYSICS, "model")
    if plant == "talos_arm" and physics != "model":
        raise ValueError("physics mujoco is for the ideal pole only (the arm's plant is the "
                         "coupled model)")
    estimator = _choice(data, "estimator", ESTIMATORS, "truth_samples")
    criteria = _choice(data, "criteria", CRITERIA, None)
    law = _choice(data, "law", LAWS, "capture" if criteria == "capture" else "working")
    if plant == "talos_arm" and law != "capture":
        raise ValueError(f"law {law} is for the ideal pole only: the arm runs its capture "
                         "strategy ARM_CAPTURE (from the orbit, the working law)")
    duration = _number(data["duration"], "duration")
    if not duration > 0.0:
        raise ValueError(f"duration must be positive, got {duration}")
    known = names()
    sections: dict[str, Mapping] = {}
    for key in ("fixed", "vary"):
        section = data.get(key) or {}
        if not isinstance(section, Mapping):
            raise ValueError(f"{key} must be a mapping of names, got {section!r}")
        bad = [name for name in section if name not in known]
        if bad:
            raise ValueError(f"{key}: unknown name(s) {', '.join(map(repr, bad))}; known: "
                             f"{', '.join(known)}")
        sections[key] = section
    both = sorted(set(sections["fixed"]) & set(sections["vary"]))
    if both:
        raise ValueError(f"{', '.join(both)} both fixed and varied")
    fixed = {name: _number(value, f"fixed.{name}") for name, value in sections["fixed"].items()}
    vary = {name: Distribution.parse(name, text) for name, text in sections["vary"].items()}
    for name, value in fixed.items():
        check_value(name, value)
    for name, dist in vary.items():
        for value in dist.checked_values():
            check_value(name, value)
    given = (*fixed, *vary)
    camera = [name for name in given if name in CAMERA_NAMES]
    if camera and estimator != "camera":
        raise ValueError(f"{', '.join(camera)} need estimator: camera (got {estimator})")
    if plant == "talos_arm" and "plant.friction" in given:
        raise ValueError("plant.friction is not supported on talos_arm: the arm's loop "
                         "records no friction ratio to judge it by")
    if estimator == "camera" and "plant.l_h" in given:
        raise ValueError("plant.l_h is not supported with estimator: camera (the camera "
                         "emulator would draw the controller's nominal ring)")
    basin = data.get("basin")
    if basin is not None:
        if (not isinstance(basin, (list, tuple)) or len(basin) != 2
                or any(name not in vary for name in basin) or basin[0] == basin[1]):
            raise ValueError(f"basin must name two different varied names, got {basin!r}")
        basin = (basin[0], basin[1])
    cold_start = data.get("cold_start", False)
    if not isinstance(cold_start, bool):
        raise ValueError(f"cold_start must be true or false, got {cold_start!r}")
    if cold_start and estimator != "camera":
        raise ValueError(f"cold_start needs estimator: camera (got {estimator})")
    return SweepSpec(name=data["name"], plant=plant, duration=duration,
                     trials=_integer(data["trials"], "trials", 1),
                     seed=_integer(data["seed"], "seed", 0), criteria=criteria,
                     law=law, physics=physics, estimator=estimator, fixed=fixed, vary=vary,
                     basin=basin, cold_start=cold_start)


def load_spec(path: Path | str) -> SweepSpec:
    """Read and validate the YAML spec at `path` (ValueError naming the file on a YAML
    syntax error or a bad spec)."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ValueError(f"{path}: not valid YAML: {error}") from None
    try:
        return parse_spec(data)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None
