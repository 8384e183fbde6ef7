"""Inverse contact kinematics (SPEC §1): hoop and pole poses in the world -> q_c.

The forward map is `hoop_core.kinematics` (contact_frame, hoop_rotation_in_pole) with the
pole pose: q_c = [gamma, psi, z_o, theta, phi] [rad, rad, m, rad, rad] and the pole pose
(R_wp, o_p) give the hoop body pose (R_wh, o_h), z_h the symmetry axis, x_h = -u at
gamma = 0. The inverse, in the pole frame p:

1. the ring is the circle of radius l_h about o_h in the plane normal to z_h; the contact
   point c is the ring point nearest the pole axis (the global minimum of the horizontal
   distance rho(a) of the ring point at angle a, found by sampling and Newton);
2. theta = atan2(c_y, c_x), z_o = c_z; x_c and e_theta follow from theta;
3. u = (o_h - c) / l_h, y_c = z_h x u (the ring tangent at c, perpendicular to x_c because
   c is a critical point of rho), z_c = x_c x y_c; phi from y_c = cos(phi) e_theta -
   sin(phi) e_z, psi from u = -cos(psi) x_c + sin(psi) z_c;
4. gamma from x_h = cos(gamma) (-u) + sin(gamma) (z_h x -u).

A pose is a contact configuration when rho(c) = r_p: the residual rho - r_p [m] measures
how far it is from one. For a pose off the contact manifold (a noisy measurement) the
same construction is the projection that moves the hoop along x_c onto the pole: the
rotation is kept and only the radial offset (rho - r_p) x_c of the centre is dropped.
Angles come in (-pi, pi] (atan2), or gamma and theta on the branch nearest a reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hoop_core.kinematics import contact_frame
from hoop_core.model import check_vector
from hoop_core.params import Params

ANGLE_INDICES = (0, 1, 3, 4)  # gamma, psi, theta, phi in q_c: wrapped; z_o is a length
_N_SAMPLES = 64  # ring samples for the global minimum of rho before Newton
_GRID = np.linspace(-math.pi, math.pi, _N_SAMPLES, endpoint=False)
_GRID_TRIG = np.vstack([np.cos(_GRID), np.sin(_GRID), np.cos(2.0 * _GRID), np.sin(2.0 * _GRID)])
_E_Z = np.array([0.0, 0.0, 1.0])


def wrap_angle(angle: np.ndarray | float) -> np.ndarray | float:
    """Angle(s) [rad] wrapped to [-pi, pi)."""
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi


def check_rotation(R: np.ndarray, name: str, tol: float = 1e-6) -> np.ndarray:
    """R as a float (3, 3) rotation matrix, or a ValueError naming it."""
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3):
        raise ValueError(f"{name} must have shape (3, 3), got {R.shape}")
    if not np.isfinite(R).all():
        raise ValueError(f"{name} contains non-finite values: {R}")
    error = np.abs(R.T @ R - np.eye(3)).max()
    if error > tol or np.linalg.det(R) <= 0.0:
        raise ValueError(f"{name} is not a rotation matrix (|R^T R - I| = {error:.2e})")
    return R


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors (np.cross is slow on single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _nearest_ring_angle(o: np.ndarray, e1: np.ndarray, e2: np.ndarray, l_h: float) -> float:
    """Angle a of the ring point o + l_h (cos a e1 + sin a e2) nearest the z axis.

    rho(a)^2 = f(a) = k0 + a1 cos a + b1 sin a + a2 cos 2a + b2 sin 2a on the horizontal
    components; global minimum by sampling, then Newton on f'(a) = 0.
    """
    (ox, oy), (px, py), (rx, ry) = o[:2].tolist(), e1[:2].tolist(), e2[:2].tolist()
    a1, b1 = 2.0 * l_h * (ox * px + oy * py), 2.0 * l_h * (ox * rx + oy * ry)
    a2 = 0.5 * l_h**2 * (px * px + py * py - rx * rx - ry * ry)
    b2 = l_h**2 * (px * rx + py * ry)
    a = float(_GRID[np.argmin(np.array([a1, b1, a2, b2]) @ _GRID_TRIG)])
    half_spacing = math.pi / _N_SAMPLES
    for _ in range(30):
        c1, s1, c2, s2 = math.cos(a), math.sin(a), math.cos(2.0 * a), math.sin(2.0 * a)
        d1 = -a1 * s1 + b1 * c1 - 2.0 * a2 * s2 + 2.0 * b2 * c2
        d2 = -a1 * c1 - b1 * s1 - 4.0 * a2 * c2 - 4.0 * b2 * s2
        if d2 <= 0.0:
            break
        step = min(max(d1 / d2, -half_spacing), half_spacing)
        a -= step
        if abs(step) < 1e-12:  # quadratic convergence: what is left is rounding
            return a
    raise ValueError(
        "contact point not resolved: the ring's distance to the pole axis has no regular "
        "minimum (degenerate geometry, e.g. cos^2(phi) near r_p / l_h)"
    )


@dataclass(frozen=True)
class _Contact:
    """The construction of the module docstring (steps 1-4) for a hoop pose (R_ph, o_ph)
    in the pole frame: a [rad] the ring angle of the contact point c [m] (radial = cos a
    x_h + sin a y_h = -u, the unit vector from the centre to c; gamma = -a), rho [m] the
    distance of c to the pole axis, and the unit vectors x_c, e_theta, y_c, z_c."""

    R_ph: np.ndarray
    a: float
    radial: np.ndarray
    c: np.ndarray
    rho: float
    x_c: np.ndarray
    e_theta: np.ndarray
    y_c: np.ndarray
    z_c: np.ndarray

    def coordinates(self, r_p: float) -> tuple[np.ndarray, float]:
        """(q_c, rho - r_p [m]) (steps 2-4)."""
        c, radial, u, y_c = self.c, self.radial, -self.radial, self.y_c
        e1, z_h = self.R_ph[:, 0], self.R_ph[:, 2]
        phi = math.atan2(-y_c[2], y_c @ self.e_theta)
        psi = math.atan2(u @ self.z_c, -(u @ self.x_c))
        # x_h = cos(gamma) x0 + sin(gamma) z_h x x0 with x0 = -u = radial.
        gamma = math.atan2(e1 @ _cross(z_h, radial), e1 @ radial)
        theta = math.atan2(c[1], c[0])
        return np.array([gamma, psi, c[2], theta, phi]), self.rho - r_p


def _contact(R_ph: np.ndarray, o_ph: np.ndarray, params: Params) -> _Contact:
    """The construction for the hoop pose (R_ph, o_ph) in the pole frame; ValueError if
    the ring does not encircle the pole axis."""
    z_h = R_ph[:, 2]
    l_h = params.l_h
    if abs(z_h[2]) < 1e-12:
        raise ValueError("the hoop ring does not encircle the pole: its plane is parallel "
                         "to the pole axis")
    # Where the pole axis pierces the ring plane, relative to the hoop centre.
    pierce = np.array([0.0, 0.0, (z_h @ o_ph) / z_h[2]]) - o_ph
    if np.linalg.norm(pierce) >= l_h:
        raise ValueError(
            f"the hoop ring does not encircle the pole: the pole axis meets the ring plane "
            f"{np.linalg.norm(pierce):.4f} m from the hoop centre (hoop radius l_h = {l_h} m)"
        )
    a = _nearest_ring_angle(o_ph, R_ph[:, 0], R_ph[:, 1], l_h)
    radial = math.cos(a) * R_ph[:, 0] + math.sin(a) * R_ph[:, 1]  # centre -> c, = -u
    c = o_ph + l_h * radial
    rho = math.hypot(c[0], c[1])
    x_c = np.array([c[0] / rho, c[1] / rho, 0.0])
    e_theta = np.array([-x_c[1], x_c[0], 0.0])
    y_c = _cross(z_h, -radial)
    return _Contact(R_ph, a, radial, c, rho, x_c, e_theta, y_c, _cross(x_c, y_c))


def contact_in_pole_frame(
    R_ph: np.ndarray, o_ph: np.ndarray, params: Params
) -> tuple[np.ndarray, float]:
    """(q_c, residual) for the hoop pose (R_ph, o_ph) in the pole frame, without the
    contact tolerance check: residual = rho - r_p [m] (distance of the ring's point nearest
    the pole axis minus the pole radius; 0 for a contact configuration).

    Raises ValueError if the ring does not encircle the pole axis.
    """
    return _contact(R_ph, o_ph, params).coordinates(params.r_p)


def _skew(v: np.ndarray) -> np.ndarray:
    """[v]_x (3, 3): [v]_x w = v x w."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _atan2_rate(y: float, x: float, dy: np.ndarray, dx: np.ndarray) -> np.ndarray:
    """d atan2(y, x) from the derivatives dy, dx (6,)."""
    return (x * dy - y * dx) / (x * x + y * y)


def contact_jacobian(
    R_ph: np.ndarray, o_ph: np.ndarray, params: Params
) -> tuple[np.ndarray, float, np.ndarray]:
    """(q_c, residual, J) of `contact_in_pole_frame` with its Jacobian J (6, 6) = d [q_c;
    residual] / d delta, delta = (translation [m], rotation vector [rad]) of the hoop pose
    in pole-frame axes (o_ph + delta[:3], exp([delta[3:]]_x) R_ph: the convention of
    `hoop_core.vision.pnp.perturb_pose` in the pole frame).

    Analytic, by the chain rule through the construction; the contact angle a moves with
    the pose by the implicit function theorem on g(a) = f'(a) / 2 = (P p) . (l_h P t) = 0,
    p = o + l_h r(a) the ring point, r = cos a e1 + sin a e2, t = dr/da and P the
    projection onto the pole's xy plane: da = -(dg / d delta) / (dg / da).
    """
    k = _contact(R_ph, o_ph, params)
    l_h = params.l_h
    e1, e2, z_h = R_ph[:, 0], R_ph[:, 1], R_ph[:, 2]
    r, x_c, e_theta, y_c, z_c = k.radial, k.x_c, k.e_theta, k.y_c, k.z_c
    u = -r
    t = math.cos(k.a) * e2 - math.sin(k.a) * e1
    Pt = np.array([t[0], t[1], 0.0])
    Pp = np.array([k.c[0], k.c[1], 0.0])
    # A vector's derivative is (3, 6): the columns d/d delta_i; d(w x v)/dw = -[v]_x.
    eye_zero = np.hstack([np.eye(3), np.zeros((3, 3))])

    def rotated(v: np.ndarray) -> np.ndarray:
        """d v / d delta of a vector carried by the hoop's rotation."""
        return np.hstack([np.zeros((3, 3)), -_skew(v)])

    g_a = l_h * (Pt @ t) - Pp @ r  # (dg/da) / l_h > 0 at the minimum of rho
    g_delta = np.concatenate([Pt, l_h * _cross(r, Pt) + _cross(t, Pp)])  # (dg/d delta) / l_h
    da = -g_delta / g_a
    d_radial = rotated(r) + np.outer(t, da)
    dc = eye_zero + l_h * d_radial
    d_rho = x_c @ dc
    d_theta = e_theta @ dc / k.rho
    dx_c = np.outer(e_theta, d_theta)
    de_theta = -np.outer(x_c, d_theta)
    du = -d_radial
    dz_h = rotated(z_h)
    dy_c = _skew(z_h) @ du - _skew(u) @ dz_h
    dz_c = _skew(x_c) @ dy_c - _skew(y_c) @ dx_c
    d_phi = _atan2_rate(-y_c[2], y_c @ e_theta, -dy_c[2], e_theta @ dy_c + y_c @ de_theta)
    d_psi = _atan2_rate(u @ z_c, -(u @ x_c), z_c @ du + u @ dz_c, -(x_c @ du + u @ dx_c))
    zh_r = _cross(z_h, r)
    de1 = rotated(e1)
    d_gamma = _atan2_rate(
        e1 @ zh_r, e1 @ r,
        zh_r @ de1 + e1 @ (_skew(z_h) @ d_radial - _skew(r) @ dz_h), r @ de1 + e1 @ d_radial)
    q_c, residual = k.coordinates(params.r_p)
    return q_c, residual, np.vstack([d_gamma, d_psi, dc[2], d_theta, d_phi, d_rho])


def _unwrap(q_c: np.ndarray, reference: np.ndarray | None) -> np.ndarray:
    """gamma and theta moved by whole turns to the branch nearest reference[0], [3]."""
    if reference is not None:
        reference = check_vector(reference, 5, "reference")
        for i in (0, 3):
            q_c[i] += 2.0 * math.pi * round((reference[i] - q_c[i]) / (2.0 * math.pi))
    return q_c


def _pose_in_pole(
    R_wh: np.ndarray, o_h: np.ndarray, R_wp: np.ndarray, o_p: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Validated world poses -> hoop pose (R_ph, o_ph) in the pole frame."""
    R_wh, R_wp = check_rotation(R_wh, "R_wh"), check_rotation(R_wp, "R_wp")
    o_h, o_p = check_vector(o_h, 3, "o_h"), check_vector(o_p, 3, "o_p")
    return R_wp.T @ R_wh, R_wp.T @ (o_h - o_p)


def _check_contact(q_c: np.ndarray, residual: float, params: Params, tol: float) -> None:
    """ValueError unless the ring touches the pole within tol [m] inside its length."""
    if not abs(residual) <= tol:
        side = "clear of" if residual > 0.0 else "inside"
        raise ValueError(
            f"not a contact configuration: the ring's point nearest the pole axis is "
            f"{abs(residual):.3e} m {side} the pole surface (distance residual "
            f"{residual:.3e} m, tolerance {tol:.1e} m)"
        )
    if abs(q_c[2]) > 0.5 * params.l_p:
        raise ValueError(
            f"not a contact configuration: the contact height z_o = {q_c[2]:.4f} m lies "
            f"beyond the pole's end (|z_o| > l_p / 2 = {0.5 * params.l_p} m)"
        )


def contact_from_hoop_pose(
    R_wh: np.ndarray,
    o_h: np.ndarray,
    R_wp: np.ndarray,
    o_p: np.ndarray,
    params: Params,
    tol: float = 1e-6,
    reference: np.ndarray | None = None,
) -> np.ndarray:
    """q_c = [gamma, psi, z_o, theta, phi] of the hoop pose (R_wh, o_h) on the pole (R_wp,
    o_p), all in the world frame [m]; the inverse of the forward kinematics of SPEC §1.

    Angles in (-pi, pi], or gamma and theta on the branch nearest `reference` (a q_c).
    Raises ValueError when the pose is not a contact configuration: the ring does not
    encircle the pole, misses (or cuts) the pole surface by more than tol [m], or touches
    it beyond the pole's ends.
    """
    q_c, residual = contact_in_pole_frame(*_pose_in_pole(R_wh, o_h, R_wp, o_p), params)
    _check_contact(q_c, residual, params, tol)
    return _unwrap(q_c, reference)


def contact_rates_from_twist(
    q_c: np.ndarray, w_rel_p: np.ndarray, params: Params
) -> tuple[float, float]:
    """(gamma_dot, psi_dot) [rad/s] from the hoop's angular velocity relative to the pole,
    w_rel_p [rad/s] in the pole frame.

    SPEC §1: w = theta_dot e_z - phi_dot x_c + psi_dot y_c + gamma_dot z_h; with the
    constraints (3)-(5), w = gamma_dot a + psi_dot y_c, a = (l_h cos(phi) / r_p) e_z +
    sin(psi) x_c + z_h. The 3 components are fitted in the least-squares sense (exact for
    a rolling twist; a and y_c are independent since a has the unit component z_h normal
    to y_c).
    """
    q_c = check_vector(q_c, 5, "q_c")
    w = check_vector(w_rel_p, 3, "w_rel_p")
    frame = contact_frame(q_c, params)
    psi, phi = q_c[1], q_c[4]
    a = params.l_h * math.cos(phi) / params.r_p * _E_Z + math.sin(psi) * frame.x_c + frame.z_h
    basis = np.column_stack([a, frame.y_c])
    (gamma_dot, psi_dot), *_ = np.linalg.lstsq(basis, w, rcond=None)
    return float(gamma_dot), float(psi_dot)


@dataclass(frozen=True)
class ContactMeasurement:
    """q_c from a measured hoop pose, with its covariance.

    q_c [rad, m] and covariance (5, 5) in q_c order, conditioned on the contact (below);
    residual [m]: distance of the measured ring from the pole surface (rho - r_p) and
    residual_std [m] its standard deviation from the pose covariance: residual /
    residual_std is a consistency statistic of the measured pose.
    """

    q_c: np.ndarray
    covariance: np.ndarray
    residual: float
    residual_std: float


def contact_measurement(
    R_wh: np.ndarray,
    o_h: np.ndarray,
    pose_covariance: np.ndarray,
    R_wp: np.ndarray,
    o_p: np.ndarray,
    params: Params,
    tol: float = 0.02,
    reference: np.ndarray | None = None,
) -> ContactMeasurement:
    """q_c and its covariance from a measured hoop pose with covariance Sigma (6, 6).

    pose_covariance: ROS PoseWithCovariance order (x, y, z, rot x, rot y, rot z), world
    frame, as `hoop_core.vision.pnp.perturb_pose` defines it. J = d [q_c; residual] / d pose
    (`contact_jacobian`, analytic, turned to world axes), C = J Sigma J^T. The true pose is
    a contact configuration (residual 0), so q_c is conditioned on it:
    q_c = q_c0 - C_qr residual / C_rr, covariance C_qq - C_qr C_rq / C_rr (the linearized
    minimum-variance projection onto the contact manifold; q_c0 is the radial projection
    of `contact_from_hoop_pose`). tol [m] is the largest distance residual accepted (a
    sanity bound, default 2 cm); ValueError beyond it, as `contact_from_hoop_pose` raises.
    """
    sigma = np.asarray(pose_covariance, dtype=float)
    if sigma.shape != (6, 6) or not np.isfinite(sigma).all():
        raise ValueError(f"pose_covariance must be a finite (6, 6) array, got {sigma.shape}")
    R_ph, o_ph = _pose_in_pole(R_wh, o_h, R_wp, o_p)
    q_c, residual, jacobian = contact_jacobian(R_ph, o_ph, params)
    _check_contact(q_c, residual, params, tol)
    # World-axes perturbations are R_wp^T of them in the pole frame (both halves).
    R_pw = np.asarray(R_wp, dtype=float).T
    jacobian = np.hstack([jacobian[:, :3] @ R_pw, jacobian[:, 3:] @ R_pw])
    C = jacobian @ sigma @ jacobian.T
    c_qr, c_rr = C[:5, 5], C[5, 5]
    q_c = q_c - c_qr * (residual / c_rr)
    covariance = C[:5, :5] - np.outer(c_qr, c_qr) / c_rr
    return ContactMeasurement(
        q_c=_unwrap(q_c, reference), covariance=0.5 * (covariance + covariance.T),
        residual=residual, residual_std=math.sqrt(c_rr),
    )
