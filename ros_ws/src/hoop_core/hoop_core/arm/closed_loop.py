"""The offline closed loop on the arm plant (issue #5, ROS-free): the paper's controller
on TALOS's arm carrying the pole and the hoop.

Per 200 Hz tick (`hoop_core.closed_loop.run_closed_loop` with an `ArmPlant`): the pole
state by forward kinematics of the measured joints, the hoop estimate as on the ideal
plant (the true hoop state sampled at 50 Hz, propagated in between); the paper's
controller (`HoopController` on the xy_rxry model with Table I's apparent 10 kg pole and
the scenario's hoop, spin and rate) computes u; the inertia-shaping controller turns u
and the wrist F/T reading into joint torques, saturated at the effort limits (counted);
the coupled model integrates with the torques held. The run starts on the scenario's
steady orbit (`steady_orbit_state`, mapped onto the arm by inverse kinematics) and stops
with the reason when the hoop leaves its domain, a joint its position or velocity
limits, or a controller its own.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hoop_core.arm.feasibility import (
    ARM_SCENARIOS,
    DEFAULT_ARM_SCENARIO,
    DEFAULT_GRASP,
    ArmMotion,
    ArmScenario,
    Feasibility,
    feasibility,
    steady_orbit_state,
)
from hoop_core.arm.inertia_shaping import ApparentBody, InertiaShapingController
from hoop_core.arm.plant import ArmLog, ArmPlant
from hoop_core.arm.talos import PoleMount, TalosArm, grasp_offset
from hoop_core.closed_loop import run_closed_loop
from hoop_core.control.controller import HoopController
from hoop_core.integrate import Trajectory
from hoop_core.report.metrics import summarize


def build_arm_loop(scenario: ArmScenario, grasp: str = DEFAULT_GRASP,
                   pole_mass: float = 0.5) -> tuple[ArmPlant, HoopController]:
    """The arm plant (the pole of `pole_mass` [kg] held at the named grasp, the hoop
    contact at the scenario's z_od; shaping with lookahead half a control period) and
    the scenario's controller on its xy_rxry model."""
    offset = grasp_offset(grasp, z_contact=scenario.z_od)
    arm = TalosArm(PoleMount(mass=pole_mass, com_above_grasp=offset))
    params = scenario.params
    shaping = InertiaShapingController(arm, ApparentBody.from_params(params),
                                       lookahead=0.5 * scenario.control_period)
    plant = ArmPlant(params, shaping, dt=scenario.timing.plant_dt)
    return plant, HoopController(plant.model, scenario.controller_config())


@dataclass(frozen=True)
class ArmLoopRun:
    """A closed-loop run on the arm plant.

    run: the loop's Trajectory in the xy_rxry model's coordinates (pole by forward
    kinematics; extra: the loop's series and the plant's DIAGNOSTICS per tick, wall_time);
    log: the arm's joints, torques and F/T readings (`ArmLog`); arm: the arm;
    scenario; saturated_steps, saturated_joint_steps (7): the shaping's saturation
    counts; saturation: its one-line report.
    """

    run: Trajectory
    log: ArmLog
    arm: TalosArm
    scenario: ArmScenario
    saturated_steps: int
    saturated_joint_steps: np.ndarray
    saturation: str

    @property
    def wall_time(self) -> float:
        """Wall-clock time of the loop [s]."""
        return float(self.run.extra["wall_time"])

    @property
    def realtime_factor(self) -> float:
        """Simulated time per wall-clock time."""
        return float(self.run.t[-1]) / self.wall_time if self.wall_time > 0.0 else math.nan

    def summary(self) -> dict[str, float | str | None]:
        """The hoop objectives and pole motion of `hoop_core.report.metrics.summarize`, on
        the model's pole coordinates, plus the arm's residuals (max |z| [m], |alpha3|
        [rad]) and the least contact normal force [N] of the coupled plant."""
        scenario = self.scenario
        summary = summarize(self.run, scenario.params, "xy_rxry", scenario.gamma_dot_d,
                            scenario.z_od, self.realtime_factor)
        extra = self.run.extra
        summary["residual_z_abs_max"] = float(np.abs(extra["arm_residual_z"]).max())
        summary["residual_alpha3_abs_max"] = float(np.abs(extra["arm_residual_alpha3"]).max())
        summary["arm_contact_normal_min"] = float(np.nanmin(extra["arm_contact_normal"]))
        return summary

    def usage(self) -> Feasibility:
        """Peak |qdot| / limit and |tau| / limit per joint, least margins to the position
        limits and the manipulability range at the control instants (`feasibility`; the
        torque is the applied, saturated one, its demand before saturation is in the log;
        qdd by finite differences)."""
        log = self.log
        if log.tau.shape[0] < 2:
            raise ValueError("the run is too short for joint figures (fewer than 2 periods)")
        starts = slice(0, -1)  # the instants each torque was applied from
        motion = ArmMotion(t=log.t[starts], q=log.q[starts], qdot=log.v[starts],
                           qdd=np.gradient(log.v[starts], log.t[starts], axis=0),
                           tau=log.tau, manipulability=self.manipulability()[starts],
                           ik_error=np.zeros(log.tau.shape[0]))
        return feasibility(self.arm, motion)

    def manipulability(self) -> np.ndarray:
        """Yoshikawa's manipulability of the pole frame at every logged instant."""
        return np.array([self.arm.manipulability(q) for q in self.log.q])


def run_arm_closed_loop(scenario: ArmScenario | str = DEFAULT_ARM_SCENARIO,
                        duration: float = 20.0,
                        start: tuple[np.ndarray, np.ndarray] | None = None,
                        grasp: str = DEFAULT_GRASP, pole_mass: float = 0.5,
                        progress: Callable[[float], None] | None = None) -> ArmLoopRun:
    """Run the loop on the arm plant for `duration` [s] from `start` = (q0, nu0), an
    xy_rxry model state (default: the scenario's steady orbit, `steady_orbit_state`)."""
    if isinstance(scenario, str):
        try:
            scenario = ARM_SCENARIOS[scenario]
        except KeyError:
            raise ValueError(f"unknown arm scenario {scenario!r}; expected one of "
                             f"{sorted(ARM_SCENARIOS)}") from None
    plant, controller = build_arm_loop(scenario, grasp, pole_mass)
    q0, nu0 = start if start is not None else steady_orbit_state(scenario)
    run = run_closed_loop(plant, controller, q0, nu0, duration, scenario.timing, progress,
                          record_contact=False)
    shaping = plant.shaping
    return ArmLoopRun(run=run, log=plant.log(), arm=plant.arm, scenario=scenario,
                      saturated_steps=shaping.saturated_steps,
                      saturated_joint_steps=shaping.saturated_joint_steps.copy(),
                      saturation=shaping.saturation_report())
