"""One control tick, shared by the offline loop (`hoop_core.closed_loop.run_closed_loop`),
the studies that run it, and the ROS node (`hoop_control`): estimate -> the law, the hold
or the safe hold -> the output, or the reason the tick stopped.

Per tick k (t_k = k T), once the estimator has been handed the tick's inputs (the
measured pole state, the hoop's samples or frames: `hoop_core.estimation.estimators`):

1. the estimate of tick k: `estimator.step(k, v_p, command)` with the previous tick's
   commanded hoop acceleration v_p and its input u held over the period (with this
   tick's pole state, for the camera's prediction under the held input);
2. the safe hold begins (latched) once the estimate has been stale for longer than
   `hold_after` [s] (`enter_safe_hold` lets the caller begin it for other reasons, e.g.
   the node's pole states going silent in real time); an estimator that raises (a
   diverged prediction: ESTIMATOR_ERRORS) begins it too, with the reason in
   `estimator_error` (latched: the estimator is not called again; the hold runs on the
   last estimate, flagged stale, or is u = 0 before any);
3. the output: without an estimate yet, `hold_output` (u = 0); in the safe hold, the
   pole held still (`SafeHold`); with a cold start (`cold_start`), the pole held at its
   first pose until the estimate is good (`hoop_core.control.cold_start`), then, from the
   first good tick on, the law with the capture strategy's governor restarted;
   otherwise the law `HoopController.step(t_k, q, nu)` on
   the estimate and the measured pole state. A law leaving its domain (or a singular
   matrix) ends the tick with `stop_reason` ("controller: ... at t = ... s") and no
   output: the caller stops commanding;
4. where the actuators could not apply the command (the arm's torque QP at a joint
   limit), the caller says what was applied (`applied`): the next prediction uses it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from hoop_core.control.backstepping import HoopControlDomainError
from hoop_core.control.cold_start import ColdStart, ColdStartConfig
from hoop_core.control.controller import ControlOutput, HoopController
from hoop_core.control.degraded import DegradedHold, DegradedReaction
from hoop_core.control.safe_hold import SafeHold
from hoop_core.estimation.camera_estimator import HoopEstimate
from hoop_core.estimation.estimators import Command, HoopEstimator
from hoop_core.model import HoopPoleModel

# What the law may raise on a state outside its domain: the tick's stop.
LAW_ERRORS = (HoopControlDomainError, ValueError, np.linalg.LinAlgError)
# What an estimator may raise (a diverged prediction or update): the safe hold, not a crash.
ESTIMATOR_ERRORS = (ValueError, ArithmeticError, np.linalg.LinAlgError)


def hold_output(m: int) -> ControlOutput:
    """The output of a tick without a hoop estimate: u = 0 on the m pole coordinates (and
    v_p = 0 for the prediction); xi and eta undefined (NaN)."""
    zeros = np.zeros(m)
    return ControlOutput(u=zeros, v_p=np.zeros(2), u_p=zeros, u_q=zeros,
                         xi=np.full(3, np.nan), eta=np.full(2, np.nan))


def stop_message(error: object, t: float) -> str:
    """The stop reason of a law that failed at t [s]."""
    return f"controller: {error} at t = {t:.3f} s"


@dataclass(frozen=True)
class TickResult:
    """What one tick gives: out (None when stopped), the estimate used (None: none yet),
    q_est, nu_est the state the law saw (the estimate and the measured pole; NaN without
    an estimate), stop_reason (None unless the law failed), safe_hold_began (the reason,
    on the tick the safe hold began)."""

    out: ControlOutput | None
    estimate: HoopEstimate | None
    q_est: np.ndarray
    nu_est: np.ndarray
    stop_reason: str | None = None
    safe_hold_began: str | None = None


class ControlTick:
    """The control tick (module docstring) around `controller` and `estimator` on
    `model`; control_period T [s]; hold_after [s]: the longest stale estimate before the
    safe hold (inf: never); reaction: what the law does with a degraded estimate
    (`hoop_core.control.degraded`: its gains per tick; a degraded spell that lasts ends
    the tick with "safe hold: ..."); None: the full gains whatever the estimate;
    cold_start: hold the pole until the estimate is good (module docstring, 3.; None:
    u = 0 while there is no estimate)."""

    def __init__(self, model: HoopPoleModel, controller: HoopController,
                 estimator: HoopEstimator, control_period: float,
                 hold_after: float = math.inf,
                 reaction: DegradedReaction | None = None,
                 cold_start: ColdStartConfig | None = None) -> None:
        if not (math.isfinite(control_period) and control_period > 0.0):
            raise ValueError(f"control_period must be positive, got {control_period}")
        if not hold_after > 0.0:
            raise ValueError(f"hold_after must be positive, got {hold_after}")
        self.model, self.controller, self.estimator = model, controller, estimator
        self.control_period, self.hold_after = control_period, hold_after
        self.reaction = reaction
        self.cold_start = (None if cold_start is None else
                           ColdStart(model, cold_start, controller.config.backstepping.z_od))
        self.safe_hold: SafeHold | None = None
        self.last_out: ControlOutput | None = None
        self.hold_ticks = 0  # ticks commanded u = 0 for want of a hoop estimate
        self.limited_ticks = 0  # ticks whose input the actuators limited (`applied`)
        self.estimator_error: str | None = None  # why the estimator failed (latched)
        self._estimate: HoopEstimate | None = None  # the last estimate the tick used
        self._state_est: tuple[np.ndarray, np.ndarray] | None = None
        self._nan_q, self._nan_nu = np.full(model.nq, np.nan), np.full(model.nv, np.nan)

    def enter_safe_hold(self, why: str, k: int, q_p: np.ndarray) -> None:
        """From tick k on, hold the pole still at q_p (latched; the hoop is released)."""
        if self.safe_hold is None:
            self.safe_hold = SafeHold(self.model, np.array(q_p, dtype=float), why,
                                      k * self.control_period, period=self.control_period)

    def estimator_failed(self, error: object, k: int, q_p: np.ndarray) -> str:
        """The estimator raised `error` at tick k (in the tick, or where the caller ran it,
        e.g. the node fusing a late frame): latched, the safe hold from tick k at q_p;
        returns the reason."""
        if self.estimator_error is None:
            self.estimator_error = f"estimator: {error} at t = {k * self.control_period:.3f} s"
            self.enter_safe_hold(self.estimator_error, k, q_p)
        return self.estimator_error

    def _estimate_of(self, k: int, v_p: np.ndarray, command: Command | None, q_p: np.ndarray
                     ) -> tuple[HoopEstimate | None, str | None]:
        """The estimate of tick k and the reason the safe hold began on it (the
        estimator's failure), or its last estimate, stale, once it has failed."""
        began = None
        if self.estimator_error is None:
            try:
                self._estimate = self.estimator.step(k, v_p, command)
                return self._estimate, None
            except ESTIMATOR_ERRORS as error:
                began = self.estimator_failed(error, k, q_p)
        last = self._estimate
        return (None if last is None else dataclasses.replace(last, stale=True)), began

    def applied(self, u_applied: np.ndarray) -> None:
        """The actuators applied u_applied [N, N m] for the last tick's command (TALOS's
        arm under its limits: the nearest feasible input): the next tick's estimate is
        predicted under it, and under the model's hoop acceleration for it, not under
        the command, and the capture governor holds its references over the next period
        (no wind-up). Nothing changes when it is the command."""
        last = self.last_out
        if last is None or np.array_equal(u_applied, last.u):
            return
        self.limited_ticks += 1
        if self.safe_hold is not None:  # its observer of the hoop's load: what was applied
            self.safe_hold.applied(u_applied)
        if self.controller.governor is not None:
            self.controller.governor.hold()
        u_applied = np.array(u_applied, dtype=float)
        v_p = (np.zeros(2) if self._state_est is None
               else self.model.forward_dynamics(*self._state_est, u_applied)[:2])
        self.last_out = dataclasses.replace(last, u=u_applied, v_p=v_p)

    def step(self, k: int, q_p: np.ndarray, qp_dot: np.ndarray) -> TickResult:
        """Tick k with the measured pole state q_p [m, rad], qp_dot [m/s, rad/s]."""
        t = k * self.control_period
        last = self.last_out
        command = None if last is None else (last.u, q_p, qp_dot)
        estimate, began = self._estimate_of(k, np.zeros(2) if last is None else last.v_p,
                                            command, q_p)
        if (self.safe_hold is None and estimate is not None and estimate.stale
                and estimate.age > self.hold_after):
            began = f"hoop estimate stale for {estimate.age:.3f} s"
            self.enter_safe_hold(began, k, q_p)
        cold = self.cold_start
        if cold is not None and cold.holding and self.safe_hold is None:
            if not cold.good(estimate):
                self.last_out, state = cold.hold(t, q_p, qp_dot, estimate)
                if state is not None:  # the next prediction's state
                    self._state_est = state
                q_est, nu_est = state or (self._nan_q, self._nan_nu)
                return TickResult(self.last_out, estimate, q_est, nu_est,
                                  safe_hold_began=began)
            cold.end(t)
            if self.controller.governor is not None:  # its references from the hoop now
                self.controller.governor.reset()
        if estimate is None:
            self.hold_ticks += 1
            self.last_out = hold_output(self.model.m)
            return TickResult(self.last_out, None, self._nan_q, self._nan_nu,
                              safe_hold_began=began)
        q_est = np.concatenate([estimate.q_c, q_p])
        nu_est = np.concatenate([estimate.nu_h, qp_dot])
        self._state_est = (q_est, nu_est)
        if self.safe_hold is not None:
            out = dataclasses.replace(hold_output(self.model.m),
                                      u=self.safe_hold.u(q_est, nu_est, t))
        else:
            try:
                gains = (None if self.reaction is None
                         else self.reaction.gains(t, estimate.degraded))
                out = self.controller.step(t, q_est, nu_est, gains)
            except DegradedHold as error:
                return TickResult(None, estimate, q_est, nu_est,
                                  f"safe hold: {error} at t = {t:.3f} s")
            except LAW_ERRORS as error:
                return TickResult(None, estimate, q_est, nu_est, stop_message(error, t))
        self.last_out = out
        return TickResult(out, estimate, q_est, nu_est, safe_hold_began=began)
