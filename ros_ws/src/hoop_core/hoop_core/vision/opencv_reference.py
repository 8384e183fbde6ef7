"""OpenCV as the reference of the camera model (hoop_core.vision.camera) and of PnP
(hoop_core.vision.pnp): the conversions between the project's frames and OpenCV's.

The camera frame is OpenCV's (x right, y down, z along the optical axis) and the pixel
model the same pinhole without distortion, so OpenCV's extrinsics are the world -> camera
transform: rvec = Rodrigues(R_wc^T), tvec = -R_wc^T t_wc; a solvePnP result (rvec, tvec)
on the hoop-frame fiducials is camera <- hoop: R_wh = R_wc R_ch, o_h = R_wc t_ch + t_wc.
"""

from __future__ import annotations

import cv2
import numpy as np

from hoop_core.vision.camera import PinholeCamera


def camera_matrix(camera: PinholeCamera) -> np.ndarray:
    """OpenCV's 3 x 3 camera matrix K of the intrinsics [px]."""
    k = camera.intrinsics
    return np.array([[k.fx, 0.0, k.cx], [0.0, k.fy, k.cy], [0.0, 0.0, 1.0]])


def world_to_camera(camera: PinholeCamera) -> tuple[np.ndarray, np.ndarray]:
    """(rvec, tvec): OpenCV's extrinsics of the camera (world -> camera frame)."""
    rvec, _ = cv2.Rodrigues(camera.R_wc.T)
    return rvec.ravel(), -camera.R_wc.T @ camera.t_wc


def project_points(camera: PinholeCamera, points_w: np.ndarray) -> np.ndarray:
    """cv2.projectPoints of world points (n, 3) [m] -> pixels (n, 2) [px]."""
    rvec, tvec = world_to_camera(camera)
    pixels, _ = cv2.projectPoints(np.asarray(points_w, dtype=float), rvec, tvec,
                                  camera_matrix(camera), None)
    return pixels.reshape(-1, 2)


def hoop_pose(camera: PinholeCamera, rvec: np.ndarray,
              tvec: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R_wh, o_h) [m] of a solvePnP result (camera <- hoop)."""
    R_ch, _ = cv2.Rodrigues(np.asarray(rvec, dtype=float))
    return camera.R_wc @ R_ch, camera.R_wc @ np.asarray(tvec, dtype=float).ravel() + camera.t_wc


def hoop_extrinsics(camera: PinholeCamera, R_wh: np.ndarray,
                    o_h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rvec, tvec) of the hoop pose (R_wh, o_h): hoop_pose's inverse (an initial guess)."""
    rvec, _ = cv2.Rodrigues(camera.R_wc.T @ R_wh)
    return rvec.ravel(), camera.R_wc.T @ (np.asarray(o_h) - camera.t_wc)
