"""The vision sensor, frame by frame: the emulated camera frame of the true hoop and pole
poses, then PnP warm-started from the pose the previous frames predict (issue #6).

One call per exposure (every vision period); what comes out is what the vision node
publishes on /hoop/pose_estimate: the hoop pose in the world with its PnP covariance, or
no estimate for that exposure (frame dropped, or PnP failed). The offline closed loop,
the camera replay and the ROS vision node all use this class, so they draw the same
random numbers in the same order for the same seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.special import chdtri  # chi-square inverse survival function (scipy.stats chi2.isf)

from hoop_core.params import Params
from hoop_core.vision.camera import (
    CameraIntrinsics,
    FiducialLayout,
    HoopCameraEmulator,
    PinholeCamera,
    look_at,
)
from hoop_core.vision.occlusion import Occlusion, OcclusionConfig
from hoop_core.vision.pnp import PnpResult, so3_exp, so3_log, solve_pnp

OK, DROPPED, PNP_FAILED = "ok", "dropped", "pnp_failed"
# [px]: the smallest pixel sigma of the PnP covariance, so that a noise-free camera still
# gives a positive definite measurement covariance (the detector's sub-pixel floor).
MIN_PIXEL_SIGMA = 0.05


@dataclass(frozen=True)
class CameraConfig:
    """The emulated camera (defaults: `PinholeCamera.default`, `FiducialLayout.ring`, the
    emulator's noise and latency): image width x height [px], horizontal field of view
    hfov [deg], optical centre `position` and the point it looks at `target` (world [m]),
    fiducials on the ring (plus the distinct marker, marker_offset [m] out of the ring
    plane), pixel_noise [px] (std per axis), drop_rate (probability of losing a frame,
    independently), latency [s] (exposure to publication); burst losses
    (`hoop_core.vision.occlusion`): burst_mean [s] and burst_fraction of the
    Gilbert-Elliott occlusions (0: none), blackout_start [s] and blackout_duration [s] of
    a single outage (0: none)."""

    width: int = 1280
    height: int = 960
    hfov: float = 60.0
    position: tuple[float, float, float] = (0.0, 1.5, 0.65)
    target: tuple[float, float, float] = (0.0, 0.0, 0.3)
    fiducials: int = 16
    marker_offset: float = -0.03
    pixel_noise: float = 0.5
    drop_rate: float = 0.0
    latency: float = 0.01
    burst_mean: float = 0.25
    burst_fraction: float = 0.0
    blackout_start: float = 0.0
    blackout_duration: float = 0.0

    def occlusion(self) -> OcclusionConfig:
        """The burst losses; ValueError on impossible settings."""
        return OcclusionConfig(self.burst_mean, self.burst_fraction, self.blackout_start,
                               self.blackout_duration)

    def sensor(self, params: Params, seed: int) -> CameraPoseSensor:
        """The sensor of this camera seeded by `seed`: the frames draw from
        default_rng(seed) (as before the burst losses existed), the occlusions from a
        child stream of the same seed (`numpy.random.SeedSequence.spawn`), so that
        turning them on leaves every frame's pixel noise and drop draw as it was."""
        sequence = np.random.SeedSequence(seed)
        return CameraPoseSensor(self.emulator(params), np.random.default_rng(sequence),
                                Occlusion(self.occlusion(),
                                          np.random.default_rng(sequence.spawn(1)[0])))

    def emulator(self, params: Params) -> HoopCameraEmulator:
        """The camera emulator; ValueError on an impossible configuration."""
        intrinsics = CameraIntrinsics.from_fov(self.width, self.height, math.radians(self.hfov))
        eye = np.array(self.position, dtype=float)
        camera = PinholeCamera(intrinsics, look_at(eye, np.array(self.target, dtype=float)), eye)
        layout = FiducialLayout.ring(params.l_h, self.fiducials, self.marker_offset)
        return HoopCameraEmulator(camera, layout, params, pixel_noise=self.pixel_noise,
                                  drop_probability=self.drop_rate, latency=self.latency)


@dataclass(frozen=True)
class PoseFrame:
    """One exposure through the sensor.

    status: OK, DROPPED (the camera lost the frame) or PNP_FAILED (message says why);
    t_exposure [s]; visible: fiducials seen (0 when dropped); R_wh, o_h: hoop pose in the
    world [m] and covariance (6, 6) in the ROS PoseWithCovariance order (x, y, z, rot x,
    y, z about the world axes; hoop_core.vision.pnp), None unless OK.
    """

    status: str
    t_exposure: float
    visible: int = 0
    message: str = ""
    R_wh: np.ndarray | None = None
    o_h: np.ndarray | None = None
    covariance: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        """A pose estimate came out of this exposure."""
        return self.status == OK


# The reprojection's sum of squares over sigma^2 is chi-square with 2 n - 6 degrees of
# freedom at the right pose; a pose beyond this tail probability is a wrong minimum.
FIT_TAIL = 1e-6


def _fits(pose: PnpResult, n: int, sigma: float) -> bool:
    """The PnP pose of n fiducials explains their pixels within the noise sigma [px]."""
    return pose.success and n * pose.rms_px**2 / sigma**2 <= chdtri(2 * n - 6, FIT_TAIL)


def predicted_pose(poses: list[tuple[float, np.ndarray, np.ndarray]], t: float
                   ) -> tuple[np.ndarray, np.ndarray] | None:
    """The PnP warm start at exposure t [s] from the last successful poses (t_i, R_wh,
    o_h) [s, -, m] (oldest first): the last one moved on by the motion between the last
    two, R_2 = D R_1 and o_2 = o_1 + D (o_1 - o_0) with D = R_1 R_0^T (exact for a
    constant screw motion, which a steady hoop orbit nearly is over a frame period), when
    they are a frame period apart and t one more period on; else the last pose as it is
    (None without any). D is rebuilt from its rotation vector, an exact rotation: the
    product itself would pass its rounding on, doubled, from frame to frame."""
    if not poses:
        return None
    t_1, R_1, o_1 = poses[-1]
    if len(poses) < 2 or not math.isclose(t - t_1, t_1 - poses[-2][0], rel_tol=1e-6):
        return R_1, o_1
    _, R_0, o_0 = poses[-2]
    D = so3_exp(so3_log(R_1 @ R_0.T))
    return D @ R_1, o_1 + D @ (o_1 - o_0)


class CameraPoseSensor:
    """The emulator (camera, fiducials, pole occlusion, pixel noise, drops) and PnP with
    the pixel noise (at least MIN_PIXEL_SIGMA) as its sigma, warm-started from the pose
    the last two successful frames predict (`predicted_pose`; from the homography after
    a failure or at the first frame); occlusion: the burst losses (None: none), whose
    frames are lost too (DROPPED, message "occluded"). A warm-started PnP whose
    reprojection error does not fit the pixel noise (`_fits`) is solved again from the
    homography, and fails if that does not fit either. Counters: frames, dropped (the
    occluded ones included), occluded, pnp_failures, restarts (from the homography)."""

    def __init__(self, emulator: HoopCameraEmulator, rng: np.random.Generator,
                 occlusion: Occlusion | None = None) -> None:
        self.emulator = emulator
        self.rng = rng
        self.occlusion = occlusion
        self._poses: list[tuple[float, np.ndarray, np.ndarray]] = []  # the last two OK
        self.frames = self.dropped = self.occluded = self.pnp_failures = self.restarts = 0

    def frame(self, R_wh: np.ndarray, o_h: np.ndarray, R_wp: np.ndarray, o_p: np.ndarray,
              t_exposure: float) -> PoseFrame:
        """The exposure at t_exposure [s] of the true hoop pose (R_wh, o_h) and pole pose
        (R_wp, o_p) (world, [m])."""
        self.frames += 1
        emulator = self.emulator
        # The emulator draws its numbers whether or not the frame is occluded.
        observation = emulator.observe(R_wh, o_h, R_wp, o_p, self.rng, t_exposure=t_exposure)
        if self.occlusion is not None and self.occlusion.occluded(t_exposure):
            self.dropped += 1
            self.occluded += 1
            return PoseFrame(DROPPED, t_exposure, message="occluded")
        if observation is None:
            self.dropped += 1
            return PoseFrame(DROPPED, t_exposure, message="frame dropped")
        sigma = max(emulator.pixel_noise, MIN_PIXEL_SIGMA)
        args = (observation.pixels, observation.ids, emulator.camera, emulator.layout)
        start = predicted_pose(self._poses, t_exposure)
        pose = solve_pnp(*args, start, sigma)
        visible = len(observation.ids)
        if start is not None and not _fits(pose, visible, sigma):
            # A warm start far from the pose (after lost frames the last pose is old) can
            # end in a wrong local minimum: start again from the homography.
            self.restarts += 1
            pose = solve_pnp(*args, None, sigma)
            if pose.success and not _fits(pose, visible, sigma):
                pose = replace(pose, success=False, message=(
                    f"reprojection error {pose.rms_px:.3g} px RMS is not the pixel noise's"))
        if not pose.success:
            self.pnp_failures += 1
            self._poses = []
            return PoseFrame(PNP_FAILED, t_exposure, visible, pose.message)
        self._poses = [*self._poses[-1:], (t_exposure, pose.R_wh, pose.o_h)]
        return PoseFrame(OK, t_exposure, visible, pose.message, pose.R_wh, pose.o_h,
                         pose.covariance)
