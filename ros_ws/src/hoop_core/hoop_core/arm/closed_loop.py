"""The offline closed loop on the arm plant (issue #5, ROS-free): the paper's controller
on TALOS's arm carrying the pole and the hoop.

Per 200 Hz tick (`hoop_core.closed_loop.run_closed_loop` with an `ArmPlant`): the pole
state by forward kinematics of the measured joints, the hoop estimate as on the ideal
plant (`hoop_core.estimation.loop_estimators`: the true hoop state sampled at 50 Hz,
propagated in between, or the camera chain of the graph); the paper's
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
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from hoop_core.arm.arm_mode import DEFAULT_SHAPING, ArmSetup
from hoop_core.arm.feasibility import (
    DEFAULT_ARM_SCENARIO,
    DEFAULT_GRASP,
    ArmScenario,
    Feasibility,
    steady_orbit_state,
)
from hoop_core.arm.plant import ArmLog, ArmPlant
from hoop_core.arm.talos import TalosArm
from hoop_core.closed_loop import run_closed_loop
from hoop_core.control.cold_start import ColdStartConfig
from hoop_core.control.controller import ControllerConfig, HoopController
from hoop_core.control.degraded import DEFAULT_POLICY, DegradedPolicy, DegradedReaction
from hoop_core.estimation.camera_estimator import handover_prior
from hoop_core.estimation.loop_estimators import make_loop_estimator
from hoop_core.integrate import Trajectory
from hoop_core.late_command import DEFAULT_LATE_POLICY, LateCommandPlant
from hoop_core.model import HoopPoleModel
from hoop_core.report.metrics import summarize
from hoop_core.vision.sensor import CameraConfig


def build_arm_loop(scenario: ArmScenario, grasp: str = DEFAULT_GRASP,
                   pole_mass: float = 0.5, shaping: str = DEFAULT_SHAPING,
                   plant_changes: Mapping[str, float] | None = None,
                   controller_config: ControllerConfig | None = None
                   ) -> tuple[ArmPlant, HoopController]:
    """The arm plant (the pole of `pole_mass` [kg] held at the named grasp, the hoop
    contact at the scenario's z_od; the named shaping with lookahead half a control
    period: `ArmSetup`) and the controller on its xy_rxry model (`controller_config`,
    default the scenario's `ArmScenario.controller_config`). plant_changes: a model
    mismatch, the plant's hoop parameters (`Params` names m_h, l_h, r_h) and real pole
    mass (`pole_mass` [kg]) changed while the controller and the shaping keep the nominal
    ones."""
    setup = ArmSetup(scenario, grasp, pole_mass, shaping)
    changes = dict(plant_changes or {})
    true_mass = changes.pop("pole_mass", pole_mass)
    timing = scenario.timing
    shaping = setup.make_shaping(setup.make_arm())
    arm = None if true_mass == pole_mass else ArmSetup(scenario, grasp, true_mass).make_arm()
    plant = ArmPlant(scenario.params.with_changes(**changes), shaping, timing.plant_dt,
                     timing.method, arm)
    model = plant.model if not plant_changes else HoopPoleModel(scenario.params, "xy_rxry")
    return plant, HoopController(model, controller_config or scenario.controller_config())


@dataclass(frozen=True)
class ArmLoopRun:
    """A closed-loop run on the arm plant.

    run: the loop's Trajectory in the xy_rxry model's coordinates (pole by forward
    kinematics; extra: the loop's series and the plant's DIAGNOSTICS per tick, wall_time);
    log: the arm's joints, torques and F/T readings (`ArmLog`); arm: the arm;
    scenario; saturated_steps, saturated_joint_steps (7): the shaping's saturation
    counts; saturation: its one-line report; bound_steps: its ticks with a bound active
    per kind (`QPShapingController.bound_steps`; effort only for the unconstrained one);
    late_ticks: the ticks whose torques came late (`run_arm_closed_loop`'s
    late_command_rate).
    """

    run: Trajectory
    log: ArmLog
    arm: TalosArm
    scenario: ArmScenario
    saturated_steps: int
    saturated_joint_steps: np.ndarray
    saturation: str
    bound_steps: dict[str, int] = field(default_factory=dict)
    late_ticks: int = 0

    @property
    def wall_time(self) -> float:
        """Wall-clock time of the loop [s]."""
        return float(self.run.extra["wall_time"])

    @property
    def realtime_factor(self) -> float:
        """Simulated time per wall-clock time."""
        return float(self.run.t[-1]) / self.wall_time if self.wall_time > 0.0 else math.nan

    def summary(self, realtime_factor: float | None = None) -> dict[str, float | str | None]:
        """The hoop objectives and pole motion of `hoop_core.report.metrics.summarize`, on
        the model's pole coordinates, plus the arm's residuals (max |z| [m], |alpha3|
        [rad]) and the least contact normal force [N] of the coupled plant.
        realtime_factor: the run's (default: from its wall time)."""
        scenario = self.scenario
        summary = summarize(self.run, scenario.params, "xy_rxry", scenario.gamma_dot_d,
                            scenario.z_od, self.realtime_factor if realtime_factor is None
                            else realtime_factor)
        extra = self.run.extra
        summary["residual_z_abs_max"] = float(np.abs(extra["arm_residual_z"]).max())
        summary["residual_alpha3_abs_max"] = float(np.abs(extra["arm_residual_alpha3"]).max())
        summary["arm_contact_normal_min"] = float(np.nanmin(extra["arm_contact_normal"]))
        return summary

    def arm_section(self) -> dict[str, object]:
        """The `arm` section of a summary.json (hoop-launch's and hoop-offline's, JSON-ready):
        the scenario, the grasp (the pole's centre of mass above it [m]) and the real
        pole's mass [kg], `arm_figures` (or, for a run too short for them, the saturation
        report and why), the residuals' maxima z [m] and alpha3 [rad]."""
        mount = self.arm.mount
        section: dict[str, object] = {"scenario": self.scenario.name,
                                      "grasp_com_above": mount.com_above_grasp,
                                      "pole_mass": mount.mass}
        try:
            section.update(self.arm_figures())
        except ValueError as exc:  # too short for joint figures
            section["saturation"] = self.saturation
            section["figures_error"] = str(exc)
        extra = self.run.extra
        for name in ("arm_residual_z", "arm_residual_alpha3"):
            section[f"{name.removeprefix('arm_')}_abs_max"] = (
                float(np.abs(extra[name]).max()) if extra[name].size else math.nan)
        return section

    def usage(self) -> Feasibility:
        """Peak |qdot| / limit and |tau| / limit per joint, least margins to the position
        limits and the manipulability range at the control instants (`ArmLog.usage`)."""
        return self.log.usage(self.arm)

    def manipulability(self) -> np.ndarray:
        """Yoshikawa's manipulability of the pole frame at every logged instant."""
        return self.log.manipulability(self.arm)

    def arm_figures(self) -> dict[str, object]:
        """The arm's figures of the run, for a summary (JSON-ready): per joint the peak
        |tau| / limit (applied and demanded), |qdot| / limit, the least margin to a
        position limit [rad] and the saturated periods; the manipulability range and
        nominal; the saturation counts and report."""
        usage, log, arm = self.usage(), self.log, self.arm
        demand = np.abs(log.tau_command).max(axis=0) / arm.effort_limit
        low, high = usage.manipulability_range
        return {
            "joints": {name: {"effort_ratio": float(usage.effort_ratio[j]),
                              "effort_demand_ratio": float(demand[j]),
                              "velocity_ratio": float(usage.velocity_ratio[j]),
                              "limit_margin": float(usage.limit_margin[j]),
                              "saturated_periods": int(self.saturated_joint_steps[j])}
                       for j, name in enumerate(arm.joint_names)},
            "peak_effort_ratio": usage.peak_effort_ratio,
            "peak_velocity_ratio": usage.peak_velocity_ratio,
            "least_limit_margin": float(usage.limit_margin.min()),
            "binding": dict(zip(("velocity", "effort"), usage.binding(), strict=True)),
            "manipulability_min": low, "manipulability_max": high,
            "manipulability_nominal": usage.manipulability_nominal,
            "periods": int(log.tau.shape[0]),
            "saturated_periods": self.saturated_steps,
            "saturation": self.saturation,
            "bound_periods": dict(self.bound_steps),
        }


def run_arm_closed_loop(scenario: ArmScenario | str = DEFAULT_ARM_SCENARIO,
                        duration: float = 20.0,
                        start: tuple[np.ndarray, np.ndarray] | None = None,
                        grasp: str = DEFAULT_GRASP, pole_mass: float = 0.5,
                        progress: Callable[[float], None] | None = None,
                        estimator: str = "truth_samples", camera: CameraConfig | None = None,
                        seed: int = 0, handover: bool = True,
                        shaping: str = DEFAULT_SHAPING,
                        plant_changes: Mapping[str, float] | None = None,
                        late_command_rate: float = 0.0, late_seed: int = 0,
                        late_policy: str = DEFAULT_LATE_POLICY,
                        controller_config: ControllerConfig | None = None,
                        measured_pole: bool = True,
                        degraded_policy: DegradedPolicy | None = DEFAULT_POLICY
                        ) -> ArmLoopRun:
    """Run the loop on the arm plant for `duration` [s] from `start` = (q0, nu0), an
    xy_rxry model state (default: the scenario's steady orbit, `steady_orbit_state`).
    estimator: the hoop estimator's name (`loop_estimators.ESTIMATORS`); camera and
    seed: the camera's settings and seed (the graph's `hoop_vision_emu` parameters);
    handover: the camera estimator starts from the start's hoop state
    (`camera_estimator.handover_prior`: the hoop was launched onto the orbit and watched
    before t = 0; without it, the cold start: the pole held at its start pose until the
    estimate is good, `hoop_core.control.cold_start`; u = 0 meanwhile would throw the arm
    off, docs/arm.md); shaping: the arm's torque layer
    (`arm_mode.SHAPINGS`); plant_changes: the plant's parameter changes
    (`build_arm_loop`). late_command_rate > 0: the joint torques of a tick come late with
    that probability (seeded by late_seed) and the torque plant applies
    `hoop_core.late_command.late_command(late_policy, ...)` instead, as hoop_sim does in
    real time (`LateCommandPlant` around the torque plant); controller_config: the hoop
    controller's (default the scenario's). The camera's: measured_pole, its prediction
    under the pole's measured motion (`CameraHoopEstimator`: the torque layer does not
    always realize the model's pole under u; False: the model's pole, as on the ideal
    pole); degraded_policy, the control tick's reaction to a degraded estimate
    (`hoop_core.control.degraded.DegradedReaction`, as on the ideal pole; None: none)."""
    if isinstance(scenario, str):
        scenario = ArmSetup.named(scenario, grasp, pole_mass, shaping).scenario
    plant, controller = build_arm_loop(scenario, grasp, pole_mass, shaping, plant_changes,
                                       controller_config)
    if late_command_rate > 0.0:
        plant.torque_plant = LateCommandPlant(plant.torque_plant, late_command_rate, late_seed,
                                              late_policy)
    q0, nu0 = start if start is not None else steady_orbit_state(scenario)
    timing = scenario.timing
    prior = handover_prior(q0[:5], nu0[:2]) if handover else None

    def true_poses() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The coupled plant's hoop and pole poses now (hoop_sim's /hoop/pose_truth and
        /pole/pose_truth): with the pole's residual z and alpha3."""
        q = plant.state[0]
        return (*plant.coupled.hoop_pose_world(q), *plant.coupled.pole_pose_world(q))

    hoop = make_loop_estimator(estimator, controller.model, timing.control_period,
                               timing.ticks_per_frame, camera, seed, prior, true_poses,
                               measured_pole=measured_pole)
    reaction = (DegradedReaction(controller.config.backstepping, degraded_policy)
                if estimator == "camera" and degraded_policy is not None else None)
    run = run_closed_loop(plant, controller, q0, nu0, duration, timing, progress,
                          record_contact=False, estimator=hoop, reaction=reaction,
                          cold_start=None if handover else ColdStartConfig())
    shaping = plant.shaping
    return ArmLoopRun(run=run, log=plant.log(), arm=plant.arm, scenario=scenario,
                      saturated_steps=shaping.saturated_steps,
                      saturated_joint_steps=shaping.saturated_joint_steps.copy(),
                      saturation=shaping.saturation_report(),
                      bound_steps=shaping.bound_steps(),
                      late_ticks=getattr(plant.torque_plant, "late_ticks", 0))
