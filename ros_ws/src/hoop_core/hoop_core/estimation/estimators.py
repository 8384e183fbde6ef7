"""The hoop state estimators behind one interface (`HoopEstimator`), shared by
hoop_control (which translates messages and calls these) and the offline loop (whose
emulated sensors feed them the same inputs: `hoop_core.estimation.loop_estimators`).

Per tick k the caller hands over, in this order: `pole(k, q_p)` for every pole state it
receives, `sample(k, ...)` / `frame(k_e, ...)` for every hoop input it receives,
`awaited(k)` (lockstep: tick k is computed only once it is None); then the control tick
(`hoop_core.control.tick.ControlTick`) calls `step(k, v_p, command)` -> the estimate of
tick k (None: no estimate yet). `values()` gives the diagnostics.

- `TruthSamples` (`truth_samples`): the true hoop state (/hoop/contact_state_truth) at
  the vision instants, propagated with v_p in between (HoopStatePropagator), as
  hoop_core.closed_loop's default estimator; a vision instant without its sample
  (realtime) is counted and propagated over.
- `CameraEstimator` (`camera`): /hoop/pose_estimate frames (late by vision_latency,
  "no estimate" frames included) into hoop_core.estimation.camera_estimator.
  CameraHoopEstimator (inverse kinematics with the pole pose of the exposure tick,
  HoopFilter), whose counters (duplicates, out of order, missing, late, ...) and stale
  flag it reports; no estimate until its rates are known (two frames), or from the
  first tick on TALOS's arm: the arm starts on the scenario's steady orbit, whose hoop
  state the estimator is handed (`camera_estimator.handover_prior`), as
  hoop_core.arm.closed_loop.run_arm_closed_loop does.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from hoop_core.estimation.camera_estimator import (
    FILTER_CONFIG,
    CameraHoopEstimator,
    HoopEstimate,
    Pose,
    Prior,
)
from hoop_core.estimation.hoop_filter import HoopFilterConfig
from hoop_core.estimation.hoop_propagator import HoopStatePropagator
from hoop_core.model import HoopPoleModel

ESTIMATORS = ("truth_samples", "camera")
Command = tuple[np.ndarray, np.ndarray, np.ndarray]  # (u of tick k-1, q_p, qp_dot of tick k)


class HoopEstimator(Protocol):
    """What the control tick and its callers need of a hoop estimator (module docstring).
    Ticks k are control ticks (t = k T); q_c = (gamma, psi, z_o, theta, phi) [rad, m];
    nu_h = (gamma_dot, psi_dot) [rad/s]."""

    name: str
    estimate: HoopEstimate | None

    def pole(self, k: int, q_p: np.ndarray) -> None:
        """The measured pole coordinates of tick k."""

    def sample(self, k: int, q_c: np.ndarray, nu_h: np.ndarray) -> None:
        """A sample of the true hoop state at tick k."""

    def frame(self, k_e: int, pose: Pose | None) -> None:
        """The camera frame exposed at tick k_e (None: no pose)."""

    def awaited(self, k: int) -> str | None:
        """What tick k still waits for (lockstep), None once it can be computed."""

    def ahead(self, k: int) -> bool:
        """Inputs for tick k or later are buffered."""

    def step(self, k: int, v_p: np.ndarray, command: Command | None = None
             ) -> HoopEstimate | None:
        """The estimate of tick k after the previous tick's v_p [rad/s^2] and command."""

    @property
    def stale(self) -> bool:
        """The estimate has not been corrected by a measurement for too long."""

    def values(self) -> dict[str, object]:
        """Diagnostics."""


class TruthSamples:
    """The interim estimator (module docstring)."""

    name = "truth_samples"

    def __init__(self, model: HoopPoleModel, control_period: float, ticks_per_frame: int
                 ) -> None:
        self._propagator = HoopStatePropagator(model.params)
        self._T, self._ticks_per_frame = control_period, ticks_per_frame
        self._samples: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._last: int | None = None
        self.missing_samples = 0
        self.estimate: HoopEstimate | None = None  # the last step's
        self.stale = False  # samples of the truth are never stale

    def pole(self, k: int, q_p: np.ndarray) -> None:
        """Not used: the samples are the hoop state itself."""

    def sample(self, k: int, q_c: np.ndarray, nu_h: np.ndarray) -> None:
        """The true hoop state (q_c, nu_h) of tick k (ignored off the vision instants)."""
        if k % self._ticks_per_frame == 0:
            self._samples[k] = (q_c, nu_h)

    def frame(self, k_e: int, pose: Pose | None) -> None:
        """Not used."""

    def awaited(self, k: int) -> str | None:
        """The sample of a vision tick k until it is in."""
        if k % self._ticks_per_frame == 0 and k not in self._samples:
            return f"the hoop sample of t = {k * self._T:.3f} s"
        return None

    def ahead(self, k: int) -> bool:
        """Inputs for tick k or later are buffered."""
        return bool(self._samples) and max(self._samples) >= k

    def step(self, k: int, v_p: np.ndarray, command: Command | None = None
             ) -> HoopEstimate | None:
        """Propagate from the previous step with v_p, correct with the sample of k."""
        p = self._propagator
        if self._last is not None and p.initialized:
            p.predict((k - self._last) * self._T, v_p)
        self._last = k
        sample = self._samples.get(k)
        if sample is None and k % self._ticks_per_frame == 0:
            self.missing_samples += 1
        elif sample is not None:
            p.correct(*sample)
        self._samples = {j: v for j, v in self._samples.items() if j > k}
        self.estimate = None if not p.initialized else HoopEstimate(
            q_c=p.q_c, nu_h=p.nu_h, covariance=None, stale=False, age=p.age)
        return self.estimate

    def values(self) -> dict[str, object]:
        """Diagnostics."""
        return {"missing_samples": self.missing_samples}


class CameraEstimator:
    """The camera estimator (module docstring)."""

    name = "camera"

    def __init__(self, model: HoopPoleModel, control_period: float, ticks_per_frame: int,
                 latency: float, filter_config: HoopFilterConfig | None = None,
                 prior: Prior | None = None, measured_pole: bool = False) -> None:
        self.core = CameraHoopEstimator(model, control_period, ticks_per_frame, latency,
                                        filter_config or FILTER_CONFIG, prior=prior,
                                        measured_pole=measured_pole)
        self._T = control_period
        self.estimate: HoopEstimate | None = None  # the last step's

    def pole(self, k: int, q_p: np.ndarray) -> None:
        """The measured pole coordinates of tick k."""
        self.core.pole(k, q_p)

    def sample(self, k: int, q_c: np.ndarray, nu_h: np.ndarray) -> None:
        """Not used: the camera estimator never sees the truth."""

    def frame(self, k_e: int, pose: Pose | None) -> None:
        """The frame exposed at tick k_e; ValueError off the vision grid."""
        self.core.add_frame(k_e, pose)

    def awaited(self, k: int) -> str | None:
        """The frames due by tick k that have not come."""
        missing = self.core.awaited(k)
        if not missing:
            return None
        return "the pose estimate of the exposure t = " + ", ".join(
            f"{k_e * self._T:.3f}" for k_e in missing) + " s"

    def ahead(self, k: int) -> bool:
        """Frames exposed at tick k or later are buffered."""
        return self.core.newest_frame >= k

    def step(self, k: int, v_p: np.ndarray, command: Command | None = None
             ) -> HoopEstimate | None:
        """Predict to tick k, fuse the frames due by then."""
        self.core.advance(k, v_p, command)
        self.estimate = self.core.fuse(k)
        return self.estimate

    @property
    def stale(self) -> bool:
        """No frame fused for more than a few frame periods (or none yet)."""
        return self.core.stale

    def values(self) -> dict[str, object]:
        """Diagnostics: the frame counters (frames_reacquired: re-acquisitions after a
        burst), stale, degraded (too uncertain to control on), the age of the last fused
        frame and the estimate's standard deviations of gamma_dot and psi_dot."""
        values: dict[str, object] = {f"frames_{k}": v
                                     for k, v in self.core.counters.as_dict().items()}
        values["estimator_stale"] = self.core.stale
        e = self.estimate
        values["estimator_degraded"] = e is not None and e.degraded
        values["measurement_age"] = math.inf if e is None else e.age
        if e is not None:
            values.update(gamma_dot_std=math.sqrt(e.covariance[5, 5]),
                          psi_dot_std=math.sqrt(e.covariance[6, 6]))
        return values


def make_estimator(name: str, model: HoopPoleModel, control_period: float,
                   ticks_per_frame: int, latency: float, prior: Prior | None = None,
                   measured_pole: bool = False) -> TruthSamples | CameraEstimator:
    """The estimator named `name` (one of ESTIMATORS); prior: the camera estimator's
    hand-over prior (e.g. `ArmSetup.orbit_prior`: the arm starts on its steady orbit);
    measured_pole: the camera's prediction under the pole's measured motion (TALOS's
    arm, `CameraHoopEstimator`)."""
    if name == "truth_samples":
        return TruthSamples(model, control_period, ticks_per_frame)
    if name == "camera":
        return CameraEstimator(model, control_period, ticks_per_frame, latency, prior=prior,
                               measured_pole=measured_pole)
    raise ValueError(f"unknown estimator {name!r}; expected one of {ESTIMATORS}")
