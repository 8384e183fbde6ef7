"""Hoop state estimation: inverse contact kinematics, the pose -> q_c measurement, and the
delayed-measurement EKF on the project's own closed-loop trajectory (issue #6)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

from hoop_core import HoopPoleModel, Params
from hoop_core.closed_loop import run_closed_loop
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.estimation.camera_replay import contact_error, replay_camera
from hoop_core.estimation.hoop_filter import HoopFilter, HoopFilterConfig
from hoop_core.estimation.hoop_propagator import contact_rates
from hoop_core.estimation.inverse_kinematics import (
    ANGLE_INDICES,
    contact_from_hoop_pose,
    contact_in_pole_frame,
    contact_jacobian,
    contact_measurement,
    contact_rates_from_twist,
    wrap_angle,
)
from hoop_core.integrate import Trajectory
from hoop_core.kinematics import contact_frame, hoop_rotation_in_pole, pole_pose, rolling_rates
from hoop_core.scenario import initial_state
from hoop_core.vision.camera import FiducialLayout, HoopCameraEmulator, PinholeCamera
from hoop_core.vision.pnp import perturb_pose, solve_pnp

PARAMS = Params.paper()
ANGLES = [0, 1, 3, 4]


def random_contact(rng: np.random.Generator) -> np.ndarray:
    """q_c well inside the domain where the ring stays outside the pole (|psi|, |phi| <=
    0.9: beyond, with both large, the ring cuts the pole away from the contact)."""
    return np.array([rng.uniform(-np.pi, np.pi), rng.uniform(-0.9, 0.9),
                     rng.uniform(-0.3, 0.3), rng.uniform(-np.pi, np.pi),
                     rng.uniform(-0.9, 0.9)])


def world_poses(
    q_c: np.ndarray, q_p: np.ndarray, pole_dofs: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(R_wh, o_h, R_wp, o_p) from the closed-form forward kinematics."""
    R_wp, o_p = pole_pose(q_p, pole_dofs)
    return (R_wp @ hoop_rotation_in_pole(q_c, PARAMS),
            o_p + R_wp @ contact_frame(q_c, PARAMS).o_h, R_wp, o_p)


# ---- inverse kinematics ---------------------------------------------------------------
@pytest.mark.parametrize("pole_dofs", ["xy_rxry", "xyz", "full"])
def test_inverse_kinematics_inverts_the_forward_map(pole_dofs: str) -> None:
    model = HoopPoleModel(PARAMS, pole_dofs)
    rng = np.random.default_rng(3)
    for _ in range(200):
        q = np.concatenate([random_contact(rng), rng.uniform(-0.5, 0.5, model.m)])
        R_wh, o_h = model.hoop_pose_world(q)
        R_wp, o_p = model.pole_pose_world(q)
        q_c = contact_from_hoop_pose(R_wh, o_h, R_wp, o_p, PARAMS)
        np.testing.assert_allclose(contact_error(q_c, q[:5]), 0.0, atol=1e-10)
        assert all(-math.pi < q_c[i] <= math.pi for i in ANGLES)


@settings(max_examples=150, deadline=None)
@given(
    q_c=st.tuples(st.floats(-50.0, 50.0), st.floats(-0.9, 0.9), st.floats(-0.34, 0.34),
                  st.floats(-50.0, 50.0), st.floats(-0.9, 0.9)),
    q_p=st.tuples(*[st.floats(-1.0, 1.0)] * 6),
)
def test_inverse_kinematics_round_trip_property(q_c: tuple, q_p: tuple) -> None:
    q_c = np.array(q_c)
    poses = world_poses(q_c, np.array(q_p), "full")
    # gamma and theta come back on the reference's branch, anywhere within half a turn.
    reference = q_c + np.array([3.0, 0.0, 0.0, -3.0, 0.0])
    result = contact_from_hoop_pose(*poses, PARAMS, reference=reference)
    np.testing.assert_allclose(result, q_c, atol=1e-9)


def test_off_manifold_pose_is_projected_radially() -> None:
    """Off the contact manifold the hoop is moved along x_c onto the pole, rotation kept."""
    rng = np.random.default_rng(4)
    q_c = random_contact(rng)
    R_wh, o_h, R_wp, o_p = world_poses(q_c, np.zeros(4), "xy_rxry")
    x_c_w = R_wp @ contact_frame(q_c, PARAMS).x_c
    q = contact_from_hoop_pose(R_wh, o_h + 0.003 * x_c_w, R_wp, o_p, PARAMS, tol=0.01)
    np.testing.assert_allclose(contact_error(q, q_c), 0.0, atol=1e-12)


def test_non_contact_poses_raise_clear_errors() -> None:
    q_c = np.array([0.3, 0.1, 0.1, 1.0, -0.2])
    R_wh, o_h, R_wp, o_p = world_poses(q_c, np.zeros(4), "xy_rxry")
    x_c = contact_frame(q_c, PARAMS).x_c
    with pytest.raises(ValueError, match=r"1\.000e-03 m clear of the pole.*residual 1\.000e-03"):
        contact_from_hoop_pose(R_wh, o_h + 1e-3 * x_c, R_wp, o_p, PARAMS)
    with pytest.raises(ValueError, match="inside the pole surface"):
        contact_from_hoop_pose(R_wh, o_h - 1e-3 * x_c, R_wp, o_p, PARAMS)
    with pytest.raises(ValueError, match="does not encircle the pole: the pole axis meets"):
        contact_from_hoop_pose(R_wh, o_h + 0.6 * x_c, R_wp, o_p, PARAMS)
    with pytest.raises(ValueError, match="plane is parallel to the pole axis"):
        contact_from_hoop_pose(np.eye(3)[:, [2, 0, 1]], o_h, R_wp, o_p, PARAMS)
    with pytest.raises(ValueError, match="beyond the pole's end"):
        contact_from_hoop_pose(R_wh, o_h + [0.0, 0.0, 0.3], R_wp, o_p, PARAMS)
    with pytest.raises(ValueError, match="R_wh is not a rotation matrix"):
        contact_from_hoop_pose(2.0 * R_wh, o_h, R_wp, o_p, PARAMS)
    with pytest.raises(ValueError, match="o_h must have shape"):
        contact_from_hoop_pose(R_wh, o_h[:2], R_wp, o_p, PARAMS)
    with pytest.raises(ValueError, match="o_p contains non-finite"):
        contact_from_hoop_pose(R_wh, o_h, R_wp, [0.0, np.nan, 0.0], PARAMS)


def test_rates_from_twist_match_finite_differences_of_the_forward_kinematics() -> None:
    rng = np.random.default_rng(5)
    h = 1e-6
    for _ in range(50):
        q_c = random_contact(rng)
        gamma_dot, psi_dot = rng.normal(size=2) * 2.0
        theta_rate, z_o_rate, phi_rate = rolling_rates(q_c[1], q_c[4], PARAMS.l_h, PARAMS.r_p)
        q_dot = np.array([1.0, 0.0, z_o_rate, theta_rate, phi_rate]) * gamma_dot
        q_dot[1] = psi_dot
        R_plus = hoop_rotation_in_pole(q_c + h * q_dot, PARAMS)
        R_minus = hoop_rotation_in_pole(q_c - h * q_dot, PARAMS)
        w = Rotation.from_matrix(R_plus @ R_minus.T).as_rotvec() / (2.0 * h)  # pole frame
        rates = contact_rates_from_twist(q_c, w, PARAMS)
        np.testing.assert_allclose(rates, [gamma_dot, psi_dot], atol=1e-7)
    with pytest.raises(ValueError, match="w_rel_p must have shape"):
        contact_rates_from_twist(q_c, np.zeros(2), PARAMS)


def test_contact_jacobian_matches_central_differences() -> None:
    """The analytic d [q_c; residual] / d pose equals central differences (step 1e-6 of
    the pose perturbation: truncation ~1e-12, rounding ~1e-10) to 1e-7, on and off the
    contact manifold, for any pole pose; q_c and the residual are those of
    contact_in_pole_frame, bit for bit."""
    rng = np.random.default_rng(7)
    h = 1e-6
    for trial in range(100):
        q_c = random_contact(rng)
        R_wh, o_h, R_wp, o_p = world_poses(q_c, rng.uniform(-0.5, 0.5, 6), "full")
        R, o = R_wp.T @ R_wh, R_wp.T @ (o_h - o_p)
        if trial % 2:  # off the manifold, as a noisy measured pose is
            R, o = perturb_pose(R, o, rng.normal(size=6) * 3e-3)
        q, residual, jacobian = contact_jacobian(R, o, PARAMS)
        q_ref, residual_ref = contact_in_pole_frame(R, o, PARAMS)
        assert np.array_equal(q, q_ref) and residual == residual_ref
        numeric = np.empty((6, 6))
        for i in range(6):
            delta = np.zeros(6)
            delta[i] = h
            plus = np.append(*contact_in_pole_frame(*perturb_pose(R, o, delta), PARAMS))
            minus = np.append(*contact_in_pole_frame(*perturb_pose(R, o, -delta), PARAMS))
            diff = plus - minus
            diff[list(ANGLE_INDICES)] = wrap_angle(diff[list(ANGLE_INDICES)])
            numeric[:, i] = diff / (2.0 * h)
        np.testing.assert_allclose(jacobian, numeric, rtol=0.0, atol=1e-7)
        assert np.abs(jacobian).max() > 0.1  # not a vacuous comparison


def test_contact_measurement_covariance_is_consistent() -> None:
    """Poses perturbed with a known covariance Sigma: the conditioned q_c errors have the
    covariance the function reports (NEES ~ chi^2(5)) and the residual that of residual_std."""
    rng = np.random.default_rng(6)
    q_c = np.array([0.3, 0.05, 0.2, 2.0, -0.05])
    R_wh, o_h, R_wp, o_p = world_poses(q_c, np.array([0.1, -0.1, 0.2, 0.1]), "xy_rxry")
    # Sigma: the PnP covariance of this pose for 0.5 px noise (correlated, realistic).
    camera, layout = PinholeCamera.default(), FiducialLayout.ring(PARAMS.l_h)
    frame = HoopCameraEmulator(camera, layout, PARAMS, pixel_noise=0.0).observe(
        R_wh, o_h, R_wp, o_p, rng)
    sigma = solve_pnp(frame.pixels, frame.ids, camera, layout, pixel_sigma=0.5).covariance
    nees, z = [], []
    n = 300
    for _ in range(n):
        R, o = perturb_pose(R_wh, o_h, np.linalg.cholesky(sigma) @ rng.normal(size=6))
        meas = contact_measurement(R, o, sigma, R_wp, o_p, PARAMS)
        e = contact_error(meas.q_c, q_c)
        nees.append(e @ np.linalg.solve(meas.covariance, e))
        z.append(meas.residual / meas.residual_std)
    lo, hi = chi2.ppf([0.001, 0.999], 5 * n) / n
    assert lo < np.mean(nees) < hi
    assert 0.8 < np.std(z) < 1.2
    with pytest.raises(ValueError, match="pose_covariance must be a finite"):
        contact_measurement(R_wh, o_h, np.eye(5), R_wp, o_p, PARAMS)


# ---- filter mechanics ------------------------------------------------------------------
T = 0.005
R5 = np.diag([1e-6, 1e-6, 1e-8, 1e-6, 1e-6])


def _measurement(k: int) -> np.ndarray:
    """A synthetic q_c measurement for the k-th frame."""
    return np.array([0.02 * k, 0.01, 0.1 + 1e-4 * k, 0.25 * k, -0.02])


def _inputs(n: int) -> np.ndarray:
    return np.column_stack([np.sin(0.1 * np.arange(n)), np.cos(0.07 * np.arange(n))])


@pytest.mark.parametrize("latency", [0.01, 0.03])
def test_late_measurements_equal_measurements_fused_on_time(latency: float) -> None:
    """Fusing a frame at t_exp + latency (re-propagating from the history) gives the same
    estimate as fusing it at t_exp; latency 30 ms keeps two frames in flight."""
    v_p = _inputs(80)
    config = HoopFilterConfig(gate=None)  # synthetic data, not consistent with v_p
    on_time, late = HoopFilter(PARAMS, config), HoopFilter(PARAMS, config)
    pending: list[tuple[int, float, np.ndarray]] = []
    lag = round(latency / T)
    compared = 0
    for k in range(80):
        t = k * T
        if k % 4 == 0 and k <= 60:
            assert on_time.update(t, _measurement(k // 4), R5)
            pending.append((k + lag, t, _measurement(k // 4)))
        while pending and pending[0][0] == k:
            _, t_exp, z = pending.pop(0)
            assert late.update(t_exp, z, R5)
        if late.initialized and not pending:  # both have fused the same frames
            np.testing.assert_allclose(late.state, on_time.state, rtol=0, atol=1e-12)
            np.testing.assert_allclose(late.covariance, on_time.covariance, atol=1e-14)
            compared += 1
        on_time.predict(t, T, v_p[k])
        late.predict(t, T, v_p[k])
    assert compared >= 10


def test_exposure_between_ticks_splits_the_control_period() -> None:
    """An exposure 2 ms into a period equals predicting to it, fusing, then the rest."""
    v_p = _inputs(10)
    split, reference = HoopFilter(PARAMS), HoopFilter(PARAMS)
    z0, z1 = _measurement(0), _measurement(0) + [1e-3, 1e-3, 1e-5, 3e-3, 1e-3]
    for f in (split, reference):
        f.update(0.0, z0, R5)
    for k in range(10):
        t = k * T
        split.predict(t, T, v_p[k])
        if k == 3:
            reference.predict(t, 0.002, v_p[k])
            assert reference.update(t + 0.002, z1, R5)
            reference.predict(t + 0.002, T - 0.002, v_p[k])
        else:
            reference.predict(t, T, v_p[k])
    assert split.update(3 * T + 0.002, z1, R5)
    np.testing.assert_allclose(split.state, reference.state, atol=1e-12)
    np.testing.assert_allclose(split.covariance, reference.covariance, atol=1e-14)


def test_first_measurement_initializes_in_the_past() -> None:
    config = HoopFilterConfig(initial_nu_h=(0.8, 0.0), initial_nu_h_std=(0.1, 0.1))
    f = HoopFilter(PARAMS, config)
    assert not f.initialized and math.isnan(f.time) and f.stale
    with pytest.raises(RuntimeError, match="no hoop measurement fused yet"):
        _ = f.q_c
    for k in range(4):
        f.predict(k * T, T, np.zeros(2))
    assert not f.initialized
    z = _measurement(0)
    assert f.update(0.005, z, R5)
    assert f.time == pytest.approx(0.02) and f.age_of_last_measurement == pytest.approx(0.015)
    theta_rate = rolling_rates(z[1], z[4], PARAMS.l_h, PARAMS.r_p)[0]
    assert f.q_c[3] == pytest.approx(z[3] + theta_rate * 0.8 * 0.015, rel=1e-3)
    np.testing.assert_allclose(f.nu_h, [0.8, 0.0])


def test_a_prior_initializes_the_filter_and_counts_as_fused() -> None:
    """initialize: the prior is the estimate at its time (age 0, not stale), a frame of
    that instant updates it, a hoop motion is evaluated per propagation,
    lazily (once the state is read, from the start it then has); bad priors and a prior
    after a measurement are refused."""
    f = HoopFilter(PARAMS)
    x = np.concatenate([_measurement(0), [0.8, 0.1]])
    P = np.diag([1e-6] * 5 + [1e-4] * 2)
    for bad, match in ((x[:6], "x"), (np.full(7, np.nan), "x")):
        with pytest.raises(ValueError, match=match):
            f.initialize(0.0, bad, P)
    with pytest.raises(ValueError, match="positive definite"):
        f.initialize(0.0, x, -P)
    f.initialize(0.0, x, P)
    assert f.initialized and not f.stale and f.age_of_last_measurement == 0.0
    np.testing.assert_array_equal(f.state, x)
    starts = []

    class Coast:  # a HoopMotion: zero hoop acceleration, each start recorded
        def end(self, state: np.ndarray, dt: float) -> np.ndarray:
            starts.append((state.copy(), dt))
            rates = contact_rates(state[1], state[4], state[5], state[6], PARAMS.l_h,
                                  PARAMS.r_p)
            return state + dt * np.concatenate([rates, np.zeros(2)])

        def acceleration(self, state: np.ndarray) -> np.ndarray:
            return np.zeros(2)

        def after(self, lead: float) -> Coast:
            return self

    f.predict(0.0, T, Coast())
    assert not starts  # nothing read yet
    predicted = f.state
    assert len(starts) == 1 and np.array_equal(starts[0][0], x) and starts[0][1] == T
    np.testing.assert_array_equal(f.state, predicted)
    assert len(starts) == 1  # computed once
    assert f.update(0.0, x[:5] + 1e-4, R5)  # the prior's instant: repropagated from it
    assert len(starts) == 1 and f.nu_h[0] == pytest.approx(0.8, abs=1e-3)
    assert len(starts) == 2 and starts[1][1] == T
    assert not np.array_equal(starts[1][0], x) and np.array_equal(starts[1][0][5:], x[5:])
    with pytest.raises(ValueError, match="already has an estimate"):
        f.initialize(T, x, P)


class _Spring:
    """A HoopMotion whose hoop acceleration depends on the state: qh_dd = -stiffness
    [psi, psi_dot] (Euler end state), each Jacobian evaluation recorded (its state)."""

    def __init__(self, evaluations: list[np.ndarray], stiffness: float = 4.0) -> None:
        self.evaluations, self.stiffness = evaluations, stiffness

    def acceleration(self, state: np.ndarray) -> np.ndarray:
        return -self.stiffness * np.array([state[1], state[6]])

    def acceleration_jacobian(self, state: np.ndarray) -> np.ndarray:
        self.evaluations.append(state.copy())
        jacobian = np.zeros((2, 7))
        jacobian[0, 1] = jacobian[1, 6] = -self.stiffness * (1.0 + state[1] ** 2)
        return jacobian

    def end(self, state: np.ndarray, dt: float) -> np.ndarray:
        rates = contact_rates(state[1], state[4], state[5], state[6], PARAMS.l_h, PARAMS.r_p)
        return state + dt * np.concatenate([rates, self.acceleration(state)])

    def after(self, lead: float) -> _Spring:
        return self


@pytest.mark.parametrize("period", [0.0, 0.02])
def test_acceleration_jacobian_evaluated_once_per_node_or_period(period: float) -> None:
    """jacobian_period 0: one Jacobian per node, kept when a late frame re-propagates the
    node (evaluated at the state before the frame); 0.02 s: one per 4 ticks, the later
    nodes of the period reuse it. The covariance then differs from one evaluated at
    every node only by the Jacobian's change over the period (here < 2 % on P's
    diagonal over 60 ticks without frames)."""
    x = np.concatenate([_measurement(0), [0.8, 0.1]])
    P = np.diag([1e-6] * 5 + [1e-4] * 2)
    config = HoopFilterConfig(acceleration_jacobian=True, jacobian_period=period, gate=None)
    evaluations: list[np.ndarray] = []
    f = HoopFilter(PARAMS, config)
    f.initialize(0.0, x, P)
    for k in range(12):
        f.predict(k * T, T, _Spring(evaluations))
        f.state  # noqa: B018 (each node computed as it comes)
    assert len(evaluations) == (12 if period == 0.0 else 3)
    before = len(evaluations)
    assert f.update(8 * T, f.q_c + 1e-4, R5)  # re-propagates the nodes from 8 T
    f.state  # noqa: B018
    assert len(evaluations) == before
    # Coasting 60 ticks: against a Jacobian evaluated at every node.
    reference = HoopFilter(PARAMS, HoopFilterConfig(acceleration_jacobian=True, gate=None))
    reference.initialize(0.0, x, P)
    f = HoopFilter(PARAMS, config)
    f.initialize(0.0, x, P)
    for k in range(60):
        for g in (f, reference):
            g.predict(k * T, T, _Spring([]))
            g.state  # noqa: B018
    np.testing.assert_allclose(np.diag(f.covariance), np.diag(reference.covariance),
                               rtol=0.02 if period else 1e-12)
    assert f.jacobian_evaluations == (60 if period == 0.0 else 15)
    with pytest.raises(ValueError, match="jacobian_period"):
        HoopFilterConfig(jacobian_period=-0.01)


def test_restarted_filter_takes_the_rates_prior_given() -> None:
    """restarted: a new filter started on the measurement, its rates' prior mean the
    config's (0) or the one given (the camera estimator's start iteration and candidates),
    their deviation the config's; predicted to the present under the same inputs; a
    restart outside the history or a prior of the wrong size is refused."""
    f = HoopFilter(PARAMS, HoopFilterConfig(gate=None))
    for k in range(12):
        if k % 4 == 0:
            f.update(k * T, _measurement(k // 4), R5)
        f.predict(k * T, T, np.zeros(2))
    z = _measurement(3)
    plain = f.restarted(12 * T, z, R5)
    given = f.restarted(12 * T, z, R5, initial_nu_h=np.array([0.9, -0.3]))
    np.testing.assert_array_equal(plain.state, np.concatenate([z, [0.0, 0.0]]))
    np.testing.assert_array_equal(given.state, np.concatenate([z, [0.9, -0.3]]))
    np.testing.assert_allclose(np.sqrt(np.diag(given.covariance)[5:]), [2.0, 2.0])
    assert given.last_fused_time == pytest.approx(12 * T) and not given.stale
    earlier = f.restarted(8 * T, _measurement(2), R5, initial_nu_h=np.array([0.9, -0.3]))
    assert earlier.time == pytest.approx(12 * T)  # predicted to the present
    assert earlier.nu_h[0] == pytest.approx(0.9, abs=1e-12)  # v_p = 0: gamma_dot kept
    with pytest.raises(ValueError, match="initial_nu_h"):
        f.restarted(12 * T, z, R5, initial_nu_h=np.zeros(3))
    with pytest.raises(ValueError, match="history"):
        f.restarted(-1.0, z, R5)


def test_stale_flag_age_and_history_rejection() -> None:
    f = HoopFilter(PARAMS, HoopFilterConfig(stale_after_frames=3, history=0.05))
    f.update(0.0, _measurement(0), R5)
    for k in range(40):
        f.predict(k * T, T, np.zeros(2))
        if (k + 1) * T <= 0.06 + 1e-9:
            assert not f.stale
    assert f.stale and f.age_of_last_measurement == pytest.approx(0.2)
    # 0.2 s: the history reaches back to 0.15 s only.
    assert not f.update(0.1, _measurement(5), R5)
    assert f.rejected_count == 1 and f.stale
    assert f.update(0.16, _measurement(8), R5)
    assert not f.stale and f.age_of_last_measurement == pytest.approx(0.04)


def test_innovation_gate_rejects_outliers_unless_stale() -> None:
    f = HoopFilter(PARAMS)
    for k in range(20):
        if k % 4 == 0:
            assert f.update(k * T, _measurement(0), R5)
        f.predict(k * T, T, np.zeros(2))
    outlier = _measurement(0) + [0.0, 0.0, 0.0, 0.5, 0.0]
    assert not f.update(20 * T, outlier, R5)
    assert f.gated_count == 1
    for k in range(20, 60):
        f.predict(k * T, T, np.zeros(2))
    assert f.stale and f.update(60 * T, outlier, R5)
    assert f.last_nis > f.config.gate


def test_bad_inputs_raise_clear_errors() -> None:
    f = HoopFilter(PARAMS)
    f.update(0.0, _measurement(0), R5)
    f.predict(0.0, T, np.zeros(2))
    with pytest.raises(ValueError, match="v_p must have shape"):
        f.predict(T, T, np.zeros(3))
    with pytest.raises(ValueError, match="v_p contains non-finite"):
        f.predict(T, T, [np.nan, 0.0])
    with pytest.raises(ValueError, match="dt must be positive"):
        f.predict(T, 0.0, np.zeros(2))
    with pytest.raises(ValueError, match="t must be finite"):
        f.predict(math.inf, T, np.zeros(2))
    with pytest.raises(ValueError, match="each call must start where the previous one ended"):
        f.predict(2 * T, T, np.zeros(2))
    with pytest.raises(ValueError, match="q_c_meas contains non-finite"):
        f.update(T, [np.nan, 0, 0, 0, 0], R5)
    with pytest.raises(ValueError, match="q_c_meas must have shape"):
        f.update(T, np.zeros(4), R5)
    with pytest.raises(ValueError, match="R_meas must be a finite"):
        f.update(T, _measurement(0), np.eye(4))
    with pytest.raises(ValueError, match="not symmetric"):
        f.update(T, _measurement(0), R5 + np.triu(np.ones((5, 5)), 1) * 1e-3)
    with pytest.raises(ValueError, match="not positive definite"):
        f.update(T, _measurement(0), -R5)
    with pytest.raises(ValueError, match="in the future"):
        f.update(2 * T, _measurement(0), R5)
    with pytest.raises(ValueError, match="not after the previous one"):
        f.update(0.0, _measurement(0), R5)
    with pytest.raises(ValueError, match="t_exposure must be finite"):
        f.update(math.nan, _measurement(0), R5)
    for kwargs in ({"accel_noise_density": (-1.0, 1.0)}, {"history": 0.0},
                   {"stale_after_frames": 0}, {"gate": -1.0}, {"initial_nu_h": (np.nan, 0)}):
        with pytest.raises(ValueError):
            HoopFilterConfig(**kwargs)


# ---- vision -> PnP -> filter on the closed loop ------------------------------------------
@pytest.fixture(scope="module")
def closed_loop() -> tuple[HoopPoleModel, Trajectory]:
    """3 s of the default controller from the paper's initial state (SPEC §4)."""
    model = HoopPoleModel(PARAMS, "xy_rxry")
    config = ControllerConfig.preset("default", paper_gamma_dot_d(PARAMS.r_p, PARAMS.l_h))
    q0, nu0 = initial_state(model)
    run = run_closed_loop(model, HoopController(model, config), q0, nu0, 3.0,
                          record_contact=False)
    assert run.stop_reason == "completed"
    return model, run


def test_filter_tracks_the_closed_loop_from_noisy_late_frames(
    closed_loop: tuple[HoopPoleModel, Trajectory],
) -> None:
    """Camera frames at 50 Hz (0.5 px noise, 10 ms latency, 5 % dropped) -> PnP -> q_c
    measurement -> filter at 200 Hz with the recorded v_p. RMS errors against the truth at
    every control tick after 0.5 s (the rates' prior is 0 +- 2 rad/s)."""
    model, run = closed_loop
    camera, layout = PinholeCamera.default(), FiducialLayout.ring(PARAMS.l_h)
    emulator = HoopCameraEmulator(camera, layout, PARAMS, pixel_noise=0.5,
                                  drop_probability=0.05, latency=0.01)
    replay = replay_camera(model, run, emulator, np.random.default_rng(7))
    assert replay.pnp_failures == 0 and replay.rejected_updates == 0
    after = run.t >= 0.5
    assert not replay.stale[after].any()
    truth = np.column_stack([run.q[:, :5], run.nu[:, :2]])
    errors = np.array([contact_error(x, y) for x, y in zip(replay.state[after], truth[after],
                                                          strict=True)])
    assert np.isfinite(errors).all()
    nees = [e @ np.linalg.solve(P, e) for e, P in zip(errors, replay.covariance[after],
                                                     strict=True)]
    f = replay.filter
    rms = np.sqrt(np.mean(np.square(errors), axis=0))
    # gamma, psi, z_o, theta, phi [rad, m]; gamma_dot, psi_dot [rad/s]
    bounds = [5e-4, 3e-3, 1e-4, 3e-3, 3e-4, 1e-2, 0.2]
    assert (rms < bounds).all(), f"RMS errors {rms} exceed {bounds}"
    assert np.mean(nees) < 2.0 * 7  # not over-confident (7 states)
    assert f.rejected_count == 0 and f.gated_count == 0
