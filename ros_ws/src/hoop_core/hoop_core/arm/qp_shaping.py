"""Inertia shaping under the arm's limits: one small QP per control tick (issue #14).

`InertiaShapingController` computes the joint accelerations qdd* that make the pole move
as the apparent body of Table I under the hoop law's u and the measured hoop wrench
(its steps 1-4), then saturates the torques. `QPShapingController` keeps those terms and
replaces the saturation by the projection of qdd* onto what the arm can do in this tick,
in the formulation of TSID (Del Prete et al.: tasks as weighted least squares of
accelerations, the dynamics eliminating the torques, bounds as linear constraints):

    min_qdd  1/2 |Js (qdd - qdd*)|^2_W + 1/2 eps |qdd - qdd*|^2_M
    s.t.     -tau_max <= M qdd + h - J^T w <= tau_max        (effort, n_in = 7 rows)
             qdd_lo <= qdd <= qdd_hi                          (velocity, position: box)

- Js = blockdiag(I_3, E(alpha)^-1) J (6 x 7): joint accelerations to the pole
  coordinate accelerations s_dd (E the Euler-rate matrix, `talos.euler_xyz_rate_matrix`);
  Js (qdd - qdd*) is the error of s_dd against the shaping's demand s_dd*.
- W = diag(m, m, r m, M_a[2,2], M_a[3,3], r I_t): the apparent body's inertia on the
  four model coordinates (x, y, alpha1, alpha2), so that the task term is
  (u_applied - u)^T M_a^-1 (u_applied - u) / 2, the apparent force error in the
  inverse-inertia metric (Gauss's least constraint); r = `residual_priority` times the
  apparent mass / tilt inertia on the directions the model does not control (z, spin).
- eps |.|^2_M: the null space of the task (one dimension), held at the shaping's
  posture solution in the kinetic-energy metric, weighted far lower (`null_space_weight`).
- The effort rows eliminate tau = M qdd + h - J^T w (h = nle), as TSID's
  formulation does with the dynamics' equality.
- The box: the joint velocity limits over the control period T, (+-v_lim - v) / T, and
  the position limits as viability bounds (Del Prete, "Joint position and velocity bounds
  in discrete-time acceleration/torque control of robot manipulators", IEEE RA-L 3(1),
  2018): the acceleration held over T must leave a state from which the joint can still
  stop before its limit decelerating at D, `viability_upper`. Both are on the realized
  acceleration qdd + d, where d is the last period's measured acceleration error (the
  velocity the plant reached minus v + T qdd_applied, over T: the hoop's wrench moving
  within the period, the torques held; `velocity_feedforward` times it), so the box on qdd
  is shifted by -d (docs/arm.md §8: it halves the margin the error uses up).
- A disturbance observer on the same d: the target becomes qdd* - c, c =
  `acceleration_feedback` d, so that a persistent model error (the real pole heavier
  than the shaping's) is compensated; what is reported applied is for qdd + c.

When qdd* satisfies every bound it is the QP's unique minimizer (zero cost, H positive
definite) and no QP is solved; otherwise proxsuite's dense ProxQP (one object reused
across ticks, warm-started from the previous solution) gives the nearest feasible motion,
the task's least squares under the hard bounds. If the bounds admit no motion at all, the
box's empty joints are resolved in favour of the position bound (counted `conflict`); if
the torques cannot meet the box (ProxQP: primal infeasible), a second QP keeps the effort
limits hard and pulls qdd into the box with a stiff quadratic penalty (counted
`infeasible`).

What was applied is reported, against wind-up: `ShapingOutput.qp_dd_applied`, the pole
acceleration of the QP's qdd, and `u_applied`, the apparent generalized force it
corresponds to (`ApparentBody.force`, the inverse of the apparent body's dynamics; u
itself when no bound binds). Every tick with a bound active is counted per kind
(`bound_steps`: effort, velocity, position, conflict, infeasible, task), per joint
(`bound_joint_steps`), never silently.

Units: joints [rad, rad/s, rad/s^2], torques [N m], the wrench [N, N m] on the pole
about its centre of mass in world axes.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from hoop_core.arm.inertia_shaping import (
    ApparentBody,
    InertiaShapingController,
    ShapingGains,
    ShapingOutput,
    ShapingTerms,
)
from hoop_core.arm.talos import TalosArm
from hoop_core.proxqp import proxqp

_LOG = logging.getLogger(__name__)
BOUND_KINDS = ("effort", "velocity", "position", "conflict", "infeasible", "task")
JOINT_KINDS = BOUND_KINDS[:4]  # the kinds counted per joint too


@dataclass(frozen=True)
class QPSettings:
    """The QP's weights, the bounds' margins and the solver's settings.

    residual_priority [-]: weight of the residual directions z and alpha3 (the model's
    constraints) relative to the apparent mass and tilt inertia; null_space_weight [-]:
    eps of the null-space term (against 1 for the task); velocity_margin [-]: the
    fraction of each velocity limit kept free (v_lim = (1 - margin) v_max: the torques
    are held over the period, the arm's response is not exactly the model's);
    position_margin [rad]: the same off each position limit; deceleration_fraction [-]:
    the viability deceleration D_i = fraction * tau_max_i / M_ii(q_nominal);
    eps_abs: ProxQP's absolute accuracy; max_iter: its iteration cap; active_tolerance:
    a bound counts as active if its dual is above this (ProxQP's scaled units);
    velocity_feedforward [-]: the fraction of the last period's measured acceleration
    error added to the box's prediction of the period's end (0: the model's qdd alone);
    acceleration_feedback [-]: the fraction of it taken off the commanded acceleration
    (a disturbance observer: the arm model's error, e.g. a pole heavier than the
    shaping's, compensated; 0: off);
    task_tolerance [-]: a tick counts as `task` (not met) if the task error, relative to
    the demand in the W metric, exceeds it; box_penalty [-]: when no motion meets every
    bound, the weight (times M) of the pull into the box (the effort limits stay hard).
    """

    residual_priority: float = 100.0
    null_space_weight: float = 1e-3
    velocity_margin: float = 0.03
    position_margin: float = 0.005
    deceleration_fraction: float = 0.5
    eps_abs: float = 1e-9
    max_iter: int = 200
    active_tolerance: float = 1e-9
    task_tolerance: float = 1e-6
    box_penalty: float = 1e3
    velocity_feedforward: float = 1.0
    acceleration_feedback: float = 1.0

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"QP setting {name} must be non-negative and finite, got "
                                 f"{value}")
        for name in ("residual_priority", "null_space_weight", "deceleration_fraction",
                     "eps_abs", "max_iter"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"QP setting {name} must be positive, got "
                                 f"{getattr(self, name)}")
        if self.velocity_margin >= 1.0:
            raise ValueError(f"velocity_margin must lie in [0, 1), got {self.velocity_margin}")


def viability_upper(q: np.ndarray, v: np.ndarray, q_max: np.ndarray,
                    deceleration: np.ndarray, period: float) -> np.ndarray:
    """The largest acceleration [rad/s^2] per joint that, held over `period` T [s] from
    (q [rad], v [rad/s]), keeps q <= q_max at the period's end and leaves a state from
    which decelerating at D (`deceleration` [rad/s^2]) stops the joint before q_max
    (Del Prete 2018): with q1 = q + T v + T^2 a / 2, v1 = v + T a,
    v1^2 <= 2 D (q_max - q1), i.e. T^2 a^2 + T (2 v + D T) a + v^2 - 2 D (q_max - q - T v)
    <= 0, whose upper root bounds a. A state already beyond viability (no real root) gets
    the acceleration that minimizes the left side, -v / T - D / 2 (the hardest braking
    the rule allows). The lower bound is -viability_upper(-q, -v, -q_min, D, T)."""
    T = period
    one_step = 2.0 * (q_max - q - T * v) / (T * T)
    b = T * (2.0 * v + deceleration * T)
    c = v * v - 2.0 * deceleration * (q_max - q - T * v)
    disc = b * b - 4.0 * T * T * c
    root = np.where(disc >= 0.0, (np.sqrt(np.maximum(disc, 0.0)) - b) / (2.0 * T * T),
                    -v / T - 0.5 * deceleration)
    return np.minimum(one_step, root)


@dataclass(frozen=True)
class JointBox:
    """The box on qdd (7 each) [rad/s^2]: lower, upper, and which bound set each side
    (True: the position's viability bound, False: the velocity's), conflict (7): the
    joints whose bounds crossed (resolved in favour of the position bound)."""

    lower: np.ndarray
    upper: np.ndarray
    lower_is_position: np.ndarray
    upper_is_position: np.ndarray
    conflict: np.ndarray


@dataclass(frozen=True)
class QPSolution:
    """One tick's answer: qdd (7) [rad/s^2]; effort (7) bool: the joints at an effort
    limit; lower, upper (7) bool: the box's active sides; infeasible: the bounds admit no
    motion (the fallback's answer: effort hard, box penalized); task_error [-]: the
    task's error relative to its demand (`QPShapingController.task_error`); multipliers
    (14): ProxQP's duals z of the effort rows then of the box (> 0 at an upper side, < 0
    at a lower one; zeros when no QP was solved; the box's zero in the fallback)."""

    qdd: np.ndarray
    effort: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    infeasible: bool
    task_error: float
    multipliers: np.ndarray


class QPShapingController:
    """The inertia shaping under the joint limits (module docstring), with the interface
    of `InertiaShapingController` (`step`, `reset`, the counters, `saturation_report`).

    arm, body, gains, lookahead: those of the unconstrained shaping (`self.shaping`, whose
    terms the QP starts from); control_period [s]: T of the velocity and viability
    bounds; settings: `QPSettings`; deceleration (7) [rad/s^2]: the viability's D
    (default from settings.deceleration_fraction).

    Counters: `steps`; `saturated_steps` and `saturated_joint_steps` (7): ticks with an
    effort bound active (the torques the QP chose at a limit); `peak_effort_ratio`: max
    |tau_command| / limit of the unconstrained demand; `bound_steps()`: ticks per kind
    (BOUND_KINDS), `bound_joint_steps[kind]` (7) per joint; `qp_solves`, `qp_iterations`,
    `qp_cold_starts` (the first solve, and a failed warm start solved again from cold);
    `peak_task_error` (relative); `last_solve_time` [s] (of ProxQP's solve, 0 when the
    demand was feasible and no QP was solved); `disturbance` (7) [rad/s^2]: the last
    period's measured acceleration error the box accounts for (zeros after a reset).
    The first tick of each kind logs a warning.
    """

    def __init__(self, arm: TalosArm, body: ApparentBody, gains: ShapingGains | None = None,
                 lookahead: float = 0.0, control_period: float = 0.005,
                 settings: QPSettings | None = None,
                 deceleration: np.ndarray | None = None) -> None:
        if not (math.isfinite(control_period) and control_period > 0.0):
            raise ValueError(f"control_period must be positive [s], got {control_period}")
        self.shaping = InertiaShapingController(arm, body, gains, lookahead)
        self.settings = settings = settings or QPSettings()
        self.control_period = float(control_period)
        n = arm.nq
        if deceleration is None:
            diagonal = np.diag(pin.crba(arm.model, arm.model.createData(), arm.q_nominal))
            deceleration = settings.deceleration_fraction * arm.effort_limit / diagonal
        self.deceleration = np.asarray(deceleration, dtype=float).copy()
        if self.deceleration.shape != (n,) or not (
                np.isfinite(self.deceleration).all() and (self.deceleration > 0.0).all()):
            raise ValueError(f"deceleration must be {n} positive accelerations [rad/s^2], "
                             f"got {deceleration}")
        self.velocity_bound = (1.0 - settings.velocity_margin) * arm.velocity_limit
        self.upper_bound = arm.upper - settings.position_margin
        self.lower_bound = arm.lower + settings.position_margin
        self._velocity_bounds = np.concatenate([self.velocity_bound] * 2)
        self._position_bounds = np.concatenate([self.upper_bound, -self.lower_bound])
        self._decelerations = np.concatenate([self.deceleration] * 2)
        self._inverse_limit = 1.0 / arm.effort_limit
        self._no_joint = np.zeros(n, dtype=bool)
        self._no_joint.flags.writeable = False
        self._residual = np.array([settings.residual_priority * body.mass,
                                   settings.residual_priority * body.transverse_inertia])
        self.reset()

    # The unconstrained shaping's attributes, as ArmModeController and the tests use them.
    @property
    def arm(self) -> TalosArm:
        return self.shaping.arm

    @property
    def body(self) -> ApparentBody:
        return self.shaping.body

    @property
    def gains(self) -> ShapingGains:
        return self.shaping.gains

    @property
    def lookahead(self) -> float:
        return self.shaping.lookahead

    def reset(self) -> None:
        """Forget the last applied acceleration and the warm start; zero the counters."""
        self.shaping.reset()
        n = self.arm.nq
        self.steps = 0
        self.saturated_steps = 0
        self.saturated_joint_steps = np.zeros(n, dtype=int)
        self.peak_effort_ratio = 0.0
        self.bound_step_counts = dict.fromkeys(BOUND_KINDS, 0)
        self.bound_joint_steps = {kind: np.zeros(n, dtype=int) for kind in JOINT_KINDS}
        self.qp_solves = 0
        self.qp_iterations = 0
        self.qp_cold_starts = 0
        self.peak_task_error = 0.0
        self.last_solve_time = 0.0
        self.disturbance = np.zeros(n)
        self._last_motion: tuple[np.ndarray, np.ndarray] | None = None
        self._initialized = False
        self._qp = self._new_qp()

    def bound_steps(self) -> dict[str, int]:
        """Ticks in which a bound of each kind was active (BOUND_KINDS)."""
        return dict(self.bound_step_counts)

    def saturation_report(self) -> str:
        """One line: ticks per bound kind (with the joints), the QP solves, the peaks."""
        parts = []
        for kind in BOUND_KINDS:
            joints = ", ".join(f"{name}: {count}" for name, count in zip(
                self.arm.joint_names, self.bound_joint_steps[kind], strict=True)
                if count) if kind in JOINT_KINDS else ""
            parts.append(f"{kind} {self.bound_step_counts[kind]}"
                         + (f" ({joints})" if joints else ""))
        return (f"QP shaping: bounds active in {'; '.join(parts)} of {self.steps} steps; "
                f"{self.qp_solves} QP solves; peak |tau demand|/limit "
                f"{self.peak_effort_ratio:.3f}; peak task error {self.peak_task_error:.2e}")

    def box(self, q: np.ndarray, v: np.ndarray, disturbance: np.ndarray | None = None
            ) -> JointBox:
        """The box on qdd at the measured state (q [rad], v [rad/s]): velocity limits over
        the control period and viability bounds of the position limits on the realized
        acceleration qdd + disturbance (7) [rad/s^2] (module docstring; None: zero);
        where they cross, the position bound wins."""
        # Both sides at once: the lower side is the upper one of the mirrored joint.
        n = self.arm.nq
        rates = np.concatenate([v, -v])
        velocity = (self._velocity_bounds - rates) / self.control_period
        position = viability_upper(np.concatenate([q, -q]), rates, self._position_bounds,
                                   self._decelerations, self.control_period)
        if disturbance is not None:
            shift = np.concatenate([disturbance, -disturbance])
            velocity, position = velocity - shift, position - shift
        is_position = position < velocity
        side = np.where(is_position, position, velocity)
        upper, lower = side[:n], -side[n:]
        upper_is_position, lower_is_position = is_position[:n], is_position[n:]
        conflict = lower > upper
        if conflict.any():  # a position bound beyond the other side's: it wins
            upper = np.where(conflict & lower_is_position, lower, upper)
            lower = np.where(conflict & upper_is_position, upper, lower)
        return JointBox(lower, upper, lower_is_position, upper_is_position, conflict)

    def step(self, q: np.ndarray, v: np.ndarray, u: np.ndarray,
             hoop_wrench: np.ndarray | None = None) -> ShapingOutput:
        """Torques for the measured arm state (q [rad], v [rad/s]), the commanded u (4)
        and the measured hoop wrench on the pole (6, world axes; None for no hoop), inside
        every bound (module docstring). ValueError on bad input, LinAlgError at a
        singular task Jacobian, RuntimeError if ProxQP fails (named with its status)."""
        terms = self.shaping.terms(q, v, u, hoop_wrench)  # validates the input
        v = np.asarray(v, dtype=float)
        settings = self.settings
        if self._last_motion is not None:  # the last period's acceleration error
            v_last, qdd_last = self._last_motion
            self.disturbance = (v - v_last) / self.control_period - qdd_last
        box = self.box(np.asarray(q, dtype=float), v,
                       settings.velocity_feedforward * self.disturbance)
        compensation = settings.acceleration_feedback * self.disturbance
        if compensation.any():  # command qdd* - c so that qdd* + (d - c) is realized
            terms = dataclasses.replace(terms, qdd=terms.qdd - compensation,
                                        tau=terms.tau - terms.M @ compensation)
        qdd_star = terms.qdd
        self.last_solve_time = 0.0
        peak = float((np.abs(terms.tau) * self._inverse_limit).max())
        if (peak <= 1.0 and (qdd_star >= box.lower).all() and (qdd_star <= box.upper).all()
                and not box.conflict.any()):  # the demand is feasible: it is the optimum
            self.steps += 1
            self.peak_effort_ratio = max(self.peak_effort_ratio, peak)
            self.shaping.qdd_applied = qdd_star
            self._last_motion = (v.copy(), qdd_star)
            return ShapingOutput(tau=terms.tau, tau_command=terms.tau,
                                 saturated=self._no_joint, qp_dd_des=terms.qp_dd,
                                 s_dd_des=terms.s_dd, pole=terms.pole,
                                 qp_dd_applied=terms.qp_dd, u_applied=u)
        solution = self.solve_qp(terms, box)
        limit = self.arm.effort_limit
        offset = terms.nle - terms.J.T @ terms.wrench  # tau = M qdd + offset
        tau = np.minimum(np.maximum(terms.M @ solution.qdd + offset, -limit), limit)
        qp_dd_applied, u_applied = self.shaping.applied(terms, solution.qdd + compensation)
        self.shaping.qdd_applied = solution.qdd
        self._last_motion = (v.copy(), solution.qdd)
        self._count(box, solution, peak)
        return ShapingOutput(tau=tau, tau_command=terms.tau, saturated=solution.effort,
                             qp_dd_des=terms.qp_dd, s_dd_des=terms.s_dd, pole=terms.pole,
                             qp_dd_applied=qp_dd_applied, u_applied=u_applied)

    def task_matrices(self, terms: ShapingTerms) -> tuple[np.ndarray, np.ndarray]:
        """(Js (6 x 7), W (6)): joint accelerations to pole coordinate accelerations at the
        state of `terms` (the angular rows through E^-1, `talos.euler_xyz_rates` on each
        column), and the task's weights (module docstring)."""
        pole, J = terms.pole, terms.J
        c1, s1 = math.cos(pole.s[3]), math.sin(pole.s[3])
        c2, s2 = math.cos(pole.s[4]), math.sin(pole.s[4])
        Js = J.copy()
        Js[5] = (c1 * J[5] - s1 * J[4]) / c2
        Js[3] = J[3] - s2 * Js[5]
        Js[4] = c1 * J[4] + s1 * J[5]
        apparent = np.diag(self.body.mass_matrix(pole.q_p))
        weights = np.array([apparent[0], apparent[1], self._residual[0], apparent[2],
                            apparent[3], self._residual[1]])
        return Js, weights

    def hessian(self, terms: ShapingTerms) -> np.ndarray:
        """H (7 x 7) of the cost: Js^T W Js + eps M."""
        return self._hessian(terms, *self.task_matrices(terms))

    def _hessian(self, terms: ShapingTerms, Js: np.ndarray, weights: np.ndarray
                 ) -> np.ndarray:
        return Js.T @ (weights[:, None] * Js) + self.settings.null_space_weight * terms.M

    def _new_qp(self) -> proxqp.dense.QP:
        """A ProxQP dense problem of this size (n = 7, no equality, 7 effort rows, the
        box), warm-starting each solve from the previous result."""
        n, settings = self.arm.nq, self.settings
        qp = proxqp.dense.QP(n, 0, n, True)
        qp.settings.eps_abs = settings.eps_abs
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = int(settings.max_iter)
        qp.settings.verbose = False
        qp.settings.initial_guess = proxqp.WARM_START_WITH_PREVIOUS_RESULT
        return qp

    def solve_qp(self, terms: ShapingTerms, box: JointBox) -> QPSolution:
        """ProxQP on the tick's problem (module docstring) for the shaping terms and the
        box, warm-started from the last solve (cold if that fails). RuntimeError if
        ProxQP fails, named with its status."""
        Js, weights = self.task_matrices(terms)
        H = self._hessian(terms, Js, weights)
        g = -H @ terms.qdd
        offset = terms.nle - terms.J.T @ terms.wrench
        limit = self.arm.effort_limit
        lower_tau, upper_tau = -limit - offset, limit - offset
        qp = self._qp
        started = time.perf_counter()
        status = proxqp.PROXQP_NOT_RUN
        if self._initialized:  # warm start from the last tick's solution
            qp.update(H=H, g=g, C=terms.M, l=lower_tau, u=upper_tau, l_box=box.lower,
                      u_box=box.upper, update_preconditioner=True)
            qp.solve()
            status = qp.results.info.status
        if status != proxqp.PROXQP_SOLVED:  # first tick, or the warm start failed: cold
            self.qp_cold_starts += 1
            if self._initialized:  # a fresh object: none of the failed solve's state
                self._qp = qp = self._new_qp()
            qp.init(H, g, None, None, terms.M, lower_tau, upper_tau, box.lower, box.upper)
            qp.solve()
            status = qp.results.info.status
        self._initialized = status == proxqp.PROXQP_SOLVED
        n = self.arm.nq
        tol = self.settings.active_tolerance
        if self._initialized:
            results = qp.results
            self.qp_solves += 1
            self.qp_iterations += int(results.info.iter)
            self.last_solve_time = time.perf_counter() - started
            z, qdd = results.z.copy(), results.x.copy()
            return QPSolution(qdd, np.abs(z[:n]) > tol, z[n:] < -tol, z[n:] > tol, False,
                              self._task_error(terms, qdd, Js, weights), z)
        # No motion meets every bound (the torques cannot brake hard enough): the effort
        # limits stay hard (the plant's), the box becomes a stiff pull towards it.
        target = np.minimum(np.maximum(terms.qdd, box.lower), box.upper)
        penalty = self.settings.box_penalty * terms.M
        fallback = proxqp.dense.QP(n, 0, n, False)
        fallback.settings.eps_abs = self.settings.eps_abs
        fallback.settings.eps_rel = 0.0
        fallback.settings.verbose = False
        fallback.init(H + penalty, g - penalty @ target, None, None, terms.M, lower_tau,
                      upper_tau)
        fallback.solve()
        self.last_solve_time = time.perf_counter() - started
        if fallback.results.info.status != proxqp.PROXQP_SOLVED:
            raise RuntimeError(f"ProxQP failed ({status.name}, then "
                               f"{fallback.results.info.status.name}) at q = {terms.q}")
        self.qp_solves += 1
        self.qp_iterations += int(fallback.results.info.iter)
        qdd, z = fallback.results.x.copy(), fallback.results.z
        slack = tol * (1.0 + np.abs(box.lower) + np.abs(box.upper))
        return QPSolution(qdd, np.abs(z) > tol, qdd <= box.lower + slack,
                          qdd >= box.upper - slack, True,
                          self._task_error(terms, qdd, Js, weights),
                          np.concatenate([z, np.zeros(n)]))

    def task_error(self, terms: ShapingTerms, qdd: np.ndarray) -> float:
        """|Js (qdd - qdd*)|_W / |s_dd*|_W: the task's error relative to its demand."""
        return self._task_error(terms, qdd, *self.task_matrices(terms))

    @staticmethod
    def _task_error(terms: ShapingTerms, qdd: np.ndarray, Js: np.ndarray,
                    weights: np.ndarray) -> float:
        error = Js @ (qdd - terms.qdd)
        demand = terms.s_dd
        return float(math.sqrt(error @ (weights * error))
                     / max(math.sqrt(demand @ (weights * demand)), 1e-12))

    def _count(self, box: JointBox, solution: QPSolution, peak: float) -> None:
        """Update the counters with a solved tick's active bounds and the demand's peak
        |tau| / limit."""
        self.steps += 1
        self.peak_effort_ratio = max(self.peak_effort_ratio, peak)
        task_error = solution.task_error
        self.peak_task_error = max(self.peak_task_error, task_error)
        lower, upper, effort = solution.lower, solution.upper, solution.effort
        position = (lower & box.lower_is_position) | (upper & box.upper_is_position)
        velocity = (lower | upper) & ~position
        per_joint = {"effort": effort, "velocity": velocity, "position": position,
                     "conflict": box.conflict}
        active = {kind: bool(joints.any()) for kind, joints in per_joint.items()}
        active["infeasible"] = solution.infeasible
        active["task"] = task_error > self.settings.task_tolerance
        for kind in BOUND_KINDS:
            if not active[kind]:
                continue
            if self.bound_step_counts[kind] == 0:
                joints = per_joint.get(kind)
                names = ("" if joints is None else ", ".join(
                    m for m, j in zip(self.arm.joint_names, joints, strict=True) if j))
                _LOG.warning("arm QP shaping: first tick with %s active (%s; task error "
                             "%.2e): the pole no longer follows the apparent body", kind,
                             names or "-", task_error)
            self.bound_step_counts[kind] += 1
            if kind in per_joint:
                self.bound_joint_steps[kind] += per_joint[kind]
        self.saturated_steps = self.bound_step_counts["effort"]
        self.saturated_joint_steps = self.bound_joint_steps["effort"]
