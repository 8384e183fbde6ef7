"""Benchmark of hoop_core.control.periodic_lqr on n = 8, m = 4, N = 200 test systems.

Systems:
  * mathieu: a chain of 4 parametrically excited (Mathieu) oscillators in principal
    resonance, x_i'' = -(1 + 0.8 cos 2t) x_i - 0.02 x_i' + coupling + b_i(t) u_i,
    period pi, unit weights;
  * stiff: a strongly unstable pole-like system with the paper's weights
    (G = diag(200, 200, 40000, 40000, 10, 10, 4, 4), Gamma = diag(.5, .5, 1, 1) / 100),
    period 0.5 s, open-loop multiplier of several hundred per period.

Prints the best-of-5 wall time of each method, the iterations, the residuals, the
agreement of the two methods and the integration error (substeps=1 against substeps=8).

Run: .venv/bin/python bench/bench_periodic_lqr.py
"""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import partial

import numpy as np

from hoop_core.control.periodic_lqr import PeriodicRiccatiSolution, solve_periodic_riccati


def mathieu_chain(N: int = 200) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """Coupled Mathieu oscillators (n = 8, m = 4): A_grid, B_grid, G, Gamma, period."""
    period = np.pi
    t = np.arange(N) * period / N
    masses = 4
    coupling = 0.3 * (np.diag(np.ones(masses - 1), 1) + np.diag(np.ones(masses - 1), -1)
                      - 2.0 * np.eye(masses))
    A = np.zeros((N, 2 * masses, 2 * masses))
    A[:, :masses, masses:] = np.eye(masses)
    A[:, masses:, :masses] = coupling - (1.0 + 0.8 * np.cos(2.0 * t))[:, None, None] * np.eye(
        masses
    )
    A[:, masses:, masses:] = -0.02 * np.eye(masses)
    B = np.zeros((N, 2 * masses, masses))
    phases = np.arange(masses) * np.pi / 4
    B[:, masses:, :] = np.eye(masses) * (1.0 + 0.5 * np.sin(2.0 * t[:, None] + phases))[:, None]
    return A, B, np.eye(2 * masses), np.eye(masses), period


def stiff_pole(N: int = 200) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """Unstable pole-like system with the paper's weights: A_grid, B_grid, G, Gamma, period."""
    period = 0.5
    w = 2.0 * np.pi / period
    t = np.arange(N) * period / N
    c, s = np.cos(w * t), np.sin(w * t)
    a21 = np.zeros((N, 4, 4))
    a21[:, 0, 2] = 9.81 * (1.0 + 0.3 * c)
    a21[:, 1, 3] = 9.81 * (1.0 + 0.3 * s)
    a21[:, 2, 2] = 160.0 * (1.0 + 0.2 * c)
    a21[:, 3, 3] = 160.0 * (1.0 - 0.2 * c)
    a21[:, 2, 3] = 40.0 * s
    a21[:, 3, 2] = -40.0 * s
    a22 = np.zeros((N, 4, 4))
    a22[:, 2, 3] = 5.0 * c
    a22[:, 3, 2] = -5.0 * c
    A = np.zeros((N, 8, 8))
    A[:, :4, 4:] = np.eye(4)
    A[:, 4:, :4] = a21
    A[:, 4:, 4:] = a22
    B = np.zeros((N, 8, 4))
    qh = np.eye(4) - 0.5 * np.einsum("ki,kj->kij", np.stack([c, s, 0 * c, 0 * c], 1),
                                     np.stack([c, s, 0 * c, 0 * c], 1))
    B[:, 4:, :] = qh
    G = np.diag([200.0, 200.0, 40000.0, 40000.0, 10.0, 10.0, 4.0, 4.0])
    Gamma = np.diag([0.5, 0.5, 1.0, 1.0]) / 100.0
    return A, B, G, Gamma, period


def best_time(fn: Callable[[], PeriodicRiccatiSolution], repeats: int = 5
              ) -> tuple[float, PeriodicRiccatiSolution]:
    """Best wall time of ``repeats`` calls and the last result."""
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    """Run the benchmark and print a table."""
    for name, system in (("mathieu", mathieu_chain), ("stiff", stiff_pole)):
        A, B, G, Gamma, T = system()
        print(f"\n{name}: n={A.shape[1]} m={B.shape[2]} N={A.shape[0]} T={T:.4g}")
        sols = {}
        for method in ("newton", "backward"):
            dt, sol = best_time(partial(solve_periodic_riccati, A, B, G, Gamma, T, method=method))
            sols[method] = sol
            print(
                f"  {method:8s} {dt * 1e3:8.1f} ms  iterations={sol.iterations:4d} "
                f"warm={sol.warm_start_periods:3d}  riccati_res={sol.riccati_residual:.2e} "
                f"periodicity={sol.periodicity_residual:.1e}  "
                f"|mu_ol|max={abs(sol.open_loop_multipliers[0]):.4g} "
                f"|mu_cl|max={abs(sol.closed_loop_multipliers[0]):.4g}"
            )
        ref = solve_periodic_riccati(A, B, G, Gamma, T, substeps=8)
        scale = np.abs(ref.R_grid).max()
        diff = np.abs(sols["newton"].R_grid - sols["backward"].R_grid).max() / scale
        err_n = np.abs(sols["newton"].R_grid - ref.R_grid).max() / scale
        err_b = np.abs(sols["backward"].R_grid - ref.R_grid).max() / scale
        print(f"  newton vs backward: {diff:.2e} (max rel.)   vs substeps=8 reference: "
              f"newton {err_n:.2e}, backward {err_b:.2e}")


if __name__ == "__main__":
    main()
