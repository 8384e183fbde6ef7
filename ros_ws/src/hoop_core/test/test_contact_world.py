"""MuJoCo contact world (issue #9): an independent check of the rolling model.

Conventions first (freejoint layout, Pinocchio twists against finite differences, the
driven pole's joint chain), then the cross-checks: a locked pole from the paper's initial
hoop state, a pole driven along a recorded closed-loop motion, and the negative control
(condim 3: no torsional friction, the hoop spins about the normal and the check fails).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from hoop_core import POLE_DOFS, HoopPoleModel, Params
from hoop_core.closed_loop import run_closed_loop
from hoop_core.contact_world.crosscheck import (
    CrossCheck,
    compare_with_reference,
    replay_inputs,
    simulate_locked_pole,
)
from hoop_core.contact_world.scene import ContactWorld, ContactWorldConfig
from hoop_core.contact_world.state import (
    BodyState,
    freejoint_from_state,
    hoop_energy,
    model_body_states,
    model_state_from_bodies,
    state_from_freejoint,
)
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.integrate import COMPLETED, Trajectory
from hoop_core.kinematics import contact_frame, pole_pose
from hoop_core.scenario import initial_state

PARAMS = Params.paper()
DEG = math.pi / 180.0
# The moving-pole window: after the closed loop's first second, where the model's normal
# force stays positive (earlier it dips below zero: the contact would have to pull).
MOVING_T0, MOVING_HORIZON = 1.0, 0.3


def _random_state(model: HoopPoleModel, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    q = np.concatenate([[0.7, 0.1, 0.05, 2.0, -0.08], 0.2 * rng.normal(size=model.m)])
    nu = np.concatenate([[0.9, 0.3], rng.normal(size=model.m)])
    return q, nu


@pytest.fixture(scope="module")
def locked_model() -> HoopPoleModel:
    return HoopPoleModel(PARAMS, "rxry")


@pytest.fixture(scope="module")
def locked_reference(locked_model: HoopPoleModel) -> Trajectory:
    q0, nu0 = initial_state(locked_model)
    return simulate_locked_pole(locked_model, q0, nu0, duration=0.5, dt=5e-4)


@pytest.fixture(scope="module")
def locked_run(
    locked_model: HoopPoleModel, locked_reference: Trajectory
) -> tuple[ContactWorld, CrossCheck]:
    """The default world after the locked-pole comparison (left at 0.5 s), and the check."""
    world = ContactWorld(PARAMS)
    return world, compare_with_reference(world, locked_model, locked_reference, every=2)


@pytest.fixture(scope="module")
def locked_check(locked_run: tuple[ContactWorld, CrossCheck]) -> CrossCheck:
    world, check = locked_run
    assert world.time == pytest.approx(check.t[-1])
    return check


@pytest.fixture(scope="module")
def moving_model() -> HoopPoleModel:
    return HoopPoleModel(PARAMS, "xy_rxry")


@pytest.fixture(scope="module")
def closed_loop_run(moving_model: HoopPoleModel) -> Trajectory:
    config = ControllerConfig.preset("default", paper_gamma_dot_d(PARAMS.r_p, PARAMS.l_h))
    q0, nu0 = initial_state(moving_model)
    return run_closed_loop(moving_model, HoopController(moving_model, config), q0, nu0,
                           MOVING_T0 + MOVING_HORIZON)


@pytest.fixture(scope="module")
def moving_reference(moving_model: HoopPoleModel, closed_loop_run: Trajectory) -> Trajectory:
    return replay_inputs(moving_model, closed_loop_run, MOVING_T0, MOVING_HORIZON,
                         ContactWorldConfig().timestep)


# ---- scene and conventions --------------------------------------------------------------
@pytest.mark.parametrize("changes", [
    {"condim": 2}, {"timestep": 3e-4}, {"friction": 0.0}, {"torsional_friction": -0.1},
    {"n_segments": 8}, {"cone": "round"}, {"pole_shape": "box"},
])
def test_config_rejects_bad_settings(changes: dict[str, object]) -> None:
    with pytest.raises(ValueError):
        ContactWorldConfig(**changes)


def test_scene_carries_the_torus_inertia_and_the_settings() -> None:
    config = ContactWorldConfig()
    world = ContactWorld(PARAMS, config)
    m = world.model
    assert m.body_mass[world.hoop_body] == pytest.approx(PARAMS.m_h)
    np.testing.assert_allclose(
        m.body_inertia[world.hoop_body],
        [PARAMS.hoop_diametral_inertia] * 2 + [PARAMS.hoop_axial_inertia], rtol=1e-12)
    np.testing.assert_allclose(m.body_ipos[world.hoop_body], 0.0, atol=1e-15)
    assert m.ngeom == config.n_segments + 1 and world.pole_body == 0
    np.testing.assert_allclose(m.geom_size[world.pole_geom][:2], [PARAMS.r_p, PARAMS.l_p / 2])
    np.testing.assert_allclose(m.opt.gravity, [0.0, 0.0, -PARAMS.g0])
    assert m.opt.timestep == config.timestep
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert set(m.geom_condim) == {4}
    np.testing.assert_allclose(m.geom_friction[world.pole_geom], [1.0, 0.1, 0.0])


def test_freejoint_layout_is_mujocos() -> None:
    rng = np.random.default_rng(3)
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    R *= np.linalg.det(R)
    state = BodyState(R=R, o=rng.normal(size=3), v=rng.normal(size=3), w=rng.normal(size=3))
    world = ContactWorld(PARAMS)
    world.reset(state)
    d = world.data
    np.testing.assert_allclose(d.xpos[world.hoop_body], state.o, atol=1e-12)
    np.testing.assert_allclose(d.xmat[world.hoop_body].reshape(3, 3), R, atol=1e-12)
    velocity = np.empty(6)
    mujoco.mj_objectVelocity(world.model, d, mujoco.mjtObj.mjOBJ_BODY, world.hoop_body,
                             velocity, 0)
    np.testing.assert_allclose(velocity, np.concatenate([state.w, state.v]), atol=1e-12)
    back = state_from_freejoint(*freejoint_from_state(state))
    for name in ("R", "o", "v", "w"):
        np.testing.assert_allclose(getattr(back, name), getattr(state, name), atol=1e-12)


@pytest.mark.parametrize("pole_dofs", ["xy_rxry", "full"])
def test_body_states_match_kinematics_and_finite_differences(pole_dofs: str) -> None:
    model = HoopPoleModel(PARAMS, pole_dofs)
    q, nu = _random_state(model, np.random.default_rng(5))
    hoop, pole = model_body_states(model, q, nu)
    R_wh, o_h = model.hoop_pose_world(q)
    R_wp, o_p = model.pole_pose_world(q)
    np.testing.assert_allclose(hoop.R, R_wh, atol=1e-14)
    np.testing.assert_allclose(hoop.o, o_h, atol=1e-14)
    np.testing.assert_allclose(pole.R, R_wp, atol=1e-14)
    np.testing.assert_allclose(pole.o, o_p, atol=1e-14)
    h = 1e-6
    qdot = model.qdot(q, nu)
    for state, pose in ((hoop, model.hoop_pose_world), (pole, model.pole_pose_world)):
        (R_plus, o_plus), (R_minus, o_minus) = pose(q + h * qdot), pose(q - h * qdot)
        np.testing.assert_allclose(state.v, (o_plus - o_minus) / (2 * h), atol=1e-7)
        w_skew = (R_plus - R_minus) / (2 * h) @ state.R.T
        w = np.array([w_skew[2, 1], w_skew[0, 2], w_skew[1, 0]])
        np.testing.assert_allclose(state.w, w, atol=1e-7)


def test_hoop_energy_is_the_models_on_a_pole_at_rest(locked_model: HoopPoleModel) -> None:
    q, nu = _random_state(locked_model, np.random.default_rng(7))
    q[5:], nu[2:] = 0.0, 0.0
    hoop, _ = model_body_states(locked_model, q, nu)
    assert hoop_energy(hoop, PARAMS) == pytest.approx(locked_model.energy(q, nu), rel=1e-12)


@pytest.mark.parametrize("pole_dofs", sorted(POLE_DOFS))
def test_driven_pole_chain_is_the_models(pole_dofs: str) -> None:
    model = HoopPoleModel(PARAMS, pole_dofs)
    q, nu = _random_state(model, np.random.default_rng(11))
    world = ContactWorld(PARAMS, pole_dofs=pole_dofs)
    world.reset(BodyState.at_rest(o=np.array([0.0, 0.0, 5.0])), q[5:], nu[2:])
    mujoco_pole = world.pole_state()
    _, model_pole = model_body_states(model, q, nu)
    R, o = pole_pose(q[5:], pole_dofs)
    np.testing.assert_allclose(mujoco_pole.R, R, atol=1e-14)
    np.testing.assert_allclose(mujoco_pole.o, o, atol=1e-14)
    np.testing.assert_allclose(mujoco_pole.v, model_pole.v, atol=1e-12)
    np.testing.assert_allclose(mujoco_pole.w, model_pole.w, atol=1e-12)
    q_p, qp_dot = world.pole_coordinates()
    np.testing.assert_allclose(q_p, q[5:])
    np.testing.assert_allclose(qp_dot, nu[2:])


def test_ring_touches_the_pole_where_the_model_puts_it(locked_model: HoopPoleModel) -> None:
    world = ContactWorld(PARAMS)
    hoop, _ = model_body_states(locked_model, *initial_state(locked_model))
    world.reset(hoop)
    gap = min(mujoco.mj_geomDistance(world.model, world.data, world.pole_geom, g, 0.01, None)
              for g in range(world.model.ngeom) if g != world.pole_geom)
    assert 0.0 <= gap < 5e-5  # the polygon's corner at the contact: about 26 um


# ---- locked pole ------------------------------------------------------------------------
def test_locked_pole_reference_conserves_energy(
    locked_model: HoopPoleModel, locked_reference: Trajectory
) -> None:
    assert locked_reference.stop_reason == COMPLETED
    np.testing.assert_array_equal(locked_reference.q[:, 5:], 0.0)
    energy = [locked_model.energy(q, nu) for q, nu in zip(locked_reference.q, locked_reference.nu,
                                                          strict=True)]
    assert np.ptp(energy) < 1e-9 * abs(energy[0])


def test_locked_pole_agrees_with_the_rolling_model(locked_check: CrossCheck) -> None:
    """Measured at 0.5 s: hoop centre 0.54 mm, axis 0.038 deg, tilt 0.034 deg, energy
    -0.115 % (dissipation of the soft contact). Slip: median 0.5 mm/s, peaks up to 9 mm/s
    where the contact passes a corner of the capsule polygon (13 mm/s at the first touch);
    spin about the normal: median 0.006 rad/s, peaks 0.14 rad/s."""
    check = locked_check
    assert check.t[-1] == pytest.approx(0.5)
    assert check.centre_error.max() < 1e-3
    assert check.axis_error[-1] < 0.05 * DEG
    assert check.tilt_error[-1] < 0.05 * DEG
    assert abs(check.energy_drift) < 1.5e-3 and check.energy_mismatch < 1.5e-3
    assert np.median(check.slip) < 1e-3 and check.slip.max() < 2e-2
    assert np.median(check.spin) < 0.01 and check.spin.max() < 0.3
    assert np.all(check.contacts[check.t > 5e-3] >= 1)


def test_contact_wrench_matches_the_models(
    locked_model: HoopPoleModel, locked_reference: Trajectory
) -> None:
    """The contact force agrees within 0.7 % (measured at 0.2 s); the torsion about the
    normal only on average (measured +4.5 % over 0.05-0.3 s): the polygon's corners take
    it in impulses, between them MuJoCo's is 20-30 % below the model's."""
    world = ContactWorld(PARAMS)
    hoop, _ = model_body_states(locked_model, locked_reference.q[0], locked_reference.nu[0])
    world.reset(hoop)
    torsion_mujoco, torsion_model = [], []
    for k in range(1, 601):  # 0.3 s, the reference's 0.5 ms samples
        world.step(2)
        q, nu = locked_reference.q[k], locked_reference.nu[k]
        M_h, c_h = locked_model.terms(q, nu)[:2]
        wrench = locked_model.contact_wrench(
            q, nu, np.concatenate([np.linalg.solve(M_h, -c_h), np.zeros(2)]))
        diagnostics = world.contact_diagnostics()
        if k >= 100:
            torsion_mujoco.append(diagnostics.torsion.sum())
            torsion_model.append(wrench.torsion)
        if k == 400:  # 0.2 s, between two corners
            assert diagnostics.count == 1
            np.testing.assert_allclose(diagnostics.force[0], wrench.force_world, rtol=0,
                                       atol=0.015 * wrench.normal)
            assert diagnostics.normal_force == pytest.approx(wrench.normal, rel=0.015)
            np.testing.assert_allclose(diagnostics.normal[0], contact_frame(q, PARAMS).x_c,
                                       atol=0.01)
            assert diagnostics.max_slip_speed < 2e-3 and diagnostics.max_abs_spin < 0.05
            assert np.all(diagnostics.penetration < 2e-5)
    assert np.mean(torsion_mujoco) == pytest.approx(np.mean(torsion_model), rel=0.1)


def test_negative_control_without_torsional_friction_fails(
    locked_model: HoopPoleModel, locked_reference: Trajectory, locked_check: CrossCheck
) -> None:
    """condim 3: the hoop spins about the contact normal (up to 2.5 rad/s); measured at
    0.5 s: axis error 6.8 deg, centre 15 mm."""
    world = ContactWorld(PARAMS, ContactWorldConfig(condim=3))
    check = compare_with_reference(world, locked_model, locked_reference, every=20)
    assert check.axis_error[-1] > 20 * locked_check.axis_error[-1]
    assert check.axis_error[-1] > 1.0 * DEG
    assert check.centre_error[-1] > 5e-3
    assert check.spin.max() > 1.0


# ---- pole driven along a closed-loop motion -----------------------------------------------
def test_replay_reproduces_the_recorded_run(
    closed_loop_run: Trajectory, moving_reference: Trajectory
) -> None:
    assert closed_loop_run.stop_reason == COMPLETED
    assert moving_reference.stop_reason == COMPLETED
    per_tick = 20  # 5 ms control period / 0.25 ms
    k0 = round(MOVING_T0 / 0.005)
    ticks = moving_reference.q[::per_tick]
    np.testing.assert_allclose(ticks, closed_loop_run.q[k0:k0 + len(ticks)], atol=1e-6)


def test_driven_pole_agrees_with_the_rolling_model(
    moving_model: HoopPoleModel, closed_loop_run: Trajectory, moving_reference: Trajectory
) -> None:
    """Window 1.0-1.3 s of the default closed loop (pole at up to 1.3 m/s and 4.4 rad/s).
    Measured: centre 0.12 mm, axis 0.054 deg, hoop energy 0.12 %, MuJoCo's normal force
    at least 0.9 N; condim 3 on the same window misses by 9.5 deg."""
    window = (closed_loop_run.t >= MOVING_T0) & (closed_loop_run.t <= MOVING_T0 + MOVING_HORIZON)
    assert closed_loop_run.extra["contact_normal"][window].min() > 0.5  # contact holds
    world = ContactWorld(PARAMS, pole_dofs="xy_rxry")
    check = compare_with_reference(world, moving_model, moving_reference, every=40)
    assert check.t[-1] == pytest.approx(MOVING_HORIZON)
    assert check.centre_error.max() < 1e-3
    assert check.axis_error.max() < 0.15 * DEG
    assert check.energy_mismatch < 3e-3
    assert check.normal_force.min() > 0.3
    assert check.pole_error.max() < 1e-6
    spinning = ContactWorld(PARAMS, ContactWorldConfig(condim=3), pole_dofs="xy_rxry")
    control = compare_with_reference(spinning, moving_model, moving_reference, every=400)
    assert control.axis_error[-1] > 1.0 * DEG


# ---- backward direction -------------------------------------------------------------------
def test_model_state_from_bodies_inverts_the_forward_map(moving_model: HoopPoleModel) -> None:
    q, nu = _random_state(moving_model, np.random.default_rng(13))
    hoop, pole = model_body_states(moving_model, q, nu)
    q_back, nu_back = model_state_from_bodies(moving_model, hoop, pole, q[5:], nu[2:],
                                              reference=q[:5], tol=1e-9)
    np.testing.assert_allclose(q_back, q, atol=1e-8)
    np.testing.assert_allclose(nu_back, nu, atol=1e-8)


def test_mujocos_contact_coordinates_follow_the_model(
    locked_model: HoopPoleModel, locked_reference: Trajectory,
    locked_run: tuple[ContactWorld, CrossCheck],
) -> None:
    """At 0.5 s on the locked pole, measured: gamma 9e-5, psi 5e-4, theta -1.9e-3,
    phi -2.8e-4 rad, z_o -0.25 mm; gamma_dot 7e-5, psi_dot -0.017 rad/s."""
    world, _ = locked_run
    q_ref, nu_ref = locked_reference.q[-1], locked_reference.nu[-1]
    q, nu = world.model_state(locked_model, reference=q_ref[:5])
    error_q, error_nu = q - q_ref, nu - nu_ref
    np.testing.assert_allclose(error_q[[0, 1, 3, 4]], 0.0, atol=4e-3)
    assert abs(error_q[2]) < 5e-4
    np.testing.assert_array_equal(q[5:], 0.0)
    assert abs(error_nu[0]) < 5e-3 and abs(error_nu[1]) < 0.05
