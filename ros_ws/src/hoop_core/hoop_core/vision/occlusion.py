"""Burst losses of the camera (issue #18): occlusions that hide the hoop for a while.

A fiducial camera in a lab does not lose frames one by one at random only (the
independent `drop_rate` of `HoopCameraEmulator`): an arm, a hand or the hoop's own
tilt hides the markers for a few hundred milliseconds, and now and then the camera
is lost for a second. Two models, both in time (a frame is lost when its exposure
instant is occluded), so that they do not depend on the frame rate:

- Gilbert-Elliott: a two-state Markov process in continuous time, clear <-> occluded,
  with the mean duration of an occlusion `mean_burst` L [s] and the fraction of time
  occluded `occluded_fraction` pi as parameters. Leaving rate of the occluded state
  mu = 1 / L, entering rate lambda = mu pi / (1 - pi) (stationary: pi = lambda /
  (lambda + mu)). Sampled at the exposures with the exact transition over the elapsed
  dt: P(occluded at t + dt | s) = pi + (1{s occluded} - pi) exp(-dt / tau), tau =
  1 / (lambda + mu) = L (1 - pi); the first exposure draws from the stationary law.
  So a fraction pi of the frames is lost on average whatever the frame rate, and the
  occlusions last L on average. Seen in frames of period T_v, a burst of consecutive
  lost frames is geometric with mean 1 / (1 - P_oo), P_oo = pi + (1 - pi)
  exp(-T_v / tau): 13.1 frames (262 ms) for L = 250 ms, pi = 0.2 at 50 Hz (the
  occlusion ends somewhere between two exposures: about T_v / 2 more than L).
- Blackout: one outage [blackout_start, blackout_start + blackout_duration) [s].

Randomness comes only from the Generator passed in (the sensor gives the occlusion
its own stream, so that the frames' pixel noise does not depend on it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class OcclusionConfig:
    """mean_burst [s] > 0 and occluded_fraction in [0, 1) of the Gilbert-Elliott
    process (module docstring; occluded_fraction 0: none); blackout_start [s] and
    blackout_duration [s] >= 0 of the single outage (duration 0: none)."""

    mean_burst: float = 0.25
    occluded_fraction: float = 0.0
    blackout_start: float = 0.0
    blackout_duration: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mean_burst) and self.mean_burst > 0.0):
            raise ValueError(f"burst_mean (mean_burst) must be positive [s], got {self.mean_burst}")
        if not 0.0 <= self.occluded_fraction < 1.0:
            raise ValueError(f"burst_fraction (occluded_fraction) must lie in [0, 1), got "
                             f"{self.occluded_fraction}")
        if not math.isfinite(self.blackout_start):
            raise ValueError(f"blackout_start must be finite [s], got {self.blackout_start}")
        if not (math.isfinite(self.blackout_duration) and self.blackout_duration >= 0.0):
            raise ValueError(f"blackout_duration must be non-negative [s], got "
                             f"{self.blackout_duration}")

    @property
    def active(self) -> bool:
        """Some frames can be occluded."""
        return self.occluded_fraction > 0.0 or self.blackout_duration > 0.0

    @property
    def correlation_time(self) -> float:
        """tau = L (1 - pi) [s]: the process forgets its state as exp(-dt / tau)."""
        return self.mean_burst * (1.0 - self.occluded_fraction)


class Occlusion:
    """The occlusion process of a config, sampled exposure by exposure (`occluded`)."""

    def __init__(self, config: OcclusionConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.rng = rng
        self._t: float | None = None  # the last exposure [s]
        self._burst = False  # the Gilbert-Elliott state there

    def occluded(self, t_exposure: float) -> bool:
        """Is the exposure at t_exposure [s] (after the previous one) occluded? Draws one
        uniform per call when the Gilbert-Elliott process is on (whatever the blackout)."""
        c = self.config
        if c.occluded_fraction > 0.0:
            pi = c.occluded_fraction
            if self._t is None:
                p = pi
            else:
                dt = t_exposure - self._t
                if not dt > 0.0:
                    raise ValueError(f"exposure at {t_exposure} s is not after the previous "
                                     f"one ({self._t} s)")
                p = pi + (float(self._burst) - pi) * math.exp(-dt / c.correlation_time)
            self._burst = bool(self.rng.random() < p)
        self._t = t_exposure
        in_blackout = (c.blackout_duration > 0.0 and
                       c.blackout_start <= t_exposure < c.blackout_start + c.blackout_duration)
        return self._burst or in_blackout
