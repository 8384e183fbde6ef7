"""Late commands: a plant wrapper that, at a seeded fraction of the control ticks, applies
the previous command instead of the new one (`late_command_rate` of SPEC §9).

On the robot a command that misses its tick leaves the actuators on the one before (the
zero-order hold of the last command received): that is what the wrapper does to any
`hoop_core.plant.Plant`. Per advance (one control tick) it draws u ~ U[0, 1) from its
generator (`numpy.random.default_rng(seed)`, restarted at each reset); when u < rate and
a command was applied before, the plant holds that previous applied command over the
period. The first tick after a reset always applies its command (there is none before).
A run of late ticks holds the last command that arrived in time.
"""

from __future__ import annotations

import math

import numpy as np

from hoop_core.plant import Plant, PlantStep


class LateCommandPlant:
    """`plant` with late commands at `rate` (in [0, 1]) per tick, seeded by `seed`.

    model: the wrapped plant's; late_ticks: the tick indices (0 = the first advance after
    the reset) whose command came late. When the wrapped plant has `acceleration(u)`
    (the model plant), so has the wrapper, under the command the next advance applies
    (what `closed_loop`'s contact force is computed for).
    """

    def __init__(self, plant: Plant, rate: float, seed: int = 0) -> None:
        if not (isinstance(rate, (int, float)) and math.isfinite(rate) and 0.0 <= rate <= 1.0):
            raise ValueError(f"late_command_rate must lie in [0, 1], got {rate!r}")
        self.plant = plant
        self.model = plant.model
        self.rate = float(rate)
        self.seed = seed
        self.late_ticks: list[int] = []
        self._rng = np.random.default_rng(seed)
        self._held: np.ndarray | None = None  # the command applied over the last tick
        self._late: bool | None = None  # this tick's draw, once made
        self._tick = 0  # advances since the reset
        inner = getattr(plant, "acceleration", None)
        if inner is not None:
            self.acceleration = lambda u: inner(self.applied(u))

    def reset(self, q: np.ndarray, nu: np.ndarray) -> PlantStep:
        """Reset the wrapped plant and the draws."""
        self._rng = np.random.default_rng(self.seed)
        self._held, self._late = None, None
        self.late_ticks, self._tick = [], 0
        return self.plant.reset(q, nu)

    def applied(self, u: np.ndarray) -> np.ndarray:
        """The command this tick applies for the controller's u: u, or the previous
        applied command when this tick's command is late."""
        if self._late is None:
            self._late = bool(self._rng.random() < self.rate) and self._held is not None
        return self._held if self._late else np.asarray(u, dtype=float)

    def advance(self, u: np.ndarray, duration: float) -> PlantStep:
        """Advance the wrapped plant over `duration` [s] holding the applied command."""
        applied = self.applied(u)
        if self._late:
            self.late_ticks.append(self._tick)
        self._tick += 1
        self._held, self._late = applied.copy(), None
        return self.plant.advance(applied, duration)
