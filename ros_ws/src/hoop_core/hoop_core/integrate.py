"""Time integration of the reduced hoop-pole dynamics (fixed-step RK4).

The state is (q, nu) in SPEC §1 order; the input u is held constant over a step
(zero-order hold). Times in seconds.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from hoop_core.model import HoopPoleModel, check_vector

COMPLETED = "completed"


# Stage states and update of a classical RK4 step as weights on [y, k1, k2, k3, k4]:
# y + h/2 k1, y + h/2 k2, y + h k3; then y + h/6 (k1 + 2 k2 + 2 k3 + k4).
_RK4_STATE = np.array([[1.0, 0.0, 0.0, 0.0, 0.0]] * 4)
_RK4_SLOPES = np.array([
    [0.0, 0.5, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.5, 0.0, 0.0],
    [0.0, 0.0, 0.0, 1.0, 0.0],
    [0.0, 1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
])


class _Rk4Stepper:
    """Classical Runge-Kutta steps of length h [s] of the stacked state y = [q; nu] (n
    entries) under a held u, on preallocated buffers: row 0 of `_stages` holds y, rows
    1-4 the slopes k1..k4, so that each stage's state and the step's update are one
    product each. model: a `HoopPoleModel` (its rhs writes the slopes in place) or any
    object with rhs(y, u) -> dy/dt (e.g. arm.plant's model with joint friction)."""

    def __init__(self, model: HoopPoleModel, h: float, n: int) -> None:
        if isinstance(model, HoopPoleModel):
            self._f = model.rhs
        else:
            rhs = model.rhs

            def in_place(y: np.ndarray, u: np.ndarray, out: np.ndarray) -> None:
                out[:] = rhs(y, u)

            self._f = in_place
        self._stages = np.zeros((5, n))
        self._weights = _RK4_STATE + h * _RK4_SLOPES

    def step(self, y: np.ndarray, u: np.ndarray, slope: np.ndarray | None = None
             ) -> np.ndarray:
        """y after one step (a new array); slope: dy/dt at (y, u) if already known."""
        f, stages, w = self._f, self._stages, self._weights
        stages[0] = y
        if slope is None:
            f(y, u, stages[1])
        else:
            stages[1] = slope
        f(w[0].dot(stages), u, stages[2])
        f(w[1].dot(stages), u, stages[3])
        f(w[2].dot(stages), u, stages[4])
        return w[3].dot(stages)


def rk4_step(
    model: HoopPoleModel, q: np.ndarray, nu: np.ndarray, u: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """One classical Runge-Kutta step of length dt [s] with u held constant."""
    y = np.concatenate([q, nu])
    y = _Rk4Stepper(model, dt, y.size).step(y, u)
    return y[: model.nq], y[model.nq :]


def rk4_advance(
    model: HoopPoleModel,
    q: np.ndarray,
    nu: np.ndarray,
    u: np.ndarray,
    duration: float,
    dt: float,
    slope: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, str | None]:
    """Advance by `duration` [s] in RK4 steps of at most dt, u held (one control period).

    slope: d/dt [q; nu] at the start under u, if the caller has it (`HoopPoleModel.rhs`),
    reused as the first step's first stage.
    Returns (q, nu, violation): violation is the reason the state left the model's
    validity domain (SPEC §2), in which case (q, nu) is the last state inside it.
    """
    steps = max(1, round(duration / dt))
    nq = model.nq
    y = np.concatenate([q, nu])
    stepper = _Rk4Stepper(model, duration / steps, y.size)
    for _ in range(steps):
        y_next = stepper.step(y, u, slope)
        slope = None
        # A finite sum means a finite state (cheap, and silent on overflow); an inf or NaN
        # one may also be an overflow of finite entries, which the exact test tells apart.
        if math.isfinite(sum(y_next.tolist())) or np.isfinite(y_next).all():
            violation = model.geometric_violation(y_next)
        else:
            violation = "non-finite state"
        if violation is not None:
            break
        y = y_next
    else:
        violation = None
    return y[:nq], y[nq:], violation


@dataclass
class Trajectory:
    """Sampled run: t [s] (N,), q (N, 5+m), nu (N, 2+m), u (N, m) applied from t[k].

    stop_reason is `completed` or why the run stopped early.
    """

    t: np.ndarray
    q: np.ndarray
    nu: np.ndarray
    u: np.ndarray
    stop_reason: str = COMPLETED
    extra: dict[str, np.ndarray] = field(default_factory=dict)


def simulate_passive(
    model: HoopPoleModel,
    q0: np.ndarray,
    nu0: np.ndarray,
    duration: float,
    dt: float = 1e-3,
    u: np.ndarray | None = None,
    progress: Callable[[float], None] | None = None,
) -> Trajectory:
    """Integrate with a constant input u (default zero) for `duration` [s] at step dt.

    Stops early, with the reason, when the state leaves the validity domain.
    """
    if not (dt > 0.0 and duration >= 0.0):
        raise ValueError(f"need dt > 0 and duration >= 0, got dt={dt}, duration={duration}")
    q, nu = model.check_state(q0, nu0)
    u = np.zeros(model.m) if u is None else check_vector(u, model.m, "u")
    steps = round(duration / dt)
    ts, qs, nus = [0.0], [q], [nu]
    reason = COMPLETED
    nq = model.nq
    y = np.concatenate([q, nu])
    stepper = _Rk4Stepper(model, dt, y.size)
    for k in range(steps):
        y = stepper.step(y, u)
        q_next, nu_next = y[:nq], y[nq:]
        violation = model.domain_violation(q_next)
        if violation is not None:
            reason = f"{violation} at t = {(k + 1) * dt:.3f} s"
            break
        q, nu = q_next, nu_next
        ts.append((k + 1) * dt)
        qs.append(q)
        nus.append(nu)
        if progress is not None and (k + 1) % 1000 == 0:
            progress((k + 1) * dt)
    n = len(ts)
    return Trajectory(
        t=np.array(ts), q=np.array(qs), nu=np.array(nus), u=np.tile(u, (n, 1)), stop_reason=reason
    )
