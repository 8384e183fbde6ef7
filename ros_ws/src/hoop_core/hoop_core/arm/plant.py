"""The coupled plant: TALOS's left arm carrying the pole and the hoop rolling on it.

`ArmCarrier` is a `hoop_core.model.Carrier`: `HoopPoleModel(params, ArmCarrier(arm))` is
the hoop-pole model with q_p = the 7 arm joint angles [rad] and u = their torques [N m],
the contact chain hanging on the arm's pole frame (origin at the real pole's centre of
mass, z along the pole), so the arm, the real pole and the hoop are solved together
(SPEC §2's reduced dynamics, exactly as for the free pole). Its `params` describe the
real pole (m_p = the mount's mass, r_p and l_p its radius and length).

`ArmPlant` is a `hoop_core.plant.Plant` for the offline closed loop: the hoop controller's
u on the xy_rxry pole coordinates goes through the inertia-shaping controller
(`InertiaShapingController`, fed the wrist F/T reading of the hoop's wrench) into joint
torques, saturated at the effort limits, held over the control period while the coupled
model is integrated (RK4). Its states are read back as the xy_rxry model's: the hoop's
contact coordinates as they are, the pole's by forward kinematics of the joints
(`TalosArm.pole_state`), as the controller measures them.

Frames and units: the world is TALOS's `base_link` (z up, gravity -g0 z); wrenches on the
pole are [force [N]; moment about the pole's centre of mass [N m]] in world axes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from hoop_core.arm.inertia_shaping import InertiaShapingController
from hoop_core.arm.talos import MODEL_INDEX, RESIDUAL_INDEX, TalosArm, rates_to_twist
from hoop_core.integrate import rk4_advance
from hoop_core.model import HoopPoleModel, check_vector
from hoop_core.params import Params
from hoop_core.plant import PlantStep

TALOS_LEFT_ARM = "talos_left_arm"  # the carrier's pole_dofs name
IK_TOLERANCE = 1e-9  # pose error (log6 norm) accepted when mapping a model state onto the arm
DIAGNOSTICS = ("arm_contact_normal", "arm_residual_z", "arm_residual_alpha3",
               "arm_peak_effort_ratio", "arm_saturated_joints")


@dataclass(frozen=True, eq=False)
class ArmCarrier:
    """TALOS's left arm holding the pole (`TalosArm`: its 7 joints, the rest of the robot
    locked, the real pole rigid in the gripper) as the carrier of a `HoopPoleModel`."""

    arm: TalosArm
    name: str = TALOS_LEFT_ARM

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """The arm's joint names, q_p's order."""
        return self.arm.joint_names

    def build(self, model: pin.Model, params: Params) -> tuple[int, pin.SE3]:
        """Copy the arm's joints (placements, limits) and bodies (the locked links and the
        pole merged in) into the empty `model`; the pole frame is the arm's `pole` frame.
        Raises ValueError if `params` do not describe the mounted pole and the arm's
        gravity."""
        mount, source = self.arm.mount, self.arm.model
        for name, value, expected in (("m_p", params.m_p, mount.mass),
                                      ("r_p", params.r_p, mount.radius),
                                      ("l_p", params.l_p, mount.length),
                                      ("g0", params.g0, -source.gravity.linear[2])):
            if not math.isclose(value, expected, rel_tol=1e-12):
                raise ValueError(f"params.{name} = {value} but the arm's pole / gravity has "
                                 f"{expected}: use real_pole_params()")
        if model.njoints != 1:
            raise ValueError("the arm carrier builds into an empty model")
        for j in range(1, source.njoints):
            v = slice(source.idx_vs[j], source.idx_vs[j] + source.nvs[j])
            q = slice(source.idx_qs[j], source.idx_qs[j] + source.nqs[j])
            joint = model.addJoint(source.parents[j], source.joints[j], source.jointPlacements[j],
                                   source.names[j], source.effortLimit[v],
                                   source.velocityLimit[v], source.lowerPositionLimit[q],
                                   source.upperPositionLimit[q])
            model.appendBodyToJoint(joint, source.inertias[j], pin.SE3.Identity())
        model.armature = source.armature.copy()
        frame = source.frames[self.arm.pole_frame]
        return frame.parentJoint, pin.SE3(frame.placement)


def real_pole_params(params: Params, arm: TalosArm) -> Params:
    """`params` (the hoop, the apparent pole) with the pole replaced by the arm's real one
    (mass, radius, length) and the arm's gravity: the coupled model's parameters."""
    mount = arm.mount
    return params.with_changes(m_p=mount.mass, r_p=mount.radius, l_p=mount.length,
                               g0=float(-arm.model.gravity.linear[2]))


def joint_limit_violation(arm: TalosArm, q: np.ndarray, v: np.ndarray) -> str | None:
    """Which joints are beyond their position [rad] or velocity [rad/s] limits, or None."""
    problems = []
    for i, name in enumerate(arm.joint_names):
        if not arm.lower[i] <= q[i] <= arm.upper[i]:
            problems.append(f"{name} at {q[i]:.4f} rad, outside [{arm.lower[i]:.4f}, "
                            f"{arm.upper[i]:.4f}]")
        if abs(v[i]) > arm.velocity_limit[i]:
            problems.append(f"{name} at {v[i]:.3f} rad/s, beyond +-{arm.velocity_limit[i]:.3f}")
    return "joint limit: " + "; ".join(problems) if problems else None


def arm_state(arm: TalosArm, q_p: np.ndarray, qp_dot: np.ndarray,
              q_start: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles [rad] and rates [rad/s] putting the pole at the xy_rxry coordinates q_p
    with rates qp_dot (z and alpha3 zero): inverse kinematics from q_start (default the
    nominal posture), rates by the pseudo-inverse of the pole Jacobian (least joint
    speed). Raises ValueError if the pose is not reached or a joint limit is exceeded."""
    s, s_dot = np.zeros(6), np.zeros(6)
    s[MODEL_INDEX] = check_vector(q_p, 4, "q_p")
    s_dot[MODEL_INDEX] = check_vector(qp_dot, 4, "qp_dot")
    ik = arm.inverse_kinematics(arm.placement(s), arm.q_nominal if q_start is None else q_start)
    if ik.error > IK_TOLERANCE:
        raise ValueError(f"pole pose q_p = {q_p} not reached (error {ik.error:.2e})")
    v = np.linalg.pinv(arm.pole_jacobian(ik.q)) @ rates_to_twist(s, s_dot)
    violation = joint_limit_violation(arm, ik.q, v)
    if violation is not None:
        raise ValueError(f"pole state q_p = {q_p} on the arm: {violation}")
    return ik.q, v


@dataclass(frozen=True)
class ArmLog:
    """What the arm plant saw and did since its reset.

    t (N+1,) [s]: the instants of the N periods' starts and the current one (after a
    violation: that of the last state inside); q (N+1, 7) [rad], v (N+1, 7) [rad/s]: the
    arm's joints there; per period (N rows): tau, tau_command
    (7) [N m] the applied (saturated) and the commanded torques, saturated (7) bool,
    wrist_wrench (6) [N, N m] the F/T reading the torques were computed with.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    tau_command: np.ndarray
    saturated: np.ndarray
    wrist_wrench: np.ndarray


class ArmPlant:
    """The arm carrying the pole and the hoop, driven through inertia shaping: a
    `hoop_core.plant.Plant` whose input is the hoop controller's u (module docstring).

    params: the hoop and the apparent pole (Table I's 10 kg, the controller's model
    `self.model`, xy_rxry); shaping: the inertia-shaping controller of the arm that holds
    the real pole (its `arm`); dt [s]: the RK4 step of the coupled model `self.coupled`.

    The wrist F/T reading at a control instant is the hoop's wrench for the accelerations
    under the torque held up to that instant (one sample old); at the first advance the
    torque held before is taken as the loop's own (the shaping torque for the wrench it
    causes, two fixed-point passes from the gravity torque: the hoop is light, so they
    converge). Diagnostics per instant (`DIAGNOSTICS`): arm_contact_normal [N] the hoop's
    normal force there (NaN at the reset: no torque held yet), arm_residual_z [m] and
    arm_residual_alpha3 [rad] the pole coordinates the model does not have, and of the
    period ending there arm_peak_effort_ratio (max |tau_command| / limit) and
    arm_saturated_joints (how many were saturated).
    """

    def __init__(self, params: Params, shaping: InertiaShapingController, dt: float = 1e-3
                 ) -> None:
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be positive, got {dt}")
        self.shaping = shaping
        self.arm = shaping.arm
        self.model = HoopPoleModel(params, "xy_rxry")
        self.coupled = HoopPoleModel(real_pole_params(params, self.arm), ArmCarrier(self.arm))
        self.dt = float(dt)
        self._state: tuple[np.ndarray, np.ndarray] | None = None
        self._started = False  # a torque has been held (the F/T reading is set)
        self._stopped: str | None = None  # the violation that stopped the plant
        self._wrench = np.zeros(6)  # the F/T reading for the next period
        self._time = 0.0
        self._rows: dict[str, list[np.ndarray]] = {}

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The coupled model's current state (q (12), nu (9): SPEC §1 order, q_p = joints)."""
        if self._state is None:
            raise RuntimeError("reset the plant first")
        return self._state

    def reset(self, q: np.ndarray, nu: np.ndarray) -> PlantStep:
        """Start from the xy_rxry model state (q, nu), the pole put there by inverse
        kinematics (`arm_state`); the shaping controller restarts too. ValueError if the
        state is outside the model's domain or the arm cannot take it."""
        q, nu = self.model.check_state(q, nu)
        violation = self.model.domain_violation(q)
        if violation is not None:
            raise ValueError(f"initial state outside the model's domain: {violation}")
        q_arm, v_arm = arm_state(self.arm, q[5:], nu[2:])
        self._state = (np.concatenate([q[:5], q_arm]), np.concatenate([nu[:2], v_arm]))
        self.shaping.reset()
        self._started, self._stopped = False, None
        self._wrench = np.zeros(6)
        self._time = 0.0
        self._rows = {
            name: [] for name in ("t", "q", "v", "tau", "tau_command", "saturated",
                                  "wrist_wrench")}
        return self._read(math.nan, math.nan, 0)

    def advance(self, u: np.ndarray, duration: float) -> PlantStep:
        """Hold the shaping torques for u (4) [N, N m] over `duration` [s]; on leaving the
        model's domain, a joint limit or a singular shaping task, the step's violation
        says which (q, nu: the last state inside) and the plant must be reset before it
        advances again."""
        q, nu = self.state
        if self._stopped is not None:
            raise RuntimeError(f"the plant stopped ({self._stopped}); reset it first")
        u = check_vector(u, 4, "u")
        if not (math.isfinite(duration) and duration > 0.0):
            raise ValueError(f"duration must be positive, got {duration}")
        q_arm, v_arm = q[5:], nu[2:]
        try:
            if not self._started:
                self._start_reading(q, nu, u)
                self._started = True
            out = self.shaping.step(q_arm, v_arm, u, self._wrench)
        except np.linalg.LinAlgError as error:
            self._stopped = f"inertia shaping: {error}"
            return self._read(math.nan, math.nan, 0, self._stopped)
        for name, value in (("t", self._time), ("q", q_arm), ("v", v_arm), ("tau", out.tau),
                            ("tau_command", out.tau_command), ("saturated", out.saturated),
                            ("wrist_wrench", self._wrench)):
            self._rows[name].append(value)
        q_next, nu_next, violation = rk4_advance(self.coupled, q, nu, out.tau, duration,
                                                 self.dt)
        if violation is None:
            violation = joint_limit_violation(self.arm, q_next[5:], nu_next[2:])
            if violation is not None:  # keep the last state inside the limits
                q_next, nu_next = q, nu
        self._state = (q_next, nu_next)
        peak = float(np.max(np.abs(out.tau_command) / self.arm.effort_limit))
        saturated = int(out.saturated.sum())
        if violation is not None:
            self._stopped = violation
            return self._read(math.nan, peak, saturated, violation)
        self._time += duration
        return self._read(self._measure(q_next, nu_next, out.tau), peak, saturated)

    def log(self) -> ArmLog:
        """The arm's joints, torques and F/T readings since the reset (`ArmLog`)."""
        q, nu = self.state
        rows = {name: np.array(values) for name, values in self._rows.items()}
        rows["t"] = np.append(rows["t"], self._time)
        rows["q"] = np.vstack([*self._rows["q"], q[5:]])
        rows["v"] = np.vstack([*self._rows["v"], nu[2:]])
        return ArmLog(**rows)

    def _start_reading(self, q: np.ndarray, nu: np.ndarray, u: np.ndarray) -> None:
        """The F/T reading at the first period: for the torque held before it, taken as
        the loop's own (class docstring); the shaping is left as reset."""
        tau = self.arm.gravity_torque(q[5:])
        for _ in range(2):
            self._measure(q, nu, tau)
            tau = self.shaping.step(q[5:], nu[2:], u, self._wrench).tau
            self.shaping.reset()
        self._measure(q, nu, tau)

    def _measure(self, q: np.ndarray, nu: np.ndarray, tau: np.ndarray) -> float:
        """Sets the F/T reading for the state (q, nu) under the torque tau; returns the
        hoop's normal force there [N]."""
        nu_dot = self.coupled.forward_dynamics(q, nu, tau)
        self._wrench = self.coupled.hoop_wrench_on_pole(q, nu, nu_dot)
        return self.coupled.contact_wrench(q, nu, nu_dot).normal

    def _read(self, normal: float, peak: float, saturated: int,
              violation: str | None = None) -> PlantStep:
        """The current state as the xy_rxry model's, with the diagnostics."""
        q, nu = self.state
        pole = self.arm.pole_state(q[5:], nu[2:])
        residual = pole.s[RESIDUAL_INDEX]
        return PlantStep(
            np.concatenate([q[:5], pole.q_p]), np.concatenate([nu[:2], pole.qp_dot]),
            violation,
            dict(zip(DIAGNOSTICS, (normal, float(residual[0]), float(residual[1]), peak,
                                   float(saturated)), strict=True)))
