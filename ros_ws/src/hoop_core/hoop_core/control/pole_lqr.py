"""The pole stabilizer: periodic LQR on the linearized zero dynamics (39)-(45).

u_q = -Gamma^{-1} B^T(t) R(t) x (44), x = [q_p; qp_dot], R(t) the periodic stabilizing
solution of the Riccati equation (45). The gain is looked up by the phase of the orbit:
either by time, phase = t / T_s (as printed), or by the measured pole angle,
phase = theta / (2 pi) (SPEC §7.4: a time-based phase drifts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hoop_core.control.periodic_lqr import PeriodicRiccatiSolution, solve_periodic_riccati
from hoop_core.control.zero_dynamics import PeriodicLinearization, linearize_zero_dynamics
from hoop_core.model import HoopPoleModel

# The weights of paper §IV for the xy_rxry pole (SPEC §4).
PAPER_G_DIAG = (200.0, 200.0, 40000.0, 40000.0, 10.0, 10.0, 4.0, 4.0)
PAPER_GAMMA_DIAG = (0.5, 0.5, 1.0, 1.0)
GAIN_SCHEDULES = ("theta", "time")


@dataclass(frozen=True)
class PoleLqrDesign:
    """Design choices of the pole LQR.

    zero_dynamics: `printed` or `exact` (see control.zero_dynamics); G_diag (2m) and
    Gamma_diag (m): the weights of (45); gamma_scale multiplies Gamma (SPEC §7.2 uses
    1/100 with the exact model); schedule: `theta` or `time`; n_grid: samples per period;
    method: `newton` (quasi-linearization) or `backward` Riccati solver; substeps: Magnus
    steps per grid interval in the solver (control.periodic_lqr.grid). The two solvers'
    gain tables differ by 1.4e-3 of max |K| with 1 step, 5.4e-6 with 4 (fourth order; the
    default design, n_grid = 200).
    """

    zero_dynamics: str = "exact"
    G_diag: tuple[float, ...] = PAPER_G_DIAG
    Gamma_diag: tuple[float, ...] = PAPER_GAMMA_DIAG
    gamma_scale: float = 0.01
    schedule: str = "theta"
    n_grid: int = 200
    method: str = "newton"
    substeps: int = 4

    def __post_init__(self) -> None:
        if self.schedule not in GAIN_SCHEDULES:
            raise ValueError(f"schedule must be one of {GAIN_SCHEDULES}, got {self.schedule!r}")
        if not (math.isfinite(self.gamma_scale) and self.gamma_scale > 0.0):
            raise ValueError(f"gamma_scale must be positive, got {self.gamma_scale}")
        for name in ("G_diag", "Gamma_diag"):
            values = getattr(self, name)
            if not all(math.isfinite(v) and v > 0.0 for v in values):
                raise ValueError(f"{name} entries must be positive and finite, got {values}")


class PoleStabilizer:
    """Gain table K(phase) (m x 2m) from the periodic Riccati solution."""

    def __init__(
        self, model: HoopPoleModel, gamma_dot_d: float, z_od: float, design: PoleLqrDesign
    ) -> None:
        m = model.m
        if len(design.G_diag) != 2 * m or len(design.Gamma_diag) != m:
            raise ValueError(
                f"pole_dofs {model.pole_dofs!r} needs {2 * m} G weights and {m} Gamma weights,"
                f" got {len(design.G_diag)} and {len(design.Gamma_diag)}"
            )
        self.design = design
        self.linearization: PeriodicLinearization = linearize_zero_dynamics(
            model, gamma_dot_d, z_od, design.zero_dynamics, design.n_grid
        )
        lin = self.linearization
        self.solution: PeriodicRiccatiSolution = solve_periodic_riccati(
            lin.A_grid,
            lin.B_grid,
            np.diag(design.G_diag),
            design.gamma_scale * np.diag(design.Gamma_diag),
            lin.period,
            method=design.method,
            substeps=design.substeps,
        )
        self.period = lin.period
        K_grid = self.solution.K_grid
        self._n = K_grid.shape[0]
        self._K = tuple(K_grid)  # per grid sample, as separate arrays for a cheap lookup

    def gain(self, phase: float) -> np.ndarray:
        """K at an orbit phase in [0, 1) (wrapped), linear between grid samples."""
        n = self._n
        s = (phase % 1.0) * n
        i = int(s)
        w = s - i
        i %= n
        return (1.0 - w) * self._K[i] + w * self._K[(i + 1) % n]

    def phase(self, t: float, theta: float) -> float:
        """The orbit phase by the design's schedule: from time t [s] or angle theta [rad]."""
        if self.design.schedule == "theta":
            return theta / (2.0 * math.pi)
        return t / self.period

    def u_q(self, x: np.ndarray, t: float, theta: float) -> np.ndarray:
        """u_q = -K(phase) x (44)."""
        return -self.gain(self.phase(t, theta)).dot(x)
