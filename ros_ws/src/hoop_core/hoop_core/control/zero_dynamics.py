"""The pole's zero dynamics (35) and its periodic linearization (39)-(43).

With the hoop held on its nominal orbit (36)-(37) (qh_dd = 0, gamma_dot = gamma_dot_d,
psi = phi = 0, z_o = z_od, theta = (l_h/r_p) gamma_dot_d t), the pole obeys, with
x = [q_p; qp_dot]:

- `printed`: qp_dd = f_p + P_h u_p + Q_h u_q, f_p = -M_p^{-1} c_p, linearized with
  P_h u_p taken as an external input (the paper's reading of (35), (42)-(43));
- `exact`: u_p's dependence on the pole state kept (SPEC §7.2):
  qp_dd = -T_h^+ c_h - Q_h M_p^{-1} c_p + Q_h u_q.

Both give A(t) = [[0, I], [a21, a22]] and B(t) = [0; Q_h(t)] (40)-(41), periodic with
T_s = 2 pi r_p / (l_h gamma_dot_d) (SPEC §3), sampled here on a uniform grid in theta.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hoop_core.control.npfl import projector, solve_spd
from hoop_core.model import HoopPoleModel

ZERO_DYNAMICS_VARIANTS = ("printed", "exact")


def nominal_state(
    model: HoopPoleModel, theta: float, gamma_dot_d: float, z_od: float, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(q, nu) on the nominal orbit (36)-(37) at pole angle theta, with pole state x."""
    m = model.m
    p = model.params
    q = np.concatenate([[theta * p.r_p / p.l_h, 0.0, z_od, theta, 0.0], x[:m]])
    nu = np.concatenate([[gamma_dot_d, 0.0], x[m:]])
    return q, nu


def zero_dynamics_acceleration(
    model: HoopPoleModel, q: np.ndarray, nu: np.ndarray, u_q: np.ndarray, variant: str
) -> np.ndarray:
    """qp_dd of (35) at (q, nu) when qh_dd = 0 [m/s^2, rad/s^2]; see the module docstring."""
    M_h, c_h, T_h, M_p, c_p = model.terms(q, nu)
    proj = projector(T_h)
    Mp_inv_cp = solve_spd(M_p, c_p)
    if variant == "exact":
        return -proj.T_pinv @ c_h - proj.Q_h @ Mp_inv_cp + proj.Q_h @ u_q
    if variant == "printed":
        return -Mp_inv_cp + proj.Q_h @ u_q
    raise ValueError(f"unknown zero-dynamics variant {variant!r}; use {ZERO_DYNAMICS_VARIANTS}")


@dataclass(frozen=True)
class PeriodicLinearization:
    """A(t) (40) (N, 2m, 2m), B(t) (41) (N, 2m, m) of (39) at t_k = k T_s / N,
    theta_k = 2 pi k / N.

    drift (N, m): qp_dd at x = 0, u_q = 0. Non-zero means q_p = 0 is not a solution
    of the zero dynamics (SPEC §7.3).
    """

    A_grid: np.ndarray
    B_grid: np.ndarray
    drift: np.ndarray
    period: float
    theta: np.ndarray
    variant: str


def orbit_period(model: HoopPoleModel, gamma_dot_d: float) -> float:
    """T_s = 2 pi r_p / (l_h gamma_dot_d) [s]: one turn of theta on the nominal orbit."""
    return 2.0 * math.pi * model.params.r_p / (model.params.l_h * gamma_dot_d)


def linearize_zero_dynamics(
    model: HoopPoleModel,
    gamma_dot_d: float,
    z_od: float,
    variant: str = "exact",
    n_grid: int = 200,
    step: float = 1e-6,
) -> PeriodicLinearization:
    """Linearize (35) along the nominal orbit (36)-(37) into x_dot = A x + B u_q (39):
    A (40) from a21, a22 (42)-(43) by central differences of size `step`, B = [0; Q_h]
    (41)."""
    if variant not in ZERO_DYNAMICS_VARIANTS:
        raise ValueError(f"unknown zero-dynamics variant {variant!r}; use {ZERO_DYNAMICS_VARIANTS}")
    if n_grid < 8:
        raise ValueError(f"n_grid must be at least 8, got {n_grid}")
    m, n = model.m, 2 * model.m
    thetas = 2.0 * math.pi * np.arange(n_grid) / n_grid
    A_grid = np.zeros((n_grid, n, n))
    B_grid = np.zeros((n_grid, n, m))
    drift = np.zeros((n_grid, m))
    zero_u = np.zeros(m)
    for k, theta in enumerate(thetas):
        x0 = np.zeros(n)
        q, nu = nominal_state(model, theta, gamma_dot_d, z_od, x0)
        drift[k] = zero_dynamics_acceleration(model, q, nu, zero_u, variant)
        A_grid[k, :m, m:] = np.eye(m)
        for j in range(n):
            dx = np.zeros(n)
            dx[j] = step
            q_plus, nu_plus = nominal_state(model, theta, gamma_dot_d, z_od, dx)
            q_minus, nu_minus = nominal_state(model, theta, gamma_dot_d, z_od, -dx)
            A_grid[k, m:, j] = (
                zero_dynamics_acceleration(model, q_plus, nu_plus, zero_u, variant)
                - zero_dynamics_acceleration(model, q_minus, nu_minus, zero_u, variant)
            ) / (2.0 * step)  # (42)-(43)
        B_grid[k, m:, :] = projector(model.terms(q, nu)[2]).Q_h  # (41)
    return PeriodicLinearization(
        A_grid=A_grid, B_grid=B_grid, drift=drift, period=orbit_period(model, gamma_dot_d),
        theta=thetas, variant=variant,
    )
