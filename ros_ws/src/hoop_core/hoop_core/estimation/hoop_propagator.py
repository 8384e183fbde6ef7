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
from hoop_core.model import check_vector
from hoop_core.params import Params


def contact_rates(psi: float, phi: float, gamma_dot: float, psi_dot: float, l_h: float,
                   r_p: float) -> tuple[float, float, float, float, float]:
    """[gamma, psi, z_o, theta, phi]_dot from the hoop rates and the constraints (3)-(5)
    (which depend on q_c only through psi and phi)."""
    theta_rate, z_o_rate, phi_rate = rolling_rates(psi, phi, l_h, r_p)
    return (gamma_dot, psi_dot, z_o_rate * gamma_dot, theta_rate * gamma_dot,
            phi_rate * gamma_dot)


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
        """Take a measurement of the hoop state (replaces the prediction); ValueError if
        it is not finite or not of sizes 5 and 2."""
        self.q_c = check_vector(q_c, 5, "q_c").copy()
        self.nu_h = check_vector(nu_h, 2, "nu_h").copy()
        self.age = 0.0

    def predict(self, dt: float, qh_dd: np.ndarray) -> None:
        """Propagate by dt [s] under the constant hoop acceleration qh_dd = v_p (15) (RK4).

        In plain floats: the stages need only psi, phi and the rates of their state."""
        if self.q_c is None or self.nu_h is None:
            raise RuntimeError("predict called before the first measurement")
        l_h, r_p = self._l_h, self._r_p
        q = self.q_c.tolist()
        v = self.nu_h.tolist()
        a = np.asarray(qh_dd, dtype=float).tolist()
        h = 0.5 * dt
        v_mid = (v[0] + h * a[0], v[1] + h * a[1])
        v_end = (v[0] + dt * a[0], v[1] + dt * a[1])
        k1 = contact_rates(q[1], q[4], v[0], v[1], l_h, r_p)
        k2 = contact_rates(q[1] + h * k1[1], q[4] + h * k1[4], *v_mid, l_h, r_p)
        k3 = contact_rates(q[1] + h * k2[1], q[4] + h * k2[4], *v_mid, l_h, r_p)
        k4 = contact_rates(q[1] + dt * k3[1], q[4] + dt * k3[4], *v_end, l_h, r_p)
        w = dt / 6.0
        self.q_c = np.array([x + w * (r1 + 2.0 * (r2 + r3) + r4)
                             for x, r1, r2, r3, r4 in zip(q, k1, k2, k3, k4, strict=True)])
        self.nu_h = np.array(v_end)
        self.age += dt
