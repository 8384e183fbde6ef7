"""Perspective-n-point: the hoop's world pose from the pixels of its fiducials.

Levenberg-Marquardt on the reprojection error (pixels) over the hoop pose (R_wh, o_h),
analytic Jacobian, warm-started from a previous pose or, without one, initialized from
the homography of the coplanar ring points (decomposed with the known intrinsics).

Pose perturbation and covariance convention (ROS geometry_msgs/PoseWithCovariance, with
the world as the header frame): a 6-vector delta = (dx, dy, dz, rx, ry, rz) acts as

    o_h = o_h_hat + (dx, dy, dz),    R_wh = exp([(rx, ry, rz)]_x) R_wh_hat,

i.e. a translation of the hoop centre in world axes [m] and a rotation vector about the
world axes, through the hoop centre [rad]. The covariance is sigma^2 (J^T J)^-1 in these
coordinates, sigma the pixel noise (given, or estimated from the residuals).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hoop_core.vision.camera import FiducialLayout, PinholeCamera

MIN_POINTS = 4


def so3_exp(rotvec: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector [rad] (Rodrigues)."""
    angle = math.sqrt(float(rotvec @ rotvec))
    K = np.array([[0.0, -rotvec[2], rotvec[1]], [rotvec[2], 0.0, -rotvec[0]],
                  [-rotvec[1], rotvec[0], 0.0]])
    if angle < 1e-8:
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + math.sin(angle) / angle * K + (1.0 - math.cos(angle)) / angle**2 * K @ K


def so3_log(R: np.ndarray) -> np.ndarray:
    """Rotation vector [rad] of a rotation matrix, angle in [0, pi] (so3_exp's inverse)."""
    cos = min(max(0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0), -1.0), 1.0)
    angle = math.acos(cos)
    vee = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if angle < 1e-8:
        return vee  # sin(angle) axis to first order
    if angle < math.pi - 1e-4:
        return angle / math.sin(angle) * vee
    # Near pi, the axis a from the symmetric part (R + R^T) / 2 = cos I + (1 - cos) a a^T,
    # its sign from vee = sin(angle) a.
    outer = (0.5 * (R + R.T) - cos * np.eye(3)) / (1.0 - cos)
    i = int(np.argmax(np.diag(outer)))
    axis = outer[:, i] / math.sqrt(outer[i, i])
    return angle * (axis if axis @ vee >= 0.0 else -axis)


def perturb_pose(
    R: np.ndarray, o: np.ndarray, delta: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The pose (R, o) moved by delta = (translation [m], rotation vector [rad]), both in
    world axes (module docstring)."""
    return so3_exp(delta[3:]) @ R, o + delta[:3]


@dataclass(frozen=True)
class PnpResult:
    """Outcome of `solve_pnp`.

    success: False with `message` saying why (too few points, no initialization,
    non-convergence, fiducials behind the camera); the pose fields are then None.
    R_wh, o_h: hoop pose in the world [m]; covariance: 6 x 6 in the module's convention
    (x, y, z [m], rot x, y, z [rad], world axes); rms_px: RMS reprojection error over the
    points, sqrt(mean |pixel residual|^2) [px]; n_points used; iterations of LM.
    """

    success: bool
    message: str
    n_points: int
    R_wh: np.ndarray | None = None
    o_h: np.ndarray | None = None
    covariance: np.ndarray | None = None
    rms_px: float = math.nan
    iterations: int = 0


def _residual_and_jacobian(
    camera: PinholeCamera, R_wh: np.ndarray, o_h: np.ndarray, points_h: np.ndarray,
    pixels: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Residual (2k,) = projected - observed [px], its Jacobian (2k, 6) in the perturbation
    coordinates, and the camera-frame depths (k,) [m]."""
    k = camera.intrinsics
    arm_w = points_h @ R_wh.T  # R_wh p, world axes
    points_c = (arm_w + o_h - camera.t_wc) @ camera.R_wc
    x, y, z = points_c[:, 0], points_c[:, 1], points_c[:, 2]
    inv_z = 1.0 / z
    residual = np.column_stack([k.fx * x * inv_z + k.cx, k.fy * y * inv_z + k.cy]) - pixels
    # d pixel / d point_c (k, 2, 3)
    d_pix = np.zeros((len(z), 2, 3))
    d_pix[:, 0, 0] = k.fx * inv_z
    d_pix[:, 0, 2] = -k.fx * x * inv_z**2
    d_pix[:, 1, 1] = k.fy * inv_z
    d_pix[:, 1, 2] = -k.fy * y * inv_z**2
    d_pix_w = d_pix @ camera.R_wc.T  # d pixel / d point_w (k, 2, 3)
    # d point_w = rot x (R_wh p), so each row d of d_pix_w gives d . (rot x a) = rot . (a x d).
    a, d = arm_w[:, None, :], d_pix_w
    d_rot = np.stack([a[..., 1] * d[..., 2] - a[..., 2] * d[..., 1],
                      a[..., 2] * d[..., 0] - a[..., 0] * d[..., 2],
                      a[..., 0] * d[..., 1] - a[..., 1] * d[..., 0]], axis=-1)
    jacobian = np.concatenate([d_pix_w, d_rot], axis=2).reshape(-1, 6)
    return residual.reshape(-1), jacobian, z


def homography_pose(
    camera: PinholeCamera, plane_xy: np.ndarray, pixels: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Pose (R_wh, o_h) of a plane z_h = 0 carrying points plane_xy (n >= 4, 2) [m] seen at
    pixels (n, 2): DLT homography in normalized image coordinates, decomposed as
    H ~ [r1 r2 t] (camera frame) with the rotation projected onto SO(3)."""
    k = camera.intrinsics
    xn = (pixels[:, 0] - k.cx) / k.fx
    yn = (pixels[:, 1] - k.cy) / k.fy
    scale = float(np.sqrt((plane_xy**2).sum(axis=1).mean()))
    X, Y = plane_xy[:, 0] / scale, plane_xy[:, 1] / scale
    zeros, ones = np.zeros_like(X), np.ones_like(X)
    rows = np.vstack([
        np.column_stack([X, Y, ones, zeros, zeros, zeros, -xn * X, -xn * Y, -xn]),
        np.column_stack([zeros, zeros, zeros, X, Y, ones, -yn * X, -yn * Y, -yn]),
    ])
    H = np.linalg.svd(rows)[2][-1].reshape(3, 3)
    lam = 2.0 / (np.linalg.norm(H[:, 0]) + np.linalg.norm(H[:, 1]))
    if H[2, 2] < 0.0:  # the plane's origin in front of the camera
        lam = -lam
    r1, r2, t = lam * H[:, 0], lam * H[:, 1], lam * H[:, 2] * scale
    U, _, Vt = np.linalg.svd(np.column_stack([r1, r2, np.cross(r1, r2)]))
    R_ch = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
    return camera.R_wc @ R_ch, camera.R_wc @ t + camera.t_wc


def solve_pnp(
    pixels: np.ndarray,
    ids: np.ndarray,
    camera: PinholeCamera,
    layout: FiducialLayout,
    initial: tuple[np.ndarray, np.ndarray] | None = None,
    pixel_sigma: float | None = None,
    max_iterations: int = 50,
    step_tol: float = 1e-10,
) -> PnpResult:
    """Hoop pose from the pixels (k, 2) [px] of the fiducials `ids` (k,) of `layout`.

    initial: a previous pose (R_wh, o_h) to warm-start from; without it, the homography of
    the visible ring points (at least 4 needed). pixel_sigma [px]: the pixel noise for the
    covariance; None estimates it from the residuals, sqrt(SSR / (2k - 6)). Converged
    when an LM step is below step_tol in both its translation [m] and rotation [rad] parts
    (that last step is not taken; `iterations` counts it).
    Raises ValueError on malformed input (shapes, non-finite pixels, unknown ids).
    """
    pixels = np.asarray(pixels, dtype=float)
    ids = np.asarray(ids)
    n = len(ids)
    if pixels.shape != (n, 2):
        raise ValueError(f"pixels must have shape ({n}, 2) for {n} ids, got {pixels.shape}")
    if not np.isfinite(pixels).all():
        raise ValueError("pixels contain non-finite values")
    rows = layout.index_of(ids)
    if n < MIN_POINTS:
        return PnpResult(False, f"too few points: {n} visible, need at least {MIN_POINTS}", n)
    points_h = layout.points_h[rows]
    if initial is None:
        planar = layout.planar[rows]
        if planar.sum() < MIN_POINTS:
            return PnpResult(False, f"no initial pose: {int(planar.sum())} ring points visible, "
                                    f"the homography needs {MIN_POINTS}", n)
        R, o = homography_pose(camera, points_h[planar, :2], pixels[planar])
    else:
        R, o = np.asarray(initial[0], dtype=float), np.asarray(initial[1], dtype=float)
    damping = 1e-3
    residual, jacobian, depth = _residual_and_jacobian(camera, R, o, points_h, pixels)
    cost = float(residual @ residual)
    converged = False
    iterations = 0
    while iterations < max_iterations and not converged:
        iterations += 1
        normal = jacobian.T @ jacobian
        gradient = jacobian.T @ residual
        step = -np.linalg.solve(normal + damping * np.diag(np.diag(normal)), gradient)
        # A step below step_tol ends the iterations without being taken: the pose would
        # move by less than the tolerance.
        converged = max(abs(step[:3]).max(), abs(step[3:]).max()) < step_tol
        if converged:
            break
        R_new, o_new = perturb_pose(R, o, step)
        res_new, jac_new, depth_new = _residual_and_jacobian(camera, R_new, o_new, points_h,
                                                             pixels)
        cost_new = float(res_new @ res_new)
        if cost_new <= cost:
            R, o, residual, jacobian, depth, cost = R_new, o_new, res_new, jac_new, depth_new, \
                cost_new
            damping = max(0.1 * damping, 1e-12)
        else:
            damping *= 10.0
    if not converged:
        return PnpResult(False, f"did not converge in {max_iterations} iterations "
                                f"(RMS reprojection error {math.sqrt(cost / n):.3g} px)", n,
                         iterations=iterations)
    if (depth <= 0.0).any():
        return PnpResult(False, "solution puts fiducials behind the camera", n,
                         iterations=iterations)
    dof = 2 * n - 6
    sigma2 = pixel_sigma**2 if pixel_sigma is not None else cost / dof
    covariance = sigma2 * np.linalg.inv(jacobian.T @ jacobian)
    return PnpResult(
        True, "converged", n, R_wh=R, o_h=o, covariance=0.5 * (covariance + covariance.T),
        rms_px=math.sqrt(cost / n), iterations=iterations,
    )
