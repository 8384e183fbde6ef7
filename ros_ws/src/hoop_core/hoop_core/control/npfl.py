"""Noncollocated partial feedback linearization with the null-space projector (paper §III).

Given the terms of (1)-(2), the input u = M_p (P_h u_p + Q_h u_q) (10) with
u_p = -T_h^+ (c_r + M_r v_p) (14) makes qh_dd = v_p (15) whatever u_q is, since T_h Q_h = 0.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack


@dataclass(frozen=True)
class Projector:
    """T_h^+ (6), P_h (7) and Q_h = I_m - P_h (8) (SPEC §3 corrects I_3 to I_m)."""

    T_pinv: np.ndarray
    P_h: np.ndarray
    Q_h: np.ndarray


@functools.cache
def _identity(m: int) -> np.ndarray:
    """I_m, read-only (shared between calls)."""
    identity = np.eye(m)
    identity.setflags(write=False)
    return identity


def projector(T_h: np.ndarray) -> Projector:
    """Right pseudo-inverse T_h^+ (6) and projectors P_h (7), Q_h (8) of the 2 x m T_h.

    Raises ValueError if T_h is not of rank 2 (the system is not strongly coupled there).
    """
    (a, b), (c, d) = T_h.dot(T_h.T).tolist()
    det = a * d - b * c
    if not det > 1e-14 * (a * d + 1e-300):
        raise ValueError(f"T_h is rank deficient (det(T_h T_h^T) = {det:.3e}): no NPFL here")
    T_pinv = T_h.T.dot(np.array([[d / det, -b / det], [-c / det, a / det]]))  # (6)
    P_h = T_pinv.dot(T_h)  # (7)
    return Projector(T_pinv=T_pinv, P_h=P_h, Q_h=_identity(T_h.shape[1]) - P_h)  # (8)


def solve_spd(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A^{-1} B for a symmetric positive definite A (Cholesky)."""
    _, X, info = lapack.dposv(A, B)
    if info != 0:
        raise np.linalg.LinAlgError("matrix is not symmetric positive definite")
    return X


@dataclass(frozen=True)
class ReducedHoopDynamics:
    """M_r (12), c_r (13), and M_p^{-1} T_h^T, M_p^{-1} c_p for reuse."""

    M_r: np.ndarray
    c_r: np.ndarray
    Mp_inv_Th_T: np.ndarray
    Mp_inv_cp: np.ndarray


def reduce_hoop_dynamics(
    M_h: np.ndarray, c_h: np.ndarray, T_h: np.ndarray, M_p: np.ndarray, c_p: np.ndarray
) -> ReducedHoopDynamics:
    """Eliminate qp_dd from (1)-(2): M_r qh_dd + c_r = -T_h M_p^{-1} u (11)-(13)."""
    rhs = np.empty((c_p.size, 3))
    rhs[:, :2] = T_h.T
    rhs[:, 2] = c_p
    X = solve_spd(M_p, rhs)  # [M_p^{-1} T_h^T, M_p^{-1} c_p]
    T_X = T_h.dot(X)
    return ReducedHoopDynamics(
        M_r=M_h - T_X[:, :2], c_r=c_h - T_X[:, 2], Mp_inv_Th_T=X[:, :2], Mp_inv_cp=X[:, 2],
    )


def npfl_u_p(proj: Projector, reduced: ReducedHoopDynamics, v_p: np.ndarray) -> np.ndarray:
    """u_p = -T_h^+ (c_r + M_r v_p) (14), which gives qh_dd = v_p (15)."""
    return -proj.T_pinv.dot(reduced.c_r + reduced.M_r.dot(v_p))


def pole_input(
    M_p: np.ndarray, proj: Projector, u_p: np.ndarray, u_q: np.ndarray
) -> np.ndarray:
    """u = M_p (P_h u_p + Q_h u_q) (10) [N, N m]."""
    return M_p.dot(proj.P_h.dot(u_p) + proj.Q_h.dot(u_q))
