"""Periodic LQR for linear periodic systems x_dot = A(t) x + B(t) u, (39)-(45).

A(t), B(t) are given by their samples on a uniform grid of one period and interpolated
by a periodic cubic spline; the periodic stabilizing solution R(t) of the Riccati
equation (45) gives the gain of the control law u = -K(t) x, K = Gamma^-1 B^T R (44).
One layer per module, each using only the ones above it:

* ``expm``: the batched scaling-and-squaring Pade [13/13] matrix exponential;
* ``grid``: input checks, the periodic spline (evaluated by FFT at the Gauss nodes) and
  the fourth-order Magnus transitions over every grid interval;
* ``floquet``: monodromy, Floquet multipliers (open and closed loop), the one-period
  controllability Gramian and its rank;
* ``riccati``: the periodic Riccati equation (45), solved backward period after period
  or by Newton-Kleinman quasi-linearisation (Bittanti, Laub, Willems, p. 137).

Accuracy: both the spline and the integrator are fourth order, so the error against the
continuous A(t) scales as (w h)^4, w the highest significant harmonic of A(t), h = T / N.
Measured (relative, N = 200): an 8-state Mathieu chain and a stiff 8-state pole-like
system with the paper's weights, R(t) within 3e-9 of a substeps=8 solution; a
rotating-frame system with harmonics up to 4 per period, monodromy within 4e-8 of its
closed form (3e-9 with N = 400), of which the integration error alone is 1.3e-8
(substeps only reduce this part). Double N and compare when in doubt. The reported
Riccati residual uses the spline derivative of R, whose own O(h^4) error (about 1e-7
above) sets its floor.
"""

# _expm and _Grid: private, re-exported for the tests of the layers.
from hoop_core.control.periodic_lqr.expm import _expm as _expm
from hoop_core.control.periodic_lqr.floquet import (
    closed_loop_multipliers,
    controllability_gramian,
    controllability_rank,
    floquet_multipliers,
    monodromy,
)
from hoop_core.control.periodic_lqr.grid import _Grid as _Grid
from hoop_core.control.periodic_lqr.grid import periodic_spline
from hoop_core.control.periodic_lqr.riccati import (
    PeriodicRiccatiSolution,
    solve_periodic_riccati,
)

__all__ = [
    "PeriodicRiccatiSolution",
    "closed_loop_multipliers",
    "controllability_gramian",
    "controllability_rank",
    "floquet_multipliers",
    "monodromy",
    "periodic_spline",
    "solve_periodic_riccati",
]
