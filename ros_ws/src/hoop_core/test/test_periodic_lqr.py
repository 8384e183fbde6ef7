"""Tests of hoop_core.control.periodic_lqr (periodic LQR toolkit)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.integrate import quad_vec
from scipy.linalg import expm, solve_continuous_are

from hoop_core.control.periodic_lqr import (
    _expm,
    _Grid,
    closed_loop_multipliers,
    controllability_gramian,
    controllability_rank,
    floquet_multipliers,
    monodromy,
    periodic_spline,
    solve_periodic_riccati,
)

METHODS = ("newton", "backward")


# ------------------------------------------------------------------------- test systems


def lti_system(N: int = 32):
    """Constant A (one unstable eigenvalue), B; samples, weights, period and the CARE."""
    A = np.array([[0.2, 1.0, 0.0, 0.0],
                  [-1.0, 0.1, 0.5, 0.0],
                  [0.0, 0.0, -0.3, 2.0],
                  [0.3, 0.0, -2.0, -0.1]])
    B = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.2, 1.0]])
    G = np.diag([2.0, 1.0, 3.0, 0.5])
    Gamma = np.array([[1.0, 0.2], [0.2, 0.5]])
    return np.tile(A, (N, 1, 1)), np.tile(B, (N, 1, 1)), G, Gamma, 1.7, A, B


def mathieu_system(N: int = 200, masses: int = 2, forces: int = 1):
    """A chain of coupled Mathieu oscillators in principal resonance (unstable).

    The first ``forces`` masses are driven, with periodically modulated input gains.
    """
    period = np.pi
    t = np.arange(N) * period / N
    n = 2 * masses
    A = np.zeros((N, n, n))
    A[:, :masses, masses:] = np.eye(masses)
    coupling = 0.3 * (np.eye(masses, k=1) + np.eye(masses, k=-1) - 2.0 * np.eye(masses))
    A[:, masses:, :masses] = coupling - (1.0 + 0.8 * np.cos(2.0 * t))[:, None, None] * np.eye(
        masses
    )
    A[:, masses:, masses:] = -0.02 * np.eye(masses)
    B = np.zeros((N, n, forces))
    for j in range(forces):
        B[:, masses + j, j] = 1.0 + 0.5 * np.sin(2.0 * t + j)
    return A, B, np.eye(n), np.eye(forces), period


def rotating_system(N: int):
    """A(t) = Omega + Rot(t) C Rot(t)^T with Rot = expm(Omega t): Phi(T, 0) = expm(C T)."""
    period = 2.0 * np.pi
    J = np.array([[0.0, -1.0], [1.0, 0.0]])
    Omega = np.zeros((4, 4))
    Omega[:2, :2], Omega[2:, 2:] = J, 2.0 * J
    C = np.array([[0.1, 1.0, 0.0, 0.2],
                  [-1.0, -0.2, 0.3, 0.0],
                  [0.0, 0.1, -0.3, 2.0],
                  [0.2, 0.0, -2.0, 0.05]])
    t = np.arange(N) * period / N
    rots = np.zeros((N, 4, 4))  # expm(Omega t): rotations by t and by 2 t
    for block, rate in ((slice(0, 2), 1.0), (slice(2, 4), 2.0)):
        c, s = np.cos(rate * t), np.sin(rate * t)
        rots[:, block, block] = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    assert np.allclose(rots[5], expm(Omega * t[5]))
    A = Omega + rots @ C @ np.swapaxes(rots, 1, 2)
    return A, period, expm(C * period)


def decoupled(A_grid: np.ndarray, period: float) -> np.ndarray:
    """The Mathieu system without coupling: the second (unstable) oscillator has no input."""
    N = A_grid.shape[0]
    A_dec = A_grid.copy()
    excitation = 1.0 + 0.8 * np.cos(2.0 * np.arange(N) * period / N)
    A_dec[:, 2:, :2] = -excitation[:, None, None] * np.eye(2)
    return A_dec


@pytest.fixture(scope="module")
def mathieu_solutions():
    """Both solutions of the Mathieu problem (computed once)."""
    A, B, G, Gamma, T = mathieu_system()
    return {m: solve_periodic_riccati(A, B, G, Gamma, T, method=m) for m in METHODS}


def rel(a: np.ndarray, b: np.ndarray) -> float:
    """Max-abs relative difference of a to the reference b."""
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


# ------------------------------------------------------------------- building blocks


def test_batched_expm_matches_scipy():
    rng = np.random.default_rng(1)
    for scale in (1e-4, 0.3, 3.0, 40.0):
        M = scale * rng.standard_normal((20, 6, 6))
        assert rel(_expm(M), expm(M)) < 1e-12


def test_grid_spline_matches_scipy_periodic_spline():
    rng = np.random.default_rng(2)
    N, T = 37, 2.3
    samples = rng.standard_normal((N, 3, 2))
    ref = periodic_spline(samples, T)
    for substeps in (1, 3):
        grid = _Grid(T, N, substeps)
        nodes = (np.arange(N * substeps)[:, None] + np.array([0.2113248654, 0.7886751346])) * (
            T / (N * substeps)
        )
        assert np.allclose(grid.at_nodes(samples), ref(nodes), rtol=0, atol=1e-9)
    assert np.allclose(grid.derivative_at_knots(samples), ref(grid.times, 1), atol=1e-12)
    assert np.allclose(ref(grid.times), samples, atol=1e-14)


# ----------------------------------------------------------------------- (c) monodromy


def test_monodromy_constant_A_is_expm():
    A_grid, _, _, _, T, A, _ = lti_system(N=16)
    assert rel(monodromy(A_grid, T), expm(A * T)) < 1e-13
    mult = floquet_multipliers(A_grid, T)
    assert np.all(np.diff(np.abs(mult)) <= 0.0)
    ref = np.linalg.eigvals(expm(A * T))
    assert np.allclose(np.sort_complex(mult), np.sort_complex(ref), atol=1e-12)


def test_monodromy_rotating_frame_closed_form_fourth_order():
    errors = []
    for N in (100, 200):
        A_grid, T, ref = rotating_system(N)
        errors.append(rel(monodromy(A_grid, T), ref))
    assert errors[1] < 1e-7
    # Fourth order: halving the step divides the error by about 16.
    assert 12.0 < errors[0] / errors[1] < 20.0
    # Sub-steps only remove the (smaller) integration error, not the spline error.
    A_grid, T, ref = rotating_system(200)
    assert rel(monodromy(A_grid, T, substeps=4), monodromy(A_grid, T)) < 0.5 * errors[1]


# --------------------------------------------------------------------- (d) controllability


def test_gramian_constant_system_matches_quadrature():
    A_grid, B_grid, _, _, T, A, B = lti_system(N=16)
    ref, _ = quad_vec(lambda s: expm(A * (T - s)) @ B @ B.T @ expm(A.T * (T - s)), 0.0, T,
                      epsabs=1e-13, epsrel=1e-13)
    W = controllability_gramian(A_grid, B_grid, T)
    assert rel(W, ref) < 1e-10
    assert np.allclose(W, W.T, atol=0.0)


def test_gramian_rotating_input_is_controllable_only_through_time_variation():
    N, T = 200, 2.0 * np.pi
    t = np.arange(N) * T / N
    A_grid = np.zeros((N, 2, 2))
    B_rot = np.stack([np.cos(t), np.sin(t)], axis=1)[:, :, None]
    W = controllability_gramian(A_grid, B_rot, T)
    assert rel(W, np.pi * np.eye(2)) < 1e-8  # int_0^2pi b b^T = pi I
    assert controllability_rank(A_grid, B_rot, T)[0] == 2
    B_fixed = np.tile(np.array([[1.0], [0.0]]), (N, 1, 1))
    assert controllability_rank(A_grid, B_fixed, T)[0] == 1


def test_controllability_rank_detects_uncontrollable_mode():
    A_grid, B_grid, _, _, T = mathieu_system()
    # Controllable: the force reaches the second oscillator through the coupling.
    rank, sv = controllability_rank(A_grid, B_grid, T)
    assert rank == 4 and np.all(np.diff(sv) <= 0.0)
    assert controllability_rank(A_grid, 1e-6 * B_grid, T)[0] == 4  # rank is scale-free
    # Decoupled oscillators: the second one has no input.
    rank, sv = controllability_rank(decoupled(A_grid, T), B_grid, T)
    assert rank == 2 and sv[2] < 1e-12 * sv[0]


# ------------------------------------------------------------------- (a) time-invariant


@pytest.mark.parametrize("method", METHODS)
def test_time_invariant_matches_care(method):
    A_grid, B_grid, G, Gamma, T, A, B = lti_system()
    assert np.abs(floquet_multipliers(A_grid, T)[0]) > 1.0  # open loop unstable
    sol = solve_periodic_riccati(A_grid, B_grid, G, Gamma, T, method=method)
    R_care = solve_continuous_are(A, B, G, Gamma)
    K_care = np.linalg.solve(Gamma, B.T @ R_care)
    assert rel(sol.R_grid, np.broadcast_to(R_care, sol.R_grid.shape)) < 1e-7
    assert rel(sol.K_grid, np.broadcast_to(K_care, sol.K_grid.shape)) < 1e-7
    assert rel(sol.R(0.123), R_care) < 1e-7
    assert sol.riccati_residual < 1e-8
    ref = np.linalg.eigvals(expm((A - B @ K_care) * T))
    assert np.allclose(np.sort_complex(sol.closed_loop_multipliers), np.sort_complex(ref),
                       atol=1e-8)
    assert sol.is_stabilizing and sol.method == method


# ------------------------------------------------------------------- (b) Mathieu system


def test_mathieu_methods_agree_and_stabilize(mathieu_solutions):
    newton, backward = mathieu_solutions["newton"], mathieu_solutions["backward"]
    assert rel(newton.R_grid, backward.R_grid) < 1e-6
    assert rel(newton.K_grid, backward.K_grid) < 1e-6
    for sol in (newton, backward):
        assert np.max(np.abs(sol.open_loop_multipliers)) > 1.2
        assert np.max(np.abs(sol.closed_loop_multipliers)) < 0.9
        assert sol.is_stabilizing
        assert sol.riccati_residual < 1e-5
        assert sol.periodicity_residual < 1e-9
        assert np.allclose(sol.R_grid, np.swapaxes(sol.R_grid, 1, 2), atol=0.0)
        assert np.all(np.linalg.eigvalsh(sol.R_grid) > 0.0)  # G > 0 gives R > 0
    assert backward.iterations > 5 and backward.warm_start_periods == 0
    assert newton.iterations <= 5 and newton.warm_start_periods > 0


def test_riccati_residual_detects_a_wrong_solution(mathieu_solutions):
    A, B, G, Gamma, T = mathieu_system()
    sol = solve_periodic_riccati(A, B, G, 2.0 * Gamma, T)  # another weight, another R
    assert rel(sol.R_grid, mathieu_solutions["newton"].R_grid) > 1e-2
    assert sol.riccati_residual < 1e-5


def test_newton_converges_quadratically():
    A, B, G, Gamma, T = mathieu_system()
    sol = solve_periodic_riccati(A, B, G, Gamma, T, warm_start_tol=0.5)
    updates = sol.update_history
    assert len(updates) == sol.iterations >= 4 and updates[-1] < 1e-10
    for prev, nxt in itertools.pairwise(updates):
        if prev < 0.1:
            assert nxt <= max(10.0 * prev**2, 1e-12)


def test_newton_from_given_stabilizing_gain(mathieu_solutions):
    A, B, G, Gamma, T = mathieu_system()
    K0 = 1.3 * mathieu_solutions["backward"].K_grid  # stabilizing but not optimal
    assert np.max(np.abs(closed_loop_multipliers(A, B, K0, T))) < 1.0
    sol = solve_periodic_riccati(A, B, G, Gamma, T, K0_grid=K0)
    assert sol.warm_start_periods == 0 and sol.update_history[0] == np.inf
    assert rel(sol.R_grid, mathieu_solutions["newton"].R_grid) < 1e-8


def test_substeps_refine_the_integration(mathieu_solutions):
    A, B, G, Gamma, T = mathieu_system()
    fine = solve_periodic_riccati(A, B, G, Gamma, T, substeps=3)
    assert rel(fine.R_grid, mathieu_solutions["newton"].R_grid) < 1e-7


def test_backward_with_terminal_value(mathieu_solutions):
    A, B, G, Gamma, T = mathieu_system()
    sol = solve_periodic_riccati(A, B, G, Gamma, T, method="backward", R_T=10.0 * np.eye(4))
    assert rel(sol.R_grid, mathieu_solutions["backward"].R_grid) < 1e-8


@pytest.mark.parametrize("method", METHODS)
def test_solves_n8_m4_n200(method):
    """The size of the pole's design (8 states, 4 inputs, a 200-point grid) is solved and
    stabilizing (its time is a benchmark figure: bench/bench_periodic_lqr.py)."""
    A, B, G, Gamma, T = mathieu_system(N=200, masses=4, forces=4)
    sol = solve_periodic_riccati(A, B, G, Gamma, T, method=method)
    assert sol.is_stabilizing


# -------------------------------------------------------------- closed-loop multipliers


def test_closed_loop_multipliers_zero_gain_and_lti_gain():
    A_grid, B_grid, _, _, T = mathieu_system()
    zero = np.zeros((A_grid.shape[0], 1, 4))
    assert np.allclose(closed_loop_multipliers(A_grid, B_grid, zero, T),
                       floquet_multipliers(A_grid, T), atol=1e-13)
    A_grid, B_grid, G, Gamma, T, A, B = lti_system(N=16)
    K = np.linalg.solve(Gamma, B.T @ solve_continuous_are(A, B, G, Gamma))
    mult = closed_loop_multipliers(A_grid, B_grid, np.tile(K, (16, 1, 1)), T)
    ref = np.linalg.eigvals(expm((A - B @ K) * T))
    assert np.allclose(np.sort_complex(mult), np.sort_complex(ref), atol=1e-12)


# ------------------------------------------------------------------ solution interface


def test_solution_interpolation_and_phase(mathieu_solutions):
    sol = mathieu_solutions["newton"]
    T = sol.period
    assert np.allclose(sol.R(sol.times), sol.R_grid, atol=1e-12)
    assert np.allclose(sol.K(sol.times[7]), sol.K_grid[7], atol=1e-12)
    assert np.allclose(sol.R(0.4 + 3.0 * T), sol.R(0.4), atol=1e-10)
    assert np.allclose(sol.K(-0.4), sol.K(T - 0.4), atol=1e-10)
    assert np.allclose(sol.K_at_phase(0.25), sol.K(0.25 * T), atol=1e-14)
    assert np.allclose(sol.K_at_phase(1.25), sol.K_at_phase(0.25), atol=1e-12)
    assert sol.K(np.array([0.1, 0.2])).shape == (2, 1, 4)
    # Between samples the interpolated gain is close to Gamma^-1 B(t)^T R(t).
    t = 0.5 * (sol.times[3] + sol.times[4])
    b = 1.0 + 0.5 * np.sin(2.0 * t)
    assert np.allclose(sol.K(t), b * sol.R(t)[2:3, :], rtol=1e-6, atol=1e-9)


# ------------------------------------------------------------------- failures, (e) inputs


@pytest.mark.parametrize("method", METHODS)
def test_not_stabilizable_raises(method):
    A_grid, B_grid, G, Gamma, T = mathieu_system(N=40)
    A_dec = decoupled(A_grid, T)
    second = A_dec[:, [1, 3]][:, :, [1, 3]]  # position and velocity of oscillator 2
    assert np.abs(floquet_multipliers(second, T)[0]) > 1.0
    with pytest.raises(RuntimeError):
        solve_periodic_riccati(A_dec, B_grid, G, Gamma, T, method=method, max_periods=60)


def test_non_stabilizing_initial_gain_rejected():
    A, B, G, Gamma, T = mathieu_system(N=40)
    with pytest.raises(ValueError, match="not stabilizing"):
        solve_periodic_riccati(A, B, G, Gamma, T, K0_grid=np.zeros((40, 1, 4)))


def _bad_calls():
    """(callable, message regex) pairs that must raise ValueError."""
    A, B, G, Gamma, T = mathieu_system(N=20)
    nan_A = A.copy()
    nan_A[3, 1, 1] = np.nan
    solve = solve_periodic_riccati
    return [
        (lambda: monodromy(A[0], T), "dimensions"),
        (lambda: monodromy(A[:, :, :3], T), "shape"),
        (lambda: monodromy(A[:3], T), "at least"),
        (lambda: monodromy(nan_A, T), "non-finite"),
        (lambda: monodromy(A, 0.0), "period"),
        (lambda: monodromy(A, np.inf), "period"),
        (lambda: monodromy(A, T, substeps=0), "substeps"),
        (lambda: floquet_multipliers(A, -1.0), "period"),
        (lambda: controllability_gramian(A, B[:10], T), "B_grid"),
        (lambda: controllability_gramian(A, B[:, :3], T), "B_grid"),
        (lambda: controllability_rank(A, B, T, rtol=0.0), "rtol"),
        (lambda: closed_loop_multipliers(A, B, np.zeros((20, 4, 1)), T), "K_grid"),
        (lambda: solve(A, B, np.eye(3), Gamma, T), "G must have shape"),
        (lambda: solve(A, B, -np.eye(4), Gamma, T), "positive definite"),
        (lambda: solve(A, B, np.diag([1.0, 1.0, 1.0, 0.0]), Gamma, T), "positive definite"),
        (lambda: solve(A, B, np.triu(np.ones((4, 4))), Gamma, T), "symmetric"),
        (lambda: solve(A, B, G, np.zeros((1, 1)), T), "Gamma must be positive definite"),
        (lambda: solve(A, B, G, Gamma, T, method="euler"), "method"),
        (lambda: solve(A, B, G, Gamma, T, tol=0.0), "tol"),
        (lambda: solve(A, B, G, Gamma, T, max_iter=0), "max_iter"),
        (lambda: solve(A, B, G, Gamma, T, max_periods=2.5), "max_periods"),
        (lambda: solve(A, B, G, Gamma, T, R_T=np.triu(np.ones((4, 4)))), "R_T"),
        (lambda: solve(A, B, G, Gamma, T, R_T=-np.eye(4)), "semi-definite"),
        (lambda: solve(A, B, G, Gamma, T, K0_grid=np.zeros((20, 4, 1))), "K0_grid"),
    ]


@pytest.mark.parametrize("index", range(len(_bad_calls())))
def test_bad_inputs_raise_value_error(index):
    call, message = _bad_calls()[index]
    with pytest.raises(ValueError, match=message):
        call()
