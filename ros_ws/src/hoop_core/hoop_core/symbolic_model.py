"""Independent symbolic (sympy) derivation of the hoop-pole dynamics, a test oracle.

This module re-derives the model of SPEC §1-§2 (paper §II) from the kinetic and
potential energy, without Pinocchio:

* generalized coordinates q = [gamma, psi, z_o, theta, phi, q_p...] (n = 5 + m) and
  free velocities nu = [gamma_dot, psi_dot, qp_dot...] (2 + m), with the rolling
  constraints (3)-(5) written as qdot = S(q) nu;
* the unconstrained Lagrangian L = T - V over all n coordinates gives the mass matrix
  M(q) and the bias b(q, qdot) = C(q, qdot) qdot + g(q) = d/dt(dT/dqdot) - M qdd - dT/dq
  + dV/dq, obtained by differentiating the momentum p = M qdot;
* Lagrange-d'Alembert: S^T (M qdd + b) = S^T Q with qdd = S nu_dot + Sdot nu, i.e.
  M_red nu_dot + h_red = [0; u], M_red = S^T M S, h_red = S^T (M Sdot nu + b),
  partitioned as in (1)-(2).

The symbolic work (kinematics, energy, momentum derivatives) is done once per
`pole_dofs` with the physical parameters as symbols and cached at module level; the
projection with S is done numerically (it is exact linear algebra).

Frames: world w (z up, gravity -g0 z_w); pole frame p (origin at the pole centre of
mass, z_p along the pole axis). Units: SI (m, kg, s, rad, N, N m, J).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import sympy as sp

from hoop_core.params import CONTACT_COORDS, Params, pole_coordinate_names

# Order of the parameter vector passed to the lambdified functions. The tube radius r_h
# and the pole length l_p only enter through the inertias.
_PARAM_NAMES: tuple[str, ...] = (
    "m_h",  # hoop mass [kg]
    "m_p",  # pole mass [kg]
    "l_h",  # hoop major radius [m]
    "r_p",  # pole radius [m]
    "g0",  # gravity [m/s^2]
    "I_ha",  # hoop axial inertia [kg m^2]
    "I_hd",  # hoop diametral inertia [kg m^2]
    "I_pt",  # pole transverse inertia [kg m^2]
    "I_pa",  # pole axial inertia [kg m^2]
)

Scalar = sp.Expr | float  # a sympy expression or a plain number

_TRANSLATION_AXES: dict[str, int] = {"x": 0, "y": 1, "z": 2}
_ROTATION_AXES: dict[str, int] = {"alpha1": 0, "alpha2": 1, "alpha3": 2}


class ContactFrame(NamedTuple):
    """Contact kinematics in the pole frame (SPEC §1), as sympy 3x1 matrices."""

    c: sp.Matrix  # contact point [m]
    x_c: sp.Matrix  # outward pole normal at the contact
    y_c: sp.Matrix  # hoop tangent at the contact
    z_c: sp.Matrix  # x_c x y_c
    u: sp.Matrix  # unit vector from the contact to the hoop centre
    o_h: sp.Matrix  # hoop centre (= hoop centre of mass) [m]
    z_h: sp.Matrix  # hoop symmetry axis


def contact_frame(
    psi: Scalar, z_o: Scalar, theta: Scalar, phi: Scalar, l_h: Scalar, r_p: Scalar
) -> ContactFrame:
    """Contact frame, hoop centre and hoop axis in the pole frame (SPEC §1).

    z_h = u x y_c is written in closed form: with x_c x y_c = z_c and z_c x y_c = -x_c,
    u x y_c = -(sin(psi) x_c + cos(psi) z_c).
    """
    x_c = sp.Matrix([sp.cos(theta), sp.sin(theta), 0])
    e_theta = sp.Matrix([-sp.sin(theta), sp.cos(theta), 0])
    e_z = sp.Matrix([0, 0, 1])
    y_c = sp.cos(phi) * e_theta - sp.sin(phi) * e_z
    z_c = sp.sin(phi) * e_theta + sp.cos(phi) * e_z
    c = sp.Matrix([r_p * sp.cos(theta), r_p * sp.sin(theta), z_o])
    u = -sp.cos(psi) * x_c + sp.sin(psi) * z_c
    z_h = -(sp.sin(psi) * x_c + sp.cos(psi) * z_c)
    return ContactFrame(c=c, x_c=x_c, y_c=y_c, z_c=z_c, u=u, o_h=c + l_h * u, z_h=z_h)


def _elementary_rotation(axis: int, angle: sp.Expr) -> sp.Matrix:
    """Rotation matrix about the x (0), y (1) or z (2) axis."""
    ca, sa = sp.cos(angle), sp.sin(angle)
    if axis == 0:
        return sp.Matrix([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    if axis == 1:
        return sp.Matrix([[ca, 0, sa], [0, 1, 0], [-sa, 0, ca]])
    return sp.Matrix([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]])


def pole_pose(pole_dofs: str, q_p: tuple[sp.Symbol, ...]) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """Pole pose and body angular-velocity Jacobian for a pole configuration (SPEC §1;
    R = Rx(alpha1) Ry(alpha2) (38) for xy_rxry).

    Returns (o_p, R, Jw): o_p (3x1) the pole centre of mass in the world [m]; R (3x3) the
    rotation world <- pole; Jw (3 x m) with w_body = Jw qp_dot the pole angular velocity
    in the pole frame [rad/s]. For R = R_1(a_1) ... R_k(a_k) (elementary rotations about
    axes e_i), R^T Rdot = sum_i skew(R_{>i}^T e_i) a_i_dot, R_{>i} = R_{i+1} ... R_k.
    """
    names = pole_coordinate_names(pole_dofs)
    if len(q_p) != len(names):
        raise ValueError(f"pole_dofs {pole_dofs!r} needs {len(names)} symbols, got {len(q_p)}")
    o_p = sp.zeros(3, 1)
    rotations: list[tuple[int, sp.Matrix]] = []  # (index in q_p, elementary rotation)
    axes: list[int] = []
    for k, (name, sym) in enumerate(zip(names, q_p, strict=True)):
        if name in _TRANSLATION_AXES:
            o_p[_TRANSLATION_AXES[name]] = sym
        else:
            axes.append(_ROTATION_AXES[name])
            rotations.append((k, _elementary_rotation(axes[-1], sym)))
    R = sp.eye(3)
    for _, rot in rotations:
        R = R * rot
    Jw = sp.zeros(3, len(names))
    tail = sp.eye(3)  # R_{>i}, built from the last rotation backwards
    for (k, rot), axis in zip(reversed(rotations), reversed(axes), strict=True):
        Jw[:, k] = tail.T[:, axis]
        tail = rot * tail
    return o_p, R, Jw


def _skew(v: sp.Matrix) -> sp.Matrix:
    """Cross-product matrix: skew(v) w = v x w."""
    return sp.Matrix([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


@dataclass(frozen=True)
class _Compiled:
    """Lambdified model of one pole configuration; every function takes prm last."""

    m: int
    # (q, qdot, prm) -> (M (n x n), b (n x 1)): unconstrained mass matrix and bias
    # b = C(q, qdot) qdot + g(q) [kg, N or N m].
    dynamics: Callable[..., tuple[np.ndarray, np.ndarray]]
    # (q, nu, prm) -> (S (n x nv), Sdot nu (n x 1)): constraint map qdot = S nu, (3)-(5).
    constraint: Callable[..., tuple[np.ndarray, np.ndarray]]
    potential: Callable[..., float]  # (q, prm) -> V [J]
    hoop_centre: Callable[..., np.ndarray]  # (q, prm) -> hoop centre in the world (3x1) [m]
    # (q, qdot, prm) -> [slip velocity at the contact, pole frame, 3 entries [m/s];
    #                    relative spin about x_c [rad/s]] (4x1).
    slip: Callable[..., np.ndarray]


@functools.cache
def _compiled(pole_dofs: str) -> _Compiled:
    """Derive and lambdify the model of one pole configuration (cached per pole_dofs)."""
    pole_names = pole_coordinate_names(pole_dofs)
    m = len(pole_names)
    n = 5 + m
    q = sp.symbols(list(CONTACT_COORDS + pole_names), real=True)
    qd = sp.symbols([f"{name}_dot" for name in CONTACT_COORDS + pole_names], real=True)
    nu = [qd[0], qd[1], *qd[5:]]
    m_h, m_p, l_h, r_p, g0, I_ha, I_hd, I_pt, I_pa = prm = sp.symbols(
        list(_PARAM_NAMES), positive=True
    )
    psi, z_o, theta, phi = q[1:5]  # gamma is cyclic: it appears in no expression
    q_vec, qd_vec = sp.Matrix(q), sp.Matrix(qd)

    # Kinematics (SPEC §1).
    cf = contact_frame(psi, z_o, theta, phi, l_h, r_p)
    o_p, R, Jw_pole_qp = pole_pose(pole_dofs, tuple(q[5:]))
    J_op = o_p.jacobian(q_vec)  # world, 3 x n
    Jw_p = sp.zeros(3, 5).row_join(Jw_pole_qp)  # pole angular velocity, pole frame
    # Hoop angular velocity relative to the pole, pole frame:
    # w_rel = theta_dot e_z - phi_dot x_c + psi_dot y_c + gamma_dot z_h.
    Jw_rel = sp.zeros(3, n)
    Jw_rel[:, 0] = cf.z_h
    Jw_rel[:, 1] = cf.y_c
    Jw_rel[:, 3] = sp.Matrix([0, 0, 1])
    Jw_rel[:, 4] = -cf.x_c
    Jw_h = Jw_p + Jw_rel  # absolute hoop angular velocity, pole frame
    J_oh = cf.o_h.jacobian(q_vec)  # hoop centre velocity relative to the pole, pole frame
    # Absolute hoop centre velocity, pole frame: R^T o_p_dot + w_p x o_h + d/dt o_h.
    Jv_h = R.T * J_op - _skew(cf.o_h) * Jw_p + J_oh

    # Kinetic energy T = qdot^T M qdot / 2; rotational parts in the pole frame, where the
    # axisymmetric hoop has inertia I_hd 1 + (I_ha - I_hd) z_h z_h^T.
    I_pole = sp.diag(I_pt, I_pt, I_pa)
    I_hoop = I_hd * sp.eye(3) + (I_ha - I_hd) * cf.z_h * cf.z_h.T
    M = m_p * J_op.T * J_op + Jw_p.T * I_pole * Jw_p + m_h * Jv_h.T * Jv_h + Jw_h.T * I_hoop * Jw_h
    # Momentum p = dT/dqdot from the body velocities (shares subexpressions).
    v_p, w_p, v_h, w_h = J_op * qd_vec, Jw_p * qd_vec, Jv_h * qd_vec, Jw_h * qd_vec
    p = m_p * J_op.T * v_p + Jw_p.T * (I_pole * w_p) + m_h * Jv_h.T * v_h
    p += Jw_h.T * (I_hoop * w_h)
    # Potential energy, zero at world z = 0 for both centres of mass.
    hoop_world = o_p + R * cf.o_h
    V = g0 * (m_p * o_p[2] + m_h * hoop_world[2])
    # b = d/dt(p)|_{qdd=0} - dT/dq + dV/dq, with dT/dq = (dp/dq)^T qdot / 2.
    Jp = p.jacobian(q_vec)
    b = Jp * qd_vec - Jp.T * qd_vec / 2 + sp.Matrix([V]).jacobian(q_vec).T

    # Constraints (3)-(5): qdot = S(q) nu.
    S = sp.zeros(n, 2 + m)
    S[0, 0] = 1
    S[1, 1] = 1
    S[2, 0] = -l_h * sp.sin(phi)  # (4)
    S[3, 0] = l_h * sp.cos(phi) / r_p  # (3)
    S[4, 0] = -sp.sin(psi)  # (5)
    S[5:, 2:] = sp.eye(m)
    S_nu = S * sp.Matrix(nu)
    Sdot_nu = S_nu.jacobian(q_vec) * S_nu

    # Velocity of the hoop material point at the contact relative to the pole, and the
    # relative spin about the contact normal: both vanish under (3)-(5).
    w_rel = Jw_rel * qd_vec
    slip = (J_oh * qd_vec + w_rel.cross(cf.c - cf.o_h)).col_join(sp.Matrix([w_rel.dot(cf.x_c)]))

    def fn(args: list, expr: object) -> Callable:
        return sp.lambdify(args, expr, modules="numpy", cse=True)

    return _Compiled(
        m=m,
        dynamics=fn([q, qd, prm], [M, b]),
        constraint=fn([q, nu, prm], [S, Sdot_nu]),
        potential=fn([q, prm], V),
        hoop_centre=fn([q, prm], hoop_world),
        slip=fn([q, qd, prm], slip),
    )


class SymbolicHoopPoleModel:
    """Hoop-pole dynamics (1)-(5) from an independent sympy derivation.

    Arrays are numpy float64: q (nq = 5 + m) [rad, m], nu (nv = 2 + m) [rad/s, m/s],
    u (m) generalized forces conjugate to q_p [N, N m]. The first call for a
    `pole_dofs` derives and compiles the model (seconds); later instances reuse it.
    """

    def __init__(self, params: Params, pole_dofs: str = "xy_rxry") -> None:
        self.params = params
        self.pole_dofs = pole_dofs
        self._model = _compiled(pole_dofs)
        self.m = self._model.m
        self.nq = 5 + self.m
        self.nv = 2 + self.m
        self._prm = np.array(
            [
                params.m_h,
                params.m_p,
                params.l_h,
                params.r_p,
                params.g0,
                params.hoop_axial_inertia,
                params.hoop_diametral_inertia,
                params.pole_transverse_inertia,
                params.pole_axial_inertia,
            ],
            dtype=np.float64,
        )

    # -- input checks ---------------------------------------------------------------
    @staticmethod
    def _vector(name: str, value: object, size: int) -> np.ndarray:
        arr = np.asarray(value, dtype=np.float64)
        if arr.shape != (size,):
            raise ValueError(f"{name} must have shape ({size},), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite, got {arr}")
        return arr

    def _state(self, q: object, nu: object) -> tuple[np.ndarray, np.ndarray]:
        return self._vector("q", q, self.nq), self._vector("nu", nu, self.nv)

    # -- model ----------------------------------------------------------------------
    def constraint_map(self, q: object) -> np.ndarray:
        """S(q) (nq x nv) with qdot = S nu, constraints (3)-(5)."""
        q = self._vector("q", q, self.nq)
        S, _ = self._model.constraint(q, np.zeros(self.nv), self._prm)
        return np.asarray(S, dtype=np.float64)

    def _reduced(self, q: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M_red, h_red) = (S^T M S, S^T (M Sdot nu + C qdot + g))."""
        S, Sdot_nu = self._model.constraint(q, nu, self._prm)
        S = np.asarray(S, dtype=np.float64)
        M, b = self._model.dynamics(q, S @ nu, self._prm)
        M = np.asarray(M, dtype=np.float64)
        h = np.asarray(M @ np.ravel(Sdot_nu) + np.ravel(b), dtype=np.float64)
        return S.T @ M @ S, S.T @ h

    def terms(
        self, q: object, nu: object
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(M_h (2x2), c_h (2), T_h (2xm), M_p (mxm), c_p (m)) of (1)-(2), SI units."""
        M_red, h_red = self._reduced(*self._state(q, nu))
        return M_red[:2, :2], h_red[:2], M_red[:2, 2:], M_red[2:, 2:], h_red[2:]

    def mass_matrix(self, q: object) -> np.ndarray:
        """M_red(q) = S^T M S, ((2+m) x (2+m)) [kg, kg m, kg m^2]."""
        q = self._vector("q", q, self.nq)
        return self._reduced(q, np.zeros(self.nv))[0]

    def forward_dynamics(self, q: object, nu: object, u: object) -> np.ndarray:
        """nu_dot solving M_red nu_dot + h_red = [0; u], (1)-(2)."""
        q, nu = self._state(q, nu)
        u = self._vector("u", u, self.m)
        M_red, h_red = self._reduced(q, nu)
        rhs = np.concatenate([np.zeros(2), u]) - h_red
        return np.linalg.solve(M_red, rhs)

    def qdot(self, q: object, nu: object) -> np.ndarray:
        """qdot = S(q) nu, (3)-(5)."""
        q, nu = self._state(q, nu)
        return self.constraint_map(q) @ nu

    def kinetic_energy(self, q: object, qdot: object) -> float:
        """Kinetic energy qdot^T M(q) qdot / 2 of hoop and pole [J] for any qdot (nq),
        constrained or not (the unconstrained system of the derivation).
        """
        q, qdot = self._vector("q", q, self.nq), self._vector("qdot", qdot, self.nq)
        M, _ = self._model.dynamics(q, qdot, self._prm)
        return float(0.5 * qdot @ np.asarray(M, dtype=np.float64) @ qdot)

    def potential_energy(self, q: object) -> float:
        """Gravitational energy of hoop and pole [J], zero at world z = 0."""
        q = self._vector("q", q, self.nq)
        return float(self._model.potential(q, self._prm))

    def energy(self, q: object, nu: object) -> float:
        """Kinetic plus potential energy of hoop and pole [J] (V = 0 at world z = 0)."""
        q, nu = self._state(q, nu)
        return self.kinetic_energy(q, self.constraint_map(q) @ nu) + self.potential_energy(q)

    def hoop_center_world(self, q: object) -> np.ndarray:
        """World position of the hoop centre o_p + R o_h [m], shape (3,)."""
        q = self._vector("q", q, self.nq)
        return np.ravel(np.asarray(self._model.hoop_centre(q, self._prm), dtype=np.float64))

    def contact_slip(self, q: object, nu: object) -> np.ndarray:
        """Rolling check, shape (4,): the velocity relative to the pole of the hoop's
        material point at the contact, pole frame [m/s] (3 entries), and the hoop's relative spin
        about the contact normal x_c [rad/s]; all zero under (3)-(5).
        """
        q, nu = self._state(q, nu)
        qd = self.constraint_map(q) @ nu
        return np.ravel(np.asarray(self._model.slip(q, qd, self._prm), dtype=np.float64))
