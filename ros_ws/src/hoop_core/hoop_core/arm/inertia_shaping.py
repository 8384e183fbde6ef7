"""Inertia shaping in the operational space: the arm makes the pole behave as Table I's.

The hoop controller commands u on the xy_rxry pole coordinates q_p = [x, y, alpha1,
alpha2] (forces [N] on x, y; torques [N m] conjugate to alpha1, alpha2) for an apparent
pole of mass m_p = 10 kg with the solid cylinder's tilt inertia (SPEC §4-§5). The real
pole is light, so the arm must supply the difference, using the hoop's wrench on the pole
measured by the wrist F/T sensor. Per step (frames and coordinates of `talos`):

1. apparent-body dynamics: qp_dd_des = M_a(q_p)^-1 (u + J_a^T w_hoop - c_a(q_p, qp_dot)),
   J_a^T w_hoop the hoop wrench as generalized forces on q_p;
2. the residual directions (z, alpha3: the model's constraints) follow a stiff damped
   impedance to 0: s_dd = -omega^2 s - 2 zeta omega s_dot;
3. the coordinate accelerations become the pole frame's classical acceleration A_des;
4. joint accelerations with the dynamically consistent pseudo-inverse
   Jbar = M^-1 J^T (J M^-1 J^T)^-1 and a posture task qdd_0 (towards the nominal posture,
   away from the joint limits) in the task's null space:
   qdd = Jbar (A_des - Jdot qdot) + (I - Jbar J) qdd_0;
5. tau = M qdd + nle(q, qdot) - J^T w_hoop, saturated at the effort limits (counted).

`simulate_arm` runs the controller on the arm plant itself (Pinocchio's ABA of the arm
and the real pole, RK4, torques held over each control period).

The velocity terms are the full nonlinear effects and J_dot q_dot (Pinocchio), not a
static J^T F: the hoop's load turns at the orbit frequency.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from hoop_core.arm.talos import (
    MODEL_INDEX,
    PoleState,
    TalosArm,
    accel_to_coordinates,
    coordinates_to_accel,
    euler_xyz,
    twist_to_rates,
)
from hoop_core.model import check_vector
from hoop_core.params import Params
from hoop_core.validation import require_finite

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_LOG = logging.getLogger(__name__)
_F64 = np.dtype(np.float64)


@dataclass(frozen=True)
class ApparentBody:
    """The pole the arm imitates: a solid cylinder of `mass` [kg] with `transverse_inertia`
    and `axial_inertia` [kg m^2] about its centre, on the xy_rxry coordinates (the
    centre of mass at (x, y, 0) of the model's world, R = Rx(alpha1) Ry(alpha2))."""

    mass: float
    transverse_inertia: float
    axial_inertia: float

    @classmethod
    def from_params(cls, params: Params) -> ApparentBody:
        """The pole of HoopPoleModel(params): m_p and its cylinder inertias."""
        return cls(params.m_p, params.pole_transverse_inertia, params.pole_axial_inertia)

    def mass_matrix(self, q_p: np.ndarray) -> np.ndarray:
        """M_a (4 x 4) [kg, kg m^2]: diag(m, m, I_t cos^2 a2 + I_a sin^2 a2, I_t)."""
        c2, s2 = math.cos(q_p[3]), math.sin(q_p[3])
        return np.diag([self.mass, self.mass,
                        self.transverse_inertia * c2 * c2 + self.axial_inertia * s2 * s2,
                        self.transverse_inertia])

    def bias(self, q_p: np.ndarray, qp_dot: np.ndarray) -> np.ndarray:
        """c_a (4): the Coriolis and centrifugal terms [N, N m] (gravity does no work)."""
        dh = 2.0 * (self.axial_inertia - self.transverse_inertia) * math.sin(q_p[3]) * math.cos(
            q_p[3])  # d/d(alpha2) of M_a[2, 2]
        return np.array([0.0, 0.0, dh * qp_dot[2] * qp_dot[3], -0.5 * dh * qp_dot[2] ** 2])

    @staticmethod
    def generalized_force(q_p: np.ndarray, wrench: np.ndarray) -> np.ndarray:
        """J_a^T w (4): a wrench [force; moment about the centre of mass] (world axes)
        as generalized forces on q_p. The rest of the wrench (the vertical force, the
        moment about Rx(alpha1) e_z) is taken by the model's constraints."""
        c1, s1 = math.cos(q_p[2]), math.sin(q_p[2])
        return np.array([wrench[0], wrench[1], wrench[3], c1 * wrench[4] + s1 * wrench[5]])

    def acceleration(self, q_p: np.ndarray, qp_dot: np.ndarray, u: np.ndarray,
                     wrench: np.ndarray) -> np.ndarray:
        """qp_dd (4) of the apparent body under u and the external wrench (M_a is
        diagonal; this is M_a^-1 (u + generalized_force - bias), written out)."""
        _, _, a1, a2 = q_p.tolist()
        _, _, d1, d2 = qp_dot.tolist()
        ux, uy, u1, u2 = u.tolist()
        fx, fy, _, mx, my, mz = wrench.tolist()
        c2, s2 = math.cos(a2), math.sin(a2)
        it, ia = self.transverse_inertia, self.axial_inertia
        dh = 2.0 * (ia - it) * s2 * c2
        q1 = u1 + mx - dh * d1 * d2
        q2 = u2 + math.cos(a1) * my + math.sin(a1) * mz + 0.5 * dh * d1 * d1
        return np.array([(ux + fx) / self.mass, (uy + fy) / self.mass,
                         q1 / (it * c2 * c2 + ia * s2 * s2), q2 / it])

    def force(self, q_p: np.ndarray, qp_dot: np.ndarray, qp_dd: np.ndarray,
              wrench: np.ndarray) -> np.ndarray:
        """u (4) [N, N m] under which the apparent body, loaded by the external wrench,
        has the acceleration qp_dd: M_a qp_dd + c_a - J_a^T w, the inverse of
        `acceleration`."""
        return (self.mass_matrix(q_p) @ qp_dd + self.bias(q_p, qp_dot)
                - self.generalized_force(q_p, wrench))


@dataclass(frozen=True)
class ShapingGains:
    """Gains of the directions the model does not control and of the posture task.

    residual_frequency [rad/s], residual_damping [-]: the impedance of z and alpha3;
    posture_stiffness [1/s^2], posture_damping [1/s]: qdd_0 = -k (q - q_nominal) - d qdot;
    limit_margin [rad]: within it of a position limit, qdd_0 also gets
    limit_gain [1/s^2] times the penetration, pointing away from the limit.
    """

    residual_frequency: float = 30.0
    residual_damping: float = 1.0
    posture_stiffness: float = 25.0
    posture_damping: float = 10.0
    limit_margin: float = 0.05
    limit_gain: float = 400.0

    def __post_init__(self) -> None:
        require_finite(self, vars(self), strict=False, what="gain")


@dataclass(frozen=True)
class ShapingOutput:
    """One step: tau (7) the applied, saturated torques [N m]; tau_command (7) before
    saturation (the unconstrained shaping's demand); saturated (7) bool per joint at an
    effort limit; qp_dd_des (4) the apparent body's acceleration; s_dd_des (6) the
    commanded pole coordinate accelerations; pole the pole state the torques were
    computed for (the measured one, advanced by lookahead); qp_dd_applied (4) the pole's
    acceleration the applied torques give (the arm's model) and u_applied (4) [N, N m] the
    apparent generalized force it corresponds to (`ApparentBody.force`: u itself when no
    limit binds; what the hoop law must be told was applied, against wind-up)."""

    tau: np.ndarray
    tau_command: np.ndarray
    saturated: np.ndarray
    qp_dd_des: np.ndarray
    s_dd_des: np.ndarray
    pole: PoleState
    qp_dd_applied: np.ndarray
    u_applied: np.ndarray


@dataclass(frozen=True)
class ShapingTerms:
    """The unconstrained shaping at one state (`InertiaShapingController.terms`).

    q [rad], v [rad/s] (7): the state the terms are for (after lookahead); wrench (6):
    the hoop wrench [N, N m]; M, M_inv (7 x 7), nle (7): Pinocchio's mass matrix, its
    inverse and nonlinear effects; J (6 x 7), jdot_qdot (6): the pole frame's Jacobian and
    classical acceleration at zero qdd (LOCAL_WORLD_ALIGNED); pole: s, s_dot; qp_dd (4):
    the apparent body's acceleration; s_dd (6): the commanded coordinate accelerations;
    qdd (7) [rad/s^2], tau (7) [N m]: the unconstrained joint accelerations and torques.
    """

    q: np.ndarray
    v: np.ndarray
    wrench: np.ndarray
    M: np.ndarray
    M_inv: np.ndarray
    nle: np.ndarray
    J: np.ndarray
    jdot_qdot: np.ndarray
    pole: PoleState
    qp_dd: np.ndarray
    s_dd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray


class InertiaShapingController:
    """Joint torques making the pole of `arm` respond as `body` (module docstring).

    lookahead [s]: compute the torques for the state predicted that far ahead from the
    last applied joint acceleration `qdd_applied` (half the control period: the torques,
    held over the period, then give the right mean acceleration; 0: the measured state as
    is). Saturation is counted, never silent: `steps`, `saturated_steps` (steps with any
    joint saturated), `saturated_joint_steps` (7, per joint), `peak_effort_ratio` (max
    |tau_command| / limit seen), `saturation_report()`, `bound_steps()`; the first
    saturated step also logs a warning.
    """

    def __init__(self, arm: TalosArm, body: ApparentBody,
                 gains: ShapingGains | None = None, lookahead: float = 0.0) -> None:
        if not (math.isfinite(lookahead) and lookahead >= 0.0):
            raise ValueError(f"lookahead must be a non-negative time [s], got {lookahead}")
        self.arm = arm
        self.body = body
        self.gains = gains or ShapingGains()
        self.lookahead = lookahead
        self._data = arm.model.createData()
        g = self.gains
        self._kp_res = g.residual_frequency**2
        self._kd_res = 2.0 * g.residual_damping * g.residual_frequency
        self._zeros6 = np.zeros(6)
        self._reference_origin = arm.reference.translation.copy()
        self._lower_zone = arm.lower + g.limit_margin
        self._upper_zone = arm.upper - g.limit_margin
        self._inverse_limit = 1.0 / arm.effort_limit
        self._negative_limit = -arm.effort_limit
        self.reset()

    def reset(self) -> None:
        """Forget the last applied acceleration (lookahead) and zero the counters."""
        self.qdd_applied = np.zeros(self.arm.nq)
        self.steps = 0
        self.saturated_steps = 0
        self.saturated_joint_steps = np.zeros(self.arm.nq, dtype=int)
        self.peak_effort_ratio = 0.0

    def saturation_report(self) -> str:
        """One line: saturated steps out of all, per joint, and the peak demand."""
        per_joint = ", ".join(
            f"{name}: {count}" for name, count in zip(
                self.arm.joint_names, self.saturated_joint_steps, strict=True) if count)
        return (f"torque saturation in {self.saturated_steps} of {self.steps} steps"
                + (f" ({per_joint})" if per_joint else "")
                + f"; peak |tau|/limit {self.peak_effort_ratio:.3f}")

    def bound_steps(self) -> dict[str, int]:
        """Steps in which a limit bound, per kind: only the effort limits here."""
        return {"effort": self.saturated_steps}

    def posture_acceleration(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """qdd_0 (7) [rad/s^2]: towards the nominal posture and away from the limits."""
        g = self.gains
        # inside - q: the penetration into the limit zones, pointing away from the limits.
        inside = np.minimum(np.maximum(q, self._lower_zone), self._upper_zone)
        return ((inside - q) * g.limit_gain
                - (q - self.arm.q_nominal) * g.posture_stiffness - v * g.posture_damping)

    def terms(self, q: np.ndarray, v: np.ndarray, u: np.ndarray,
              hoop_wrench: np.ndarray | None = None) -> ShapingTerms:
        """The unconstrained shaping (steps 1-4 of the module docstring and its torques)
        for the arm state (q [rad], v [rad/s]), advanced by lookahead, the commanded u (4)
        and the measured hoop wrench on the pole (6, world axes; None for no hoop).
        Counts nothing. Raises ValueError on bad input and numpy.linalg.LinAlgError at a
        singular task Jacobian."""
        arm = self.arm
        w = self._zeros6 if hoop_wrench is None else hoop_wrench
        if not _valid(q, v, u, w):  # fast path; check_vector names the bad input
            q, v = check_vector(q, arm.nq, "q"), check_vector(v, arm.nq, "v")
            u = check_vector(u, 4, "u")
            w = check_vector(w, 6, "hoop_wrench")
        if self.lookahead:  # the state the held torques will meet mid-period
            h = self.lookahead
            q = q + h * v + (0.5 * h * h) * self.qdd_applied
            v = v + h * self.qdd_applied
        model, data, frame = arm.model, self._data, arm.pole_frame
        pin.computeAllTerms(model, data, q, v)  # M, nle, joint Jacobians, zero-qdd accels
        J = pin.getFrameJacobian(model, data, frame, _LWA)
        jdot_qdot = pin.getFrameClassicalAcceleration(model, data, frame, _LWA).vector
        placement = data.oMf[frame]
        s = np.concatenate([placement.translation - self._reference_origin,
                            euler_xyz(placement.rotation)])
        s_dot = twist_to_rates(s, J @ v)
        qp_dd = self.body.acceleration(s[MODEL_INDEX], s_dot[MODEL_INDEX], u, w)
        x_dd, y_dd, a1_dd, a2_dd = qp_dd.tolist()
        kp, kd = self._kp_res, self._kd_res
        s_dd = np.array([x_dd, y_dd, -kp * s[2] - kd * s_dot[2],
                         a1_dd, a2_dd, -kp * s[5] - kd * s_dot[5]])
        task = coordinates_to_accel(s, s_dot, s_dd) - jdot_qdot
        qdd_0 = self.posture_acceleration(q, v)
        # Dynamically consistent: qdd = qdd_0 + M^-1 J^T (J M^-1 J^T)^-1 (task - J qdd_0).
        # Pinocchio's Python M and M^-1 are full symmetric matrices.
        Minv = pin.computeMinverse(model, data, q)
        Minv_Jt = Minv @ J.T
        _, weights, info = lapack.dposv(J @ Minv_Jt, task - J @ qdd_0)
        if info != 0:
            raise np.linalg.LinAlgError(f"pole task Jacobian singular at q = {q}")
        qdd = Minv_Jt @ weights + qdd_0
        return ShapingTerms(q=q, v=v, wrench=w, M=data.M, M_inv=Minv, nle=data.nle, J=J,
                            jdot_qdot=jdot_qdot, pole=PoleState(s=s, s_dot=s_dot),
                            qp_dd=qp_dd, s_dd=s_dd, qdd=qdd,
                            tau=data.M @ qdd + data.nle - J.T @ w)

    def applied(self, terms: ShapingTerms, qdd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(qp_dd_applied (4), u_applied (4)): the pole's acceleration for the joint
        acceleration qdd at the state of `terms`, and the apparent generalized force it
        corresponds to (`ApparentBody.force`, the same hoop wrench)."""
        pole = terms.pole
        s_dd = accel_to_coordinates(pole.s, pole.s_dot, terms.J @ qdd + terms.jdot_qdot)
        qp_dd = s_dd[MODEL_INDEX]
        return qp_dd, self.body.force(pole.q_p, pole.qp_dot, qp_dd, terms.wrench)

    def step(self, q: np.ndarray, v: np.ndarray, u: np.ndarray,
             hoop_wrench: np.ndarray | None = None) -> ShapingOutput:
        """Torques for the arm state (q [rad], v [rad/s]), the commanded u (4) and the
        measured hoop wrench on the pole [force; moment about the pole's centre of mass]
        (6, world axes; None for no hoop), saturated at the effort limits. Raises
        ValueError on bad input and numpy.linalg.LinAlgError at a singular task
        Jacobian."""
        terms = self.terms(q, v, u, hoop_wrench)
        tau_command = terms.tau
        ratio = np.abs(tau_command) * self._inverse_limit
        saturated = ratio > 1.0
        peak = float(ratio.max())
        if peak <= 1.0:
            tau, qp_dd_applied, u_applied = tau_command, terms.qp_dd, u
            self.qdd_applied = terms.qdd
        else:
            tau = np.minimum(np.maximum(tau_command, self._negative_limit),
                             self.arm.effort_limit)
            self.qdd_applied = terms.M_inv @ (tau - terms.nle + terms.J.T @ terms.wrench)
            qp_dd_applied, u_applied = self.applied(terms, self.qdd_applied)
        self._count(peak, saturated)
        return ShapingOutput(tau=tau, tau_command=tau_command, saturated=saturated,
                             qp_dd_des=terms.qp_dd, s_dd_des=terms.s_dd, pole=terms.pole,
                             qp_dd_applied=qp_dd_applied, u_applied=u_applied)

    def _count(self, ratio: float, saturated: np.ndarray) -> None:
        """Update the counters with this step's peak |tau|/limit and saturated joints."""
        self.steps += 1
        self.peak_effort_ratio = max(self.peak_effort_ratio, ratio)
        if ratio > 1.0:
            if self.saturated_steps == 0:
                names = [n for n, s in zip(self.arm.joint_names, saturated, strict=True) if s]
                _LOG.warning("arm torque saturated (%s; |tau|/limit %.2f): the pole no longer "
                             "follows the apparent body", ", ".join(names), ratio)
            self.saturated_steps += 1
            self.saturated_joint_steps += saturated


@dataclass(frozen=True)
class ArmRun:
    """A run of the arm plant, sampled at every plant step.

    t [s] (N,); q [rad], v [rad/s], tau [N m] (N, 7): the state at t and the torque
    applied from t; s, s_dd (N, 6): pole coordinates and their accelerations (from the
    plant's ABA at t) [m, rad, m/s^2, rad/s^2]; qp_dd_des (N, 4): the apparent body's
    acceleration the controller aimed at; saturated (N,): any joint saturated.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    s: np.ndarray
    s_dd: np.ndarray
    qp_dd_des: np.ndarray
    saturated: np.ndarray


def rk4_arm_step(arm: TalosArm, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One RK4 step of h [s] of the arm plant (ABA) under the held generalized force tau
    [N m] (joint torques plus J^T of any external wrench): (q, v) at t + h and the joint
    acceleration at t [rad/s^2]."""
    def rate(q_: np.ndarray, v_: np.ndarray) -> np.ndarray:
        return pin.aba(arm.model, arm.data, q_, v_, tau).copy()

    a1 = rate(q, v)
    a2 = rate(q + 0.5 * h * v, v + 0.5 * h * a1)
    a3 = rate(q + 0.5 * h * (v + 0.5 * h * a1), v + 0.5 * h * a2)
    a4 = rate(q + h * (v + 0.5 * h * a2), v + h * a3)
    return (q + h * v + h * h / 6.0 * (a1 + a2 + a3),
            v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4), a1)


def simulate_arm(controller: InertiaShapingController, q0: np.ndarray, v0: np.ndarray,
                 command: Callable[[float], tuple[np.ndarray, np.ndarray | None]],
                 duration: float, control_period: float = 0.005,
                 plant_dt: float = 0.001) -> ArmRun:
    """Run `controller` on the arm plant from (q0, v0) for `duration` [s].

    command(t) gives (u, hoop_wrench) at each control instant; the torques and the
    wrench (applied to the plant's pole) are held over the control period, the plant is
    integrated by RK4 steps of about plant_dt [s].
    """
    arm = controller.arm
    q, v = check_vector(q0, arm.nq, "q0").copy(), check_vector(v0, arm.nq, "v0").copy()
    substeps = max(1, round(control_period / plant_dt))
    h = control_period / substeps
    rows: dict[str, list[np.ndarray]] = {
        name: [] for name in ("t", "q", "v", "tau", "s", "s_dd", "qp_dd_des", "saturated")}
    for k in range(round(duration / control_period)):
        u, wrench = command(k * control_period)
        out = controller.step(q, v, u, wrench)
        generalized = out.tau if wrench is None else out.tau + arm.pole_jacobian(q).T @ wrench
        for i in range(substeps):
            q_next, v_next, a = rk4_arm_step(arm, q, v, generalized, h)
            for name, value in (("t", (k * substeps + i) * h), ("q", q), ("v", v),
                                ("tau", out.tau), ("s", arm.pole_state(q, v).s),
                                ("s_dd", arm.pole_acceleration(q, v, a)),
                                ("qp_dd_des", out.qp_dd_des),
                                ("saturated", out.saturated.any())):
                rows[name].append(value)
            q, v = q_next, v_next
    return ArmRun(**{name: np.array(values) for name, values in rows.items()})


def _valid(q: np.ndarray, v: np.ndarray, u: np.ndarray, w: np.ndarray) -> bool:
    """True if q, v (7), u (4), w (6) are float64 arrays of those shapes with finite
    squared norms (a fast test: check_vector has the last word when it fails)."""
    for array, size in ((q, 7), (v, 7), (u, 4), (w, 6)):
        if type(array) is not np.ndarray or array.shape != (size,) or array.dtype is not _F64:
            return False
    return math.isfinite(q @ q + v @ v + u @ u + w @ w)
