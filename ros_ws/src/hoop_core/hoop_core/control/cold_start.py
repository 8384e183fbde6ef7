"""The cold start (issue #14): the hoop estimator starts with nothing handed over, and the
controller holds the pole safely until the estimate is good, then starts the law.

A camera estimate needs two fused frames before it has the hoop's rates, and more before
its uncertainty is small (`hoop_core.estimation.camera_estimator`). Commanding u = 0 while
waiting lets the pole fall: on TALOS's arm 10 ms of u = 0 throw the arm off (docs/arm.md).
So until the estimate is *good* the pole is held at the pose it had at the first tick
(for a launch state of SPEC §8 its nominal pose: the arm at its nominal posture), by the
critically damped PD of the safe hold (`hoop_core.control.safe_hold.SafeHold`: u = M_p a +
c_p, a = -omega^2 (q_p - q_hold) - 2 omega qp_dot, paper (2)), with the model's terms at
the estimate when there is one, else at a hoop at rest on the pole at the target height
(the hoop's 50 g weigh little against the pole's terms; the PD absorbs the rest). The
hold is stiffer than the safe hold's (5 Hz against 2 Hz; the hoop is still spinning on
the pole and pushes it): measured on TALOS's arm from a launch state with no estimate for
0.5 s, the pole tilted at most 5 mrad at 5 Hz, 17 mrad at 2 Hz and 0.18 rad under u = 0
(docs/capture.md, "The graph side").

Good: there is an estimate, and each standard deviation of [q_c; nu_h] (7: gamma, psi,
z_o, theta, phi [rad, m], gamma_dot, psi_dot [rad/s]) is at most its bound in
`ColdStartConfig.std_max` (an estimator without a covariance, truth samples, is good as
soon as it has an estimate). The default bounds are the camera estimate's
"no longer degraded" level (`camera_estimator.DEGRADED_STD` times `DEGRADED_CLEAR`: psi,
phi 5 mrad, z_o 2 mm, gamma_dot 0.01 rad/s, psi_dot 0.1 rad/s; gamma, theta unchecked):
the law then starts on an estimate the degraded reaction would accept. The first good tick
ends the cold start for good; the control tick (`ControlTick`) then restarts the capture
strategy's governor (`controller.governor.reset()`), so that its references start from
the hoop as estimated then, not at t = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hoop_core.control.controller import ControlOutput
from hoop_core.control.safe_hold import SafeHold
from hoop_core.estimation.camera_estimator import DEGRADED_CLEAR, DEGRADED_STD, HoopEstimate
from hoop_core.model import HoopPoleModel

COLD_START_STD = tuple(DEGRADED_CLEAR * s for s in DEGRADED_STD)
HOLD_FREQUENCY_HZ = 5.0


@dataclass(frozen=True)
class ColdStartConfig:
    """std_max (7): the largest standard deviations of [q_c; nu_h] [rad, m, rad/s] of a
    good estimate (inf: not checked); hold_frequency [Hz]: the hold's natural frequency
    (module docstring: 5 Hz, stiffer than the safe hold's 2 Hz)."""

    std_max: tuple[float, ...] = COLD_START_STD
    hold_frequency: float = HOLD_FREQUENCY_HZ

    def __post_init__(self) -> None:
        if len(self.std_max) != 7 or not all(s > 0.0 for s in self.std_max):
            raise ValueError(f"cold start std_max must be 7 positive bounds, got {self.std_max}")
        if not (math.isfinite(self.hold_frequency) and self.hold_frequency > 0.0):
            raise ValueError(f"cold start hold_frequency must be positive, got "
                             f"{self.hold_frequency}")


class ColdStart:
    """The cold start's state (module docstring) on `model`, z_rest [m] the resting hoop's
    height (the law's target): `holding` until the first good estimate; `ticks` held;
    `law_start` [s] the time of the first good tick (NaN before)."""

    def __init__(self, model: HoopPoleModel, config: ColdStartConfig | None = None,
                 z_rest: float = 0.3) -> None:
        if not math.isfinite(z_rest):
            raise ValueError(f"cold start z_rest must be finite, got {z_rest}")
        self.model = model
        self.config = config or ColdStartConfig()
        self._std_max = np.asarray(self.config.std_max, dtype=float)
        self._hold: SafeHold | None = None
        self.holding = True
        self.ticks = 0
        self.law_start = math.nan
        rest = np.zeros(model.nq)
        rest[2] = z_rest
        self._rest_q_c, self._rest_nu_h = rest[:5], np.zeros(2)

    def good(self, estimate: HoopEstimate | None) -> bool:
        """The estimate is there and inside the bounds (module docstring)."""
        if estimate is None:
            return False
        if estimate.covariance is None:
            return True
        std = np.sqrt(np.diag(estimate.covariance))
        return bool((std <= self._std_max).all())

    def end(self, t: float) -> None:
        """The law takes over at t [s]."""
        self.holding = False
        self.law_start = t

    def hold(self, t: float, q_p: np.ndarray, qp_dot: np.ndarray,
             estimate: HoopEstimate | None
             ) -> tuple[ControlOutput, tuple[np.ndarray, np.ndarray] | None]:
        """The output of the tick at t [s] while holding, for the measured pole q_p, qp_dot
        (the first call fixes the pose held), and the state (q, nu) it was computed at
        (the estimate's hoop with the measured pole; None without an estimate). v_p is the
        model's hoop acceleration under u at that state (0 without one); xi, eta NaN."""
        if self._hold is None:
            self._hold = SafeHold(self.model, np.array(q_p, dtype=float),
                                  "cold start: waiting for a good hoop estimate", t,
                                  2.0 * math.pi * self.config.hold_frequency)
        self.ticks += 1
        q_c, nu_h = ((self._rest_q_c, self._rest_nu_h) if estimate is None
                     else (estimate.q_c, estimate.nu_h))
        q, nu = np.concatenate([q_c, q_p]), np.concatenate([nu_h, qp_dot])
        u = self._hold.u(q, nu)
        v_p = np.zeros(2) if estimate is None else self.model.forward_dynamics(q, nu, u)[:2]
        out = ControlOutput(u=u, v_p=v_p, u_p=np.zeros_like(u), u_q=np.zeros_like(u),
                            xi=np.full(3, np.nan), eta=np.full(2, np.nan))
        return out, None if estimate is None else (q, nu)
