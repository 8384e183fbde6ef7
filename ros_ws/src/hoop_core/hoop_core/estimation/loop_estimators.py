"""Hoop estimators of the offline closed loop (`hoop_core.closed_loop.run_closed_loop`),
behind one interface: per control tick k, `estimate(k, q, nu)` gets the true state (the
sensors' input) and returns the controller's hoop estimate (q_c, nu_h), or None while
there is none yet (the loop then holds u = 0); after the tick's command,
`predict(k, v_p, u)` with its commanded hoop acceleration and input.

- `TruthSampleEstimator` (`truth_samples`, the interim estimator): the true hoop state
  at every vision instant, propagated with v_p in between (`HoopStatePropagator`).
- `CameraLoopEstimator` (`camera`): the vision sensor (`CameraPoseSensor`: emulated
  frames, PnP) at every vision instant, the frames delivered latency_ticks later to the
  `CameraHoopEstimator` (inverse kinematics, HoopFilter), as in the ROS graph; no
  estimate until its rates are known (two frames), or from the first tick with a
  hand-over prior.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from hoop_core.control.controller import ControlOutput
from hoop_core.estimation.camera_estimator import FILTER_CONFIG, CameraHoopEstimator, Prior
from hoop_core.estimation.hoop_filter import HoopFilterConfig
from hoop_core.estimation.hoop_propagator import HoopStatePropagator
from hoop_core.estimation.inverse_kinematics import ANGLE_INDICES, wrap_angle
from hoop_core.integrate import Trajectory
from hoop_core.model import HoopPoleModel
from hoop_core.report.metrics import estimation_rms
from hoop_core.vision.sensor import CameraConfig

ESTIMATORS = ("truth_samples", "camera")
# The true world poses (R_wh, o_h, R_wp, o_p) [-, m] of the hoop and the pole now.
WorldPoses = Callable[[], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]


class LoopEstimator(Protocol):
    """What run_closed_loop needs of a hoop estimator (module docstring)."""

    def estimate(self, k: int, q: np.ndarray, nu: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray] | None:
        """(q_c, nu_h) for tick k from the true state (q, nu), or None."""

    def predict(self, k: int, v_p: np.ndarray, u: np.ndarray) -> None:
        """Tick k commanded the hoop acceleration v_p [rad/s^2] with the input u."""


class TruthSampleEstimator:
    """The true hoop state sampled every ticks_per_frame ticks, propagated in between."""

    def __init__(self, model: HoopPoleModel, control_period: float, ticks_per_frame: int
                 ) -> None:
        self._propagator = HoopStatePropagator(model.params)
        self._T, self._ticks_per_frame = control_period, ticks_per_frame

    def estimate(self, k: int, q: np.ndarray, nu: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        p = self._propagator
        if k % self._ticks_per_frame == 0:
            p.correct(q[:5], nu[:2])
        return p.q_c, p.nu_h

    def predict(self, k: int, v_p: np.ndarray, u: np.ndarray) -> None:
        self._propagator.predict(self._T, v_p)


class CameraLoopEstimator:
    """The camera chain of the graph, offline: frames of the true poses through the
    sensor, delayed by the latency, into the CameraHoopEstimator; seeded by `seed`;
    prior: the estimator's hand-over prior (`camera_estimator.handover_prior`); poses:
    the plant's true poses at the tick (what the graph's camera sees: /hoop/pose_truth,
    /pole/pose_truth; default: the model's at the state the loop gives, which on TALOS's
    arm lacks the pole's residual z and alpha3)."""

    def __init__(self, model: HoopPoleModel, control_period: float, ticks_per_frame: int,
                 camera: CameraConfig | None = None, seed: int = 0,
                 filter_config: HoopFilterConfig | None = None,
                 prior: Prior | None = None, poses: WorldPoses | None = None) -> None:
        camera = camera or CameraConfig()
        self.model = model
        self.sensor = camera.sensor(model.params, seed)
        self.estimator = CameraHoopEstimator(model, control_period, ticks_per_frame,
                                             camera.latency,
                                             filter_config or FILTER_CONFIG, prior=prior)
        self._T, self._ticks_per_frame = control_period, ticks_per_frame
        self._poses = poses
        self._v_p = np.zeros(2)
        self._u: np.ndarray | None = None
        self.degraded = False  # the last estimate's flag (HoopEstimate.degraded)

    def estimate(self, k: int, q: np.ndarray, nu: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray] | None:
        est = self.estimator
        est.advance(k, self._v_p, None if self._u is None else (self._u, q[5:], nu[2:]))
        est.pole(k, q[5:])
        if k % self._ticks_per_frame == 0:
            poses = (self._poses() if self._poses is not None else
                     (*self.model.hoop_pose_world(q), *self.model.pole_pose_world(q)))
            frame = self.sensor.frame(*poses, k * self._T)
            est.add_frame(k, (frame.R_wh, frame.o_h, frame.covariance) if frame.ok else None)
        estimate = est.fuse(k)
        self.degraded = estimate is not None and estimate.degraded
        return None if estimate is None else (estimate.q_c, estimate.nu_h)

    def predict(self, k: int, v_p: np.ndarray, u: np.ndarray) -> None:
        self._v_p = np.asarray(v_p, dtype=float).copy()
        self._u = np.asarray(u, dtype=float).copy()


def hold_output(m: int) -> ControlOutput:
    """The output of a tick without a hoop estimate: u = 0 on the m pole coordinates (and
    v_p = 0 for the prediction); xi and eta undefined (NaN)."""
    zeros = np.zeros(m)
    return ControlOutput(u=zeros, v_p=np.zeros(2), u_p=zeros, u_q=zeros,
                         xi=np.full(3, np.nan), eta=np.full(2, np.nan))


ERROR_NAMES = ("gamma", "psi", "z_o", "theta", "phi", "gamma_rate", "psi_rate")


def make_loop_estimator(name: str, model: HoopPoleModel, control_period: float,
                        ticks_per_frame: int, camera: CameraConfig | None = None,
                        seed: int = 0, prior: Prior | None = None,
                        poses: WorldPoses | None = None) -> LoopEstimator:
    """The estimator named `name` (ESTIMATORS); camera, seed, prior (hand-over) and
    poses (the plant's true poses) are the camera's (`CameraLoopEstimator`)."""
    if name == "truth_samples":
        return TruthSampleEstimator(model, control_period, ticks_per_frame)
    if name == "camera":
        return CameraLoopEstimator(model, control_period, ticks_per_frame, camera, seed,
                                   prior=prior, poses=poses)
    raise ValueError(f"unknown estimator {name!r}; expected one of {ESTIMATORS}")


def estimation_summary(run: Trajectory) -> dict[str, float]:
    """RMS of the run's recorded hoop_estimate_error (angles wrapped) per coordinate and
    rate (ERROR_NAMES), over the run and its last 10 s (report.metrics.estimation_rms)."""
    errors = np.array(run.extra["hoop_estimate_error"], dtype=float).reshape(-1, 7)
    errors[:, list(ANGLE_INDICES)] = wrap_angle(errors[:, list(ANGLE_INDICES)])
    return estimation_rms(run.t, errors, ERROR_NAMES)
