"""The safe hold (issue #8): when the controller's inputs go stale it stops spinning the
hoop and holds the pole still where it is; the hoop is released to its fate.

The pole is driven to its pose at the hold's start with a critically damped PD through
the pole rows of the model (paper (2)): u = M_p a + c_p - d_hat, a = -omega^2 (q_p - q_hold)
- 2 omega qp_dot, with M_p, c_p at the state given and d_hat the released hoop's load
on the pole's coordinates as the observer below estimates it. On the arm plant the
inertia shaping maps this u to joint torques as any other.

The hoop's load (issue #16). The hold begins because the estimate is stale, and a stale
estimate's hoop rates are its least known part (in the real-time graph test they were
3-8 rad/s off in psi_dot, the camera's frames discarded as late after its outage). The
released hoop rolls down the pole: its contact circles the pole at theta_dot (about
12 rad/s, 2 Hz, at the hold's start, faster as it slides), and its centripetal force,
m_h (l_h - r_p) theta_dot^2 (2-4 N here), turns with it, its moment about the pole's
centre growing with the hoop's distance from it. Against a force turning at w the
critically damped PD lets the pole move at |qp_dot| = w |d| / (M_p (omega^2 + w^2)),
largest at w = omega: the 2 Hz hold and the hoop's 2-3 Hz meet there. With the model's
terms at the stale estimate the error of c_p (up to 4 N, 1 N m) added to it and the
pole's tilt rates reached 0.13 rad/s (bound 0.1).

With `period` (the control period T [s] of the ticks the hold is called at) the hold
evaluates M_p, c_p at the estimated hoop pose with the hoop's rates zero and estimates
the rest, the hoop's load d (pole rows of (2): M_p qp_dd + c_p = u + d) from the pole's
measured motion, a disturbance observer:

    d_meas,k = M_p,k-1 (qp_dot_k - qp_dot_k-1) / T + c_p,k-1 - u_k-1
    d_hat,k = clip(d_hat,k-1 + beta (d_meas,k - d_hat,k-1), -d_max, d_max),

beta = 1 - exp(-2 pi f_d T), f_d = OBSERVER_FREQUENCY_HZ: a first-order filter of the
measured residual. With it the hold has integral action (a constant load is cancelled:
no steady-state offset) and a force turning at the hoop's 2-4 Hz is cancelled up to the
filter's lag and the period's (d_hat acts a period after the motion it is measured
from). f_d = 20 Hz (beta 0.47 at T = 5 ms): at the pole's lower end, the hoop spinning
at twice the orbit's gamma_dot, the pole's rates reached 0.089, 0.058, 0.039 rad/s
with f_d = 10, 20, 40 Hz (`test_safe_hold_load.py`'s scene). Anti-wind-up: d_hat is
bounded by the largest load the released hoop can put on each pole coordinate (`load_bound`:
its weight and its centripetal force at theta_dot_max, applied at the pole's end), and
the observer is updated only from one tick to the next (a gap in the ticks, e.g. pole
states silent, restarts its difference), with the input the actuators applied where
the caller says it differed (`applied`: the arm's torque QP at a limit), so that what
the actuators could not do is not taken for the hoop's load; and it starts once the
braking is over, half a period of the hold's frequency (0.25 s) after the hold's first
tick (`braking`). What it would measure while the PD brakes the pole is mostly what the
actuators did not apply (on the arm the torque QP at its limits, the late commands of a
burst: with the observer on from the first tick the braking took `arm_left_7_joint` past
its velocity limit in `test_arm_safe_hold.py`); started a full period (0.5 s) in, the
pole was still moving at 0.07 rad/s then with a fast hoop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hoop_core.model import HoopPoleModel

HOLD_FREQUENCY_HZ = 2.0  # natural frequency of the hold [Hz]
OBSERVER_FREQUENCY_HZ = 20.0  # bandwidth f_d of the hoop-load observer [Hz]
THETA_DOT_MAX = 30.0  # [rad/s] the fastest rolling of the released hoop the bound allows
# (the orbit's 12.6 rad/s; measured up to 22 rad/s at the pole's lower end in the hold)
_TRANSLATIONS = ("x", "y", "z")


def load_bound(model: HoopPoleModel, theta_dot_max: float = THETA_DOT_MAX) -> np.ndarray:
    """The largest generalized force [N, N m] the released hoop can put on each pole
    coordinate: a force F = m_h (g0 + (l_h - r_p) theta_dot_max^2) (its weight and its
    centripetal force, the hoop's centre circling the pole at radius l_h - r_p) at the
    contact, which lies on the pole, within sqrt((l_p/2)^2 + r_p^2) of the pole's centre
    of mass (the rotations' centre; r_p about the pole's own axis, alpha3)."""
    if not (math.isfinite(theta_dot_max) and theta_dot_max >= 0.0):
        raise ValueError(f"theta_dot_max must be finite and >= 0, got {theta_dot_max}")
    p = model.params
    force = p.m_h * (p.g0 + (p.l_h - p.r_p) * theta_dot_max**2)
    lever = {"alpha3": p.r_p, **dict.fromkeys(_TRANSLATIONS, 1.0)}
    return np.array([force * lever.get(name, math.hypot(0.5 * p.l_p, p.r_p))
                     for name in model.pole_names])


@dataclass
class SafeHold:
    """Holds the pole at q_hold (the pole coordinates [m, rad] when the hold began) with
    the natural frequency omega [rad/s]; `reason` says why the hold began, `since` [s]
    when. period: the control period [s] of the ticks u is called at, which turns on the
    hoop-load observer (module docstring); None: the PD alone with the model's terms at
    the state given (the cold start's hold)."""

    model: HoopPoleModel
    q_hold: np.ndarray
    reason: str
    since: float
    omega: float = 2.0 * math.pi * HOLD_FREQUENCY_HZ
    period: float | None = None
    d_hat: np.ndarray = field(init=False)  # the observer's load estimate [N, N m]
    d_max: np.ndarray = field(init=False)  # its bound (`load_bound`)
    _last: tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = field(
        init=False, default=None)  # (t, M_p, c_p, u, qp_dot) of the last call
    _first: float | None = field(init=False, default=None)  # t of the first call [s]

    def __post_init__(self) -> None:
        if not (math.isfinite(self.omega) and self.omega > 0.0):
            raise ValueError(f"safe hold omega must be positive, got {self.omega}")
        if self.period is not None and not (math.isfinite(self.period) and self.period > 0.0):
            raise ValueError(f"safe hold period must be positive, got {self.period}")
        self.d_hat = np.zeros(self.model.m)
        self.d_max = load_bound(self.model)

    @property
    def braking(self) -> float:
        """The braking [s]: the observer starts this long after the hold's first tick."""
        return math.pi / self.omega

    def u(self, q: np.ndarray, nu: np.ndarray, t: float | None = None) -> np.ndarray:
        """The pole input [N, N m] at the state (q, nu) (hoop part: the last estimate) at
        the tick's time t [s] (needed with the observer; one call per tick)."""
        q_p, qp_dot = q[5:], nu[2:]
        if self.period is None:
            _, _, _, M_p, c_p = self.model.terms(q, nu)  # paper (1)-(2)
        else:
            if t is None:
                raise ValueError("a safe hold with the observer (period set) needs t")
            at_rest = np.concatenate([np.zeros(2), qp_dot])  # the hoop's rates: the observer's
            _, _, _, M_p, c_p = self.model.terms(q, at_rest)
            self._observe(t, qp_dot)
        a = -self.omega**2 * (q_p - self.q_hold) - 2.0 * self.omega * qp_dot
        u = M_p @ a + c_p - self.d_hat
        if self.period is not None:
            self._last = (t, M_p, c_p, u, np.array(qp_dot, dtype=float))
        return u

    def applied(self, u_applied: np.ndarray) -> None:
        """The actuators applied u_applied [N, N m] instead of the last call's u: the
        observer's next difference uses it (module docstring: anti-wind-up)."""
        if self._last is not None:
            t, M_p, c_p, _, qp_dot = self._last
            self._last = (t, M_p, c_p, np.array(u_applied, dtype=float), qp_dot)

    def _observe(self, t: float, qp_dot: np.ndarray) -> None:
        """Update d_hat from the pole's motion over the last period (module docstring)."""
        last, T = self._last, self.period
        if self._first is None:
            self._first = t
        if t - self._first < self.braking:
            return  # the braking (module docstring)
        if last is None or not math.isclose(t - last[0], T, rel_tol=1e-6):
            return  # a gap: nothing known of the inputs in between
        _, M_p, c_p, u, v = last
        d_meas = M_p @ ((qp_dot - v) / T) + c_p - u
        beta = 1.0 - math.exp(-2.0 * math.pi * OBSERVER_FREQUENCY_HZ * T)
        self.d_hat = np.clip(self.d_hat + beta * (d_meas - self.d_hat), -self.d_max,
                             self.d_max)
