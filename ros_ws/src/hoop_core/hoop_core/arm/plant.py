"""The coupled plant: TALOS's left arm carrying the pole and the hoop rolling on it.

`ArmCarrier` is a `hoop_core.model.Carrier`: `HoopPoleModel(params, ArmCarrier(arm))` is
the hoop-pole model with q_p = the 7 arm joint angles [rad] and u = their torques [N m],
the contact chain hanging on the arm's pole frame (origin at the real pole's centre of
mass, z along the pole), so the arm, the real pole and the hoop are solved together
(SPEC §2's reduced dynamics, exactly as for the free pole). Its `params` describe the
real pole (m_p = the mount's mass, r_p and l_p its radius and length).

Two plants (`hoop_core.plant.Plant`) share it:

- `ArmTorquePlant`, driven by the joint torques (what hoop_sim's `plant: talos_arm`
  steps): saturated at the effort limits (counted), optional joint friction
  (`JointFriction`), RK4 of the coupled model with the torques held, the joint position
  and velocity limits checked; after each period the wrist F/T reading (the hoop's wrench
  on the pole for the accelerations under the torques just held, optional seeded noise).
- `ArmPlant`, for the offline closed loop: the hoop controller's u on the xy_rxry pole
  coordinates goes through the inertia-shaping controller (`InertiaShapingController`,
  fed the torque plant's F/T reading) into joint torques for an `ArmTorquePlant`. Its
  states are read back as the xy_rxry model's: the hoop's contact coordinates as they
  are, the pole's by forward kinematics of the joints (`TalosArm.pole_state`), as the
  controller measures them. The graph splits the same two parts over hoop_control (the
  shaping) and hoop_sim (the torque plant).

Frames and units: the world is TALOS's `base_link` (z up, gravity -g0 z); wrenches on the
pole are [force [N]; moment about the pole's centre of mass [N m]] in world axes.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from hoop_core.arm.feasibility import ArmMotion, Feasibility, feasibility
from hoop_core.arm.inertia_shaping import InertiaShapingController
from hoop_core.arm.qp_shaping import QPShapingController
from hoop_core.arm.talos import MODEL_INDEX, PoleState, TalosArm, rates_to_twist
from hoop_core.integrate import RK4, ButcherTableau, rk_advance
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
    locked, the real pole rigid in the gripper) as the carrier of a `HoopPoleModel`.

    The coupled model's world is the hoop model's (`talos` module docstring): the axes of
    TALOS's base_link, the origin o_ref at the pole's centre of mass at the nominal
    posture, so that its poses (`pole_pose_world`, `hoop_pose_world`) are those of the
    xy_rxry model at the same pole coordinates; the base sits at -o_ref."""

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
        base = pin.SE3(np.eye(3), -self.arm.reference.translation)  # base_link in the world
        for j in range(1, source.njoints):
            v = slice(source.idx_vs[j], source.idx_vs[j] + source.nvs[j])
            q = slice(source.idx_qs[j], source.idx_qs[j] + source.nqs[j])
            placement = source.jointPlacements[j]
            if source.parents[j] == 0:
                placement = base * placement
            joint = model.addJoint(source.parents[j], source.joints[j], placement,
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


def coupled_state(arm: TalosArm, model: HoopPoleModel, q: np.ndarray, nu: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The coupled model's state (q (12), nu (9)) for the state (q, nu) of `model` (the
    xy_rxry model): the hoop's contact coordinates as they are, the pole put at q_p with
    rates qp_dot by `arm_state`. ValueError outside the model's domain or if the arm
    cannot take the pole state."""
    q, nu = model.check_state(q, nu)
    violation = model.domain_violation(q)
    if violation is not None:
        raise ValueError(f"initial state outside the model's domain: {violation}")
    q_arm, v_arm = arm_state(arm, q[5:], nu[2:])
    return np.concatenate([q[:5], q_arm]), np.concatenate([nu[:2], v_arm])


def model_state(arm: TalosArm, q: np.ndarray, nu: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, PoleState]:
    """The xy_rxry model's state (q (9), nu (6)) of the coupled state (q (12), nu (9)): the
    hoop's contact coordinates as they are, the pole's by forward kinematics of the joints
    (`TalosArm.pole_state`, also returned: it has the residuals z, alpha3)."""
    pole = arm.pole_state(q[5:], nu[2:])
    return np.concatenate([q[:5], pole.q_p]), np.concatenate([nu[:2], pole.qp_dot]), pole


def hoop_reading(coupled: HoopPoleModel, q: np.ndarray, nu: np.ndarray, tau: np.ndarray
                 ) -> tuple[np.ndarray, float]:
    """(the hoop's wrench on the pole (6) [N, N m], the hoop's normal force [N]) for the
    coupled state (q, nu) under the net joint torques tau [N m]: the accelerations by the
    coupled forward dynamics, then `HoopPoleModel.hoop_wrench_on_pole` / `contact_wrench`."""
    nu_dot = coupled.forward_dynamics(q, nu, tau)
    return (coupled.hoop_wrench_on_pole(q, nu, nu_dot),
            coupled.contact_wrench(q, nu, nu_dot).normal)


@dataclass(frozen=True)
class JointFriction:
    """Friction in each arm joint (the same for all 7): viscous `damping` [N m s/rad] and
    Coulomb friction `coulomb` [N m], smoothed as coulomb tanh(qdot / smoothing)
    (`smoothing` [rad/s]) so that RK4 integrates it (the steepest slope, damping +
    coulomb / smoothing, must stay well below the joint inertia / plant step)."""

    damping: float = 0.0
    coulomb: float = 0.0
    smoothing: float = 0.01

    def __post_init__(self) -> None:
        for name in ("damping", "coulomb"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"joint friction {name} must be >= 0, got {value}")
        if not (math.isfinite(self.smoothing) and self.smoothing > 0.0):
            raise ValueError(f"joint friction smoothing must be > 0, got {self.smoothing}")

    @property
    def active(self) -> bool:
        """Any friction at all."""
        return self.damping > 0.0 or self.coulomb > 0.0

    def torque(self, v: np.ndarray) -> np.ndarray:
        """The friction torques [N m] on the joints at the rates v [rad/s] (opposing them)."""
        return -(self.damping * v + self.coulomb * np.tanh(v / self.smoothing))


class _WithFriction:
    """The coupled model with the joints' friction in its right-hand side: what
    `rk_advance` integrates (rhs, nq, nv, geometric_violation)."""

    def __init__(self, model: HoopPoleModel, friction: JointFriction) -> None:
        self.nq, self.nv = model.nq, model.nv
        self.geometric_violation = model.geometric_violation
        self._rhs = model.rhs
        self._friction = friction
        self._rates = slice(model.nq + 2, None)  # the joint rates in y = [q; nu]

    def rhs(self, y: np.ndarray, u: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """d/dt [q; nu] under the joint torques u plus friction (into `out` if given)."""
        return self._rhs(y, u + self._friction.torque(y[self._rates]), out)


TORQUE_DIAGNOSTICS = ("arm_contact_normal", "arm_saturated_joints")


class ArmTorquePlant:
    """The arm carrying the pole and the hoop, driven by the joint torques: a
    `hoop_core.plant.Plant` on the coupled model `self.model` (q = [gamma, psi, z_o, theta,
    phi, 7 joint angles], nu = [gamma_dot, psi_dot, 7 joint rates], u = 7 torques [N m]).

    params: the scenario's (the hoop; the pole is replaced by the arm's real one,
    `real_pole_params`); arm: the arm holding the real pole; dt [s] and method: the step
    and the Runge-Kutta method of the integration (`hoop_core.integrate`); friction:
    joint friction (default none); wrench_noise: standard deviations of the Gaussian noise
    on the F/T reading's force [N] and moment [N m] components (default none), drawn from
    numpy's default_rng(seed), restarted at each reset.

    Per advance: the torques saturated at the effort limits (counted: `steps`,
    `saturated_steps`, `saturated_joint_steps`, `peak_effort_ratio` of the commands),
    held over the period (RK4 with the friction inside), then the position and velocity
    limits (a violation names the joint(s)). The wrist F/T reading (`wrist_wrench`: the
    hoop's wrench on the pole [force; moment about the pole's centre of mass], world
    axes) is that for the accelerations under the torques just held (`hoop_reading`;
    after a reset: under `tau_held`, by default the gravity torque of arm and pole, the
    arm holding its posture); `hoop_wrench` is it without noise. Diagnostics per step
    (`TORQUE_DIAGNOSTICS`): arm_contact_normal [N] the hoop's normal force of that
    reading (NaN after a violation), arm_saturated_joints the joints saturated in the
    period.
    """

    def __init__(self, params: Params, arm: TalosArm, dt: float = 1e-3,
                 friction: JointFriction | None = None,
                 wrench_noise: tuple[float, float] = (0.0, 0.0), seed: int = 0,
                 method: ButcherTableau = RK4) -> None:
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be positive, got {dt}")
        noise = np.asarray(wrench_noise, dtype=float)
        if noise.shape != (2,) or not (np.isfinite(noise).all() and (noise >= 0.0).all()):
            raise ValueError(f"wrench_noise must be two standard deviations >= 0, got "
                             f"{wrench_noise}")
        self.arm = arm
        self.model = HoopPoleModel(real_pole_params(params, arm), ArmCarrier(arm))
        self.dt = float(dt)
        self.method = method
        self.friction = friction or JointFriction()
        self._integrated = (_WithFriction(self.model, self.friction) if self.friction.active
                            else self.model)
        self._noise = np.repeat(noise, 3) if noise.any() else None
        self._seed = seed
        self._rng = np.random.default_rng(seed)
        self._state: tuple[np.ndarray, np.ndarray] | None = None
        self.stopped: str | None = None  # the violation that stopped the plant
        self.time = 0.0  # [s] since the reset
        self.hoop_wrench = np.zeros(6)
        self.wrist_wrench = np.zeros(6)
        self.contact_normal = math.nan
        self.applied = np.zeros(arm.nq)  # the torques [N m] held over the last period
        self._reset_counters()

    def _reset_counters(self) -> None:
        self.steps = 0
        self.saturated_steps = 0
        self.saturated_joint_steps = np.zeros(self.arm.nq, dtype=int)
        self.peak_effort_ratio = 0.0

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The coupled model's current state (q (12), nu (9))."""
        if self._state is None:
            raise RuntimeError("reset the plant first")
        return self._state

    def reset(self, q: np.ndarray, nu: np.ndarray, tau_held: np.ndarray | None = None
              ) -> PlantStep:
        """Start from the coupled state (q, nu) (`coupled_state` maps a model state), the
        F/T reading that under tau_held [N m] (default the gravity torque). ValueError if
        the state is outside the model's domain or the joint limits."""
        q, nu = self.model.check_state(q, nu)
        violation = self.model.domain_violation(q) or joint_limit_violation(
            self.arm, q[5:], nu[2:])
        if violation is not None:
            raise ValueError(f"initial state outside the plant's domain: {violation}")
        held = (self.arm.gravity_torque(q[5:]) if tau_held is None
                else check_vector(tau_held, self.arm.nq, "tau_held"))
        self._state = (q, nu)
        self.stopped = None
        self.time = 0.0
        self._reset_counters()
        self._rng = np.random.default_rng(self._seed)
        self.applied = held
        self._measure(q, nu, held)
        return PlantStep(q, nu, None, dict(zip(TORQUE_DIAGNOSTICS, (self.contact_normal, 0.0),
                                               strict=True)))

    def acceleration(self, tau: np.ndarray) -> np.ndarray:
        """nu_dot (9) [SI] at the current state under the joint torques tau (7) [N m] as
        the plant applies them: saturated at the effort limits, plus the joint friction
        (what the contact-loss check of `hoop_core.plant.model_acceleration` needs)."""
        q, nu = self.state
        tau = check_vector(tau, self.arm.nq, "tau")
        limit = self.arm.effort_limit
        y = np.concatenate([q, nu])
        return self._integrated.rhs(y, np.clip(tau, -limit, limit))[self.model.nq :]

    def advance(self, tau: np.ndarray, duration: float) -> PlantStep:
        """Hold the torques tau (7) [N m], saturated, over `duration` [s]; on leaving the
        model's domain or a joint limit the step's violation says which (q, nu: the last
        state inside) and the plant must be reset before it advances again."""
        q, nu = self.state
        if self.stopped is not None:
            raise RuntimeError(f"the plant stopped ({self.stopped}); reset it first")
        tau = check_vector(tau, self.arm.nq, "tau")
        if not (math.isfinite(duration) and duration > 0.0):
            raise ValueError(f"duration must be positive, got {duration}")
        limit = self.arm.effort_limit
        ratio = np.abs(tau) / limit
        saturated = ratio > 1.0
        applied = np.clip(tau, -limit, limit)
        self.steps += 1
        self.peak_effort_ratio = max(self.peak_effort_ratio, float(ratio.max()))
        if saturated.any():
            self.saturated_steps += 1
            self.saturated_joint_steps += saturated
        q_next, nu_next, violation = rk_advance(self._integrated, q, nu, applied, duration,
                                                self.dt, method=self.method)
        if violation is None:
            violation = joint_limit_violation(self.arm, q_next[5:], nu_next[2:])
            if violation is not None:  # keep the last state inside the limits
                q_next, nu_next = q, nu
        self._state = (q_next, nu_next)
        self.applied = applied
        diagnostics = dict(zip(TORQUE_DIAGNOSTICS, (math.nan, float(saturated.sum())),
                               strict=True))
        if violation is not None:
            self.stopped = violation
            return PlantStep(q_next, nu_next, violation, diagnostics)
        self.time += duration
        self._measure(q_next, nu_next, applied)
        diagnostics["arm_contact_normal"] = self.contact_normal
        return PlantStep(q_next, nu_next, None, diagnostics)

    def _measure(self, q: np.ndarray, nu: np.ndarray, tau: np.ndarray) -> None:
        """The F/T reading and the normal force at (q, nu) under the torques tau held."""
        net = tau + self.friction.torque(nu[2:]) if self.friction.active else tau
        self.hoop_wrench, self.contact_normal = hoop_reading(self.model, q, nu, net)
        self.wrist_wrench = (self.hoop_wrench if self._noise is None
                             else self.hoop_wrench + self._noise * self._rng.standard_normal(6))


@dataclass(frozen=True)
class ArmLog:
    """What the arm did in a run: the joints at the control instants, the torques held
    over each period and the F/T readings they were computed with.

    t (N+1,) [s]: the instants of the N periods' starts and the current one (after a
    violation: that of the last state inside); q (N+1, 7) [rad], v (N+1, 7) [rad/s]: the
    arm's joints there; per period (N rows): tau, tau_command (7) [N m] the applied
    (saturated) and the commanded torques, saturated (7) bool, wrist_wrench (6) [N, N m]
    the F/T reading the torques were computed with.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    tau_command: np.ndarray
    saturated: np.ndarray
    wrist_wrench: np.ndarray

    def manipulability(self, arm: TalosArm) -> np.ndarray:
        """Yoshikawa's manipulability of the pole frame at every logged instant."""
        return np.array([arm.manipulability(q) for q in self.q])

    def usage(self, arm: TalosArm) -> Feasibility:
        """Peak |qdot| / limit and |tau| / limit per joint, least margins to the position
        limits and the manipulability range at the periods' starts (`feasibility`; the
        torque is the applied, saturated one, the demand before saturation is
        tau_command; qdd by finite differences). ValueError under 2 periods."""
        if self.tau.shape[0] < 2:
            raise ValueError("the run is too short for joint figures (fewer than 2 periods)")
        starts = slice(0, -1)  # the instants each torque was applied from
        motion = ArmMotion(t=self.t[starts], q=self.q[starts], qdot=self.v[starts],
                           qdd=np.gradient(self.v[starts], self.t[starts], axis=0),
                           tau=self.tau, manipulability=self.manipulability(arm)[starts],
                           ik_error=np.zeros(self.tau.shape[0]))
        return feasibility(arm, motion)


class ArmPlant:
    """The arm carrying the pole and the hoop, driven through inertia shaping: a
    `hoop_core.plant.Plant` whose input is the hoop controller's u (module docstring).

    params: the hoop and the apparent pole (Table I's 10 kg, the controller's model
    `self.model`, xy_rxry); shaping: the inertia-shaping controller of the arm that holds
    the real pole (its `arm`; unconstrained or the QP under the joint limits); dt [s] and
    method: the integration step and method of the torque plant `self.torque_plant` (an
    `ArmTorquePlant`; its coupled model is `self.coupled`); arm: the arm the torque plant
    carries (default the shaping's; another pole mass on the same mount geometry is a
    model mismatch: `hoop-sweep`'s plant.pole_mass).

    Per advance the shaping turns u and the torque plant's F/T reading (the hoop's wrench
    for the accelerations under the torque held up to that instant, one sample old; at
    the first period under the gravity torque the torque plant holds after a reset)
    into joint torques, which the torque plant holds over the period. Diagnostics per
    instant (`DIAGNOSTICS`): arm_contact_normal [N] the hoop's normal force there (the
    reading's), arm_residual_z [m] and arm_residual_alpha3 [rad] the pole coordinates
    the model does not have, and of the period ending there arm_peak_effort_ratio (max
    |tau_command| / limit) and arm_saturated_joints (how many the shaping saturated).
    """

    def __init__(self, params: Params, shaping: InertiaShapingController | QPShapingController,
                 dt: float = 1e-3, method: ButcherTableau = RK4, arm: TalosArm | None = None
                 ) -> None:
        self.shaping = shaping
        self.arm = arm or shaping.arm
        self.model = HoopPoleModel(params, "xy_rxry")
        self.torque_plant = ArmTorquePlant(params, self.arm, dt, method=method)
        self.coupled = self.torque_plant.model
        self.dt = self.torque_plant.dt
        self._stopped: str | None = None  # the violation that stopped the plant
        self._rows: dict[str, list[np.ndarray]] = {}

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The coupled model's current state (q (12), nu (9): SPEC §1 order, q_p = joints)."""
        return self.torque_plant.state

    def reset(self, q: np.ndarray, nu: np.ndarray) -> PlantStep:
        """Start from the xy_rxry model state (q, nu), the pole put there by inverse
        kinematics (`coupled_state`); the shaping controller restarts too. ValueError if
        the state is outside the model's domain or the arm cannot take it."""
        self.torque_plant.reset(*coupled_state(self.arm, self.model, q, nu))
        self.shaping.reset()
        self._stopped = None
        self._rows = {
            name: [] for name in ("t", "q", "v", "tau", "tau_command", "saturated",
                                  "wrist_wrench")}
        return self._read(self.torque_plant.contact_normal, math.nan, 0)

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
        wrench = self.torque_plant.wrist_wrench
        try:
            out = self.shaping.step(q[5:], nu[2:], u, wrench)
        except np.linalg.LinAlgError as error:
            self._stopped = f"inertia shaping: {error}"
            return self._read(math.nan, math.nan, 0, self._stopped)
        for name, value in (("t", self.torque_plant.time), ("q", q[5:]), ("v", nu[2:]),
                            ("tau", out.tau), ("tau_command", out.tau_command),
                            ("saturated", out.saturated), ("wrist_wrench", wrench)):
            self._rows[name].append(value)
        step = self.torque_plant.advance(out.tau, duration)
        peak = float(np.max(np.abs(out.tau_command) / self.arm.effort_limit))
        saturated = int(out.saturated.sum())
        if step.violation is not None:
            self._stopped = step.violation
            return self._read(math.nan, peak, saturated, step.violation)
        reading = self._read(step.diagnostics["arm_contact_normal"], peak, saturated)
        if np.array_equal(out.u_applied, u):
            return reading
        return dataclasses.replace(reading, applied=out.u_applied)

    def log(self) -> ArmLog:
        """The arm's joints, torques and F/T readings since the reset (`ArmLog`)."""
        q, nu = self.state
        rows = {name: np.array(values) for name, values in self._rows.items()}
        rows["t"] = np.append(rows["t"], self.torque_plant.time)
        rows["q"] = np.vstack([*self._rows["q"], q[5:]])
        rows["v"] = np.vstack([*self._rows["v"], nu[2:]])
        return ArmLog(**rows)

    def _read(self, normal: float, peak: float, saturated: int,
              violation: str | None = None) -> PlantStep:
        """The current state as the xy_rxry model's, with the diagnostics."""
        q, nu, pole = model_state(self.arm, *self.state)
        residual = pole.residual
        return PlantStep(
            q, nu, violation,
            dict(zip(DIAGNOSTICS, (normal, float(residual[0]), float(residual[1]), peak,
                                   float(saturated)), strict=True)))
