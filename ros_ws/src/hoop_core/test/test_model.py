"""Physics checks of the Pinocchio hoop-pole model (SPEC §1-§2)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from hoop_core import HoopPoleModel, Params
from hoop_core.integrate import rk4_step, simulate_passive
from hoop_core.kinematics import contact_frame, hoop_rotation_in_pole, pole_pose
from hoop_core.scenario import initial_state

ALL_DOFS = ["xy_rxry", "xyz", "rxry", "xy_rxry_z", "full"]


def random_state(model: HoopPoleModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random state well inside the validity domain."""
    q = np.concatenate(
        [
            [rng.uniform(-np.pi, np.pi), rng.uniform(-0.6, 0.6), rng.uniform(-0.3, 0.3),
             rng.uniform(-np.pi, np.pi), rng.uniform(-0.6, 0.6)],
            rng.uniform(-0.4, 0.4, model.m),
        ]
    )
    nu = rng.normal(size=model.nv) * np.concatenate([[3.0, 2.0], np.full(model.m, 0.5)])
    return q, nu


@pytest.fixture(scope="module", params=ALL_DOFS)
def model(request: pytest.FixtureRequest) -> HoopPoleModel:
    return HoopPoleModel(Params.paper(), pole_dofs=request.param)


def test_tree_matches_closed_form_kinematics(model: HoopPoleModel) -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, _ = random_state(model, rng)
        R_wh, o_h = model.hoop_pose_world(q)
        R_wp, o_p = pole_pose(q[5:], model.pole_dofs)
        frame = contact_frame(q[:5], model.params)
        np.testing.assert_allclose(o_h, o_p + R_wp @ frame.o_h, atol=1e-14)
        np.testing.assert_allclose(R_wh, R_wp @ hoop_rotation_in_pole(q[:5], model.params),
                                   atol=1e-14)
        R_wp_tree, o_p_tree = model.pole_pose_world(q)
        np.testing.assert_allclose(R_wp_tree, R_wp, atol=1e-14)
        np.testing.assert_allclose(o_p_tree, o_p, atol=1e-14)


def test_rolling_without_slipping_and_without_spin(model: HoopPoleModel) -> None:
    """The hoop's material point at the contact is at rest relative to the pole and the
    relative angular velocity has no component along the contact normal x_c."""
    rng = np.random.default_rng(2)
    pm, data = model.pin_model, model.pin_data
    hoop, pole = pm.getJointId("gamma"), pm.getJointId("theta") - 1
    for _ in range(20):
        q, nu = random_state(model, rng)
        q_pin = q[model._pin_from_q]
        v_pin = model.qdot(q, nu)[model._pin_from_q]
        pin.forwardKinematics(pm, data, q_pin, v_pin)
        v_h = pin.getVelocity(pm, data, hoop, pin.WORLD)
        v_p = pin.getVelocity(pm, data, pole, pin.WORLD) if pole > 0 else pin.Motion.Zero()
        R_wp, o_p = pole_pose(q[5:], model.pole_dofs)
        frame = contact_frame(q[:5], model.params)
        c_w = o_p + R_wp @ frame.c
        rel = v_h - v_p
        point_velocity = rel.linear + np.cross(rel.angular, c_w)
        assert np.linalg.norm(point_velocity) < 1e-12 * (1 + np.linalg.norm(v_pin))
        assert abs(rel.angular @ (R_wp @ frame.x_c)) < 1e-12 * (1 + np.linalg.norm(v_pin))


def test_qdot_is_the_constraint_map() -> None:
    model = HoopPoleModel(Params.paper())
    p = model.params
    q = np.array([0.3, 0.2, 0.1, 1.0, -0.4, 0.0, 0.0, 0.1, 0.0])
    nu = np.array([2.0, 0.5, 0.1, 0.2, 0.3, 0.4])
    rates = model.qdot(q, nu)
    np.testing.assert_allclose(rates[[0, 1]], nu[:2])
    assert rates[2] == pytest.approx(-p.l_h * math.sin(-0.4) * 2.0)  # (4)
    assert rates[3] == pytest.approx(p.l_h * math.cos(-0.4) / p.r_p * 2.0)  # (3)
    assert rates[4] == pytest.approx(-math.sin(0.2) * 2.0)  # (5)
    np.testing.assert_allclose(rates[5:], nu[2:])


def test_mass_matrix_symmetric_positive_definite(model: HoopPoleModel) -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, _ = random_state(model, rng)
        M = model.mass_matrix(q)
        np.testing.assert_allclose(M, M.T, atol=1e-15)
        assert np.linalg.eigvalsh(M).min() > 0.0


def test_gamma_is_cyclic(model: HoopPoleModel) -> None:
    rng = np.random.default_rng(4)
    q, nu = random_state(model, rng)
    reference = model.terms(q, nu)
    for gamma in rng.uniform(-10, 10, 5):
        shifted = q.copy()
        shifted[0] = gamma
        for a, b in zip(model.terms(shifted, nu), reference, strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-14)


def test_forward_dynamics_satisfies_equations_of_motion(model: HoopPoleModel) -> None:
    rng = np.random.default_rng(5)
    q, nu = random_state(model, rng)
    u = rng.normal(size=model.m)
    M_h, c_h, T_h, M_p, c_p = model.terms(q, nu)
    nu_dot = model.forward_dynamics(q, nu, u)
    qh_dd, qp_dd = nu_dot[:2], nu_dot[2:]
    np.testing.assert_allclose(M_h @ qh_dd + c_h + T_h @ qp_dd, 0.0, atol=1e-12)  # (1)
    np.testing.assert_allclose(M_p @ qp_dd + c_p + T_h.T @ qh_dd, u, atol=1e-11)  # (2)


def test_energy_conserved_until_the_hoop_leaves_the_pole() -> None:
    """u = 0 from the paper's start, 1 ms RK4: the hoop spirals down and leaves the pole,
    with the total energy conserved to better than 1e-8 (relative)."""
    model = HoopPoleModel(Params.paper(), "xy_rxry")
    q0, nu0 = initial_state(model)
    run = simulate_passive(model, q0, nu0, duration=30.0, dt=1e-3)
    assert "left the pole past its lower end" in run.stop_reason
    assert run.t[-1] < 30.0
    energy = np.array([model.energy(q, nu) for q, nu in zip(run.q, run.nu, strict=True)])
    assert np.abs(energy - energy[0]).max() / abs(energy[0]) < 1e-8


@pytest.mark.parametrize("pole_dofs", ["xy_rxry", "xyz"])
def test_energy_drift_shrinks_at_fourth_order(pole_dofs: str) -> None:
    model = HoopPoleModel(Params.paper(), pole_dofs)
    q0, nu0 = initial_state(model, {"gamma_dot": 2.0})
    drifts = []
    for dt in (8e-3, 4e-3, 2e-3):
        run = simulate_passive(model, q0, nu0, duration=0.5, dt=dt)
        assert run.stop_reason == "completed"
        drifts.append(abs(model.energy(run.q[-1], run.nu[-1]) - model.energy(q0, nu0)))
    ratios = np.array(drifts[:-1]) / np.array(drifts[1:])
    assert np.all((ratios > 12.0) & (ratios < 20.0)), ratios


def test_contact_wrench_matches_newton_on_the_hoop_centre() -> None:
    """The contact force equals m_h (a_oh - g), a_oh from finite differences of the hoop
    centre along the trajectory; the rolling moments vanish (ideal rolling contact)."""
    model = HoopPoleModel(Params.paper(), "xy_rxry")
    rng = np.random.default_rng(6)
    q, nu = random_state(model, rng)
    u = rng.normal(size=model.m) * 5.0
    h = 1e-4
    q_back, nu_back = rk4_step(model, q, nu, u, -h)
    q_fwd, nu_fwd = rk4_step(model, q, nu, u, h)
    centres = [model.hoop_pose_world(x)[1] for x in (q_back, q, q_fwd)]
    a_fd = (centres[0] - 2 * centres[1] + centres[2]) / h**2
    wrench = model.contact_wrench(q, nu, model.forward_dynamics(q, nu, u))
    expected = model.params.m_h * (a_fd - np.array([0.0, 0.0, -model.params.g0]))
    np.testing.assert_allclose(wrench.force_world, expected, rtol=1e-5, atol=1e-6)
    assert np.abs(wrench.rolling_moment).max() < 1e-10 * (1 + abs(wrench.torsion) + 1)


def test_contact_wrench_normal_force_in_a_fast_level_spin() -> None:
    """Hoop level (psi = phi = 0), pole still: the normal force is about the centripetal
    force of the centre's orbit, m_h (l_h - r_p) theta_dot^2 (paper (46))."""
    model = HoopPoleModel(Params.paper(), "xy_rxry")
    p = model.params
    theta_dot = 30.0
    gamma_dot = theta_dot * p.r_p / p.l_h
    q = np.zeros(model.nq)
    nu = np.zeros(model.nv)
    nu[0] = gamma_dot
    wrench = model.contact_wrench(q, nu, model.forward_dynamics(q, nu, np.zeros(model.m)))
    centripetal = p.m_h * (p.l_h - p.r_p) * theta_dot**2
    assert wrench.normal == pytest.approx(centripetal, rel=0.05)
    assert wrench.friction_ratio < 1.0


def test_domain_violations() -> None:
    model = HoopPoleModel(Params.paper())
    q = np.zeros(model.nq)
    assert model.domain_violation(q) is None
    q[2] = 0.36
    assert "upper end" in model.domain_violation(q)
    q[2] = -0.36
    assert "lower end" in model.domain_violation(q)
    q[2] = 0.0
    q[4] = 1.3
    assert "ring meets the pole" in model.domain_violation(q)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda m: m.forward_dynamics(np.zeros(8), np.zeros(6), np.zeros(4)), r"q must have"),
        (lambda m: m.forward_dynamics(np.zeros(9), np.zeros(5), np.zeros(4)), r"nu must have"),
        (lambda m: m.forward_dynamics(np.zeros(9), np.zeros(6), np.zeros(3)), r"u must have"),
        (lambda m: m.terms(np.full(9, np.nan), np.zeros(6)), r"q contains non-finite"),
        (lambda m: m.energy(np.zeros(9), np.array([0, 0, np.inf, 0, 0, 0])), r"nu contains"),
        (lambda m: m.qdot(np.zeros(9), np.array([0, 0, np.nan, 0, 0, 0])), r"nu contains"),
    ],
)
def test_bad_state_input_is_rejected(call, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        call(HoopPoleModel(Params.paper()))


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"m_h": 0.0}, "m_h must be positive"),
        ({"r_p": -0.1}, "r_p must be positive"),
        ({"l_h": 0.02}, "must exceed the pole radius"),
        ({"l_p": float("nan")}, "l_p must be a finite number"),
        ({"g0": -1.0}, "g0 must be non-negative"),
    ],
)
def test_invalid_parameters_are_rejected(changes: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Params.paper().with_changes(**changes)


def test_unknown_pole_dofs_rejected() -> None:
    with pytest.raises(ValueError, match="unknown pole_dofs 'xyzw'"):
        HoopPoleModel(Params.paper(), pole_dofs="xyzw")
