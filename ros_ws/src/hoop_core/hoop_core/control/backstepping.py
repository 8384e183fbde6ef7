"""Backstepping law for the hoop (paper (16)-(22)), with d/dt f_psi analytic.

Works on the contact coordinates q_c = [gamma, psi, z_o, theta, phi] and the hoop rates
[gamma_dot, psi_dot]; returns the hoop acceleration command v_p = qh_dd (15).
The working default saturates xi_1 inside f_psi, delta tanh(xi_1 / delta) (SPEC §7.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


class HoopControlDomainError(RuntimeError):
    """The state left the domain of the law: f_psi needs |phi|, |psi| < pi/2 (19)."""


@dataclass(frozen=True)
class BacksteppingGains:
    """Targets and gains of (16)-(22).

    gamma_dot_d [rad/s], z_od [m]; k_eta1, k_eta2 [1/s]; k_xi = (k_xi1, k_xi2, k_xi3);
    xi1_saturation: delta [m] of delta tanh(xi_1/delta) in f_psi, or None as printed;
    climb_saturation: S [m] of the height terms of f_psi's numerator (19) saturated as a
    whole, S tanh((k_xi1 xi_1 + k_xi2 xi_2) / S) (a nested saturation: the demand of the
    height loop on psi bounded, the psi loop's own k_xi3 xi_3 not), or None as printed
    (the capture governor's, `hoop_core.control.capture`).
    """

    gamma_dot_d: float
    z_od: float = 0.3
    k_eta1: float = 20.0
    k_eta2: float = 10.0
    k_xi: tuple[float, float, float] = (40.0, 40.0, 4.0)
    xi1_saturation: float | None = 0.02
    climb_saturation: float | None = None

    def __post_init__(self) -> None:
        for name in ("gamma_dot_d", "k_eta1", "k_eta2"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be positive and finite, got {value}")
        if not math.isfinite(self.z_od):
            raise ValueError(f"z_od must be finite, got {self.z_od}")
        if len(self.k_xi) != 3 or not all(math.isfinite(k) and k > 0.0 for k in self.k_xi):
            raise ValueError(f"k_xi must be three positive gains, got {self.k_xi}")
        for name in ("xi1_saturation", "climb_saturation"):
            value = getattr(self, name)
            if value is not None and not value > 0.0:
                raise ValueError(f"{name} must be positive or None, got {value}")


@dataclass(frozen=True)
class BacksteppingOutput:
    """v_p (22) with the intermediate quantities xi (16), eta (18), f_psi (19), d/dt f_psi."""

    v_p: np.ndarray
    xi: np.ndarray
    eta: np.ndarray
    f_psi: float
    f_psi_dot: float


def backstepping_law(
    q_c: np.ndarray, nu_h: np.ndarray, gains: BacksteppingGains, l_h: float
) -> BacksteppingOutput:
    """v_p (22) for the hoop state (q_c, nu_h = [gamma_dot, psi_dot]); l_h the hoop radius [m].

    On the way: xi (16), eta (18), f_psi (19), and d/dt f_psi by the chain rule through
    the rates (17) of xi and the constraints (3)-(5) (SPEC §3)."""
    _, psi, z_o, _, phi = q_c.tolist()  # Python floats: faster scalar arithmetic
    gamma_dot, psi_dot = nu_h.tolist()
    sphi, cphi, spsi, cpsi = math.sin(phi), math.cos(phi), math.sin(psi), math.cos(psi)
    if not (abs(phi) < 0.5 * math.pi and abs(psi) < 0.5 * math.pi):
        raise HoopControlDomainError(
            f"backstepping law left its domain: psi = {psi:.4f}, phi = {phi:.4f} rad "
            "(f_psi (19) is singular at pi/2)"
        )
    k1, k2, k3 = gains.k_xi
    xi1 = z_o - gains.z_od  # (16)
    xi2 = -l_h * sphi
    xi3 = l_h * cphi * spsi
    # Rates from the constraints (3)-(5) and (17).
    phi_dot = -spsi * gamma_dot
    z_o_dot = -l_h * sphi * gamma_dot
    delta = gains.xi1_saturation
    if delta is None:
        xi1_f, xi1_f_dot = xi1, z_o_dot
    else:  # SPEC §7.1: saturated xi_1, differentiated exactly
        th = math.tanh(xi1 / delta)
        xi1_f, xi1_f_dot = delta * th, (1.0 - th * th) * z_o_dot
    climb_gain = 1.0  # d(saturated climb terms) / d(climb terms)
    if gains.climb_saturation is None:
        numerator = l_h * sphi * spsi**2 + k1 * xi1_f + k2 * xi2 + k3 * xi3
    else:  # the height terms saturated as a whole
        s_c = gains.climb_saturation
        th_c = math.tanh((k1 * xi1_f + k2 * xi2) / s_c)
        climb_gain = 1.0 - th_c * th_c
        numerator = l_h * sphi * spsi**2 + s_c * th_c + k3 * xi3
    denominator = l_h * cphi * cpsi
    f_psi = -numerator * gamma_dot / denominator  # (19)
    eta1 = gamma_dot - gains.gamma_dot_d  # (18)
    eta2 = psi_dot - f_psi
    v_p1 = -gains.k_eta1 * eta1  # (22), and gamma_dd = v_p1 in d/dt f_psi
    numerator_dot = (
        l_h * (cphi * phi_dot * spsi**2 + 2.0 * sphi * spsi * cpsi * psi_dot)
        + climb_gain * k1 * xi1_f_dot
        + climb_gain * k2 * (-l_h * cphi * phi_dot)
        + k3 * l_h * (-sphi * phi_dot * spsi + cphi * cpsi * psi_dot)
    )
    denominator_dot = -l_h * (sphi * phi_dot * cpsi + cphi * spsi * psi_dot)
    f_psi_dot = -(
        (numerator_dot * gamma_dot + numerator * v_p1) * denominator
        - numerator * gamma_dot * denominator_dot
    ) / denominator**2
    v_p2 = f_psi_dot - gains.k_eta2 * eta2  # (22)
    return BacksteppingOutput(
        v_p=np.array([v_p1, v_p2]),
        xi=np.array([xi1, xi2, xi3]),
        eta=np.array([eta1, eta2]),
        f_psi=f_psi,
        f_psi_dot=f_psi_dot,
    )
