"""OpenCV as the reference of the camera (issue #17): the project's projection against
cv2.projectPoints, its PnP (hoop_core.vision.pnp.solve_pnp) against cv2.solvePnP on the
same pixels of the emulated camera (the default camera and the ring of fiducials)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hoop_core import HoopPoleModel, Params
from hoop_core.vision.camera import FiducialLayout, HoopCameraEmulator, PinholeCamera
from hoop_core.vision.opencv_reference import (
    camera_matrix,
    hoop_extrinsics,
    hoop_pose,
    project_points,
)
from hoop_core.vision.pnp import solve_pnp

PARAMS = Params.paper()
CAMERA = PinholeCamera.default()
LAYOUT = FiducialLayout.ring(PARAMS.l_h)
MODEL = HoopPoleModel(PARAMS, "xy_rxry")
K = camera_matrix(CAMERA)


def frames(pixel_noise: float, n: int, seed: int):
    """n camera frames with at least 6 fiducials: (ids, pixels, true R_wh, true o_h), the
    hoop on the pole in states like the closed loop's (test_vision.random_state's)."""
    rng = np.random.default_rng(seed)
    emulator = HoopCameraEmulator(CAMERA, LAYOUT, PARAMS, pixel_noise=pixel_noise, latency=0.0)
    found = []
    while len(found) < n:
        q = np.concatenate([
            [rng.uniform(-np.pi, np.pi), rng.uniform(-0.1, 0.1), rng.uniform(0.05, 0.3),
             rng.uniform(-np.pi, np.pi), rng.uniform(-0.1, 0.1)],
            rng.uniform(-0.15, 0.15, 2), rng.uniform(-0.3, 0.3, 2)])
        R_wh, o_h = MODEL.hoop_pose_world(q)
        frame = emulator.observe(R_wh, o_h, *MODEL.pole_pose_world(q), rng)
        if frame is not None and len(frame.ids) >= 6:
            found.append((frame.ids, frame.pixels, R_wh, o_h))
    return found


def distance(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]
             ) -> tuple[float, float]:
    """(position [m], rotation angle [rad]) between two poses (R, o)."""
    return (float(np.linalg.norm(a[1] - b[1])),
            float(np.linalg.norm(Rotation.from_matrix(a[0] @ b[0].T).as_rotvec())))


def rms_px(ids: np.ndarray, pixels: np.ndarray, pose: tuple[np.ndarray, np.ndarray]) -> float:
    """RMS reprojection error [px] of a pose, projected by OpenCV."""
    predicted = project_points(CAMERA, LAYOUT.world_points(*pose)[LAYOUT.index_of(ids)])
    return float(np.sqrt(((predicted - pixels) ** 2).sum(axis=1).mean()))


def test_projection_equals_cv2_project_points():
    rng = np.random.default_rng(1)
    points = rng.uniform([-0.6, -0.6, -0.2], [0.6, 0.6, 0.8], (500, 3))  # all in front
    ours = CAMERA.pixels(CAMERA.to_camera(points))
    np.testing.assert_allclose(ours, project_points(CAMERA, points), rtol=0, atol=1e-9)
    for ids, _, R_wh, o_h in frames(0.0, 20, 2):  # the emulator's noise-free fiducials
        world = LAYOUT.world_points(R_wh, o_h)[LAYOUT.index_of(ids)]
        np.testing.assert_allclose(CAMERA.project(world)[0], project_points(CAMERA, world),
                                   rtol=0, atol=1e-9)


@pytest.mark.parametrize("flag", [cv2.SOLVEPNP_SQPNP, cv2.SOLVEPNP_ITERATIVE])
def test_pnp_without_noise_both_exact(flag):
    """Noise-free pixels: ours (cold, homography start) and OpenCV's (SQPNP cold; the
    ITERATIVE Levenberg-Marquardt from the hoop pose 2 cm / 0.05 rad off, as our warm
    start) give the true pose: ours to 1e-9, OpenCV's to 1e-6 (its iterations stop at
    single-precision-sized steps: ~3e-8 rad seen)."""
    rng = np.random.default_rng(3)
    for ids, pixels, R_wh, o_h in frames(0.0, 30, 4):
        points_h = LAYOUT.points_h[LAYOUT.index_of(ids)]
        ours = solve_pnp(pixels, ids, CAMERA, LAYOUT)
        assert ours.success
        guess = hoop_extrinsics(CAMERA, Rotation.from_rotvec(rng.normal(0, 0.05, 3)).as_matrix()
                                @ R_wh, o_h + rng.normal(0, 0.02, 3))
        ok, rvec, tvec = cv2.solvePnP(points_h, pixels, K, None, *guess,
                                      useExtrinsicGuess=flag == cv2.SOLVEPNP_ITERATIVE,
                                      flags=flag)
        assert ok
        position, angle = distance((ours.R_wh, ours.o_h), (R_wh, o_h))
        assert position < 1e-9 and angle < 1e-9
        position, angle = distance(hoop_pose(CAMERA, rvec, tvec), (R_wh, o_h))
        assert position < 1e-6 and angle < 1e-6


def test_pnp_with_noise_agrees_with_opencv_least_squares():
    """0.5 px noise, 100 frames. Ours and SQPNP refined by cv2.solvePnPRefineLM minimize
    the same reprojection error: they agree far below the error against the truth
    (~1 mm). SQPNP alone minimizes another (object-space) error: its reprojection error
    is never below ours."""
    gaps, errors = [], []
    for ids, pixels, R_wh, o_h in frames(0.5, 100, 5):
        points_h = LAYOUT.points_h[LAYOUT.index_of(ids)]
        ours = solve_pnp(pixels, ids, CAMERA, LAYOUT)
        assert ours.success
        _, rvec, tvec = cv2.solvePnP(points_h, pixels, K, None, flags=cv2.SOLVEPNP_SQPNP)
        sqpnp = hoop_pose(CAMERA, rvec, tvec)
        refined = hoop_pose(CAMERA, *cv2.solvePnPRefineLM(points_h, pixels, K, None, rvec,
                                                          tvec))
        mine = (ours.R_wh, ours.o_h)
        gaps.append(distance(mine, refined))
        errors.append(distance(mine, (R_wh, o_h)))
        assert rms_px(ids, pixels, mine) <= rms_px(ids, pixels, sqpnp) + 1e-9
        assert rms_px(ids, pixels, mine) == pytest.approx(ours.rms_px, rel=1e-9)
    gaps, errors = np.array(gaps), np.array(errors)
    assert gaps[:, 0].max() < 1e-5 and gaps[:, 1].max() < 1e-5  # [m], [rad]
    assert np.median(errors[:, 0]) > 100 * gaps[:, 0].max()
