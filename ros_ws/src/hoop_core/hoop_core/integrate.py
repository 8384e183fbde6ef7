"""Time integration of the reduced hoop-pole dynamics (fixed-step RK4).

The state is (q, nu) in SPEC §1 order; the input u is held constant over a step
(zero-order hold). Times in seconds.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from hoop_core.model import HoopPoleModel, check_vector

COMPLETED = "completed"


def _rk4(model: HoopPoleModel, y: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    """One classical Runge-Kutta step of the stacked state y = [q; nu]."""
    f = model.rhs
    h = 0.5 * dt
    k1 = f(y, u)
    k2 = f(y + h * k1, u)
    k3 = f(y + h * k2, u)
    k4 = f(y + dt * k3, u)
    k2 += k3
    k2 *= 2.0
    k2 += k1
    k2 += k4
    k2 *= dt / 6.0
    return y + k2


def rk4_step(
    model: HoopPoleModel, q: np.ndarray, nu: np.ndarray, u: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """One classical Runge-Kutta step of length dt [s] with u held constant."""
    y = _rk4(model, np.concatenate([q, nu]), u, dt)
    return y[: model.nq], y[model.nq :]


def rk4_advance(
    model: HoopPoleModel,
    q: np.ndarray,
    nu: np.ndarray,
    u: np.ndarray,
    duration: float,
    dt: float,
) -> tuple[np.ndarray, np.ndarray, str | None]:
    """Advance by `duration` [s] in RK4 steps of at most dt, u held (one control period).

    Returns (q, nu, violation): violation is the reason the state left the model's
    validity domain (SPEC §2), in which case (q, nu) is the last state inside it.
    """
    steps = max(1, round(duration / dt))
    h = duration / steps
    nq = model.nq
    y = np.concatenate([q, nu])
    for _ in range(steps):
        y_next = _rk4(model, y, u, h)
        if np.isfinite(y_next).all():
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
    for k in range(steps):
        q_next, nu_next = rk4_step(model, q, nu, u, dt)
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
