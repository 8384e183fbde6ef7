"""The project's PnP (hoop_core.vision.pnp.solve_pnp) against OpenCV's cv2.solvePnP on the
same frames of the emulated camera (default camera, ring of 16 fiducials + 1 marker,
pixel noise --noise px, frames with >= 6 fiducials, hoop states like the closed loop's):
agreement with ours and error against the truth, and the wall time per frame.

Solvers:
  ours_cold       solve_pnp from the homography of the ring points (the first frame)
  ours_warm       solve_pnp from the true pose 1 cm / 0.02 rad off (as the sensor's warm
                  start from the previous frame's prediction)
  ours_covariance the covariance alone at the solution (one Jacobian, one 6 x 6 inverse)
  cv_iterative    SOLVEPNP_ITERATIVE, no guess (its DLT / homography start)
  cv_iterative_warm  SOLVEPNP_ITERATIVE from the same guess as ours_warm
  cv_sqpnp        SOLVEPNP_SQPNP (global, object-space error)
  cv_sqpnp_lm     SOLVEPNP_SQPNP then cv2.solvePnPRefineLM (the reprojection error)

Times: median and 90th percentile [us] over the frames (one process; the machine is
shared: compare within one run). Agreement: max and median of the distance to ours_cold
(position [m], angle [rad]); "wrong" counts frames more than 5 cm from the truth.

Run: .venv/bin/python bench/bench_pnp_opencv.py [--frames 500] [--noise 0.5] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import time

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from hoop_core import HoopPoleModel, Params
from hoop_core.vision.camera import FiducialLayout, HoopCameraEmulator, PinholeCamera
from hoop_core.vision.opencv_reference import camera_matrix, hoop_extrinsics, hoop_pose
from hoop_core.vision.pnp import _residual_and_jacobian, solve_pnp

WRONG_M = 0.05


def distance(a, b) -> tuple[float, float]:
    """(position [m], angle [rad]) between poses (R, o)."""
    return (float(np.linalg.norm(a[1] - b[1])),
            float(np.linalg.norm(Rotation.from_matrix(a[0] @ b[0].T).as_rotvec())))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=500)
    parser.add_argument("--noise", type=float, default=0.5)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    params = Params.paper()
    camera, layout = PinholeCamera.default(), FiducialLayout.ring(params.l_h)
    model = HoopPoleModel(params, "xy_rxry")
    emulator = HoopCameraEmulator(camera, layout, params, pixel_noise=args.noise, latency=0.0)
    K = camera_matrix(camera)
    rng = np.random.default_rng(args.seed)
    times: dict[str, list[float]] = {}
    gaps: dict[str, list[tuple[float, float]]] = {}
    truth_errors: dict[str, list[float]] = {}

    def timed(name, solve, truth, reference=None):
        start = time.perf_counter()
        pose = solve()
        times.setdefault(name, []).append(time.perf_counter() - start)
        if pose is not None:
            truth_errors.setdefault(name, []).append(distance(pose, truth)[0])
            if reference is not None:
                gaps.setdefault(name, []).append(distance(pose, reference))
        return pose

    n = 0
    while n < args.frames:
        q = np.concatenate([
            [rng.uniform(-np.pi, np.pi), rng.uniform(-0.1, 0.1), rng.uniform(0.05, 0.3),
             rng.uniform(-np.pi, np.pi), rng.uniform(-0.1, 0.1)],
            rng.uniform(-0.15, 0.15, 2), rng.uniform(-0.3, 0.3, 2)])
        truth = model.hoop_pose_world(q)
        frame = emulator.observe(*truth, *model.pole_pose_world(q), rng)
        if frame is None or len(frame.ids) < 6:
            continue
        n += 1
        ids, pixels = frame.ids, frame.pixels
        points_h = layout.points_h[layout.index_of(ids)]
        guess = (Rotation.from_rotvec(rng.normal(0, 0.02, 3)).as_matrix() @ truth[0],
                 truth[1] + rng.normal(0, 0.01, 3))
        cold = solve_pnp(pixels, ids, camera, layout)
        ours = (cold.R_wh, cold.o_h)
        timed("ours_cold", lambda p=pixels, i=ids: (lambda r: (r.R_wh, r.o_h))(
            solve_pnp(p, i, camera, layout)), truth)
        timed("ours_warm", lambda p=pixels, i=ids, g=guess: (lambda r: (r.R_wh, r.o_h))(
            solve_pnp(p, i, camera, layout, initial=g)), truth, ours)

        def covariance(o=ours, h=points_h, p=pixels):
            _, jacobian, _ = _residual_and_jacobian(camera, *o, h, p)
            np.linalg.inv(jacobian.T @ jacobian)

        timed("ours_covariance", covariance, truth)
        extrinsic = hoop_extrinsics(camera, *guess)

        def cv(flag, use_guess=False, refine=False, h=points_h, p=pixels, e=extrinsic):
            _, rvec, tvec = cv2.solvePnP(h, p, K, None, *e, useExtrinsicGuess=use_guess,
                                         flags=flag)
            if refine:
                rvec, tvec = cv2.solvePnPRefineLM(h, p, K, None, rvec, tvec)
            return hoop_pose(camera, rvec, tvec)

        timed("cv_iterative", lambda: cv(cv2.SOLVEPNP_ITERATIVE), truth, ours)
        timed("cv_iterative_warm", lambda: cv(cv2.SOLVEPNP_ITERATIVE, True), truth, ours)
        timed("cv_sqpnp", lambda: cv(cv2.SOLVEPNP_SQPNP), truth, ours)
        timed("cv_sqpnp_lm", lambda: cv(cv2.SOLVEPNP_SQPNP, refine=True), truth, ours)
    result = {"frames": n, "pixel_noise": args.noise, "opencv": cv2.__version__}
    for name, values in times.items():
        us = 1e6 * np.array(values)
        entry = {"time_us_median": float(np.median(us)),
                 "time_us_p90": float(np.percentile(us, 90))}
        if name in truth_errors:
            err = np.array(truth_errors[name])
            entry.update(truth_position_error_median=float(np.median(err)),
                         wrong=int((err > WRONG_M).sum()))
        if name in gaps:
            gap = np.array(gaps[name])
            entry.update(vs_ours_position_max=float(gap[:, 0].max()),
                         vs_ours_position_median=float(np.median(gap[:, 0])),
                         vs_ours_angle_max=float(gap[:, 1].max()))
        result[name] = entry
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
