"""The periodic Riccati equation (45) and its two solvers.

Riccati equation (45), with S(t) = B Gamma^-1 B^T:

    R_dot + A^T R + R A + G - R S R = 0,   R(t + T) = R(t),

and R stabilizing: the closed loop A - B K, K = Gamma^-1 B^T R, has all Floquet
multipliers inside the unit circle. The control law is u = -K(t) x (44).

Two solvers (``solve_periodic_riccati``):

* ``"backward"``: the Riccati equation integrated backward in time from R(T) = R_T
  (default 0, the paper's boundary condition R(T_s) = 0), period after period, until
  R(0) repeats. One grid step is the exact Moebius map of the Hamiltonian transition
  Psi = [[P11, P12], [P21, P22]] (from t_{k+1} back to t_k):
  R_k = (P21 + P22 R_{k+1}) (P11 + P12 R_{k+1})^-1, since R = Y X^-1 for the
  Hamiltonian system d/dt [X; Y] = [[A, -S], [-G, -A^T]] [X; Y]. The iteration converges
  linearly, by the factor rho_cl^2 per period (rho_cl the largest closed-loop multiplier
  modulus).
* ``"newton"``: quasi-linearisation / Newton-Kleinman (Bittanti, Laub, Willems, "The
  Riccati Equation", p. 137). From a stabilizing periodic gain K_0, solve the periodic
  Lyapunov equation P_dot + F^T P + P F + G + K^T Gamma K = 0, F = A - B K, for its
  periodic solution and update K = Gamma^-1 B^T P, until P stops changing (quadratic
  convergence). The periodic solution is P(t_k) = Z_k + Phi(T, t_k)^T P_0 Phi(T, t_k)
  where Z is the backward sweep from P(T) = 0 and P_0 solves the discrete Lyapunov
  equation P_0 = Psi^T P_0 Psi + Z_0, Psi = Phi(T, 0) the closed-loop monodromy. The
  segment integrals come from Van Loan's block exponential of [[-F^T, Q], [0, F]].
  K_0 (unless given) comes from the backward method run to a loose tolerance
  (``warm_start_tol``), tightened by 10x until the gain is stabilizing; this works for
  unstable open loops, which is the case of the hoop pole (SPEC §7.2).

Gains between samples (inside the Newton iteration, in ``closed_loop_multipliers`` and
in ``PeriodicRiccatiSolution.K``) are the periodic cubic spline of the sampled K_grid.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.linalg import lapack, solve_discrete_lyapunov

from hoop_core.control.periodic_lqr.floquet import (
    _closed_loop_multipliers_nodes,
    _monodromy_nodes,
    _sorted_eigvals,
)
from hoop_core.control.periodic_lqr.grid import (
    _as_finite,
    _check_AB,
    _check_period,
    _check_substeps,
    _Grid,
    periodic_spline,
)

_METHODS = ("newton", "backward")


def _check_weight(W: np.ndarray, size: int, name: str) -> np.ndarray:
    """Validate a symmetric positive-definite weight of shape (size, size)."""
    arr = _as_finite(W, name, 2)
    if arr.shape != (size, size):
        raise ValueError(f"{name} must have shape ({size}, {size}), got {arr.shape}")
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=1e-12 * np.abs(arr).max()):
        raise ValueError(f"{name} must be symmetric")
    try:
        np.linalg.cholesky(arr)
    except np.linalg.LinAlgError:
        raise ValueError(f"{name} must be positive definite") from None
    return 0.5 * (arr + arr.T)


@dataclass(frozen=True)
class PeriodicRiccatiSolution:
    """Periodic stabilizing solution of R_dot + A^T R + R A + G - R B Gamma^-1 B^T R = 0 (45),
    with the gain of u = -K x (44).

    Attributes:
        times: grid times t_k = k period / N, shape (N,).
        period: the period T.
        R_grid: R(t_k), symmetric, shape (N, n, n).
        K_grid: gains K(t_k) = Gamma^-1 B(t_k)^T R(t_k), shape (N, m, n); u = -K x.
        method: "newton" or "backward".
        iterations: Newton iterations, or backward periods integrated.
        periodicity_residual: ||R(0) - R(T)||_F / ||R(0)||_F of the last period.
        riccati_residual: max over the grid of ||R_dot + A^T R + R A + G - R S R||_F
            / ||G||_F, with R_dot from the derivative of the periodic spline of R.
        closed_loop_multipliers: Floquet multipliers of A - B K (modulus descending).
        open_loop_multipliers: Floquet multipliers of A (modulus descending).
        warm_start_periods: backward periods used to get the Newton initial gain
            (0 for the backward method or a user-supplied K0_grid).
        update_history: per-iteration relative change of R(0) (backward) or of the
            Newton iterate max_k ||P_new - P_old||_F / max_k ||P_new||_F (inf when
            there is no previous iterate).
    """

    times: np.ndarray
    period: float
    R_grid: np.ndarray
    K_grid: np.ndarray
    method: str
    iterations: int
    periodicity_residual: float
    riccati_residual: float
    closed_loop_multipliers: np.ndarray
    open_loop_multipliers: np.ndarray
    warm_start_periods: int = 0
    update_history: tuple[float, ...] = ()

    @cached_property
    def _R_spline(self) -> CubicSpline:
        """Periodic spline of R_grid (built on first use)."""
        return periodic_spline(self.R_grid, self.period)

    @cached_property
    def _K_spline(self) -> CubicSpline:
        """Periodic spline of K_grid (built on first use)."""
        return periodic_spline(self.K_grid, self.period)

    def R(self, t: float | np.ndarray) -> np.ndarray:
        """R(t) from the periodic cubic spline, t wrapped modulo the period."""
        return self._R_spline(np.mod(t, self.period))

    def K(self, t: float | np.ndarray) -> np.ndarray:
        """Gain K(t) (u = -K x) from the periodic cubic spline, t wrapped modulo the period."""
        return self._K_spline(np.mod(t, self.period))

    def K_at_phase(self, phase: float | np.ndarray) -> np.ndarray:
        """Gain at phase t / period in [0, 1) (other values are wrapped modulo 1)."""
        return self.K(np.asarray(phase) * self.period)

    @property
    def is_stabilizing(self) -> bool:
        """True if all closed-loop multipliers are strictly inside the unit circle."""
        return bool(np.max(np.abs(self.closed_loop_multipliers)) < 1.0)


class _Problem:
    """A periodic LQR problem prepared for the solvers (system at the Magnus nodes)."""

    def __init__(
        self, A: np.ndarray, B: np.ndarray, G: np.ndarray, Gamma: np.ndarray, grid: _Grid
    ) -> None:
        self.A, self.B, self.G, self.Gamma, self.grid = A, B, G, Gamma, grid
        self.Gamma_inv = np.linalg.inv(Gamma)
        self.gib_grid = self.Gamma_inv @ np.swapaxes(B, -1, -2)  # Gamma^-1 B^T at t_k
        self.a_nodes, self.b_nodes = grid.at_nodes(A), grid.at_nodes(B)

    def gain(self, R_grid: np.ndarray) -> np.ndarray:
        """K = Gamma^-1 B^T R on the grid, shape (N, m, n)."""
        return self.gib_grid @ R_grid

    def rho(self, K_grid: np.ndarray) -> float:
        """Largest closed-loop multiplier modulus for the gain K_grid."""
        mult = _closed_loop_multipliers_nodes(self.a_nodes, self.b_nodes, K_grid, self.grid)
        return float(np.abs(mult[0]))

    def hamiltonian_transitions(self) -> np.ndarray:
        """Backward transitions Phi_H(t_k, t_{k+1}) of H = [[A, -S], [-G, -A^T]]."""
        a, b = self.a_nodes, self.b_nodes
        n = a.shape[-1]
        h_nodes = np.zeros((*a.shape[:2], 2 * n, 2 * n))
        h_nodes[..., :n, :n] = a
        h_nodes[..., :n, n:] = -(b @ self.Gamma_inv @ np.swapaxes(b, -1, -2))
        h_nodes[..., n:, :n] = -self.G
        h_nodes[..., n:, n:] = -np.swapaxes(a, -1, -2)
        return self.grid.transitions(h_nodes, backward=True)

    def riccati_residual(self, R: np.ndarray) -> float:
        """Max over the grid of ||R_dot + A^T R + R A + G - R S R||_F / ||G||_F."""
        RA = R @ self.A
        RB = R @ self.B
        res = (self.grid.derivative_at_knots(R) + np.swapaxes(RA, -1, -2) + RA + self.G
               - RB @ self.gib_grid @ R)
        return float(np.max(np.linalg.norm(res, axis=(1, 2))) / np.linalg.norm(self.G))


def _backward_sweeps(
    psi: np.ndarray,
    R_start: np.ndarray,
    tol: float,
    max_periods: int,
) -> tuple[np.ndarray, int, tuple[float, ...]]:
    """Integrate the Riccati equation backward, period after period, until R(0) repeats.

    ``psi`` holds the backward Hamiltonian transitions Phi_H(t_k, t_{k+1}), shape
    (N, 2n, 2n); one step is the Moebius map R_k = (P21 + P22 R) (P11 + P12 R)^-1.
    Returns the last period's R_grid, the number of periods and the history of relative
    changes of R(0).
    """
    N, two_n, _ = psi.shape
    n = two_n // 2
    # With XY = [P11; P21] + [P12; P22] R = [den; num], R_k^T solves den^T X = num^T.
    left_T = np.ascontiguousarray(np.swapaxes(psi[:, :, :n], -1, -2))
    right_T = np.ascontiguousarray(np.swapaxes(psi[:, :, n:], -1, -2))
    R_grid = np.empty((N, n, n))
    R = R_start  # R holds R_k^T below, which keeps R @ right_T = (P_right R_k)^T exact
    history: list[float] = []
    for period_count in range(1, max_periods + 1):
        R_end = R
        with np.errstate(over="ignore", invalid="ignore"):  # divergence is checked below
            for k in range(N - 1, -1, -1):
                XY_T = left_T[k] + R @ right_T[k]  # (n, 2n) = [den^T, num^T]
                _, _, R, info = lapack.dgesv(XY_T[:, :n], XY_T[:, n:])
                if info != 0:
                    raise RuntimeError("backward Riccati integration hit a singular step")
                R_grid[k] = R
            size = np.linalg.norm(R)
            change = float(np.linalg.norm(R - R_end) / max(size, np.finfo(float).tiny))
        if not np.isfinite(size * change):
            raise RuntimeError("backward Riccati integration diverged (not stabilizable?)")
        history.append(change)
        if change < tol:
            return 0.5 * (R_grid + np.swapaxes(R_grid, -1, -2)), period_count, tuple(history)
    raise RuntimeError(
        f"backward Riccati integration did not converge in {max_periods} periods "
        f"(last relative change {history[-1]:.3e}); is (A, B) stabilizable?"
    )


def _periodic_lyapunov(
    f_nodes: np.ndarray, q_nodes: np.ndarray, grid: _Grid
) -> tuple[np.ndarray, float]:
    """Periodic solution of P_dot + F^T P + P F + Q = 0 on the grid.

    Returns P_grid (N, n, n) and the periodicity residual ||P(0) - P(T)||_F / ||P(0)||_F.
    Raises RuntimeError if x_dot = F x is not asymptotically stable.
    """
    n = f_nodes.shape[-1]
    m_nodes = np.zeros((*f_nodes.shape[:2], 2 * n, 2 * n))
    m_nodes[..., :n, :n] = -np.swapaxes(f_nodes, -1, -2)
    m_nodes[..., :n, n:] = q_nodes
    m_nodes[..., n:, n:] = f_nodes
    E = grid.transitions(m_nodes)
    phis = E[:, n:, n:]  # Phi(t_{k+1}, t_k)
    vs = np.swapaxes(phis, -1, -2) @ E[:, :n, n:]  # int Phi(s, t_k)^T Q Phi(s, t_k) ds
    N = grid.n_samples
    Z = np.empty((N, n, n))  # backward sweep from P(T) = 0
    to_end = np.empty((N, n, n))  # Phi(T, t_k)
    z, t_end = np.zeros((n, n)), np.eye(n)
    for k in range(N - 1, -1, -1):
        z = phis[k].T @ z @ phis[k] + vs[k]
        t_end = t_end @ phis[k]
        Z[k], to_end[k] = z, t_end
    rho = float(np.max(np.abs(np.linalg.eigvals(t_end))))
    if rho >= 1.0:
        raise RuntimeError(f"Newton iterate lost stability (closed-loop rho = {rho:.4g})")
    P0 = solve_discrete_lyapunov(t_end.T, Z[0])
    P = Z + np.swapaxes(to_end, -1, -2) @ P0 @ to_end
    P = 0.5 * (P + np.swapaxes(P, -1, -2))
    return P, float(np.linalg.norm(P[0] - P0) / np.linalg.norm(P[0]))


def _warm_start(
    prob: _Problem, R_T: np.ndarray, warm_tol: float, tol: float, max_periods: int
) -> tuple[np.ndarray, np.ndarray, int]:
    """Stabilizing initial gain for Newton from backward periods.

    Runs the backward method to ``warm_tol`` and, while the gain is not stabilizing,
    continues with a 10x tighter tolerance (down to ``tol``). Returns the gain, the
    backward R_grid and the number of periods.
    """
    psi = prob.hamiltonian_transitions()
    warm = max(warm_tol, tol)
    try:
        R, periods, _ = _backward_sweeps(psi, R_T, warm, max_periods)
        K = prob.gain(R)
        while prob.rho(K) >= 1.0:
            if warm <= tol or periods >= max_periods:
                raise RuntimeError("no stabilizing gain found")
            warm = max(warm / 10.0, tol)
            R, more, _ = _backward_sweeps(psi, R[0], warm, max_periods - periods)
            periods += more
            K = prob.gain(R)
    except RuntimeError as exc:
        raise RuntimeError(f"Newton warm start failed: {exc}") from exc
    return K, R, periods


def _newton(
    prob: _Problem, K: np.ndarray, P_prev: np.ndarray | None, tol: float, max_iter: int
) -> tuple[np.ndarray, int, float, tuple[float, ...]]:
    """Newton-Kleinman iteration from the stabilizing gain K (N, m, n).

    Returns P_grid, the number of iterations, the periodicity residual of the last
    Lyapunov solution and the history of relative updates.
    """
    grid = prob.grid
    history: list[float] = []
    for iteration in range(1, max_iter + 1):
        k_nodes = grid.at_nodes(K)
        f_nodes = prob.a_nodes - prob.b_nodes @ k_nodes
        q_nodes = prob.G + np.swapaxes(k_nodes, -1, -2) @ prob.Gamma @ k_nodes
        P, periodicity = _periodic_lyapunov(f_nodes, q_nodes, grid)
        K = prob.gain(P)
        change = np.inf
        if P_prev is not None:
            change = float(np.max(np.linalg.norm(P - P_prev, axis=(1, 2)))
                           / np.max(np.linalg.norm(P, axis=(1, 2))))
        history.append(change)
        if change < tol:
            return P, iteration, periodicity, tuple(history)
        P_prev = P
    raise RuntimeError(
        f"Newton iteration did not converge in {max_iter} iterations "
        f"(last relative update {history[-1]:.3e})"
    )


def solve_periodic_riccati(
    A_grid: np.ndarray,
    B_grid: np.ndarray,
    G: np.ndarray,
    Gamma: np.ndarray,
    period: float,
    method: str = "newton",
    *,
    tol: float = 1e-10,
    max_iter: int = 30,
    max_periods: int = 5000,
    R_T: np.ndarray | None = None,
    K0_grid: np.ndarray | None = None,
    warm_start_tol: float = 1e-3,
    substeps: int = 1,
) -> PeriodicRiccatiSolution:
    """Periodic stabilizing solution of the periodic Riccati equation (45).

    Args:
        A_grid: A(t_k), shape (N, n, n), t_k = k period / N.
        B_grid: B(t_k), shape (N, n, m).
        G: state weight, symmetric positive definite (n, n).
        Gamma: input weight, symmetric positive definite (m, m).
        period: the period T > 0.
        method: "newton" (Newton-Kleinman, default) or "backward".
        tol: stopping tolerance on the relative change of R(0) per period (backward) or
            of the Newton iterate.
        max_iter: maximum Newton iterations.
        max_periods: maximum backward periods (also bounds the Newton warm start).
        R_T: terminal value of the backward integration (also of the Newton warm
            start), symmetric positive semi-definite (default zeros, the paper's
            R(T_s) = 0).
        K0_grid: stabilizing initial gain for Newton, shape (N, m, n). If None, the
            backward method is run to ``warm_start_tol`` (tightened until stabilizing).
        warm_start_tol: tolerance of the backward warm start of Newton.
        substeps: Magnus steps per grid interval.

    Returns:
        A ``PeriodicRiccatiSolution``.

    Raises:
        ValueError: bad shapes, non-finite data, weights not symmetric positive
            definite, unknown method, bad options or a non-stabilizing K0_grid.
        RuntimeError: no convergence (typically (A, B) not stabilizable).
    """
    A, B = _check_AB(A_grid, B_grid)
    N, n, m = B.shape
    T = _check_period(period)
    G = _check_weight(G, n, "G")
    Gamma = _check_weight(Gamma, m, "Gamma")
    if method not in _METHODS:
        raise ValueError(f"method must be one of {_METHODS}, got {method!r}")
    for name, value in (("tol", tol), ("warm_start_tol", warm_start_tol)):
        if not np.isfinite(value) or value <= 0.0:
            raise ValueError(f"{name} must be finite and positive, got {value!r}")
    for name, value in (("max_iter", max_iter), ("max_periods", max_periods)):
        if int(value) != value or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    if R_T is None:
        R_T = np.zeros((n, n))
    else:
        R_T = _as_finite(R_T, "R_T", 2)
        if R_T.shape != (n, n) or not np.allclose(R_T, R_T.T, rtol=1e-12, atol=1e-12):
            raise ValueError(f"R_T must be symmetric of shape ({n}, {n})")
        if np.linalg.eigvalsh(R_T)[0] < -1e-12 * max(1.0, np.abs(R_T).max()):
            raise ValueError("R_T must be positive semi-definite")
    if K0_grid is not None:
        K0_grid = _as_finite(K0_grid, "K0_grid", 3)
        if K0_grid.shape != (N, m, n):
            raise ValueError(f"K0_grid must have shape {(N, m, n)}, got {K0_grid.shape}")
    prob = _Problem(A, B, G, Gamma, _Grid(T, N, _check_substeps(substeps)))

    warm_periods = 0
    if method == "backward":
        R, iterations, history = _backward_sweeps(
            prob.hamiltonian_transitions(), R_T, tol, max_periods
        )
        periodicity = history[-1]
    else:
        if K0_grid is None:
            K0_grid, R_warm, warm_periods = _warm_start(prob, R_T, warm_start_tol, tol,
                                                        max_periods)
        elif prob.rho(K0_grid) >= 1.0:
            raise ValueError("K0_grid is not stabilizing")
        else:
            R_warm = None
        R, iterations, periodicity, history = _newton(prob, K0_grid, R_warm, tol, max_iter)
    K_grid = prob.gain(R)
    return PeriodicRiccatiSolution(
        times=prob.grid.times,
        period=T,
        R_grid=R,
        K_grid=K_grid,
        method=method,
        iterations=iterations,
        periodicity_residual=periodicity,
        riccati_residual=prob.riccati_residual(R),
        closed_loop_multipliers=_closed_loop_multipliers_nodes(
            prob.a_nodes, prob.b_nodes, K_grid, prob.grid
        ),
        open_loop_multipliers=_sorted_eigvals(_monodromy_nodes(prob.a_nodes, prob.grid)),
        warm_start_periods=warm_periods,
        update_history=history,
    )
