"""The sample grid of one period: input checks, periodic cubic spline, Magnus transitions.

A(t) and B(t) are given sampled on the uniform grid t_k = k T / N, k = 0..N-1, of one
period T (``A_grid`` of shape (N, n, n), ``B_grid`` of shape (N, n, m); sample N would
equal sample 0 and is not passed). Between samples they are interpolated by a periodic
cubic spline (``scipy.interpolate.CubicSpline`` with ``bc_type="periodic"`` through the
N + 1 knots t_0..t_N, sample 0 repeated at t_N = T). The spline is C2 and periodic; its
interpolation error is O((T / N)^4).

Every linear matrix ODE Z_dot = M(t) Z (state transition, Van Loan blocks for Lyapunov
and Gramian integrals, Hamiltonian system of the Riccati equation) is integrated with the
fourth-order Magnus method: each grid interval is cut into ``substeps`` steps of length
h = T / (N substeps), M is evaluated (from the splines) at the two Gauss-Legendre nodes
of each step, and

    Z(t + h) = expm(h / 2 (M1 + M2) + sqrt(3) / 12 h^2 [M2, M1]) Z(t).

All exponentials are computed at once (``expm._expm``), and the spline values at the
nodes come from an FFT of the samples, so the Python loops only multiply small matrices.
The method is exact for constant M, stable for stiff (strongly damped) closed loops, and
keeps the Hamiltonian flow symplectic.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from hoop_core.control.periodic_lqr.expm import _expm

_GAUSS_NODES = np.array([0.5 - np.sqrt(3.0) / 6.0, 0.5 + np.sqrt(3.0) / 6.0])
_MAGNUS_C = np.sqrt(3.0) / 12.0
_MIN_SAMPLES = 4


# --------------------------------------------------------------------------- validation


def _as_finite(x: np.ndarray, name: str, ndim: int) -> np.ndarray:
    """Return ``x`` as a float array of dimension ``ndim``, all entries finite."""
    arr = np.asarray(x, dtype=float)
    if arr.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimensions, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains non-finite values")
    return arr


def _check_period(period: float) -> float:
    """Return the period as a float; it must be finite and positive."""
    p = float(period)
    if not np.isfinite(p) or p <= 0.0:
        raise ValueError(f"period must be finite and positive, got {period!r}")
    return p


def _check_A(A_grid: np.ndarray) -> np.ndarray:
    """Validate A samples of shape (N, n, n)."""
    A = _as_finite(A_grid, "A_grid", 3)
    N, n, n2 = A.shape
    if n != n2 or n == 0:
        raise ValueError(f"A_grid must have shape (N, n, n), got {A.shape}")
    if N < _MIN_SAMPLES:
        raise ValueError(f"need at least {_MIN_SAMPLES} samples per period, got {N}")
    return A


def _check_AB(A_grid: np.ndarray, B_grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validate A (N, n, n) and B (N, n, m) samples on the same grid."""
    A = _check_A(A_grid)
    B = _as_finite(B_grid, "B_grid", 3)
    if B.shape[:2] != A.shape[:2] or B.shape[2] == 0:
        raise ValueError(
            f"B_grid must have shape (N, n, m) = ({A.shape[0]}, {A.shape[1]}, m), got {B.shape}"
        )
    return A, B


def _check_substeps(substeps: int) -> int:
    """Validate the number of Magnus steps per grid interval."""
    if int(substeps) != substeps or substeps < 1:
        raise ValueError(f"substeps must be a positive integer, got {substeps!r}")
    return int(substeps)


# ------------------------------------------------------------------ grid and integrator


def periodic_spline(samples: np.ndarray, period: float) -> CubicSpline:
    """Periodic cubic spline through samples at t_k = k period / N (axis 0 is k).

    The spline passes through the N + 1 knots t_0..t_N with sample 0 repeated at
    t_N = period, and extrapolates periodically (any real t is accepted).
    """
    y = np.asarray(samples, dtype=float)
    knots = np.linspace(0.0, period, y.shape[0] + 1)
    return CubicSpline(knots, np.concatenate([y, y[:1]]), axis=0, bc_type="periodic")


class _Grid:
    """Uniform sample grid of one period, its Magnus steps and spline evaluation.

    The periodic cubic spline is evaluated without scipy (same spline as
    ``periodic_spline``): on interval k with local coordinate u in [0, 1],
    S = (1-u) y_k + u y_{k+1} + ((1-u)^3 - (1-u)) m_k + (u^3 - u) m_{k+1}, where
    m = h^2 S'' / 6 solves the circulant system m_{k-1} + 4 m_k + m_{k+1} = y_{k+1} - 2 y_k
    + y_{k-1}, diagonalised by the FFT.
    """

    def __init__(self, period: float, n_samples: int, substeps: int) -> None:
        self.period = period
        self.n_samples = n_samples
        self.substeps = substeps
        self.times = np.arange(n_samples) * (period / n_samples)
        self.h = period / (n_samples * substeps)
        cos = np.cos(2.0 * np.pi * np.arange(n_samples // 2 + 1) / n_samples)
        self._m_multiplier = (2.0 * cos - 2.0) / (4.0 + 2.0 * cos)
        # Local coordinates of the Gauss nodes of all sub-steps of one interval, (2 s,).
        u = ((np.arange(substeps)[:, None] + _GAUSS_NODES[None, :]) / substeps).ravel()
        v = 1.0 - u
        self._node_coeffs = tuple(c[None, :, None] for c in (v, u, v**3 - v, u**3 - u))

    def _curvatures(self, flat: np.ndarray) -> np.ndarray:
        """Scaled second derivatives m = h^2 S'' / 6 at the knots, for samples (N, p)."""
        spectrum = np.fft.rfft(flat, axis=0) * self._m_multiplier[:, None]
        return np.fft.irfft(spectrum, n=self.n_samples, axis=0)

    def at_nodes(self, samples: np.ndarray) -> np.ndarray:
        """Periodic spline of ``samples`` (N, ...) at the Gauss nodes, shape (N s, 2, ...)."""
        y = samples.reshape(self.n_samples, -1)
        m = self._curvatures(y)
        c0, c1, c2, c3 = self._node_coeffs
        out = (c0 * y[:, None] + c1 * np.roll(y, -1, axis=0)[:, None]
               + c2 * m[:, None] + c3 * np.roll(m, -1, axis=0)[:, None])
        return out.reshape((self.n_samples * self.substeps, 2, *samples.shape[1:]))

    def derivative_at_knots(self, samples: np.ndarray) -> np.ndarray:
        """Time derivative of the periodic spline of ``samples`` (N, ...) at the knots t_k."""
        y = samples.reshape(self.n_samples, -1)
        m = self._curvatures(y)
        dy = np.roll(y, -1, axis=0) - y - 2.0 * m - np.roll(m, -1, axis=0)
        return (dy * (self.n_samples / self.period)).reshape(samples.shape)

    def transitions(self, m_nodes: np.ndarray, backward: bool = False) -> np.ndarray:
        """Magnus transition matrices of Z_dot = M Z over every grid interval.

        ``m_nodes`` holds M at the Gauss nodes, shape (N s, 2, d, d). Returns
        Phi(t_{k+1}, t_k) (or Phi(t_k, t_{k+1}) if ``backward``), shape (N, d, d).
        """
        m1, m2 = m_nodes[:, 0], m_nodes[:, 1]
        omega = (0.5 * self.h) * (m1 + m2) + (_MAGNUS_C * self.h**2) * (m2 @ m1 - m1 @ m2)
        d = omega.shape[-1]
        steps = _expm(-omega if backward else omega).reshape(self.n_samples, self.substeps, d, d)
        out = steps[:, 0]
        for j in range(1, self.substeps):
            out = out @ steps[:, j] if backward else steps[:, j] @ out
        return out
