"""The paper's controller, piece by piece (§III, SPEC §3, §7)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hoop_core import HoopPoleModel, Params
from hoop_core.control.backstepping import (
    BacksteppingGains,
    HoopControlDomainError,
    backstepping_law,
)
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.control.npfl import npfl_u_p, pole_input, projector, reduce_hoop_dynamics
from hoop_core.control.periodic_lqr import controllability_rank
from hoop_core.control.zero_dynamics import linearize_zero_dynamics
from hoop_core.estimation.hoop_propagator import HoopStatePropagator
from hoop_core.integrate import rk4_step
from hoop_core.scenario import initial_state

PARAMS = Params.paper()
GAMMA_DOT_D = paper_gamma_dot_d(PARAMS.r_p, PARAMS.l_h)


@pytest.fixture(scope="module")
def model() -> HoopPoleModel:
    return HoopPoleModel(PARAMS, "xy_rxry")


@pytest.fixture(scope="module")
def controller(model: HoopPoleModel) -> HoopController:
    return HoopController(model, ControllerConfig.preset("default", GAMMA_DOT_D))


def _states(model: HoopPoleModel, n: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = np.concatenate([[rng.uniform(-3, 3), rng.uniform(-0.4, 0.4), rng.uniform(-0.2, 0.3),
                             rng.uniform(-3, 3), rng.uniform(-0.4, 0.4)],
                            rng.uniform(-0.3, 0.3, model.m)])
        nu = np.concatenate([[rng.uniform(0.5, 2.0), rng.normal()], rng.normal(size=model.m)])
        yield q, nu


def test_projector_identities(model: HoopPoleModel) -> None:
    for q, nu in _states(model, 10, 1):
        T_h = model.terms(q, nu)[2]
        proj = projector(T_h)
        np.testing.assert_allclose(proj.P_h @ T_h.T, T_h.T, atol=1e-12)  # P_h T_h^T = T_h^T
        np.testing.assert_allclose(T_h @ proj.P_h, T_h, atol=1e-12)  # T_h P_h = T_h
        np.testing.assert_allclose(proj.Q_h @ T_h.T, 0.0, atol=1e-12)  # Q_h T_h^T = 0
        np.testing.assert_allclose(T_h @ proj.Q_h, 0.0, atol=1e-12)  # T_h Q_h = 0
        np.testing.assert_allclose(proj.P_h @ proj.P_h, proj.P_h, atol=1e-12)
        np.testing.assert_allclose(proj.P_h, proj.P_h.T, atol=1e-12)
        np.testing.assert_allclose(T_h @ proj.T_pinv, np.eye(2), atol=1e-12)


def test_projector_rejects_rank_deficient_coupling() -> None:
    with pytest.raises(ValueError, match="rank deficient"):
        projector(np.array([[1.0, 2.0, 0.0], [2.0, 4.0, 0.0]]))


def test_npfl_gives_qh_dd_equal_to_v_p_whatever_u_q(model: HoopPoleModel) -> None:
    rng = np.random.default_rng(2)
    for q, nu in _states(model, 10, 3):
        M_h, c_h, T_h, M_p, c_p = model.terms(q, nu)
        proj = projector(T_h)
        reduced = reduce_hoop_dynamics(M_h, c_h, T_h, M_p, c_p)
        v_p = rng.normal(size=2)
        u_p = npfl_u_p(proj, reduced, v_p)
        for u_q in (np.zeros(model.m), rng.normal(size=model.m) * 10.0):
            u = pole_input(M_p, proj, u_p, u_q)
            np.testing.assert_allclose(model.forward_dynamics(q, nu, u)[:2], v_p,
                                       rtol=1e-9, atol=1e-9)


def test_analytic_f_psi_dot_matches_finite_difference(model: HoopPoleModel) -> None:
    """Along the NPFL closed loop (qh_dd = v_p exactly), d/dt f_psi equals the central
    difference of f_psi, for the printed and the saturated law, and with the capture's
    climb saturation."""
    for saturation, climb in ((None, None), (0.02, None), (0.02, 0.2), (None, 0.05)):
        gains = BacksteppingGains(GAMMA_DOT_D, 0.3, xi1_saturation=saturation,
                                  climb_saturation=climb)
        for q, nu in _states(model, 5, 4):
            out = backstepping_law(q[:5], nu[:2], gains, PARAMS.l_h)
            # the hoop's own kinematics only: integrate the contact coordinates exactly
            # with qh_dd = v_p held (the pole does not enter f_psi).
            h = 1e-5
            values = []
            for sign in (-1.0, 1.0):
                prop = HoopStatePropagator(PARAMS)
                prop.correct(q[:5], nu[:2])
                prop.predict(sign * h, out.v_p)
                values.append(backstepping_law(prop.q_c, prop.nu_h, gains, PARAMS.l_h).f_psi)
            fd = (values[1] - values[0]) / (2 * h)
            assert out.f_psi_dot == pytest.approx(fd, rel=1e-6, abs=1e-7)


def test_backstepping_matches_the_printed_formulas() -> None:
    gains = BacksteppingGains(GAMMA_DOT_D, 0.3, xi1_saturation=None)
    q_c = np.array([0.0, 0.1, 0.2, 1.0, -0.05])
    nu_h = np.array([1.2, 0.3])
    out = backstepping_law(q_c, nu_h, gains, PARAMS.l_h)
    l_h, (psi, z_o, phi) = PARAMS.l_h, (0.1, 0.2, -0.05)
    xi = np.array([z_o - 0.3, -l_h * math.sin(phi), l_h * math.cos(phi) * math.sin(psi)])
    np.testing.assert_allclose(out.xi, xi)  # (16)
    f_psi = -(l_h * math.sin(phi) * math.sin(psi) ** 2 + np.dot(gains.k_xi, xi)) * 1.2 / (
        l_h * math.cos(phi) * math.cos(psi))  # (19)
    assert out.f_psi == pytest.approx(f_psi)
    np.testing.assert_allclose(out.eta, [1.2 - GAMMA_DOT_D, 0.3 - f_psi])  # (18)
    assert out.v_p[0] == pytest.approx(-20.0 * (1.2 - GAMMA_DOT_D))  # (22)


def test_backstepping_domain_error() -> None:
    gains = BacksteppingGains(GAMMA_DOT_D)
    with pytest.raises(HoopControlDomainError, match="psi"):
        backstepping_law(np.array([0, 1.6, 0, 0, 0.0]), np.array([1.0, 0.0]), gains, 0.3)


def test_bad_gains_rejected() -> None:
    with pytest.raises(ValueError, match="k_eta1"):
        BacksteppingGains(GAMMA_DOT_D, k_eta1=-1.0)
    with pytest.raises(ValueError, match="k_xi"):
        BacksteppingGains(GAMMA_DOT_D, k_xi=(1.0, 2.0))
    with pytest.raises(ValueError, match="unknown controller variant"):
        ControllerConfig.preset("bogus", GAMMA_DOT_D)


def test_exact_zero_dynamics_lqr_stabilizes(controller: HoopController) -> None:
    """SPEC §7.2: open loop about 578 per period; closed loop inside the unit circle."""
    solution = controller.stabilizer.solution
    assert abs(solution.open_loop_multipliers[0]) == pytest.approx(578, rel=0.02)
    assert abs(solution.closed_loop_multipliers[0]) < 0.9
    assert solution.riccati_residual < 1e-3


def test_riccati_solvers_agree(model: HoopPoleModel, controller: HoopController) -> None:
    """Newton-Kleinman and backward integration from R(T_s) = 0 give the same R(t)."""
    from hoop_core.control.periodic_lqr import solve_periodic_riccati

    lin = controller.stabilizer.linearization
    design = controller.stabilizer.design
    backward = solve_periodic_riccati(lin.A_grid, lin.B_grid, np.diag(design.G_diag),
                                      design.gamma_scale * np.diag(design.Gamma_diag),
                                      lin.period, method="backward",
                                      substeps=design.substeps)
    newton = controller.stabilizer.solution
    scale = np.abs(newton.R_grid).max()
    assert np.abs(backward.R_grid - newton.R_grid).max() / scale < 5e-5
    assert backward.periodicity_residual < 1e-8


def test_printed_linearization_is_mild(model: HoopPoleModel) -> None:
    """SPEC §7.2: open-loop multipliers about 1.34, 1, 0.75 for the printed reading."""
    from hoop_core.control.periodic_lqr import floquet_multipliers

    lin = linearize_zero_dynamics(model, GAMMA_DOT_D, 0.3, "printed", n_grid=100)
    moduli = np.abs(floquet_multipliers(lin.A_grid, lin.period))
    assert moduli[0] == pytest.approx(1.34, abs=0.01)
    assert moduli[-1] == pytest.approx(0.75, abs=0.01)


def test_linearization_repeats_every_half_turn(controller: HoopController) -> None:
    """SPEC §7.4: A(t), B(t), R(t) repeat every T_s / 2 (pi in theta)."""
    lin = controller.stabilizer.linearization
    half = lin.A_grid.shape[0] // 2
    np.testing.assert_allclose(lin.A_grid[:half], lin.A_grid[half:], atol=1e-6)
    np.testing.assert_allclose(lin.B_grid[:half], lin.B_grid[half:], atol=1e-9)
    R = controller.stabilizer.solution.R_grid
    assert np.abs(R[:half] - R[half:]).max() < 1e-6 * np.abs(R).max()


def test_q_p_zero_is_not_a_solution_of_the_zero_dynamics(controller: HoopController) -> None:
    """SPEC §7.3: the drift of the zero dynamics at x = 0 does not vanish."""
    assert np.abs(controller.stabilizer.linearization.drift).max() > 1.0


@pytest.mark.parametrize(("pole_dofs", "expected_rank"), [("xyz", 4), ("xy_rxry", 8)])
def test_controllability_of_the_periodic_linearization(pole_dofs: str,
                                                        expected_rank: int) -> None:
    """Paper §III, SPEC §7.6: xyz is not controllable (rank 4 of 6), xy_rxry is."""
    model = HoopPoleModel(PARAMS, pole_dofs)
    lin = linearize_zero_dynamics(model, GAMMA_DOT_D, 0.3, "printed", n_grid=100)
    rank, _ = controllability_rank(lin.A_grid, lin.B_grid, lin.period, rtol=1e-9)
    assert rank == expected_rank


def test_controller_step_outputs_match_the_equations(model: HoopPoleModel,
                                                     controller: HoopController) -> None:
    q, nu = initial_state(model)
    out = controller.step(0.0, q, nu)
    assert out.u.shape == (4,) and np.isfinite(out.u).all()
    np.testing.assert_allclose(model.forward_dynamics(q, nu, out.u)[:2], out.v_p, rtol=1e-9)


def test_propagator_is_exact_for_pure_spin() -> None:
    """With psi = phi = 0 and no acceleration, theta grows at (l_h / r_p) gamma_dot."""
    prop = HoopStatePropagator(PARAMS)
    prop.correct(np.array([0.0, 0.0, 0.1, 0.5, 0.0]), np.array([1.0, 0.0]))
    for _ in range(4):
        prop.predict(0.005, np.zeros(2))
    assert prop.q_c[3] == pytest.approx(0.5 + PARAMS.l_h / PARAMS.r_p * 0.02)
    assert prop.q_c[0] == pytest.approx(0.02)
    assert prop.age == pytest.approx(0.02)


def test_propagator_matches_the_plant_between_frames(model: HoopPoleModel,
                                                     controller: HoopController) -> None:
    """Under NPFL the hoop follows v_p, so the propagated estimate tracks the plant
    (near the target, where v_p changes little over a tick)."""
    q, nu = initial_state(model, {"z_o": 0.29, "gamma_dot": 1.0})
    prop = HoopStatePropagator(PARAMS)
    prop.correct(q[:5], nu[:2])
    for k in range(4):
        out = controller.step(k * 0.005, np.concatenate([prop.q_c, q[5:]]),
                              np.concatenate([prop.nu_h, nu[2:]]))
        for _ in range(5):
            q, nu = rk4_step(model, q, nu, out.u, 1e-3)
        prop.predict(0.005, out.v_p)
    # u is held over a tick, so qh_dd = v_p holds at the ticks only: O(T^2) mismatch.
    assert np.abs(prop.q_c - q[:5]).max() < 5e-4
    assert np.abs(prop.nu_h - nu[:2]).max() < 2e-2  # rates: O(T) mismatch per tick


def test_safe_hold_brings_the_pole_to_rest_where_it_began():
    """Safe hold (issue #8) on the model: from a moving pole with the hoop spinning, the
    pole comes to rest at the pose it had when the hold began (measured: within 1.2 mm /
    rad and 6 mm/s after 2 s), whatever the released hoop does."""
    from hoop_core.control.safe_hold import SafeHold
    from hoop_core.plant import ModelPlant

    model = HoopPoleModel(Params.paper(), "xy_rxry")
    q, nu = initial_state(model, {"x_dot": 0.3, "alpha1_dot": -0.5, "gamma_dot": 0.4})
    hold = SafeHold(model, q[5:].copy(), "test", 0.0)
    plant = ModelPlant(model, 1e-3)
    step = plant.reset(q, nu)
    for _ in range(400):  # 2 s at 200 Hz
        step = plant.advance(hold.u(step.q, step.nu), 0.005)
        assert step.violation is None
        q, nu = step.q, step.nu
    assert np.abs(q[5:] - hold.q_hold).max() < 0.05
    assert np.abs(nu[2:]).max() < 0.1
