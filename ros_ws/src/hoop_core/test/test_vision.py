"""Vision emulation (pinhole camera, fiducials, occlusion by the pole) and PnP (issue #6)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

from hoop_core import HoopPoleModel, Params
from hoop_core.kinematics import rolling_rates
from hoop_core.vision.camera import (
    CameraIntrinsics,
    Cylinder,
    FiducialLayout,
    HoopCameraEmulator,
    PinholeCamera,
    look_at,
)
from hoop_core.vision.pnp import perturb_pose, so3_exp, so3_log, solve_pnp
from hoop_core.vision.sensor import CameraConfig, CameraPoseSensor, predicted_pose

PARAMS = Params.paper()
CAMERA = PinholeCamera.default()
LAYOUT = FiducialLayout.ring(PARAMS.l_h)
MODEL = HoopPoleModel(PARAMS, "xy_rxry")


def hoop_and_pole(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(R_wh, o_h, R_wp, o_p) of the model state q."""
    return (*MODEL.hoop_pose_world(q), *MODEL.pole_pose_world(q))


def random_state(rng: np.random.Generator) -> np.ndarray:
    """A state like those of the closed loop: hoop on the pole, the pole wobbling."""
    return np.concatenate([
        [rng.uniform(-np.pi, np.pi), rng.uniform(-0.1, 0.1), rng.uniform(0.05, 0.3),
         rng.uniform(-np.pi, np.pi), rng.uniform(-0.1, 0.1)],
        rng.uniform(-0.15, 0.15, 2), rng.uniform(-0.3, 0.3, 2),
    ])


def pose_error(R: np.ndarray, o: np.ndarray, R_true: np.ndarray, o_true: np.ndarray
               ) -> np.ndarray:
    """The 6-vector delta with (R, o) = perturb_pose(R_true, o_true, delta)."""
    return np.concatenate([o - o_true, Rotation.from_matrix(R @ R_true.T).as_rotvec()])


# ---- camera ----------------------------------------------------------------------------
def test_default_camera_geometry() -> None:
    k = CAMERA.intrinsics
    assert (k.width, k.height) == (1280, 960)
    assert 2.0 * math.degrees(math.atan(0.5 * k.width / k.fx)) == pytest.approx(60.0)
    assert np.linalg.norm(CAMERA.t_wc[:2]) == pytest.approx(1.5)
    np.testing.assert_allclose(CAMERA.R_wc.T @ CAMERA.R_wc, np.eye(3), atol=1e-15)
    # The pole axis at the hoop height projects to the image centre; up is up in the image.
    pixels, visible = CAMERA.project(np.array([[0.0, 0.0, 0.3], [0.0, 0.0, 0.4]]))
    np.testing.assert_allclose(pixels[0], [k.cx, k.cy], atol=1e-9)
    assert visible.all() and pixels[1, 1] < pixels[0, 1]
    with pytest.raises(ValueError, match="hfov"):
        CameraIntrinsics.from_fov(hfov=4.0)
    with pytest.raises(ValueError, match="parallel"):
        look_at(np.zeros(3), np.array([0.0, 0.0, 1.0]))


def test_points_behind_or_outside_the_image_are_dropped() -> None:
    ahead = CAMERA.t_wc + 2.0 * CAMERA.R_wc[:, 2]
    points = np.array([ahead, CAMERA.t_wc - CAMERA.R_wc[:, 2],  # in front, behind
                       ahead + 5.0 * CAMERA.R_wc[:, 0], ahead + 5.0 * CAMERA.R_wc[:, 1]])
    pixels, visible = CAMERA.project(points)
    assert visible.tolist() == [True, False, False, False]
    assert np.isnan(pixels[1]).all()


def test_the_pole_hides_what_is_behind_it() -> None:
    pole = Cylinder(np.eye(3), np.zeros(3), PARAMS.r_p, PARAMS.l_p)
    toward = CAMERA.t_wc / np.linalg.norm(CAMERA.t_wc)
    behind = -0.2 * toward + [0.0, 0.0, 0.05]  # the pole lies between it and the camera
    in_front = 0.2 * toward
    beside = behind + 0.1 * CAMERA.R_wc[:, 0]
    above = np.array([0.0, -0.2, 0.6])  # line of sight passes above the pole's top
    points = np.array([behind, in_front, beside, above])
    assert CAMERA.project(points)[1].all()
    assert CAMERA.project(points, pole)[1].tolist() == [False, True, True, True]
    # Through the top cap: a camera above the pole looking down its axis.
    down = PinholeCamera(CAMERA.intrinsics, look_at([0.0, 0.0, 2.0], [0.0, 0.0, 0.0],
                                                    up=[0.0, 1.0, 0.0]), np.array([0., 0., 2.]))
    assert down.project(np.array([[0.0, 0.0, -0.5], [0.1, 0.0, -0.5]]), pole)[1].tolist() == \
        [False, True]
    # A fiducial on the pole surface facing the camera is seen, the one facing away is not.
    surface = PARAMS.r_p * np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]])
    assert CAMERA.project(surface, pole)[1].tolist() == [True, False]


def test_emulator_occlusion_noise_drops_and_determinism() -> None:
    # theta = -pi/2: the hoop centre lies between the pole and the camera (+y side); with
    # gamma = 0 ring point 0 is the contact, on the far side of the pole.
    R_wh, o_h, R_wp, o_p = hoop_and_pole(np.array([0.0, 0.0, 0.3, -math.pi / 2, 0.0,
                                                    0.0, 0.0, 0.0, 0.0]))
    emulator = HoopCameraEmulator(CAMERA, LAYOUT, PARAMS, pixel_noise=0.0)
    clean = emulator.observe(R_wh, o_h, R_wp, o_p, np.random.default_rng(0), t_exposure=1.0)
    pixels, visible = CAMERA.project(LAYOUT.world_points(R_wh, o_h))
    hidden = visible & ~CAMERA.project(LAYOUT.world_points(R_wh, o_h),
                                       emulator.pole(R_wp, o_p))[1]
    assert hidden[0] and set(clean.ids) == set(LAYOUT.ids[visible & ~hidden])
    np.testing.assert_allclose(clean.pixels, pixels[LAYOUT.index_of(clean.ids)], atol=1e-12)
    assert (clean.t_exposure, clean.t_arrival) == (1.0, pytest.approx(1.01))
    noisy = HoopCameraEmulator(CAMERA, LAYOUT, PARAMS, pixel_noise=0.5)
    a = noisy.observe(R_wh, o_h, R_wp, o_p, np.random.default_rng(1))
    b = noisy.observe(R_wh, o_h, R_wp, o_p, np.random.default_rng(1))
    np.testing.assert_array_equal(a.pixels, b.pixels)
    assert 0.2 < np.std(a.pixels - clean.pixels) < 1.0
    always = HoopCameraEmulator(CAMERA, LAYOUT, PARAMS, drop_probability=1.0)
    assert always.observe(R_wh, o_h, R_wp, o_p, np.random.default_rng(2)) is None
    with pytest.raises(ValueError, match="drop_probability"):
        HoopCameraEmulator(CAMERA, LAYOUT, PARAMS, drop_probability=1.5)


def test_a_ring_point_behind_the_pole_is_dropped() -> None:
    """Every fiducial the pole hides, over random states, has its line of sight passing
    within r_p of the pole axis between the camera and the point."""
    rng = np.random.default_rng(3)
    emulator = HoopCameraEmulator(CAMERA, LAYOUT, PARAMS, pixel_noise=0.0)
    found = 0
    for _ in range(200):
        q = random_state(rng)
        R_wh, o_h, R_wp, o_p = hoop_and_pole(q)
        points = LAYOUT.world_points(R_wh, o_h)
        visible = CAMERA.project(points)[1]
        seen = CAMERA.project(points, emulator.pole(R_wp, o_p))[1]
        for i in np.flatnonzero(visible & ~seen):
            a = (CAMERA.t_wc - o_p) @ R_wp  # pole frame: camera, then the sight line
            d = (points[i] - o_p) @ R_wp - a
            s = -(a[:2] @ d[:2]) / (d[:2] @ d[:2])
            assert 0.0 < s < 1.0 and np.linalg.norm(a[:2] + s * d[:2]) < PARAMS.r_p
            found += 1
    assert found >= 5


# ---- PnP -------------------------------------------------------------------------------
def test_pnp_is_exact_without_noise() -> None:
    rng = np.random.default_rng(4)
    emulator = HoopCameraEmulator(CAMERA, LAYOUT, PARAMS, pixel_noise=0.0)
    for trial in range(20):
        R_wh, o_h, R_wp, o_p = hoop_and_pole(random_state(rng))
        frame = emulator.observe(R_wh, o_h, R_wp, o_p, rng)
        warm = perturb_pose(R_wh, o_h, rng.normal(size=6) * 0.02) if trial % 2 else None
        result = solve_pnp(frame.pixels, frame.ids, CAMERA, LAYOUT, initial=warm)
        assert result.success, result.message
        assert np.abs(pose_error(result.R_wh, result.o_h, R_wh, o_h)).max() < 1e-8
        assert result.rms_px < 1e-6 and result.n_points == len(frame.ids)


def test_pnp_covariance_matches_its_errors() -> None:
    """0.5 px noise, 200 frames of one pose: the normalized estimation error squared with
    the returned covariance is chi^2(6) distributed (mean within the 99.9 % bounds)."""
    rng = np.random.default_rng(5)
    R_wh, o_h, R_wp, o_p = hoop_and_pole(np.array([0.4, 0.03, 0.25, 2.0, -0.05,
                                                   0.05, -0.05, 0.1, 0.15]))
    emulator = HoopCameraEmulator(CAMERA, LAYOUT, PARAMS, pixel_noise=0.5)
    n = 200
    nees, nees_estimated_sigma = [], []
    for _ in range(n):
        frame = emulator.observe(R_wh, o_h, R_wp, o_p, rng)
        for sigma, out in ((0.5, nees), (None, nees_estimated_sigma)):
            result = solve_pnp(frame.pixels, frame.ids, CAMERA, LAYOUT, (R_wh, o_h), sigma)
            e = pose_error(result.R_wh, result.o_h, R_wh, o_h)
            out.append(e @ np.linalg.solve(result.covariance, e))
    lo, hi = chi2.ppf([0.001, 0.999], 6 * n) / n
    assert lo < np.mean(nees) < hi
    assert lo < np.mean(nees_estimated_sigma) < 1.3 * hi  # heavier tail (Student)
    assert np.sqrt(result.covariance[0, 0]) < 1e-3  # sub-millimetre on x


def test_gamma_is_observable_through_the_distinct_marker() -> None:
    """Turning the hoop by one ring spacing maps the ring onto itself: only the marker
    tells the two poses apart, and PnP (no warm start) recovers each gamma."""
    q = np.array([0.3, 0.02, 0.3, 1.0, -0.03, 0.0, 0.0, 0.0, 0.0])
    q_turned = q.copy()
    q_turned[0] += 2.0 * np.pi / 16
    ring = LAYOUT.planar
    seen = []
    for state in (q, q_turned):
        R_wh, o_h, R_wp, o_p = hoop_and_pole(state)
        points = LAYOUT.world_points(R_wh, o_h)
        seen.append(CAMERA.project(points)[0])
        result = solve_pnp(seen[-1], LAYOUT.ids, CAMERA, LAYOUT)
        assert np.abs(pose_error(result.R_wh, result.o_h, R_wh, o_h)).max() < 1e-8
    ring_a, ring_b = seen[0][ring], seen[1][ring]
    np.testing.assert_allclose(np.roll(ring_a, -1, axis=0), ring_b, atol=1e-8)  # same set
    assert np.linalg.norm(seen[0][~ring] - seen[1][~ring]) > 10.0  # the marker moved


def test_pnp_failures_are_reported() -> None:
    R_wh, o_h, R_wp, o_p = hoop_and_pole(np.array([0.3, 0.0, 0.3, 1.0, 0.0, 0, 0, 0, 0]))
    pixels = CAMERA.project(LAYOUT.world_points(R_wh, o_h))[0]
    few = solve_pnp(pixels[:3], LAYOUT.ids[:3], CAMERA, LAYOUT)
    assert not few.success and "too few points: 3 visible" in few.message and few.R_wh is None
    some = [0, 5, 10, 16]  # three ring points and the marker
    no_init = solve_pnp(pixels[some], LAYOUT.ids[some], CAMERA, LAYOUT)
    assert not no_init.success and "no initial pose: 3 ring points" in no_init.message
    assert solve_pnp(pixels[some], LAYOUT.ids[some], CAMERA, LAYOUT, (R_wh, o_h)).success
    far = perturb_pose(R_wh, o_h, np.array([0.1, 0.1, 0.0, 0.3, 0.0, 0.0]))
    stuck = solve_pnp(pixels, LAYOUT.ids, CAMERA, LAYOUT, far, max_iterations=2)
    assert not stuck.success and "did not converge in 2 iterations" in stuck.message
    with pytest.raises(ValueError, match="unknown fiducial ids"):
        solve_pnp(pixels[:4], [0, 1, 2, 99], CAMERA, LAYOUT)
    with pytest.raises(ValueError, match="repeated fiducial ids"):
        solve_pnp(pixels[:4], [0, 1, 2, 2], CAMERA, LAYOUT)
    with pytest.raises(ValueError, match="pixels must have shape"):
        solve_pnp(pixels[:4], LAYOUT.ids[:5], CAMERA, LAYOUT)
    with pytest.raises(ValueError, match="non-finite"):
        solve_pnp(np.full((4, 2), np.nan), LAYOUT.ids[:4], CAMERA, LAYOUT)


def test_so3_log_inverts_so3_exp() -> None:
    """Round trip over all angles, including near 0 and near pi (the axis branch)."""
    rng = np.random.default_rng(8)
    for angle in (0.0, 1e-10, 1e-5, 0.3, 2.0, math.pi - 1e-3, math.pi - 1e-6):
        axis = rng.normal(size=3)
        rotvec = angle * axis / np.linalg.norm(axis)
        back = so3_log(so3_exp(rotvec))
        np.testing.assert_allclose(so3_exp(back), so3_exp(rotvec), atol=1e-9)
        np.testing.assert_allclose(back, rotvec, atol=1e-9 if angle < 3.0 else 1e-5)


def test_predicted_pose_is_exact_for_a_screw_motion() -> None:
    """A constant screw motion (rotation about a fixed axis through c, translation along
    it) is extrapolated exactly; unequal spacing, or one pose, gives the last pose."""
    axis = np.array([0.3, -0.2, 0.9]) / np.linalg.norm([0.3, -0.2, 0.9])
    c, R_start, o_start = np.array([0.1, 0.2, 0.0]), so3_exp(np.array([0.2, 0.1, 1.0])), \
        np.array([0.4, 0.0, 0.3])

    def pose(t: float) -> tuple[float, np.ndarray, np.ndarray]:
        D = so3_exp(20.0 * t * axis)
        return t, D @ R_start, c + D @ (o_start - c) + 0.5 * t * axis

    _, R_2, o_2 = pose(0.04)
    R, o = predicted_pose([pose(0.0), pose(0.02)], 0.04)
    np.testing.assert_allclose(R, R_2, atol=1e-12)
    np.testing.assert_allclose(o, o_2, atol=1e-12)
    assert np.abs(R.T @ R - np.eye(3)).max() < 1e-14
    for poses, t in (([pose(0.0), pose(0.02)], 0.06), ([pose(0.02)], 0.04)):
        R, o = predicted_pose(poses, t)
        assert np.array_equal(R, poses[-1][1]) and np.array_equal(o, poses[-1][2])
    assert predicted_pose([], 0.0) is None


def test_sensor_warm_start_converges_to_the_cold_solution() -> None:
    """Along a rolling hoop (theta_dot 20 rad/s, constraints (3)-(5), the pole wobbling) the
    sensor's predicted warm start needs fewer iterations than the previous pose and
    lands on the solution PnP finds from the homography, frame after frame (one that
    drifted off the rotations, or into a wrong minimum, would not)."""
    emulator = CameraConfig(pixel_noise=0.5).emulator(PARAMS)
    sensor = CameraPoseSensor(emulator, np.random.default_rng(9))
    draws = np.random.default_rng(9)  # the same frames: observe draws alike per call
    q0 = np.array([0.0, 0.03, 0.25, 0.0, -0.05, 0.0, -0.02, 0.0, 0.05])
    theta_rate, z_o_rate, phi_rate = rolling_rates(q0[1], q0[4], PARAMS.l_h, PARAMS.r_p)
    gamma_dot = 20.0 / theta_rate
    rates = gamma_dot * np.array([1.0, 0.0, z_o_rate, theta_rate, phi_rate, 0, 0, 0, 0])
    history, iterations = [], []
    for k in range(150):
        t = 0.02 * k
        state = q0 + rates * t
        state[5], state[7] = 0.02 * math.sin(3.0 * t), 0.05 * math.cos(3.0 * t)  # the pole
        poses = hoop_and_pole(state)
        frame = sensor.frame(*poses, t)
        observation = emulator.observe(*poses, draws)
        assert frame.ok, frame.message
        warm = solve_pnp(observation.pixels, observation.ids, CAMERA, LAYOUT,
                         predicted_pose(history, t), 0.5)
        cold = solve_pnp(observation.pixels, observation.ids, CAMERA, LAYOUT, None, 0.5)
        assert np.array_equal(warm.o_h, frame.o_h)  # what the sensor did
        assert np.abs(pose_error(frame.R_wh, frame.o_h, cold.R_wh, cold.o_h)).max() < 1e-9
        plain = solve_pnp(observation.pixels, observation.ids, CAMERA, LAYOUT,
                          history[-1][1:] if history else None, 0.5)
        history = [*history[-1:], (t, frame.R_wh, frame.o_h)]
        iterations.append((warm.iterations, plain.iterations))
    warm_mean, plain_mean = np.mean(iterations[2:], axis=0)
    assert warm_mean < plain_mean - 1.0, (warm_mean, plain_mean)  # 4.0 and 6.25 iterations
