"""Tests of the independent sympy model (hoop_core.symbolic_model)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from hoop_core.params import POLE_DOFS, Params, pole_coordinate_names
from hoop_core.symbolic_model import SymbolicHoopPoleModel, contact_frame, pole_pose

ALL_DOFS = tuple(POLE_DOFS)


def paper_state(model: SymbolicHoopPoleModel) -> tuple[np.ndarray, np.ndarray]:
    """Initial state of the paper (SPEC §4), pole at rest at q_p = 0."""
    q = np.zeros(model.nq)
    q[:5] = [0.0, 0.05, 0.05, np.pi, -0.05]
    nu = np.zeros(model.nv)
    nu[0] = 0.8
    return q, nu


def random_state(
    model: SymbolicHoopPoleModel, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """A random state inside the validity domain (|phi| well below 1.28 rad)."""
    q = np.concatenate(
        [
            [rng.uniform(-np.pi, np.pi), rng.uniform(-0.6, 0.6), rng.uniform(-0.3, 0.3)],
            [rng.uniform(-np.pi, np.pi), rng.uniform(-0.6, 0.6)],
            rng.uniform(-0.4, 0.4, model.m),
        ]
    )
    nu = np.concatenate([[rng.uniform(0.5, 1.5), rng.uniform(-1, 1)], rng.uniform(-1, 1, model.m)])
    return q, nu


def rk4_step(
    model: SymbolicHoopPoleModel, q: np.ndarray, nu: np.ndarray, u: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """One RK4 step of qdot = S(q) nu, nu_dot = forward_dynamics(q, nu, u)."""

    def f(x: np.ndarray) -> np.ndarray:
        qq, vv = x[: model.nq], x[model.nq :]
        return np.concatenate([model.qdot(qq, vv), model.forward_dynamics(qq, vv, u)])

    x = np.concatenate([q, nu])
    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x[: model.nq], x[model.nq :]


@pytest.fixture(scope="module", params=ALL_DOFS)
def model(request: pytest.FixtureRequest) -> SymbolicHoopPoleModel:
    return SymbolicHoopPoleModel(Params.paper(), request.param)


def test_sizes(model: SymbolicHoopPoleModel) -> None:
    m = len(pole_coordinate_names(model.pole_dofs))
    assert (model.m, model.nq, model.nv) == (m, 5 + m, 2 + m)
    q, nu = paper_state(model)
    M_h, c_h, T_h, M_p, c_p = model.terms(q, nu)
    assert M_h.shape == (2, 2) and c_h.shape == (2,) and T_h.shape == (2, m)
    assert M_p.shape == (m, m) and c_p.shape == (m,)
    assert model.mass_matrix(q).shape == (2 + m, 2 + m)
    assert model.hoop_center_world(q).shape == (3,)


def test_energy_conserved(model: SymbolicHoopPoleModel) -> None:
    """u = 0: total energy conserved over 0.2 s (RK4, 1 ms) from the paper's start."""
    q, nu = paper_state(model)
    u = np.zeros(model.m)
    e0 = model.energy(q, nu)
    energies = []
    for _ in range(200):
        q, nu = rk4_step(model, q, nu, u, 1e-3)
        energies.append(model.energy(q, nu))
    assert np.max(np.abs(np.array(energies) - e0)) / abs(e0) < 1e-8
    assert np.linalg.norm(q[5:]) > 1e-6  # the pole did move: the test is not trivial


def test_mass_matrix_spd(model: SymbolicHoopPoleModel) -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, nu = random_state(model, rng)
        M_red = model.mass_matrix(q)
        np.testing.assert_allclose(M_red, M_red.T, rtol=0, atol=1e-12)
        assert np.linalg.eigvalsh(M_red).min() > 0.0
        M_h, _, T_h, M_p, _ = model.terms(q, nu)
        np.testing.assert_allclose(M_red, np.block([[M_h, T_h], [T_h.T, M_p]]), atol=1e-14)


def test_gamma_cyclic(model: SymbolicHoopPoleModel) -> None:
    rng = np.random.default_rng(2)
    q, nu = random_state(model, rng)
    ref = model.terms(q, nu)
    q[0] += 1.234
    for a, b in zip(ref, model.terms(q, nu), strict=True):
        np.testing.assert_array_equal(a, b)


def test_rolling_without_slipping(model: SymbolicHoopPoleModel) -> None:
    """Under (3)-(5) the hoop point at the contact is at rest relative to the pole."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, nu = random_state(model, rng)
        np.testing.assert_allclose(model.contact_slip(q, nu), 0.0, atol=1e-14)


def test_contact_frame_orthonormal() -> None:
    rng = np.random.default_rng(4)
    psi, z_o, theta, phi = rng.uniform(-1, 1, 4)
    cf = contact_frame(psi, z_o, theta, phi, 0.3, 0.025)
    vec = {k: np.array(v, dtype=float).ravel() for k, v in cf._asdict().items()}
    frame = np.column_stack([vec["x_c"], vec["y_c"], vec["z_c"]])
    np.testing.assert_allclose(frame.T @ frame, np.eye(3), atol=1e-14)
    assert np.linalg.det(frame) == pytest.approx(1.0)
    np.testing.assert_allclose(vec["z_h"], np.cross(vec["u"], vec["y_c"]), atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(vec["o_h"] - vec["c"]), 0.3)


@pytest.mark.parametrize("pole_dofs", ALL_DOFS)
def test_pole_angular_velocity(pole_dofs: str) -> None:
    """Jw qp_dot equals vee(R^T Rdot), with Rdot by central differences."""
    q_p = sp.symbols(list(pole_coordinate_names(pole_dofs)))
    _, R, Jw = pole_pose(pole_dofs, tuple(q_p))
    R_fn, Jw_fn = sp.lambdify([q_p], R), sp.lambdify([q_p], Jw)
    rng = np.random.default_rng(5)
    qp, qp_dot = rng.uniform(-1, 1, len(q_p)), rng.uniform(-1, 1, len(q_p))
    h = 1e-6
    R_dot = (np.array(R_fn(qp + h * qp_dot)) - np.array(R_fn(qp - h * qp_dot))) / (2 * h)
    W = np.array(R_fn(qp)).T @ R_dot
    np.testing.assert_allclose(W, -W.T, atol=1e-9)
    w = np.array([W[2, 1], W[0, 2], W[1, 0]])
    np.testing.assert_allclose(np.array(Jw_fn(qp), dtype=float) @ qp_dot, w, atol=1e-9)


def _rot(axis: int, a: float) -> np.ndarray:
    """Elementary rotation about x (0), y (1) or z (2)."""
    c, s = np.cos(a), np.sin(a)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


def _pole_pose_np(pole_dofs: str, q_p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hand-written pole pose (SPEC §1): translations, then Rx Ry Rz in the listed order."""
    o_p, R = np.zeros(3), np.eye(3)
    for name, value in zip(pole_coordinate_names(pole_dofs), q_p, strict=True):
        if name in ("x", "y", "z"):
            o_p["xyz".index(name)] = value
        else:
            R = R @ _rot(int(name[-1]) - 1, value)
    return o_p, R


def _ring_points(pole_dofs: str, q: np.ndarray, p: Params, n_pts: int = 16) -> np.ndarray:
    """World positions (n_pts x 3) of material points of a thin ring (r_h -> 0).

    The contact-attached hoop frame in the pole frame is F = Rz(theta) Rx(-phi) Ry(pi + psi)
    (its columns are u, y_c, z_h of SPEC §1); the material turns by gamma about z_h, so the
    ring's angular velocity relative to the pole is the SPEC's w.
    """
    gamma, psi, z_o, theta, phi = q[:5]
    o_p, R = _pole_pose_np(pole_dofs, q[5:])
    F = _rot(2, theta) @ _rot(0, -phi) @ _rot(1, np.pi + psi)
    o_h = np.array([p.r_p * np.cos(theta), p.r_p * np.sin(theta), z_o]) + p.l_h * F[:, 0]
    s = 2 * np.pi * np.arange(n_pts) / n_pts
    ring = p.l_h * np.stack([np.cos(s), np.sin(s), np.zeros(n_pts)])
    return (o_p[:, None] + R @ (o_h[:, None] + F @ _rot(2, gamma) @ ring)).T


@pytest.mark.parametrize("pole_dofs", ALL_DOFS)
def test_energy_by_hand(pole_dofs: str) -> None:
    """T and V against a hand model: ring of point masses (r_h -> 0) and a rigid cylinder,
    velocities by central differences, for an arbitrary (unconstrained) qdot.
    """
    p = Params.paper().with_changes(r_h=1e-9)
    model = SymbolicHoopPoleModel(p, pole_dofs)
    rng = np.random.default_rng(6)
    q, _ = random_state(model, rng)
    qdot = rng.uniform(-1, 1, model.nq)
    n_pts, h = 16, 1e-6
    pts = _ring_points(pole_dofs, q, p, n_pts)
    np.testing.assert_allclose(pts.mean(axis=0), model.hoop_center_world(q), atol=1e-14)
    v_pts = _ring_points(pole_dofs, q + h * qdot, p) - _ring_points(pole_dofs, q - h * qdot, p)
    v_pts /= 2 * h
    (op_plus, R_plus), (op_minus, R_minus) = (
        _pole_pose_np(pole_dofs, (q + sign * h * qdot)[5:]) for sign in (1.0, -1.0)
    )
    o_p, R = _pole_pose_np(pole_dofs, q[5:])
    W = R.T @ (R_plus - R_minus) / (2 * h)
    w_body = np.array([W[2, 1], W[0, 2], W[1, 0]])
    v_op = (op_plus - op_minus) / (2 * h)
    inertia = np.diag([p.pole_transverse_inertia] * 2 + [p.pole_axial_inertia])
    T_hand = 0.5 * p.m_h / n_pts * np.sum(v_pts**2)
    T_hand += 0.5 * p.m_p * v_op @ v_op + 0.5 * w_body @ inertia @ w_body
    V_hand = p.g0 * (p.m_p * o_p[2] + p.m_h * pts[:, 2].mean())
    assert model.kinetic_energy(q, qdot) == pytest.approx(T_hand, rel=1e-8)
    assert model.potential_energy(q) == pytest.approx(V_hand, rel=1e-12, abs=1e-14)


@pytest.mark.parametrize("pole_dofs", [d for d in ALL_DOFS if "x" in POLE_DOFS[d]])
def test_linear_momentum_balance(pole_dofs: str) -> None:
    """Newton for the whole system: m_p a_p + m_h a_h = u on the translations of the pole
    (minus the weight on z), a_h from central differences of the hoop centre along the flow.
    """
    p = Params.paper()
    model = SymbolicHoopPoleModel(p, pole_dofs)
    rng = np.random.default_rng(7)
    q, nu = random_state(model, rng)
    u = rng.uniform(-5, 5, model.m)
    nu_dot = model.forward_dynamics(q, nu, u)
    h = 1e-4
    before, after = (model.hoop_center_world(rk4_step(model, q, nu, u, dt)[0]) for dt in (-h, h))
    a_h = (before - 2 * model.hoop_center_world(q) + after) / h**2
    for k, name in enumerate(pole_coordinate_names(pole_dofs)):
        if name in ("x", "y", "z"):
            axis = "xyz".index(name)
            weight = (p.m_p + p.m_h) * p.g0 if name == "z" else 0.0
            force = p.m_p * nu_dot[2 + k] + p.m_h * a_h[axis]
            assert force == pytest.approx(u[k] - weight, abs=1e-5)


def test_input_validation() -> None:
    model = SymbolicHoopPoleModel(Params.paper(), "xyz")
    q, nu = paper_state(model)
    with pytest.raises(ValueError, match="q must have shape"):
        model.terms(q[:-1], nu)
    with pytest.raises(ValueError, match="nu must have shape"):
        model.energy(q, np.zeros((model.nv, 1)))
    with pytest.raises(ValueError, match="u must have shape"):
        model.forward_dynamics(q, nu, np.zeros(model.m + 1))
    bad = q.copy()
    bad[2] = np.nan
    with pytest.raises(ValueError, match="q must be finite"):
        model.mass_matrix(bad)
    with pytest.raises(ValueError, match="nu must be finite"):
        model.contact_slip(q, np.full(model.nv, np.inf))
    with pytest.raises(ValueError, match="unknown pole_dofs"):
        SymbolicHoopPoleModel(Params.paper(), "xy")
