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


def rk4_step(
    model: HoopPoleModel, q: np.ndarray, nu: np.ndarray, u: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """One classical Runge-Kutta step of length dt [s] with u held constant."""
    f = model.state_derivative
    k1q, k1v = f(q, nu, u)
    h = 0.5 * dt
    k2q, k2v = f(q + h * k1q, nu + h * k1v, u)
    k3q, k3v = f(q + h * k2q, nu + h * k2v, u)
    k4q, k4v = f(q + dt * k3q, nu + dt * k3v, u)
    w = dt / 6.0
    return q + w * (k1q + 2.0 * (k2q + k3q) + k4q), nu + w * (k1v + 2.0 * (k2v + k3v) + k4v)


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
    for _ in range(steps):
        q_next, nu_next = rk4_step(model, q, nu, u, h)
        violation = model.domain_violation(q_next)
        if violation is None and not np.all(np.isfinite(nu_next)):
            violation = "non-finite velocity"
        if violation is not None:
            return q, nu, violation
        q, nu = q_next, nu_next
    return q, nu, None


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
