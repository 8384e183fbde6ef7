"""The safe hold (issue #8): when the controller's inputs go stale it stops spinning the
hoop and holds the pole still where it is; the hoop is released to its fate.

The pole is driven to its pose at the hold's start with a critically damped PD through
the pole rows of the model (paper (2)): u = M_p a + c_p, a = -omega^2 (q_p - q_hold) -
2 omega qp_dot, with M_p, c_p at the last state known (the hoop's acceleration, unknown
once the hoop is released, acts as a disturbance the PD absorbs). On the arm plant the
inertia shaping maps this u to joint torques as any other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hoop_core.model import HoopPoleModel

HOLD_FREQUENCY_HZ = 2.0  # natural frequency of the hold [Hz]


@dataclass
class SafeHold:
    """Holds the pole at q_hold (the pole coordinates [m, rad] when the hold began) with
    the natural frequency omega [rad/s]; `reason` says why the hold began, `since` [s]
    when."""

    model: HoopPoleModel
    q_hold: np.ndarray
    reason: str
    since: float
    omega: float = 2.0 * math.pi * HOLD_FREQUENCY_HZ

    def u(self, q: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """The pole input [N, N m] at the state (q, nu) (hoop part: the last estimate)."""
        _, _, _, M_p, c_p = self.model.terms(q, nu)  # paper (1)-(2)
        q_p, qp_dot = q[5:], nu[2:]
        a = -self.omega**2 * (q_p - self.q_hold) - 2.0 * self.omega * qp_dot
        return M_p @ a + c_p
