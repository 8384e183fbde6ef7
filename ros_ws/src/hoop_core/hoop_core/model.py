"""The hoop-and-pole dynamics model (paper (1)-(5), SPEC §1-§2), built on Pinocchio.

A carrier's joints (the free pole's of SPEC §1, or a manipulator holding the pole) end in
the pole body; a serial chain of standard joints for the contact coordinates (theta, z_o,
the offset r_p, phi, psi, the offset l_h, gamma) hangs on the pole frame and ends in the
hoop body. Pinocchio gives the unconstrained mass matrix M and nonlinear effects of that
tree; the rolling constraints (3)-(5), qdot = S(q) nu, reduce it by Lagrange-d'Alembert:

    S^T M S nu_dot + S^T (M S_dot nu + nle(q, S nu)) = [0; u].

Conventions (SPEC §1): q = [gamma, psi, z_o, theta, phi, q_p...],
nu = [gamma_dot, psi_dot, qp_dot...], q_p the carrier's coordinates, u the generalized
forces conjugate to them. SI units; world z up, gravity -g0 z_w.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from hoop_core.kinematics import rolling_rates
from hoop_core.params import CONTACT_COORDS, HOOP_COORDS, Params, pole_coordinate_names

# Pole joints for each coordinate name (SPEC §1 table): translations along the world
# axes, then R = Rx(alpha1) Ry(alpha2) [Rz(alpha3)] as a serial chain.
_POLE_JOINTS = {
    "x": pin.JointModelPX,
    "y": pin.JointModelPY,
    "z": pin.JointModelPZ,
    "alpha1": pin.JointModelRX,
    "alpha2": pin.JointModelRY,
    "alpha3": pin.JointModelRZ,
}

_dposv = lapack.dposv  # Cholesky solve of a symmetric positive definite system

# Index of each contact coordinate in the Pinocchio tree, after the m pole joints.
_PIN_THETA, _PIN_Z_O, _PIN_PHI, _PIN_PSI, _PIN_GAMMA = range(5)


@dataclass(frozen=True)
class ContactWrench:
    """Wrench of the pole on the hoop at the contact point, in the contact frame.

    normal [N] along x_c (positive: the pole pushes the hoop, contact holds);
    tangential [N] along (y_c, z_c); torsion [N m] about x_c (the no-spin constraint);
    rolling_moment [N m] about (y_c, z_c): zero for an ideal rolling contact, kept as a
    consistency check. force_world [N] is the same force in world coordinates.
    """

    normal: float
    tangential: np.ndarray
    torsion: float
    rolling_moment: np.ndarray
    force_world: np.ndarray

    @property
    def friction_ratio(self) -> float:
        """|F_t| / F_n: the friction coefficient the contact needs (inf if F_n <= 0)."""
        if self.normal <= 0.0:
            return math.inf
        tangential = self.tangential
        return math.sqrt(tangential.dot(tangential)) / self.normal  # np.linalg.norm's sum


def check_vector(value: np.ndarray, size: int, name: str) -> np.ndarray:
    """`value` as a float64 vector of `size` finite entries, or a ValueError naming it."""
    array = value if type(value) is np.ndarray else np.asarray(value, dtype=float)
    if array.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {array.shape}")
    if array.dtype != np.float64:
        array = array.astype(float)
    # A finite sum means every entry is finite (cheap, and silent on overflow); an inf or
    # NaN sum may also be an overflow of finite entries, which the exact test tells apart.
    if not (math.isfinite(sum(array.tolist())) or np.isfinite(array).all()):
        raise ValueError(f"{name} contains non-finite values: {array}")
    return array


class StateParts(NamedTuple):
    """A state (q, nu) split by name (SPEC §1): views into q and nu, not copies.

    q_c: contact coordinates [gamma, psi, z_o, theta, phi] [rad, m]; q_p: pole coordinates
    (m entries) [m, rad]; nu_h: hoop rates [gamma_dot, psi_dot] [rad/s]; qp_dot: pole
    rates (m entries) [m/s, rad/s].
    """

    q_c: np.ndarray
    q_p: np.ndarray
    nu_h: np.ndarray
    qp_dot: np.ndarray

    @property
    def x(self) -> np.ndarray:
        """The pole state x = [q_p; qp_dot] of (39) (a new array, 2 m entries)."""
        return np.concatenate([self.q_p, self.qp_dot])


@runtime_checkable
class Carrier(Protocol):
    """What carries the pole: the joints from the world to the pole body (the model is
    general in the pole's degrees of freedom: SPEC §1's configurations, or an arm).

    name: the model's `pole_dofs`; coordinate_names: q_p, in the order of the joints
    `build` appends (each with one position and one velocity coordinate).
    """

    name: str
    coordinate_names: tuple[str, ...]

    def build(self, model: pin.Model, params: Params) -> tuple[int, pin.SE3]:
        """Append the carrier's joints and bodies, the pole's included, to the empty
        `model` (gravity set); return the joint the pole body hangs on and the placement
        in that joint's frame of the pole frame (origin at the pole's centre of mass, z
        along the pole axis), where the contact chain starts."""
        ...


@dataclass(frozen=True)
class FreePole:
    """The pole of SPEC §1's table moving on its own joints: translations along the world
    axes, then R = Rx(alpha1) Ry(alpha2) (38) [Rz(alpha3)] as a serial chain; the pole body is
    the solid cylinder of mass m_p. `name` is one of `params.POLE_DOFS`."""

    name: str

    def __post_init__(self) -> None:
        pole_coordinate_names(self.name)  # ValueError for an unknown configuration

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """q_p's names (SPEC §1)."""
        return pole_coordinate_names(self.name)

    def build(self, model: pin.Model, params: Params) -> tuple[int, pin.SE3]:
        """The pole joints and the cylinder, its frame the last joint's (see Carrier)."""
        identity = pin.SE3.Identity()
        parent = 0
        for name in self.coordinate_names:
            parent = model.addJoint(parent, _POLE_JOINTS[name](), identity, f"pole_{name}")
        pole_inertia = pin.Inertia(
            params.m_p,
            np.zeros(3),
            np.diag(
                [params.pole_transverse_inertia] * 2 + [params.pole_axial_inertia]
            ),
        )
        model.appendBodyToJoint(parent, pole_inertia, identity)
        return parent, identity


def _build_tree(params: Params, carrier: Carrier) -> tuple[pin.Model, int, pin.SE3]:
    """Pinocchio tree: the carrier's joints, then theta, z_o, phi, psi, gamma and the hoop;
    also the joint carrying the pole and the pole frame's placement in it."""
    model = pin.Model()
    model.name = "hoop_pole"
    model.gravity = pin.Motion(np.array([0.0, 0.0, -params.g0]), np.zeros(3))
    identity = pin.SE3.Identity()
    pole_joint, pole_placement = carrier.build(model, params)
    m = len(carrier.coordinate_names)
    if not (model.nq == model.nv == m and pole_joint < model.njoints):
        raise ValueError(
            f"carrier {carrier.name!r} built {model.nq} positions and {model.nv} velocities "
            f"for {m} coordinates (joint {pole_joint} of {model.njoints - 1})"
        )
    # theta: about z_p through the pole axis; z_o: along z_p.
    parent = model.addJoint(pole_joint, pin.JointModelRZ(), pole_placement, "theta")
    parent = model.addJoint(parent, pin.JointModelPZ(), identity, "z_o")
    # phi: the frame at the contact has axes (x_c, e_theta, e_z); y_c = Rx(-phi) e_theta,
    # so phi turns about -x_c.
    at_contact = pin.SE3(np.eye(3), np.array([params.r_p, 0.0, 0.0]))
    parent = model.addJoint(
        parent, pin.JointModelRevoluteUnaligned(-1.0, 0.0, 0.0), at_contact, "phi"
    )
    # psi: about y_c; afterwards the x axis is -u (hoop centre towards the contact).
    parent = model.addJoint(parent, pin.JointModelRY(), identity, "psi")
    # gamma: at the hoop centre o_h = c + l_h u, about z_h = u x y_c, which is -z of
    # the frame left by psi: flip it by Rx(pi) so the joint is a plain z revolute.
    at_centre = pin.SE3(pin.utils.rotate("x", math.pi), np.array([-params.l_h, 0.0, 0.0]))
    parent = model.addJoint(parent, pin.JointModelRZ(), at_centre, "gamma")
    hoop_inertia = pin.Inertia(
        params.m_h,
        np.zeros(3),
        np.diag([params.hoop_diametral_inertia] * 2 + [params.hoop_axial_inertia]),
    )
    model.appendBodyToJoint(parent, hoop_inertia, identity)
    return model, pole_joint, pole_placement


class HoopPoleModel:
    """Reduced dynamics of the hoop rolling on a pole with `pole_dofs` degrees of freedom.

    pole_dofs: a configuration of SPEC §1 (`params.POLE_DOFS`, a `FreePole`) or any
    `Carrier` (e.g. `hoop_core.arm.plant.ArmCarrier`: an arm's joints, u its torques).
    Arrays are numpy float64. q has 5 + m entries, nu 2 + m, u m (forces [N] on the
    translations, torques [N m] conjugate to the angles), where m = len(pole_names).
    """

    def __init__(self, params: Params, pole_dofs: str | Carrier = "xy_rxry") -> None:
        if not isinstance(params, Params):
            raise TypeError(f"params must be a hoop_core.Params, got {type(params).__name__}")
        self.params = params
        self.carrier = pole_dofs if isinstance(pole_dofs, Carrier) else FreePole(pole_dofs)
        self.pole_dofs = self.carrier.name
        self.pole_names = self.carrier.coordinate_names
        self.m = len(self.pole_names)
        self.nq = 5 + self.m
        self.nv = 2 + self.m
        self.pin_model, self._pole_joint, self._pole_placement = _build_tree(
            params, self.carrier)
        self.pin_data = self.pin_model.createData()
        m = self.m
        # Pinocchio's coordinate order as indices into q (SPEC order).
        self._pin_from_q = np.array([*range(5, 5 + m), 3, 2, 4, 1, 0])
        self._q_from_pin = np.argsort(self._pin_from_q)
        self._hoop_joint = self.pin_model.getJointId("gamma")
        self._phi_joint = self.pin_model.getJointId("phi")
        self._theta_joint = self.pin_model.getJointId("theta")
        # References into pin_data (they follow its updates): the hoop's and phi's
        # placements and the wrench transmitted to the hoop, for contact_wrench.
        self._oM_hoop = self.pin_data.oMi[self._hoop_joint]
        self._oM_phi = self.pin_data.oMi[self._phi_joint]
        self._f_hoop = self.pin_data.f[self._hoop_joint]
        # Constant part of S (Pinocchio rows, nu columns); the gamma column is filled
        # per state.
        self._S = np.zeros((5 + m, 2 + m))
        self._S[np.arange(m), 2 + np.arange(m)] = 1.0
        self._S[m + _PIN_PSI, 1] = 1.0
        self._S[m + _PIN_GAMMA, 0] = 1.0
        self._S_T = self._S.T  # a view: S^T follows S's per-state entries
        self._drift = np.zeros(5 + m)  # S_dot nu, Pinocchio rows; filled per state
        self._forces = np.zeros(2 + m)  # [0; u], the generalized forces on nu; per input
        self._theta_rate = params.l_h / params.r_p

    # ---- input checks -------------------------------------------------------------
    def check_state(self, q: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Validate sizes and finiteness of (q, nu); returns them as float arrays."""
        return check_vector(q, self.nq, "q"), check_vector(nu, self.nv, "nu")

    def split(self, q: np.ndarray, nu: np.ndarray) -> StateParts:
        """(q_c, q_p, nu_h, qp_dot) of the state (q, nu), as views into them (no copy, no
        finiteness check: `check_state` does that); ValueError if q, nu are not vectors
        of 5 + m and 2 + m entries."""
        q, nu = np.asarray(q), np.asarray(nu)
        if q.shape != (self.nq,) or nu.shape != (self.nv,):
            raise ValueError(
                f"split needs q of shape ({self.nq},) and nu of shape ({self.nv},), "
                f"got {q.shape} and {nu.shape}"
            )
        n_c, n_h = len(CONTACT_COORDS), len(HOOP_COORDS)
        return StateParts(q_c=q[:n_c], q_p=q[n_c:], nu_h=nu[:n_h], qp_dot=nu[n_h:])

    # ---- constraint map (3)-(5) --------------------------------------------------
    def _constraint(self, q: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """S(q) (Pinocchio rows, nu columns) with qdot = S nu, and the drift S_dot nu.

        Both are the model's buffers, overwritten by the next call: use them at once."""
        m, l_h = self.m, self.params.l_h
        psi, phi, gamma_dot = q.item(1), q.item(4), nu.item(0)
        theta_rate, z_o_rate, phi_rate = rolling_rates(psi, phi, l_h, self.params.r_p)
        S = self._S
        S[m + _PIN_THETA, 0] = theta_rate
        S[m + _PIN_Z_O, 0] = z_o_rate
        S[m + _PIN_PHI, 0] = phi_rate
        phi_dot = phi_rate * gamma_dot
        drift = self._drift
        drift[m + _PIN_THETA] = -self._theta_rate * math.sin(phi) * phi_dot * gamma_dot
        drift[m + _PIN_Z_O] = -l_h * math.cos(phi) * phi_dot * gamma_dot
        drift[m + _PIN_PHI] = -math.cos(psi) * nu.item(1) * gamma_dot
        return S, drift

    def qdot(self, q: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """All coordinate rates [gamma, psi, z_o, theta, phi, q_p]_dot from nu, (3)-(5)."""
        q, nu = self.check_state(q, nu)
        S, _ = self._constraint(q, nu)
        return S.dot(nu)[self._q_from_pin]

    # ---- dynamics (1)-(2) -----------------------------------------------------------
    def _reduced(
        self, q: np.ndarray, S: np.ndarray, v_pin: np.ndarray, drift: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(S^T M S, S^T (M S_dot nu + nle)) in nu order, with v_pin = S nu (S the buffer
        of `_constraint`, whose transpose view is `_S_T`)."""
        q_pin = q[self._pin_from_q]
        tau = pin.rnea(self.pin_model, self.pin_data, q_pin, v_pin, drift)
        M = pin.crba(self.pin_model, self.pin_data, q_pin)
        S_T = self._S_T
        return S_T.dot(M).dot(S), S_T.dot(tau)

    def _reduced_at(self, q: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        S, drift = self._constraint(q, nu)
        return self._reduced(q, S, S.dot(nu), drift)

    def _motion(self, q: np.ndarray, nu: np.ndarray, u: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """(v_pin = S nu, nu_dot) at (q, nu) under u: the one evaluation of the dynamics
        behind `rhs` and `forward_dynamics` (inputs not validated); nu_dot solves
        M_red nu_dot = [0; u] - h."""
        S, drift = self._constraint(q, nu)
        v_pin = S.dot(nu)
        M_red, b = self._reduced(q, S, v_pin, drift)
        forces = self._forces
        forces[2:] = u
        np.subtract(forces, b, out=b)
        # M_red is symmetric positive definite; its transpose view is the same matrix in
        # the Fortran order LAPACK works in, so no copy (arguments: lower, overwrite_a,
        # overwrite_b).
        _, nu_dot, info = _dposv(M_red.T, b, 0, 1, 1)
        if info != 0:
            raise np.linalg.LinAlgError(f"reduced mass matrix not positive definite at q = {q}")
        return v_pin, nu_dot

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Reduced mass matrix [[M_h, T_h], [T_h^T, M_p]] of (1)-(2), (2+m) x (2+m) [SI]."""
        q, nu = self.check_state(q, np.zeros(self.nv))
        return self._reduced_at(q, nu)[0]

    def terms(
        self, q: np.ndarray, nu: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(M_h, c_h, T_h, M_p, c_p) of the paper's (1)-(2) at (q, nu)."""
        q, nu = self.check_state(q, nu)
        M_red, h = self._reduced_at(q, nu)
        return M_red[:2, :2], h[:2], M_red[:2, 2:], M_red[2:, 2:], h[2:]

    def forward_dynamics(self, q: np.ndarray, nu: np.ndarray, u: np.ndarray) -> np.ndarray:
        """nu_dot = [gamma_dd, psi_dd, qp_dd] of (1)-(2) under the pole input u [N, N m];
        ValueError if the inputs are not finite or so large that the accelerations
        overflow."""
        q, nu = self.check_state(q, nu)
        u = check_vector(u, self.m, "u")
        nu_dot = self._motion(q, nu, u)[1]
        if not np.isfinite(nu_dot).all():
            raise ValueError(f"non-finite accelerations {nu_dot.tolist()}: state or input too "
                             f"large for float64")
        return nu_dot

    def rhs(self, y: np.ndarray, u: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """d/dt [q; nu] for the stacked state y = [q; nu], written into `out` if given
        (integrators' fast path; inputs are not validated)."""
        nq = self.nq
        v_pin, nu_dot = self._motion(y[:nq], y[nq:], u)
        if out is None:
            out = np.empty(nq + self.nv)
        out[:nq] = v_pin[self._q_from_pin]
        out[nq:] = nu_dot
        return out

    def state_derivative(
        self, q: np.ndarray, nu: np.ndarray, u: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(q_dot, nu_dot); inputs assumed already validated."""
        ydot = self.rhs(np.concatenate([q, nu]), u)
        return ydot[: self.nq], ydot[self.nq :]

    # ---- energy, poses, contact wrench -----------------------------------------
    def energy(self, q: np.ndarray, nu: np.ndarray) -> float:
        """Total mechanical energy of hoop and pole [J] (potential zero at world z = 0)."""
        q, nu = self.check_state(q, nu)
        q_pin = q[self._pin_from_q]
        v_pin = self._constraint(q, nu)[0].dot(nu)
        kinetic = pin.computeKineticEnergy(self.pin_model, self.pin_data, q_pin, v_pin)
        potential = pin.computePotentialEnergy(self.pin_model, self.pin_data, q_pin)
        return float(kinetic + potential)

    def hoop_pose_world(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(R_wh, o_h) of the hoop body frame: z_h its axis, x_h = -u at gamma = 0 [m]."""
        q, _ = self.check_state(q, np.zeros(self.nv))
        pin.forwardKinematics(self.pin_model, self.pin_data, q[self._pin_from_q])
        placement = self.pin_data.oMi[self._hoop_joint]
        return placement.rotation.copy(), placement.translation.copy()

    def pole_pose_world(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(R_wp, o_p): pole frame orientation and centre of mass in the world [m]."""
        q, _ = self.check_state(q, np.zeros(self.nv))
        pin.forwardKinematics(self.pin_model, self.pin_data, q[self._pin_from_q])
        placement = self.pin_data.oMi[self._pole_joint] * self._pole_placement
        return placement.rotation.copy(), placement.translation.copy()

    def _transmitted(self, q: np.ndarray, nu: np.ndarray, nu_dot: np.ndarray) -> None:
        """Validated RNEA for the motion (q, nu, nu_dot): pin_data.f holds the wrench each
        joint transmits to its subtree (in the joint's frame), pin_data.oMi the placements."""
        q, nu = self.check_state(q, nu)
        nu_dot = check_vector(nu_dot, self.nv, "nu_dot")
        q_pin = q[self._pin_from_q]
        S, drift = self._constraint(q, nu)
        a_pin = S.dot(nu_dot) + drift
        pin.rnea(self.pin_model, self.pin_data, q_pin, S.dot(nu), a_pin)
        pin.forwardKinematics(self.pin_model, self.pin_data, q_pin)  # rnea leaves oMi stale

    def contact_wrench(self, q: np.ndarray, nu: np.ndarray, nu_dot: np.ndarray) -> ContactWrench:
        """Wrench of the pole on the hoop, at the contact point, for the motion (q, nu, nu_dot).

        From Newton-Euler on the hoop (Pinocchio's RNEA: the wrench the contact chain
        transmits to the hoop body), moved to the contact point and expressed in the
        contact frame (x_c, y_c, z_c) of SPEC §1. A positive normal force is the contact
        condition, of which (46) is the paper's steady-state estimate.
        """
        self._transmitted(q, nu, nu_dot)
        # Wrench on the hoop about its centre, in the hoop joint frame; moved to the world
        # (about the world origin), then to the contact frame (origin at c, axes
        # (x_c, y_c, z_c)): tau_c = tau_o + (o_h - c) x F. Pinocchio's Force accessors are
        # views into the (temporary) Force, hence the copies.
        world = self._oM_hoop.act(self._f_hoop)
        at_contact = self._oM_phi.actInv(world)
        f_x, f_y, f_z, n_x, n_y, n_z = at_contact.vector.tolist()
        return ContactWrench(
            normal=f_x,
            tangential=np.array([f_y, f_z]),
            torsion=n_x,
            rolling_moment=np.array([n_y, n_z]),
            force_world=world.linear.copy(),
        )

    def hoop_wrench_on_pole(self, q: np.ndarray, nu: np.ndarray, nu_dot: np.ndarray
                            ) -> np.ndarray:
        """The hoop's wrench on the pole [force [N]; moment [N m] about the pole's centre of
        mass], world axes, shape (6,), for the motion (q, nu, nu_dot): what a wrist F/T sensor
        reads of the hoop once the pole's own weight and inertia are subtracted.

        The contact chain is massless up to the hoop, so the wrench the pole transmits to
        it through theta (whose frame's origin is the pole's centre of mass) is the one it
        exerts on the hoop.
        """
        self._transmitted(q, nu, nu_dot)
        wrench = self.pin_data.f[self._theta_joint]
        rotation = self.pin_data.oMi[self._theta_joint].rotation
        return -np.concatenate([rotation @ wrench.linear, rotation @ wrench.angular])

    # ---- validity domain (SPEC §2) ---------------------------------------------
    def domain_violation(self, q: np.ndarray) -> str | None:
        """Why q lies outside the model's validity domain, or None inside it."""
        if not np.isfinite(q).all():
            return "non-finite state"
        return self.geometric_violation(q)

    def geometric_violation(self, q: np.ndarray) -> str | None:
        """The domain check of SPEC §2 for a q known to be finite (integrators' fast path)."""
        p = self.params
        z_o, phi = float(q[2]), float(q[4])
        if z_o > 0.5 * p.l_p:
            return f"hoop left the pole past its upper end (z_o = {z_o:.4f} m)"
        if z_o < -0.5 * p.l_p:
            return f"hoop left the pole past its lower end (z_o = {z_o:.4f} m)"
        if math.cos(phi) ** 2 <= p.r_p / p.l_h:
            return f"ring meets the pole (cos^2(phi) <= r_p/l_h, phi = {phi:.4f} rad)"
        return None

