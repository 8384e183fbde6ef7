"""Floquet analysis and controllability of x_dot = A(t) x + B(t) u over one period.

Monodromy Phi(T, 0) and its eigenvalues (the Floquet multipliers), open and closed loop
(u = -K(t) x), and the one-period controllability Gramian with its rank (a periodic
system is controllable iff that Gramian is nonsingular).
"""

from __future__ import annotations

import numpy as np

from hoop_core.control.periodic_lqr.grid import (
    _as_finite,
    _check_A,
    _check_AB,
    _check_period,
    _check_substeps,
    _Grid,
)


def _product(phis: np.ndarray) -> np.ndarray:
    """Phi_{N-1} ... Phi_1 Phi_0 for forward interval transitions of shape (N, d, d)."""
    total = phis[0]
    for phi in phis[1:]:
        total = phi @ total
    return total


def _sorted_eigvals(M: np.ndarray) -> np.ndarray:
    """Eigenvalues of M sorted by modulus, descending."""
    ev = np.linalg.eigvals(M)
    return ev[np.argsort(-np.abs(ev), kind="stable")]


def _monodromy_nodes(a_nodes: np.ndarray, grid: _Grid) -> np.ndarray:
    """Monodromy Phi(T, 0) from the system matrix at the Gauss nodes."""
    return _product(grid.transitions(a_nodes))


# ---------------------------------------------------------------------- Floquet analysis


def monodromy(A_grid: np.ndarray, period: float, *, substeps: int = 1) -> np.ndarray:
    """State transition matrix Phi(T, 0) of x_dot = A(t) x over one period.

    Args:
        A_grid: A(t_k) at t_k = k period / N, shape (N, n, n).
        period: the period T > 0.
        substeps: Magnus steps per grid interval (the integration error scales as
            substeps^-4; the spline interpolation error does not change).

    Returns:
        Phi(T, 0), shape (n, n).
    """
    A = _check_A(A_grid)
    grid = _Grid(_check_period(period), A.shape[0], _check_substeps(substeps))
    return _monodromy_nodes(grid.at_nodes(A), grid)


def floquet_multipliers(A_grid: np.ndarray, period: float, *, substeps: int = 1) -> np.ndarray:
    """Floquet multipliers (eigenvalues of the monodromy), sorted by modulus, descending."""
    return _sorted_eigvals(monodromy(A_grid, period, substeps=substeps))


def closed_loop_multipliers(
    A_grid: np.ndarray,
    B_grid: np.ndarray,
    K_grid: np.ndarray,
    period: float,
    *,
    substeps: int = 1,
) -> np.ndarray:
    """Floquet multipliers of x_dot = (A - B K) x, sorted by modulus, descending.

    A, B and K (shape (N, m, n), u = -K x) are each interpolated by their periodic
    spline and A(t) - B(t) K(t) is formed from the three splines.
    """
    A, B = _check_AB(A_grid, B_grid)
    K = _as_finite(K_grid, "K_grid", 3)
    if K.shape != (A.shape[0], B.shape[2], A.shape[1]):
        raise ValueError(
            f"K_grid must have shape (N, m, n) = {(A.shape[0], B.shape[2], A.shape[1])}, "
            f"got {K.shape}"
        )
    grid = _Grid(_check_period(period), A.shape[0], _check_substeps(substeps))
    return _closed_loop_multipliers_nodes(grid.at_nodes(A), grid.at_nodes(B), K, grid)


def _closed_loop_multipliers_nodes(
    a_nodes: np.ndarray, b_nodes: np.ndarray, K: np.ndarray, grid: _Grid
) -> np.ndarray:
    """Closed-loop multipliers with A, B given at the nodes and K sampled on the grid."""
    f_nodes = a_nodes - b_nodes @ grid.at_nodes(K)
    return _sorted_eigvals(_monodromy_nodes(f_nodes, grid))


# ----------------------------------------------------------------------- controllability


def controllability_gramian(
    A_grid: np.ndarray, B_grid: np.ndarray, period: float, *, substeps: int = 1
) -> np.ndarray:
    """Controllability Gramian over one period, W = int_0^T Phi(T,s) B B^T Phi(T,s)^T ds.

    Each interval contributes Phi_k W Phi_k^T + V_k, with Phi_k and V_k from the Van
    Loan block exponential of [[A, B B^T], [0, -A^T]] (V_k = E12 E11^T).

    Returns:
        W, symmetric positive semi-definite, shape (n, n).
    """
    A, B = _check_AB(A_grid, B_grid)
    n = A.shape[1]
    grid = _Grid(_check_period(period), A.shape[0], _check_substeps(substeps))
    a_nodes = grid.at_nodes(A)
    b_nodes = grid.at_nodes(B)
    m_nodes = np.zeros((*a_nodes.shape[:2], 2 * n, 2 * n))
    m_nodes[..., :n, :n] = a_nodes
    m_nodes[..., :n, n:] = b_nodes @ np.swapaxes(b_nodes, -1, -2)
    m_nodes[..., n:, n:] = -np.swapaxes(a_nodes, -1, -2)
    E = grid.transitions(m_nodes)
    phis = E[:, :n, :n]
    vs = E[:, :n, n:] @ np.swapaxes(phis, -1, -2)
    W = np.zeros((n, n))
    for phi, v in zip(phis, vs, strict=True):
        W = phi @ W @ phi.T + v
    return 0.5 * (W + W.T)


def controllability_rank(
    A_grid: np.ndarray,
    B_grid: np.ndarray,
    period: float,
    rtol: float = 1e-9,
    *,
    substeps: int = 1,
) -> tuple[int, np.ndarray]:
    """Rank of the one-period controllability Gramian and its singular values.

    The rank counts singular values above ``rtol`` times the largest one (0 if W = 0).
    A periodic system is controllable iff the Gramian over one period is nonsingular
    (the paper's controllability claims on (39): SPEC §4).

    Returns:
        (rank, singular values in descending order).
    """
    if not np.isfinite(rtol) or rtol <= 0.0:
        raise ValueError(f"rtol must be finite and positive, got {rtol!r}")
    sv = np.linalg.svd(controllability_gramian(A_grid, B_grid, period, substeps=substeps),
                       compute_uv=False)
    rank = int(np.count_nonzero(sv > rtol * sv[0])) if sv[0] > 0.0 else 0
    return rank, sv
