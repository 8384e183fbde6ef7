"""The hoop sensors of the offline closed loop (`hoop_core.closed_loop.run_closed_loop`):
per control tick k, `deliver(k, q, nu)` turns the true state (the sensors' input) into
the inputs the graph's hoop_control receives, handed to the same estimator the node runs
(`hoop_core.estimation.estimators`, `self.estimator`): the measured pole coordinates at
every tick and the hoop's sample or camera frame at the vision instants. The control tick
(`hoop_core.control.tick.ControlTick`) then asks the estimator for the tick's estimate.

- `TruthSampleEstimator` (`truth_samples`, the interim estimator): the true hoop state
  at every vision instant (`TruthSamples`: propagated with v_p in between).
- `CameraLoopEstimator` (`camera`): the vision sensor (`CameraPoseSensor`: emulated
  frames, PnP) at every vision instant, exposed at that tick; the `CameraEstimator`
  fuses each once its latency has passed, as in the ROS graph; no estimate until its
  rates are known (two frames), or from the first tick with a hand-over prior.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from hoop_core.estimation.camera_estimator import FILTER_CONFIG, Prior
from hoop_core.estimation.estimators import (
    ESTIMATORS,
    CameraEstimator,
    HoopEstimator,
    TruthSamples,
)
from hoop_core.estimation.hoop_filter import HoopFilterConfig
from hoop_core.estimation.inverse_kinematics import ANGLE_INDICES, wrap_angle
from hoop_core.integrate import Trajectory
from hoop_core.model import HoopPoleModel
from hoop_core.report.metrics import estimation_rms
from hoop_core.vision.sensor import CameraConfig

# The true world poses (R_wh, o_h, R_wp, o_p) [-, m] of the hoop and the pole now.
WorldPoses = Callable[[], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]


class LoopEstimator(Protocol):
    """What run_closed_loop needs of the offline hoop sensors (module docstring)."""

    estimator: HoopEstimator

    def deliver(self, k: int, q: np.ndarray, nu: np.ndarray) -> None:
        """Hand the estimator tick k's inputs, measured from the true state (q, nu)."""


class TruthSampleEstimator:
    """The true hoop state at every ticks_per_frame-th tick, into `TruthSamples`."""

    def __init__(self, model: HoopPoleModel, control_period: float, ticks_per_frame: int
                 ) -> None:
        self.estimator = TruthSamples(model, control_period, ticks_per_frame)
        self._ticks_per_frame = ticks_per_frame

    def deliver(self, k: int, q: np.ndarray, nu: np.ndarray) -> None:
        if k % self._ticks_per_frame == 0:
            self.estimator.sample(k, q[:5], nu[:2])


class CameraLoopEstimator:
    """The camera chain of the graph, offline: frames of the true poses through the
    sensor into the `CameraEstimator` (which waits for the latency); seeded by `seed`;
    prior: the estimator's hand-over prior (`camera_estimator.handover_prior`); poses:
    the plant's true poses at the tick (what the graph's camera sees: /hoop/pose_truth,
    /pole/pose_truth; default: the model's at the state the loop gives, which on TALOS's
    arm lacks the pole's residual z and alpha3); measured_pole: the estimator's
    prediction under the pole's measured motion (TALOS's arm, `CameraHoopEstimator`)."""

    def __init__(self, model: HoopPoleModel, control_period: float, ticks_per_frame: int,
                 camera: CameraConfig | None = None, seed: int = 0,
                 filter_config: HoopFilterConfig | None = None,
                 prior: Prior | None = None, poses: WorldPoses | None = None,
                 measured_pole: bool = False) -> None:
        camera = camera or CameraConfig()
        self.model = model
        self.sensor = camera.sensor(model.params, seed)
        self.estimator = CameraEstimator(model, control_period, ticks_per_frame,
                                         camera.latency, filter_config or FILTER_CONFIG,
                                         prior=prior, measured_pole=measured_pole)
        self._T, self._ticks_per_frame = control_period, ticks_per_frame
        self._poses = poses

    def deliver(self, k: int, q: np.ndarray, nu: np.ndarray) -> None:
        self.estimator.pole(k, q[5:])
        if k % self._ticks_per_frame == 0:
            poses = (self._poses() if self._poses is not None else
                     (*self.model.hoop_pose_world(q), *self.model.pole_pose_world(q)))
            frame = self.sensor.frame(*poses, k * self._T)
            self.estimator.frame(k, (frame.R_wh, frame.o_h, frame.covariance) if frame.ok
                                 else None)


ERROR_NAMES = ("gamma", "psi", "z_o", "theta", "phi", "gamma_rate", "psi_rate")


def make_loop_estimator(name: str, model: HoopPoleModel, control_period: float,
                        ticks_per_frame: int, camera: CameraConfig | None = None,
                        seed: int = 0, prior: Prior | None = None,
                        poses: WorldPoses | None = None, measured_pole: bool = False
                        ) -> LoopEstimator:
    """The offline sensors and estimator named `name` (ESTIMATORS); camera, seed, prior
    (hand-over), poses (the plant's true poses) and measured_pole (the prediction under
    the pole's measured motion) are the camera's (`CameraLoopEstimator`)."""
    if name == "truth_samples":
        return TruthSampleEstimator(model, control_period, ticks_per_frame)
    if name == "camera":
        return CameraLoopEstimator(model, control_period, ticks_per_frame, camera, seed,
                                   prior=prior, poses=poses, measured_pole=measured_pole)
    raise ValueError(f"unknown estimator {name!r}; expected one of {ESTIMATORS}")


def estimation_summary(run: Trajectory) -> dict[str, float]:
    """RMS of the run's recorded hoop_estimate_error (angles wrapped) per coordinate and
    rate (ERROR_NAMES), over the run and its last 10 s (report.metrics.estimation_rms)."""
    errors = np.array(run.extra["hoop_estimate_error"], dtype=float).reshape(-1, 7)
    errors[:, list(ANGLE_INDICES)] = wrap_angle(errors[:, list(ANGLE_INDICES)])
    return estimation_rms(run.t, errors, ERROR_NAMES)
