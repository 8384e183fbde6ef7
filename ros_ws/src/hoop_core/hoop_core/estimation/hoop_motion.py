"""The hoop's motion over one control period under the input u held (issue #18): what the
camera filter predicts with (`hoop_filter.HoopFilter.predict`).

Over a period [0, h] the pole input u [N, N m] is held and the pole's measured states
(q_p, qp_dot) at both ends are known. The hoop state x = [q_c; nu_h] then follows the
model's hoop rows, (1)-(2) solved for qh_dd under u (`HoopPoleModel.forward_dynamics`)
with the pole's state along the period interpolated by the cubic Hermite polynomial
of its two measured ends, and (z_o, theta, phi) the rolling constraints (3)-(5). One
classical Runge-Kutta 4 step integrates it.

Why (docs/vision.md, "The prediction"): the former prediction held the mean of the
hoop accelerations at the period's two ends (a trapezoid). Along the paper's orbit the
hoop turns 0.063 rad per tick under a pole force fixed in the world, so the
acceleration's curvature over the period is of one sign and the trapezoid's error
(h^2 / 12 times it) is a bias: +0.029 rad/s^2 on psi_dd (1.45e-4 rad/s per tick,
RMS 1.46e-4), which the filter could only cover with a large process noise. The RK4
step is 1.4e-8 rad/s per tick off the plant (its Dormand-Prince step), 10^4 times less.

The measured pole (`measured_pole`, TALOS's arm): the model's pole under u is Table I's
apparent 10 kg body, which the arm's torque layer realizes only while no joint bound is
active (the QP shaping under its effort, velocity and position limits: "the pole no
longer follows the apparent body"). The hoop's acceleration under u is then that of a
pole that is not there: on the arm's launch, 1e-2 rad/s of psi_dot per tick off the
plant from 2 to 10 s (RMS), 100 times the filter's process noise (docs/vision.md, "The
arm's psi error"). With measured_pole the hoop rows (1) alone give it,
M_h qh_dd = -(c_h + T_h qp_dd), with qp_dd the second derivative of the pole's Hermite
cubic (the pole's measured motion, whatever moved it): 4e-5 rad/s per tick there.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from hoop_core.estimation.hoop_propagator import contact_rates
from hoop_core.model import HoopPoleModel

PoleState = tuple[np.ndarray, np.ndarray]  # (q_p [m, rad], qp_dot [m/s, rad/s])
# Forward-difference steps of the hoop acceleration's Jacobian [rad, m, rad/s] along
# x = [gamma, psi, z_o, theta, phi, gamma_dot, psi_dot]: about sqrt(machine epsilon) times
# the state's scale (1 rad, 0.3 m, 1 rad/s).
_JACOBIAN_STEPS = (1e-7, 1e-7, 3e-8, 1e-7, 1e-7, 1e-7, 1e-7)


def hermite_pole_state(start: PoleState, end: PoleState, period: float, s: float
                       ) -> PoleState:
    """The pole's state at time s [s] into a period of `period` [s] from its states at
    the start and the end: the cubic Hermite interpolation of q_p and its derivative."""
    (q0, v0), (q1, v1) = start, end
    tau = s / period
    h00, h10 = 2 * tau**3 - 3 * tau**2 + 1, tau**3 - 2 * tau**2 + tau
    h01, h11 = -2 * tau**3 + 3 * tau**2, tau**3 - tau**2
    d00, d10 = (6 * tau**2 - 6 * tau) / period, 3 * tau**2 - 4 * tau + 1
    d01, d11 = (-6 * tau**2 + 6 * tau) / period, 3 * tau**2 - 2 * tau
    q = h00 * q0 + h10 * period * v0 + h01 * q1 + h11 * period * v1
    v = d00 * q0 + d10 * v0 + d01 * q1 + d11 * v1
    return q, v


def hermite_pole_acceleration(start: PoleState, end: PoleState, period: float, s: float
                              ) -> np.ndarray:
    """qp_dd [m/s^2, rad/s^2] at time s [s] into the period: the second derivative of the
    cubic Hermite interpolation of `hermite_pole_state` (linear in s)."""
    (q0, v0), (q1, v1) = start, end
    tau = s / period
    a00 = (12.0 * tau - 6.0) / period**2
    a10 = (6.0 * tau - 4.0) / period
    a11 = (6.0 * tau - 2.0) / period
    return a00 * (q0 - q1) + a10 * v0 + a11 * v1


@dataclass(frozen=True)
class HeldInputMotion:
    """The hoop's motion (module docstring) over the period [0, period] [s] under u held,
    with the pole's measured states at its start and end; `offset` [s]: where in the
    period this motion starts (a period split at a measurement's stamp); measured_pole:
    the hoop's acceleration from the hoop rows (1) under the pole's measured motion
    (the Hermite cubic's qp_dd) instead of (1)-(2) under u (module docstring)."""

    model: HoopPoleModel
    u: np.ndarray
    start: PoleState
    end_pole: PoleState
    period: float
    offset: float = 0.0
    measured_pole: bool = False

    def _pole(self, s: float) -> PoleState:
        return hermite_pole_state(self.start, self.end_pole, self.period, self.offset + s)

    def _hoop_acceleration(self, q: np.ndarray, nu: np.ndarray, s: float) -> np.ndarray:
        """qh_dd [rad/s^2] (2,) at the state (q, nu) s [s] into this motion: (1)-(2) under
        u, or with measured_pole M_h qh_dd = -(c_h + T_h qp_dd) (1)."""
        if not self.measured_pole:
            return self.model.forward_dynamics(q, nu, self.u)[:2]
        qp_dd = hermite_pole_acceleration(self.start, self.end_pole, self.period,
                                          self.offset + s)
        M_h, c_h, T_h = self.model.terms(q, nu)[:3]
        r = -(c_h + T_h @ qp_dd)
        (a, b), (_, d) = M_h.tolist()  # symmetric positive definite 2 x 2: Cramer's rule
        det = a * d - b * b
        return np.array([(d * r[0] - b * r[1]) / det, (a * r[1] - b * r[0]) / det])

    def _rates(self, x: np.ndarray, s: float) -> np.ndarray:
        """d x / dt at the hoop state x (7,) s [s] into this motion."""
        q_p, qp_dot = self._pole(s)
        a = self._hoop_acceleration(np.concatenate([x[:5], q_p]),
                                    np.concatenate([x[5:], qp_dot]), s)
        p = self.model.params
        return np.array([*contact_rates(x[1], x[4], x[5], x[6], p.l_h, p.r_p), *a])

    def acceleration(self, x: np.ndarray) -> np.ndarray:
        """qh_dd [rad/s^2] (2,) at the hoop state x (7,) at this motion's start."""
        return self._rates(x, 0.0)[5:]

    def acceleration_jacobian(self, x: np.ndarray) -> np.ndarray:
        """d qh_dd / d x (2, 7) [SI] at the hoop state x (7,) at this motion's start:
        forward differences of (1)-(2) under u, or of (1) under the measured qp_dd (the
        pole's state held at the start's), 6 evaluations besides the one at x. The column
        of gamma is exactly zero: the hoop is a ring (inertia axisymmetric about gamma's
        axis, its centre on it), so the dynamics do not depend on gamma
        (`test_hoop_motion`)."""
        q_p, qp_dot = self._pole(0.0)
        q = np.concatenate([x[:5], q_p])
        nu = np.concatenate([x[5:], qp_dot])
        a = self._hoop_acceleration(q, nu, 0.0)
        jacobian = np.zeros((2, 7))
        for j in range(1, 7):
            y, i = (q, j) if j < 5 else (nu, j - 5)
            saved = y[i]
            y[i] = saved + _JACOBIAN_STEPS[j]
            jacobian[:, j] = (self._hoop_acceleration(q, nu, 0.0) - a) / _JACOBIAN_STEPS[j]
            y[i] = saved
        return jacobian

    def end(self, x: np.ndarray, dt: float) -> np.ndarray:
        """The hoop state dt [s] after the state x (7,) at this motion's start (RK4)."""
        k1 = self._rates(x, 0.0)
        k2 = self._rates(x + 0.5 * dt * k1, 0.5 * dt)
        k3 = self._rates(x + 0.5 * dt * k2, 0.5 * dt)
        k4 = self._rates(x + dt * k3, dt)
        return x + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)

    def after(self, lead: float) -> HeldInputMotion:
        """The same motion from `lead` [s] later in the period."""
        return replace(self, offset=self.offset + lead)
