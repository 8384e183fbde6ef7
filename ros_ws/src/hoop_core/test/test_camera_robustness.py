"""The camera loop through bursts of lost frames (issue #18): the occlusion model, the
innovation gate, the re-acquisition rule, the degraded flag and the controller's
reaction to it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hoop_core.model import HoopPoleModel
from hoop_core.params import Params
from hoop_core.scenario import initial_state
from hoop_core.vision.occlusion import Occlusion, OcclusionConfig
from hoop_core.vision.sensor import CameraConfig

FRAME = 0.02  # [s]: 50 Hz
PARAMS = Params.paper()


def _occluded_series(config: OcclusionConfig, n: int, seed: int, dt: float = FRAME
                     ) -> np.ndarray:
    occlusion = Occlusion(config, np.random.default_rng(seed))
    return np.array([occlusion.occluded(i * dt) for i in range(n)])


def _runs(series: np.ndarray) -> np.ndarray:
    """Lengths of the runs of True in a boolean series."""
    edges = np.diff(np.concatenate([[0], series.astype(int), [0]]))
    return np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)


def test_gilbert_elliott_fraction_and_mean_burst() -> None:
    """Over 10^4 s at 50 Hz, the fraction of occluded frames is pi and the occlusions
    last L on average, within 4 standard deviations of the estimators.

    Bounds: the time average of a two-state Markov process of correlation time tau =
    L (1 - pi) over D seconds has variance about 2 pi (1 - pi) tau / D (its
    autocovariance is pi (1 - pi) exp(-|s| / tau)); 4 sigma = 0.010 here. The mean
    burst: the sampled runs are geometric with mean m = 1 / (1 - P_oo), P_oo = pi +
    (1 - pi) exp(-T_v / tau) (occlusion's docstring); the mean of N runs has standard
    deviation sqrt(m (m - 1) / N). L itself comes back from the transition
    frequencies: P_oo - P_co = exp(-T_v / tau), then L = tau / (1 - pi), checked to 5 %
    (the delta method gives a standard deviation of 1.1 % for these counts)."""
    L, pi = 0.25, 0.2
    config = OcclusionConfig(mean_burst=L, occluded_fraction=pi)
    n = 500_000
    series = _occluded_series(config, n, seed=18)
    tau = config.correlation_time
    assert abs(series.mean() - pi) < 4.0 * math.sqrt(2.0 * pi * (1.0 - pi) * tau / (n * FRAME))
    runs = _runs(series)
    p_oo = pi + (1.0 - pi) * math.exp(-FRAME / tau)
    m = 1.0 / (1.0 - p_oo)
    assert abs(runs.mean() - m) < 4.0 * math.sqrt(m * (m - 1.0) / len(runs))
    before, after = series[:-1], series[1:]
    p_oo_hat = (before & after).sum() / before.sum()
    p_co_hat = (~before & after).sum() / (~before).sum()
    tau_hat = -FRAME / math.log(p_oo_hat - p_co_hat)
    pi_hat = p_co_hat / (1.0 - p_oo_hat + p_co_hat)
    assert tau_hat / (1.0 - pi_hat) == pytest.approx(L, rel=0.05)


def test_gilbert_elliott_is_seeded_and_rate_free() -> None:
    """Same seed, same occlusions; sampled 4x faster, the fraction of occluded frames is
    still pi (the model is in time, not in frames)."""
    config = OcclusionConfig(mean_burst=0.25, occluded_fraction=0.2)
    a = _occluded_series(config, 20_000, seed=3)
    assert np.array_equal(a, _occluded_series(config, 20_000, seed=3))
    assert not np.array_equal(a, _occluded_series(config, 20_000, seed=4))
    fast = _occluded_series(config, 400_000, seed=5, dt=FRAME / 4)
    tau = config.correlation_time
    assert abs(fast.mean() - 0.2) < 4.0 * math.sqrt(2.0 * 0.16 * tau / (400_000 * FRAME / 4))


def test_blackout_and_bad_settings() -> None:
    config = OcclusionConfig(blackout_start=1.0, blackout_duration=0.5)
    series = _occluded_series(config, 200, seed=0)
    lost = np.flatnonzero(series) * FRAME
    assert lost[0] == pytest.approx(1.0) and lost[-1] == pytest.approx(1.48)
    assert len(lost) == 25
    for bad in ({"mean_burst": 0.0}, {"occluded_fraction": 1.0},
                {"occluded_fraction": -0.1}, {"blackout_duration": -1.0},
                {"blackout_start": math.nan}):
        with pytest.raises(ValueError):
            OcclusionConfig(**bad)
    with pytest.raises(ValueError, match="burst_fraction|occluded_fraction"):
        CameraConfig(burst_fraction=1.5).sensor(PARAMS, 0)


def test_sensor_occlusion_leaves_the_frames_stream() -> None:
    """Turning the bursts on loses frames but leaves the pixel noise of the others as it
    was (the occlusions draw from their own stream): the same poses up to the PnP's
    convergence from another warm start."""
    model = HoopPoleModel(PARAMS, "xy_rxry")
    q, _ = initial_state(model)
    poses = (*model.hoop_pose_world(q), *model.pole_pose_world(q))
    plain = CameraConfig().sensor(model.params, 7)
    bursty = CameraConfig(burst_fraction=0.5, burst_mean=0.1).sensor(model.params, 7)
    lost = 0
    for i in range(100):
        a, b = plain.frame(*poses, i * FRAME), bursty.frame(*poses, i * FRAME)
        if b.ok:
            np.testing.assert_allclose(b.o_h, a.o_h, rtol=0, atol=1e-7)
        else:
            lost += 1
            assert b.message == "occluded"
    assert lost == bursty.occluded == bursty.dropped and 20 < lost < 80
