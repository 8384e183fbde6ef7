"""The plant protocol of the offline loop: what advances the true state under u.

A `Plant` holds its own state: `reset(q, nu)` starts it from a model state (SPEC §1 order),
`advance(u, duration)` holds the input u (SPEC §1: forces [N] on the pole's translations,
torques [N m] conjugate to its angles) for `duration` [s] and returns a `PlantStep`: the
model state it reaches, why it left its domain (or None) and its per-instant diagnostics.
Two plants satisfy it: `ModelPlant` (the model `HoopPoleModel` itself, integrated by a
fixed-step Runge-Kutta method of `hoop_core.integrate`) and
`hoop_core.contact_world.plant.MujocoPlant` (MuJoCo's contact physics).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from hoop_core.integrate import DOPRI5, ButcherTableau, rk_advance
from hoop_core.model import HoopPoleModel, check_vector

# The model plant's method and step [s]: one Dormand-Prince 5th-order step per 5 ms
# control period (6 evaluations of the dynamics). Chosen by the convergence study
# (`hoop_core.plant_convergence`, docs/reproduction.md): on the paper's scenario the state
# stays within 4.1e-8 of a 0.25 ms reference (the bound is 1e-6), where RK4 needs three
# steps per period (12 evaluations) for 6.4e-7.
PLANT_METHOD = DOPRI5
PLANT_DT = 0.005


@dataclass(frozen=True)
class PlantStep:
    """A plant's state after a reset or an advance.

    q (5+m), nu (2+m): the model state (SPEC §1); violation: why the plant left its domain
    during the advance (then q, nu are its last state inside it), None otherwise;
    diagnostics: scalar figures of the plant at that instant, by name (units in the
    plant's documentation; none for the model plant); applied: the input the plant
    applied over the advance, where its actuators could not apply the command (the arm's
    limits: the nearest feasible input, in the command's coordinates), None otherwise.
    """

    q: np.ndarray
    nu: np.ndarray
    violation: str | None = None
    diagnostics: dict[str, float] = field(default_factory=dict)
    applied: np.ndarray | None = None


class Plant(Protocol):
    """What `hoop_core.closed_loop.run_closed_loop` needs of a plant (module docstring).

    model: the hoop-pole model whose coordinates the plant's states use.
    """

    model: HoopPoleModel

    def reset(self, q: np.ndarray, nu: np.ndarray) -> PlantStep:
        """Start from the model state (q, nu); returns the state as the plant holds it."""
        ...

    def advance(self, u: np.ndarray, duration: float) -> PlantStep:
        """Hold u for `duration` [s] from the current state."""
        ...


class ModelPlant:
    """The model as the plant: `rk_advance` of `HoopPoleModel` by `method` in steps of at
    most dt [s], stopping at the model's validity domain (SPEC §2)."""

    def __init__(self, model: HoopPoleModel, dt: float = PLANT_DT,
                 method: ButcherTableau = PLANT_METHOD) -> None:
        if not isinstance(model, HoopPoleModel):
            raise TypeError(f"model must be a HoopPoleModel, got {type(model).__name__}")
        if not (np.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be positive, got {dt}")
        self.model = model
        self.dt = float(dt)
        self.method = method
        self._state: tuple[np.ndarray, np.ndarray] | None = None
        # (u, d/dt [q; nu]) at the current state, from `acceleration`, for the next advance.
        self._slope: tuple[np.ndarray, np.ndarray] | None = None

    def reset(self, q: np.ndarray, nu: np.ndarray) -> PlantStep:
        """Start from (q, nu), which must lie inside the model's domain."""
        q, nu = self.model.check_state(q, nu)
        violation = self.model.domain_violation(q)
        if violation is not None:
            raise ValueError(f"initial state outside the model's domain: {violation}")
        self._state = (q, nu)
        self._slope = None
        return PlantStep(q, nu)

    def acceleration(self, u: np.ndarray) -> np.ndarray:
        """nu_dot (`HoopPoleModel.forward_dynamics`, bit for bit) at the current state
        under u; the next advance holding the same u reuses it as its first stage."""
        if self._state is None:
            raise RuntimeError("reset the plant before asking its acceleration")
        u = check_vector(u, self.model.m, "u")
        slope = self.model.rhs(np.concatenate(self._state), u)
        self._slope = (u.copy(), slope)
        return slope[self.model.nq :].copy()

    def advance(self, u: np.ndarray, duration: float) -> PlantStep:
        """Integrate over `duration` [s] with u held (see `rk_advance`)."""
        if self._state is None:
            raise RuntimeError("reset the plant before advancing it")
        u = check_vector(u, self.model.m, "u")
        if not (math.isfinite(duration) and duration > 0.0):
            raise ValueError(f"duration must be positive, got {duration}")
        slope = None
        if self._slope is not None and (self._slope[0] == u).all():
            slope = self._slope[1]
        self._slope = None
        q, nu, violation = rk_advance(self.model, *self._state, u, duration, self.dt, slope,
                                      self.method)
        self._state = (q, nu)
        return PlantStep(q, nu, violation)


def model_acceleration(plant: Plant, q: np.ndarray, nu: np.ndarray, u: np.ndarray
                       ) -> np.ndarray:
    """The model's nu_dot at (q, nu), the plant's current state, under u: the plant's own
    `acceleration(u)` when it has one (a ModelPlant: its next advance reuses it as the
    first stage, so asking costs nothing extra; TALOS's torque plant: under the torques
    as it applies them, saturated, with the joint friction), else the model's forward
    dynamics."""
    acceleration = getattr(plant, "acceleration", None)
    if acceleration is not None:
        return acceleration(u)
    return plant.model.forward_dynamics(q, nu, u)
