"""The quantities of Proposition 3.1 for given gains (paper (23)-(32)).

A_xi (23) is Hurwitz for positive k_xi; with Q_xi = I, P_xi solves (24). The bounds give
mu (31), the ultimate bound, and the radius of B_delta, the guaranteed region of starts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from hoop_core.control.backstepping import BacksteppingGains, backstepping_law


@dataclass(frozen=True)
class Proposition31:
    """P_xi, Q_xi, their eigenvalue bounds, c_eta1, c_eta2, mu (31), B_delta radius."""

    A_xi: np.ndarray
    P_xi: np.ndarray
    Q_xi: np.ndarray
    lambda_P: tuple[float, float]
    lambda_Q: tuple[float, float]
    c_eta1: float
    c_eta2: float
    mu: float
    b_delta_radius: float
    b_r_radius: float

    def as_dict(self) -> dict[str, object]:
        """A JSON-friendly form."""
        return {
            "P_xi": self.P_xi.tolist(), "Q_xi": self.Q_xi.tolist(),
            "lambda_P_min_max": list(self.lambda_P), "lambda_Q_min_max": list(self.lambda_Q),
            "c_eta1": self.c_eta1, "c_eta2": self.c_eta2, "mu": self.mu,
            "b_delta_radius": self.b_delta_radius, "b_r_radius": self.b_r_radius,
        }


def proposition_3_1(
    gains: BacksteppingGains, l_h: float, Q_xi: np.ndarray | None = None
) -> Proposition31:
    """Evaluate the proof's constants: A_xi (23), P_xi solving (24), the bounds lambda_Vm,
    lambda_VM of V (26), c_eta1 and c_eta2 of (30), mu (31) and the B_delta radius of (32)
    (B_mu lies in B_r when mu is below it). Raises ValueError where the proof does not
    apply (k_eta <= gamma_dot_d lambda_Qm)."""
    k1, k2, k3 = gains.k_xi
    A_xi = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-k1, -k2, -k3]])  # (23)
    Q = np.eye(3) if Q_xi is None else np.asarray(Q_xi, dtype=float)
    P = solve_continuous_lyapunov(A_xi.T, -Q)  # (24): A^T P + P A = -Q
    lp, lq = np.linalg.eigvalsh(P), np.linalg.eigvalsh(Q)
    if lp[0] <= 0.0:
        raise ValueError(f"A_xi is not Hurwitz for k_xi = {gains.k_xi}")
    gd = gains.gamma_dot_d
    margin1, margin2 = gains.k_eta1 - gd * lq[0], gains.k_eta2 - gd * lq[0]
    if margin1 <= 0.0 or margin2 <= 0.0:
        raise ValueError("the proof needs k_eta1, k_eta2 > gamma_dot_d lambda_Qm")
    c_eta1 = lq[-1] ** 2 * l_h**4 / (2.0 * margin1)
    c_eta2 = 2.0 * lp[-1] ** 2 * l_h**4 / margin2
    mu = math.sqrt((c_eta1 + c_eta2) / (gd * lq[0]))  # (31)
    lv_min, lv_max = min(1.0, lp[0]), max(1.0, lp[-1])  # (26)
    return Proposition31(
        A_xi=A_xi, P_xi=P, Q_xi=Q, lambda_P=(float(lp[0]), float(lp[-1])),
        lambda_Q=(float(lq[0]), float(lq[-1])), c_eta1=float(c_eta1), c_eta2=float(c_eta2),
        mu=float(mu), b_delta_radius=float(math.sqrt(lv_min / lv_max) * l_h), b_r_radius=l_h,
    )


def zeta_norm(q_c: np.ndarray, nu_h: np.ndarray, gains: BacksteppingGains, l_h: float) -> float:
    """||zeta|| = ||[xi; eta]|| (21) at a hoop state."""
    out = backstepping_law(q_c, nu_h, gains, l_h)
    return float(np.linalg.norm(np.concatenate([out.xi, out.eta])))
