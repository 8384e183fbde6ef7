"""Can TALOS's arm do it? Inverse kinematics and dynamics along the ideal plant's wobble.

For an arm scenario (spin, hoop size, control rate), the project's offline closed loop
(ideal plant: the pole is the 10 kg apparent body) gives the steady wobble of the pole
q_p(t) and the hoop's wrench on it. The arm must reproduce that pole motion with the
real, light pole while taking the hoop's wrench: along the last seconds of the run,

- inverse kinematics of the pole pose (damped least squares, warm-started from the
  nominal posture), z and the spin alpha3 held at 0;
- joint velocities qdot = J^+ V (V the pole twist) and accelerations
  qdd = J^+ (A - Jdot qdot);
- torques tau = rnea(q, qdot, qdd) - J^T w_hoop (the real pole's inertia is in the arm
  model, the hoop's wrench enters through the pole-frame Jacobian);

reported as peak |qdot| / limit and |tau| / limit per joint, the least margin to the
position limits, and the manipulability along the run. Collisions are not checked.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from hoop_core.arm.talos import (
    MODEL_INDEX,
    TalosArm,
    coordinates_to_accel,
    rates_to_twist,
)
from hoop_core.closed_loop import LoopTiming, run_closed_loop
from hoop_core.control.capture import CaptureConfig
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.integrate import COMPLETED, Trajectory
from hoop_core.model import HoopPoleModel
from hoop_core.params import Params
from hoop_core.scenario import PAPER_INITIAL, initial_state

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
ACCELERATION_METHODS = ("finite_difference", "exact")
IK_TOLERANCE = 1e-6  # pose error (log6 norm) above which the pole pose counts as unreached


@dataclass(frozen=True)
class ArmScenario:
    """A hoop scenario for the arm.

    spin: factor on the paper's theta_dot_d = 4 pi rad/s (gamma_dot_d = spin 4 pi r_p / l_h,
    and the initial gamma_dot scaled alike: the paper's 0.8 rad/s at spin 1, l_h 0.3);
    l_h: hoop radius [m] (the rest of Table I unchanged); control_period and
    vision_period [s] of the loop; z_od: the hoop's target height [m]; plant_dt [s] and
    plant_method: the plants' integration step (at most; at most the control period) and
    Runge-Kutta method (`hoop_core.integrate.METHODS`).
    """

    name: str
    spin: float = 1.0
    l_h: float = 0.3
    control_period: float = 0.005
    vision_period: float = 0.02
    z_od: float = 0.3
    plant_dt: float = 1e-3
    plant_method: str = "rk4"

    @property
    def params(self) -> Params:
        """Table I with this hoop radius."""
        return Params.paper().with_changes(l_h=self.l_h)

    @property
    def gamma_dot_d(self) -> float:
        """The hoop's target rate [rad/s]."""
        return self.spin * paper_gamma_dot_d(self.params.r_p, self.l_h)

    @property
    def timing(self) -> LoopTiming:
        """The loop's periods and the plants' integration (plant_dt or the control period
        if shorter)."""
        return LoopTiming(self.control_period, self.vision_period,
                          min(self.plant_dt, self.control_period), self.plant_method)

    def controller_config(self, capture: bool = True) -> ControllerConfig:
        """The working (`default`) controller for this scenario's targets; with `capture`
        the arm's capture strategy on it (`with_arm_capture`, docs/capture.md: what the
        arm loops use by default), without it the working law as on the ideal pole (the
        ideal plant's runs of the scenario, `run_scenario`, `steady_orbit_state`)."""
        config = ControllerConfig.preset("default", self.gamma_dot_d, self.z_od)
        return with_arm_capture(config) if capture else config

    def initial_state(self, model: HoopPoleModel, overrides: Mapping[str, float] | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
        """The paper's initial state, gamma_dot scaled by gamma_dot_d / the paper's, with
        `overrides` by name applied (`hoop_core.scenario.initial_state`)."""
        paper = paper_gamma_dot_d(Params.paper().r_p, Params.paper().l_h)
        gamma_dot = PAPER_INITIAL["gamma_dot"] * self.gamma_dot_d / paper
        return initial_state(model, {"gamma_dot": gamma_dot, **(overrides or {})})


# The arm's capture strategy (docs/capture.md): the capture governor and guard, and during
# the capture the pole LQR's Gamma of (45) 10 times the working law's (gamma_scale 0.1
# against SPEC §7.2's 0.01), handed over to the working law's LQR once the hoop is on the
# orbit (`LqrHandover`). Measured on SPEC §8's launch set: with the working law's LQR the
# pole's zero dynamics keep asking the arm's wrists for more than they can do (the torque
# QP saturated in most ticks for 10 s, the hoop sinking); the softer one lets them lag
# while the hoop is caught, but on the orbit it costs 0.90 / 0.89 of the effort / velocity
# limits against the working law's 0.81 / 0.78, hence the hand-over. And the height terms
# of f_psi saturated as a whole at S = 0.2 m, widened at 0.05 m/s (`climb_saturation_*`):
# a hoop launched low and sinking (phi > 0) otherwise asks psi_dot of 2-3 rad/s at once,
# the wrists saturate for seconds and psi swings +-0.1 rad about a mean that decides the
# launch by luck (docs/capture.md, "Where it failed"). v4: the psi loop's k_eta2 of (22)
# three times the law's during the capture, handed over with the LQR's weight
# (`eta2_scale`): under the saturated QP the law's psi rate demand must outweigh the
# capture LQR's share of the arm's motion for psi's mean to reverse a sinking phi
# (docs/capture.md, "v4").
ARM_CAPTURE = CaptureConfig(lqr_gamma_scale=0.1, climb_saturation_start=0.2, eta2_scale=3.0)


def with_arm_capture(config: ControllerConfig, capture: CaptureConfig = ARM_CAPTURE
                     ) -> ControllerConfig:
    """`config` with the arm's capture strategy `capture` (default ARM_CAPTURE)."""
    return dataclasses.replace(config, capture=capture)


ARM_SCENARIOS: dict[str, ArmScenario] = {
    s.name: s for s in (
        ArmScenario("paper"),
        ArmScenario("spin2", spin=2.0),
        ArmScenario("spin3", spin=3.0),
        ArmScenario("spin3_400hz", spin=3.0, control_period=0.0025),
        ArmScenario("spin2_lh045", spin=2.0, l_h=0.45),
        ArmScenario("spin2_lh045_400hz", spin=2.0, l_h=0.45, control_period=0.0025),
        ArmScenario("spin1.5_lh045", spin=1.5, l_h=0.45),
    )
}
# The arm's default (docs/arm.md): inside every limit at the project's 200 Hz, the hand
# holding the pole's top end, 5 cm above the hoop's contact.
DEFAULT_ARM_SCENARIO = "spin1.5_lh045"
DEFAULT_GRASP = "near_top"


def run_scenario(scenario: ArmScenario, duration: float = 20.0,
                 start: tuple[np.ndarray, np.ndarray] | None = None
                 ) -> tuple[HoopPoleModel, Trajectory]:
    """The offline closed loop (ideal plant) of a scenario for `duration` [s], from
    `start` = (q0, nu0) or the scenario's initial state."""
    model = HoopPoleModel(scenario.params, "xy_rxry")
    controller = HoopController(model, scenario.controller_config(capture=False))
    q0, nu0 = start or scenario.initial_state(model)
    run = run_closed_loop(model, controller, q0, nu0, duration, scenario.timing,
                          record_contact=False)
    return model, run


def steady_orbit_state(scenario: ArmScenario, settle: float = 15.0
                       ) -> tuple[np.ndarray, np.ndarray]:
    """(q, nu) on the ideal plant's steady orbit: the state after `settle` [s] from the
    scenario's initial state. Starting there skips the climb of the hoop, whose pole
    motion is far beyond the arm's limits (docs/arm.md)."""
    _, run = run_scenario(scenario, settle)
    if run.stop_reason != COMPLETED:
        raise RuntimeError(f"scenario {scenario.name} did not settle: {run.stop_reason}")
    return run.q[-1].copy(), run.nu[-1].copy()


def hoop_wrench_on_pole(model: HoopPoleModel, q: np.ndarray, nu: np.ndarray,
                        nu_dot: np.ndarray) -> np.ndarray:
    """The hoop's wrench on the pole [force; moment about the pole's centre of mass]
    (6, world axes, [N, N m]) for the motion (q, nu, nu_dot) of the ideal plant
    (`HoopPoleModel.hoop_wrench_on_pole`, the wrench the arm's F/T sensor reads)."""
    return model.hoop_wrench_on_pole(q, nu, nu_dot)


@dataclass(frozen=True)
class Wobble:
    """The pole's motion and load over a window of a run.

    t [s] (N,); q_p, qp_dot, qp_dd (N, 4) on [x, y, alpha1, alpha2] [m, rad, per s, per
    s^2]; hoop_wrench (N, 6): the hoop's wrench on the pole (hoop_wrench_on_pole);
    theta_dot (N,) [rad/s]: the contact's rate around the pole.
    """

    t: np.ndarray
    q_p: np.ndarray
    qp_dot: np.ndarray
    qp_dd: np.ndarray
    hoop_wrench: np.ndarray
    theta_dot: np.ndarray

    @property
    def amplitude(self) -> tuple[float, float]:
        """(max |(x, y)| [m], max |(alpha1, alpha2)| [rad]) over the window."""
        return (float(np.max(np.linalg.norm(self.q_p[:, :2], axis=1))),
                float(np.max(np.linalg.norm(self.q_p[:, 2:], axis=1))))

    @property
    def growth(self) -> float:
        """max |q_p| over the window's second half / over its first half (1: steady)."""
        half = self.t.size // 2
        return float(np.abs(self.q_p[half:]).max() / np.abs(self.q_p[:half]).max())

    @property
    def peak_hoop_force(self) -> float:
        """max |force| of the hoop on the pole [N]."""
        return float(np.linalg.norm(self.hoop_wrench[:, :3], axis=1).max())


def steady_wobble(model: HoopPoleModel, run: Trajectory, window: float = 5.0,
                  acceleration: str = "finite_difference") -> Wobble:
    """The last `window` seconds of a completed run of the xy_rxry model.

    acceleration: `finite_difference` (second-order differences of nu over the samples)
    or `exact` (the model's forward dynamics under the recorded, held u: the value just
    after each control update).
    """
    if model.pole_dofs != "xy_rxry":
        raise ValueError(f"the arm follows the xy_rxry pole, not {model.pole_dofs!r}")
    if acceleration not in ACCELERATION_METHODS:
        raise ValueError(f"acceleration must be one of {ACCELERATION_METHODS}")
    if run.stop_reason != COMPLETED or run.t[-1] - run.t[0] < window:
        raise ValueError(f"run unusable for a {window} s window: {run.t[-1]:.2f} s, "
                         f"stop reason: {run.stop_reason}")
    differences = (np.gradient(run.nu, run.t, axis=0, edge_order=2)
                   if acceleration == "finite_difference" else None)
    keep = np.nonzero(run.t >= run.t[-1] - window)[0]
    nu_dot = np.empty((keep.size, model.nv))
    wrench = np.empty((keep.size, 6))
    for row, k in enumerate(keep):
        q, nu = run.q[k], run.nu[k]
        nu_dot[row] = (differences[k] if differences is not None
                       else model.forward_dynamics(q, nu, run.u[k]))
        wrench[row] = hoop_wrench_on_pole(model, q, nu, nu_dot[row])
    p = model.params
    theta_dot = p.l_h * np.cos(run.q[keep, 4]) / p.r_p * run.nu[keep, 0]
    return Wobble(t=run.t[keep], q_p=run.q[keep, 5:], qp_dot=run.nu[keep, 2:],
                  qp_dd=nu_dot[:, 2:], hoop_wrench=wrench, theta_dot=theta_dot)


@dataclass(frozen=True)
class ArmMotion:
    """The arm along a wobble: t [s] (N,); q [rad], qdot [rad/s], qdd [rad/s^2], tau [N m]
    (N, 7); manipulability (N,) (TalosArm.manipulability); ik_error (N,) (log6 norm)."""

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    manipulability: np.ndarray
    ik_error: np.ndarray


def arm_along_wobble(arm: TalosArm, wobble: Wobble) -> ArmMotion:
    """Inverse kinematics and dynamics of `arm` reproducing the wobble (module docstring)."""
    model, data, frame = arm.model, arm.data, arm.pole_frame
    n = wobble.t.size
    out = {name: np.empty((n, arm.nq)) for name in ("q", "qdot", "qdd", "tau")}
    manipulability, ik_error = np.empty(n), np.empty(n)
    q = arm.q_nominal.copy()
    s, s_dot, s_dd = np.zeros(6), np.zeros(6), np.zeros(6)
    for k in range(n):
        s[MODEL_INDEX], s_dot[MODEL_INDEX] = wobble.q_p[k], wobble.qp_dot[k]
        s_dd[MODEL_INDEX] = wobble.qp_dd[k]
        ik = arm.inverse_kinematics(arm.placement(s), q)
        q = ik.q
        J = arm.pole_jacobian(q)
        J_pinv = np.linalg.pinv(J)
        qdot = J_pinv @ rates_to_twist(s, s_dot)
        pin.forwardKinematics(model, data, q, qdot, np.zeros(arm.nq))
        jdot_qdot = pin.getFrameClassicalAcceleration(model, data, frame, _LWA).vector
        qdd = J_pinv @ (coordinates_to_accel(s, s_dot, s_dd) - jdot_qdot)
        tau = pin.rnea(model, data, q, qdot, qdd) - J.T @ wobble.hoop_wrench[k]
        for name, value in (("q", q), ("qdot", qdot), ("qdd", qdd), ("tau", tau)):
            out[name][k] = value
        manipulability[k] = math.sqrt(max(0.0, np.linalg.det(J @ J.T)))
        ik_error[k] = ik.error
    return ArmMotion(t=wobble.t, manipulability=manipulability, ik_error=ik_error, **out)


@dataclass(frozen=True)
class Feasibility:
    """Peaks of an ArmMotion against the arm's limits, per joint (7,).

    velocity_ratio, effort_ratio: max |qdot| / limit, max |tau| / limit; limit_margin
    [rad]: least distance to a position limit (negative: beyond it);
    manipulability_range: (min, max) along the run, nominal: at the nominal posture;
    ik_error: the worst pose error of the inverse kinematics; joint_names (7).
    """

    velocity_ratio: np.ndarray
    effort_ratio: np.ndarray
    limit_margin: np.ndarray
    manipulability_range: tuple[float, float]
    manipulability_nominal: float
    ik_error: float
    joint_names: tuple[str, ...]

    @property
    def peak_velocity_ratio(self) -> float:
        """max over joints of velocity_ratio."""
        return float(self.velocity_ratio.max())

    @property
    def peak_effort_ratio(self) -> float:
        """max over joints of effort_ratio."""
        return float(self.effort_ratio.max())

    @property
    def feasible(self) -> bool:
        """Within the velocity, effort and position limits, the pose reached."""
        return bool(self.peak_velocity_ratio <= 1.0 and self.peak_effort_ratio <= 1.0
                    and self.limit_margin.min() >= 0.0 and self.ik_error < IK_TOLERANCE)

    def binding(self) -> tuple[str, str]:
        """Names of the joints with the largest velocity and effort ratios."""
        return (self.joint_names[int(self.velocity_ratio.argmax())],
                self.joint_names[int(self.effort_ratio.argmax())])


def feasibility(arm: TalosArm, motion: ArmMotion) -> Feasibility:
    """The peaks of `motion` against the limits of `arm`."""
    margin = np.minimum(motion.q - arm.lower, arm.upper - motion.q).min(axis=0)
    return Feasibility(
        velocity_ratio=np.abs(motion.qdot).max(axis=0) / arm.velocity_limit,
        effort_ratio=np.abs(motion.tau).max(axis=0) / arm.effort_limit,
        limit_margin=margin,
        manipulability_range=(float(motion.manipulability.min()),
                              float(motion.manipulability.max())),
        manipulability_nominal=arm.manipulability(arm.q_nominal),
        ik_error=float(motion.ik_error.max()),
        joint_names=arm.joint_names,
    )
