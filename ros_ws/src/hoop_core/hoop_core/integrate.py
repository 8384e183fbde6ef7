"""Time integration of the reduced hoop-pole dynamics: fixed-step explicit Runge-Kutta.

Two methods (`METHODS`): classical RK4 and the fifth-order solution of Dormand-Prince 5(4)
(`DOPRI5`, six evaluations per step, no step-size control: the steps are fixed, so the
embedded error estimate and its seventh stage are not used). The state is (q, nu) in SPEC
§1 order; the input u is held constant over a step (zero-order hold). Times in seconds.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from hoop_core.model import HoopPoleModel, check_vector

COMPLETED = "completed"


@dataclass(frozen=True)
class ButcherTableau:
    """An explicit Runge-Kutta method of `order`: stage i (i >= 1) is evaluated at
    y + h sum_j a[i][j] k_j (a[0] is empty: k_1 at y), the step is y + h sum_i b[i] k_i."""

    name: str
    order: int
    a: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.b) != len(self.a) or any(len(row) != i for i, row in enumerate(self.a)):
            raise ValueError(f"{self.name}: a must be strictly lower triangular, b one per stage")

    def weights(self, h: float) -> np.ndarray:
        """Rows of weights on [y, k_1, ..., k_s]: the states of stages 2..s, then the step
        (read only; cached per step h: the plant asks for the same few every period)."""
        return _stage_weights(self, h)


@functools.lru_cache(maxsize=16)  # a few module-level tableaus and steps
def _stage_weights(method: ButcherTableau, h: float) -> np.ndarray:
    """`ButcherTableau.weights`."""
    s = len(method.b)
    w = np.zeros((s, s + 1))
    w[:, 0] = 1.0
    for i, row in enumerate([*method.a[1:], method.b]):
        w[i, 1 : len(row) + 1] = np.multiply(h, row)
    w.flags.writeable = False
    return w


RK4 = ButcherTableau("rk4", 4, ((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)),
                     (1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0))
# Dormand & Prince (1980), the fifth-order weights (those of the FSAL seventh stage).
DOPRI5 = ButcherTableau(
    "dopri5", 5,
    ((),
     (1 / 5,),
     (3 / 40, 9 / 40),
     (44 / 45, -56 / 15, 32 / 9),
     (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
     (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656)),
    (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84),
)
METHODS = {method.name: method for method in (RK4, DOPRI5)}


def integration_method(name: str) -> ButcherTableau:
    """The method of METHODS called name; ValueError naming the choices otherwise."""
    try:
        return METHODS[name]
    except KeyError:
        raise ValueError(f"unknown integration method {name!r}: one of {sorted(METHODS)}"
                         ) from None


class _RkStepper:
    """Steps of length h [s] of an explicit Runge-Kutta method of the stacked state
    y = [q; nu] (n entries) under a held u, on preallocated buffers: row 0 of `_stages`
    holds y, rows 1..s the slopes, so that each stage's state and the step's update are
    one product each. model: a `HoopPoleModel` (its rhs writes the slopes in place) or any
    object with rhs(y, u) -> dy/dt (e.g. arm.plant's model with joint friction)."""

    def __init__(self, model: HoopPoleModel, h: float, n: int,
                 method: ButcherTableau = RK4) -> None:
        if isinstance(model, HoopPoleModel):
            self._f = model.rhs
        else:
            rhs = model.rhs

            def in_place(y: np.ndarray, u: np.ndarray, out: np.ndarray) -> None:
                out[:] = rhs(y, u)

            self._f = in_place
        self._stages = np.zeros((len(method.b) + 1, n))
        self._weights = method.weights(h)

    def step(self, y: np.ndarray, u: np.ndarray, slope: np.ndarray | None = None
             ) -> np.ndarray:
        """y after one step (a new array); slope: dy/dt at (y, u) if already known."""
        f, stages, w = self._f, self._stages, self._weights
        stages[0] = y
        if slope is None:
            f(y, u, stages[1])
        else:
            stages[1] = slope
        for i in range(1, len(w)):
            f(w[i - 1].dot(stages), u, stages[i + 1])
        return w[-1].dot(stages)


def rk4_step(
    model: HoopPoleModel, q: np.ndarray, nu: np.ndarray, u: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """One classical Runge-Kutta step of length dt [s] with u held constant."""
    y = np.concatenate([q, nu])
    y = _RkStepper(model, dt, y.size).step(y, u)
    return y[: model.nq], y[model.nq :]


def rk_advance(
    model: HoopPoleModel,
    q: np.ndarray,
    nu: np.ndarray,
    u: np.ndarray,
    duration: float,
    dt: float,
    slope: np.ndarray | None = None,
    method: ButcherTableau = RK4,
) -> tuple[np.ndarray, np.ndarray, str | None]:
    """Advance by `duration` [s] in steps of at most dt of `method`, u held (one control
    period).

    slope: d/dt [q; nu] at the start under u, if the caller has it (`HoopPoleModel.rhs`),
    reused as the first step's first stage.
    Returns (q, nu, violation): violation is the reason the state left the model's
    validity domain (SPEC §2), in which case (q, nu) is the last state inside it.
    """
    steps = max(1, round(duration / dt))
    nq = model.nq
    y = np.concatenate([q, nu])
    stepper = _RkStepper(model, duration / steps, y.size, method)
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
    stepper = _RkStepper(model, dt, y.size)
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
