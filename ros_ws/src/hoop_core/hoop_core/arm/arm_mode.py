"""The arm in the ROS graph, ROS-free: what hoop_sim's `plant: talos_arm` and hoop_control's
arm mode share, and hoop_control's arm part.

- `ArmSetup`: the arm scenario (hoop, spin, targets, control rate), the grasp and the real
  pole's mass; both nodes build their arm from it (`make_arm`), hoop_control its
  inertia shaping (`make_shaping`, as the offline loop `build_arm_loop` does).
- `ArmModeController`: per control tick, the pole state for the hoop controller by
  forward kinematics of the measured joints (`pole_state`), then the joint torques for
  the controller's u and the measured hoop wrench (`torques`, the inertia shaping,
  saturated at the effort limits). Events are counted and reported, never silent:
  torque saturation and, with the QP shaping, every bound kind (the shaping's counters,
  `bound_steps`), measured joints beyond a position or
  velocity limit or inside the shaping's limit zone (`ShapingGains.limit_margin` from a
  position limit), singular postures (manipulability below `singular_ratio` of the
  nominal posture's); `events()` gives each kind's first occurrence for the node's log,
  `diagnostic_values()` the figures for /diagnostics.

Units: joints [rad, rad/s], torques [N m], the wrench [N, N m] on the pole about its
centre of mass in world axes (TALOS's base_link).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hoop_core.arm.feasibility import (
    ARM_SCENARIOS,
    DEFAULT_GRASP,
    ArmScenario,
    steady_orbit_state,
)
from hoop_core.arm.inertia_shaping import (
    ApparentBody,
    InertiaShapingController,
    ShapingOutput,
)
from hoop_core.arm.plant import coupled_state, joint_limit_violation
from hoop_core.arm.qp_shaping import QPShapingController
from hoop_core.arm.talos import PoleMount, PoleState, TalosArm, grasp_offset
from hoop_core.estimation.camera_estimator import Prior, handover_prior
from hoop_core.model import HoopPoleModel

SINGULAR_RATIO = 0.25  # manipulability / nominal below which a posture counts as singular
SHAPINGS = ("unconstrained", "qp")  # ArmSetup.shaping: the torque layer (make_shaping)
DEFAULT_SHAPING = "qp"  # docs/arm.md §8: the orbit as before, the perturbed starts inside
_BOUND_EVENTS = {"velocity": "velocity bound active", "position": "position bound active",
                 "conflict": "velocity and position bounds crossed",
                 "infeasible": "no motion inside every bound", "task": "task not met"}


@dataclass(frozen=True)
class ArmSetup:
    """The arm scenario, the grasp (`talos.GRASP_NAMES`) and the real pole's mass [kg]:
    what the plant and the controller must agree on; shaping (`SHAPINGS`): the torque
    layer of the controller, "unconstrained" (`InertiaShapingController`, saturated) or
    "qp" (`QPShapingController`, inside the joint limits). ValueError on an unknown
    grasp or shaping or a bad mass."""

    scenario: ArmScenario
    grasp: str = DEFAULT_GRASP
    pole_mass: float = 0.5
    shaping: str = DEFAULT_SHAPING

    def __post_init__(self) -> None:
        if not isinstance(self.scenario, ArmScenario):
            raise TypeError(f"scenario must be an ArmScenario, got {type(self.scenario).__name__}")
        if self.shaping not in SHAPINGS:
            raise ValueError(f"unknown shaping {self.shaping!r}; expected one of {SHAPINGS}")
        _ = self.mount  # builds the mount: validates the grasp and the mass

    @classmethod
    def named(cls, scenario: str, grasp: str = DEFAULT_GRASP, pole_mass: float = 0.5,
              shaping: str = DEFAULT_SHAPING) -> ArmSetup:
        """The setup of a scenario of `ARM_SCENARIOS` by name (ValueError if unknown)."""
        try:
            return cls(ARM_SCENARIOS[scenario], grasp, pole_mass, shaping)
        except KeyError:
            raise ValueError(f"unknown arm scenario {scenario!r}; expected one of "
                             f"{sorted(ARM_SCENARIOS)}") from None

    @property
    def mount(self) -> PoleMount:
        """The real pole in the gripper, held at the grasp for the scenario's z_od."""
        return PoleMount(mass=self.pole_mass,
                         com_above_grasp=grasp_offset(self.grasp, z_contact=self.scenario.z_od))

    def make_arm(self) -> TalosArm:
        """TALOS's arm holding the real pole."""
        return TalosArm(self.mount)

    def orbit_start(self, arm: TalosArm) -> tuple[np.ndarray, np.ndarray]:
        """The coupled model's state (q (12), nu (9)) on the scenario's steady orbit: the
        ideal plant's state after 15 s (`steady_orbit_state`, the ideal closed loop: a few
        seconds) put onto the arm by inverse kinematics (`coupled_state`)."""
        model = HoopPoleModel(self.scenario.params, "xy_rxry")
        return coupled_state(arm, model, *steady_orbit_state(self.scenario))

    def orbit_prior(self) -> Prior:
        """The camera estimator's hand-over prior of the hoop on the steady orbit (where
        the graph's arm starts: `camera_estimator.handover_prior`)."""
        q0, nu0 = steady_orbit_state(self.scenario)
        return handover_prior(q0[:5], nu0[:2])

    def make_shaping(self, arm: TalosArm) -> InertiaShapingController | QPShapingController:
        """The inertia shaping onto Table I's apparent pole with the scenario's hoop,
        looking half a control period ahead (docs/arm.md §2), unconstrained or the QP
        under the joint limits over the scenario's control period (docs/arm.md §8)."""
        scenario = self.scenario
        body = ApparentBody.from_params(scenario.params)
        lookahead = 0.5 * scenario.control_period
        if self.shaping == "qp":
            return QPShapingController(arm, body, lookahead=lookahead,
                                       control_period=scenario.control_period)
        return InertiaShapingController(arm, body, lookahead=lookahead)


class ArmModeController:
    """hoop_control's arm part (module docstring): the arm and its shaping of `setup`."""

    def __init__(self, setup: ArmSetup, singular_ratio: float = SINGULAR_RATIO) -> None:
        if not (math.isfinite(singular_ratio) and 0.0 <= singular_ratio < 1.0):
            raise ValueError(f"singular_ratio must lie in [0, 1), got {singular_ratio}")
        self.setup = setup
        self.arm = arm = setup.make_arm()
        self.shaping = setup.make_shaping(arm)
        self.manipulability_nominal = arm.manipulability(arm.q_nominal)
        self.singular_threshold = singular_ratio * self.manipulability_nominal
        self._zone = self.shaping.gains.limit_margin
        self.ticks = 0
        self.limit_ticks = 0  # measured beyond a position or velocity limit
        self.limit_zone_ticks = 0  # measured within the limit zone of a position limit
        self.singular_ticks = 0
        self.least_margin = np.full(arm.nq, math.inf)  # [rad] per joint, over the run
        self.manipulability = math.nan
        self.manipulability_min = math.inf
        self.last_event = ""
        self._new_events: list[str] = []

    def pole_state(self, q: np.ndarray, v: np.ndarray) -> PoleState:
        """The pole coordinates and rates by forward kinematics of the measured joints (q
        [rad], v [rad/s]); checks the limits and the posture (counted)."""
        arm = self.arm
        pole = arm.pole_state(q, v)
        self.ticks += 1
        margin = np.minimum(q - arm.lower, arm.upper - q)
        np.minimum(self.least_margin, margin, out=self.least_margin)
        violation = joint_limit_violation(arm, q, v)
        if violation is not None:
            self.limit_ticks += 1
            self._event(self.limit_ticks, f"measured {violation}")
        elif margin.min() < self._zone:
            self.limit_zone_ticks += 1
        self.manipulability = arm.manipulability(q)
        self.manipulability_min = min(self.manipulability_min, self.manipulability)
        if self.manipulability < self.singular_threshold:
            self.singular_ticks += 1
            self._event(self.singular_ticks, f"singular posture: manipulability "
                        f"{self.manipulability:.4f} < {self.singular_threshold:.4f}")
        return pole

    def torques(self, q: np.ndarray, v: np.ndarray, u: np.ndarray, hoop_wrench: np.ndarray
                ) -> ShapingOutput:
        """The shaping torques (`ShapingOutput.tau`, saturated) for the commanded u (4)
        and the measured hoop wrench (6); LinAlgError at a singular task Jacobian."""
        before = self.shaping.bound_steps()
        out = self.shaping.step(q, v, u, hoop_wrench)
        if out.saturated.any():
            names = [n for n, s in zip(self.arm.joint_names, out.saturated, strict=True) if s]
            self._event(self.shaping.saturated_steps,
                        f"torque saturated ({', '.join(names)}; |tau|/limit "
                        f"{float(np.max(np.abs(out.tau_command) / self.arm.effort_limit)):.2f})")
        for kind, count in self.shaping.bound_steps().items():
            if kind != "effort" and count > before[kind]:
                self._event(count, f"QP shaping: {_BOUND_EVENTS[kind]} (u_applied "
                            f"{np.array2string(out.u_applied, precision=2)} for u "
                            f"{np.array2string(u, precision=2)})")
        return out

    def _event(self, count: int, message: str) -> None:
        self.last_event = message
        if count == 1:
            self._new_events.append(f"arm: {message} (first of its kind; counted)")

    def events(self) -> list[str]:
        """The first occurrence of each kind of event since the last call."""
        events, self._new_events = self._new_events, []
        return events

    @property
    def warning(self) -> bool:
        """Any saturation (any active bound of the QP shaping), limit or singular-posture
        event since the start."""
        return bool(any(self.shaping.bound_steps().values()) or self.limit_ticks
                    or self.singular_ticks)

    def diagnostic_values(self) -> dict[str, object]:
        """The arm's figures for /diagnostics (keys `arm_...`)."""
        shaping, arm = self.shaping, self.arm
        values: dict[str, object] = {
            "arm_scenario": self.setup.scenario.name, "arm_grasp": self.setup.grasp,
            "arm_ticks": self.ticks,
            "arm_saturated_steps": shaping.saturated_steps,
            "arm_peak_effort_ratio": shaping.peak_effort_ratio,
            "arm_saturation": shaping.saturation_report(),
            "arm_limit_ticks": self.limit_ticks,
            "arm_limit_zone_ticks": self.limit_zone_ticks,
            "arm_singular_ticks": self.singular_ticks,
            "arm_manipulability": self.manipulability,
            "arm_manipulability_min": self.manipulability_min if self.ticks else math.nan,
            "arm_manipulability_nominal": self.manipulability_nominal,
        }
        if self.ticks:
            j = int(self.least_margin.argmin())
            values["arm_least_limit_margin"] = float(self.least_margin[j])
            values["arm_least_limit_margin_joint"] = arm.joint_names[j]
        for name, count in zip(arm.joint_names, shaping.saturated_joint_steps, strict=True):
            values[f"arm_saturated_steps {name}"] = int(count)
        for kind, count in shaping.bound_steps().items():
            values[f"arm_bound_steps {kind}"] = int(count)
        if self.last_event:
            values["arm_last_event"] = self.last_event
        return values
