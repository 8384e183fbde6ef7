"""Interim hoop state estimator: samples of the hoop state at the vision rate, propagated
with the model between them (paper §IV: hoop measured every T_v = 0.02 s).

Between samples the commanded hoop acceleration qh_dd = v_p (15) is known; gamma_dot and
psi_dot grow linearly over a control period and (z_o, theta, phi) follow the rolling
constraints (3)-(5). State: q_c = [gamma, psi, z_o, theta, phi] [rad, m], nu_h =
[gamma_dot, psi_dot] [rad/s].
"""

from __future__ import annotations

import numpy as np

from hoop_core.kinematics import rolling_rates
from hoop_core.params import Params


def _contact_rates(q_c: np.ndarray, nu_h: np.ndarray, l_h: float, r_p: float) -> np.ndarray:
    """[gamma, psi, z_o, theta, phi]_dot from the hoop rates and the constraints (3)-(5)."""
    gamma_dot, psi_dot = nu_h
    theta_rate, z_o_rate, phi_rate = rolling_rates(q_c[1], q_c[4], l_h, r_p)
    return np.array([gamma_dot, psi_dot, z_o_rate * gamma_dot, theta_rate * gamma_dot,
                     phi_rate * gamma_dot])


class HoopStatePropagator:
    """Holds the latest hoop estimate; `correct` on a measurement, `predict` in between."""

    def __init__(self, params: Params) -> None:
        self._l_h, self._r_p = params.l_h, params.r_p
        self.q_c: np.ndarray | None = None
        self.nu_h: np.ndarray | None = None
        self.age = 0.0  # time since the last measurement [s]

    @property
    def initialized(self) -> bool:
        """True once a measurement has arrived."""
        return self.q_c is not None

    def correct(self, q_c: np.ndarray, nu_h: np.ndarray) -> None:
        """Take a measurement of the hoop state (replaces the prediction)."""
        q_c, nu_h = np.asarray(q_c, dtype=float), np.asarray(nu_h, dtype=float)
        if q_c.shape != (5,) or nu_h.shape != (2,):
            raise ValueError(f"need q_c (5,) and nu_h (2,), got {q_c.shape} and {nu_h.shape}")
        if not (np.isfinite(q_c).all() and np.isfinite(nu_h).all()):
            raise ValueError("hoop measurement contains non-finite values")
        self.q_c, self.nu_h, self.age = q_c.copy(), nu_h.copy(), 0.0

    def predict(self, dt: float, qh_dd: np.ndarray) -> None:
        """Propagate by dt [s] under the constant hoop acceleration qh_dd (RK4)."""
        if self.q_c is None or self.nu_h is None:
            raise RuntimeError("predict called before the first measurement")
        l_h, r_p = self._l_h, self._r_p
        q, v, a = self.q_c, self.nu_h, np.asarray(qh_dd, dtype=float)
        h = 0.5 * dt
        k1 = _contact_rates(q, v, l_h, r_p)
        k2 = _contact_rates(q + h * k1, v + h * a, l_h, r_p)
        k3 = _contact_rates(q + h * k2, v + h * a, l_h, r_p)
        k4 = _contact_rates(q + dt * k3, v + dt * a, l_h, r_p)
        self.q_c = q + dt / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)
        self.nu_h = v + dt * a
        self.age += dt
