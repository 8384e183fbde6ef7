"""SPEC §8's launch set L: the states a hand-launched hoop starts from.

The pole at rest in its nominal pose (q_p = 0, qp_dot = 0; on the arm the nominal
posture, joints at rest: `hoop_core.arm.plant.coupled_state` maps q_p = 0 there),
gamma = 0, and, independent and uniform: z_o in [0.22, 0.33] m, psi and phi in
[-0.04, 0.04] rad, theta in [0, 2 pi), gamma_dot in [0.8, 1.2] gamma_dot_d, psi_dot in
[-0.5, 0.5] rad/s. Draw i of a study with seed s uses `np.random.default_rng([s, i])`, so a
draw does not depend on how many others are drawn, nor in which order or process.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hoop_core.model import HoopPoleModel


@dataclass(frozen=True)
class LaunchSet:
    """The ranges of L (module docstring): z_o [m], psi, phi [rad], gamma_dot as factors
    of gamma_dot_d, psi_dot [rad/s]; theta is uniform on [0, 2 pi)."""

    z_o: tuple[float, float] = (0.22, 0.33)
    psi: tuple[float, float] = (-0.04, 0.04)
    phi: tuple[float, float] = (-0.04, 0.04)
    gamma_dot_factor: tuple[float, float] = (0.8, 1.2)
    psi_dot: tuple[float, float] = (-0.5, 0.5)

    def __post_init__(self) -> None:
        for name, (low, high) in vars(self).items():
            if not (math.isfinite(low) and math.isfinite(high) and low <= high):
                raise ValueError(f"launch range {name} must be finite with low <= high, "
                                 f"got ({low}, {high})")

    def draw(self, model: HoopPoleModel, gamma_dot_d: float, rng: np.random.Generator
             ) -> tuple[np.ndarray, np.ndarray]:
        """One launch state (q0, nu0) of `model` (SPEC §1 order), the pole at rest at 0."""
        if not (math.isfinite(gamma_dot_d) and gamma_dot_d > 0.0):
            raise ValueError(f"gamma_dot_d must be positive, got {gamma_dot_d}")
        z_o = rng.uniform(*self.z_o)
        psi = rng.uniform(*self.psi)
        phi = rng.uniform(*self.phi)
        theta = rng.uniform(0.0, 2.0 * math.pi)
        gamma_dot = gamma_dot_d * rng.uniform(*self.gamma_dot_factor)
        psi_dot = rng.uniform(*self.psi_dot)
        q0 = np.zeros(model.nq)
        q0[:5] = (0.0, psi, z_o, theta, phi)
        nu0 = np.zeros(model.nv)
        nu0[:2] = (gamma_dot, psi_dot)
        return model.check_state(q0, nu0)


def launch_draw(model: HoopPoleModel, gamma_dot_d: float, seed: int, index: int,
                launch: LaunchSet | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Draw `index` of the study seeded `seed`: `LaunchSet.draw` with
    `np.random.default_rng([seed, index])`."""
    if seed < 0 or index < 0:
        raise ValueError(f"seed and index must be non-negative, got {seed}, {index}")
    return (launch or LaunchSet()).draw(model, gamma_dot_d, np.random.default_rng([seed, index]))
