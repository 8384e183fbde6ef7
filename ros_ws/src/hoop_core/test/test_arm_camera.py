"""The camera loop on TALOS's arm (issue #18): the estimator's prediction under the pole's
measured motion and the control tick's degraded reaction in `run_arm_closed_loop`."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from hoop_core.arm.closed_loop import run_arm_closed_loop
from hoop_core.arm.feasibility import ARM_SCENARIOS, DEFAULT_ARM_SCENARIO
from hoop_core.control.degraded import DegradedPolicy
from hoop_core.model import HoopPoleModel
from hoop_core.vision.sensor import CameraConfig

SCENARIO = ARM_SCENARIOS[DEFAULT_ARM_SCENARIO]
# studies/arm_vision_*.yaml's launch (SPEC §8's set, the arm at its nominal posture)
LAUNCH = {"gamma": 0.0, "z_o": 0.30329, "psi": -0.00954, "phi": -0.02384,
          "theta": 5.17266, "gamma_dot": 1.0856, "psi_dot": -0.10582}


@pytest.fixture(autouse=True)
def _quiet_shaping():
    logging.getLogger("hoop_core.arm").setLevel(logging.ERROR)


def _start() -> tuple[np.ndarray, np.ndarray]:
    return SCENARIO.initial_state(HoopPoleModel(SCENARIO.params, "xy_rxry"), LAUNCH)


def test_the_arms_estimate_follows_the_measured_pole() -> None:
    """3 px, the first 2 s of the launch (the arm's QP at its joint bounds: the pole does
    not move as the model's pole under u): with the prediction under the pole's measured
    motion (the arm loop's default) the estimate's RMS errors over 0.5-2 s are below
    4e-4 rad in psi, 1e-4 m in z_o and 6e-3 rad/s in psi_dot; under the model's pole
    (measured_pole False, main before issue #18's arm work) above them (measured:
    2.2e-4, 3.6e-5, 3.8e-3 against 6.6e-4, 3.1e-4, 1.1e-2; docs/vision.md)."""
    rms = {}
    for measured in (True, False):
        run = run_arm_closed_loop(SCENARIO, 2.0, _start(), estimator="camera",
                                  camera=CameraConfig(pixel_noise=3.0), seed=0,
                                  measured_pole=measured).run
        assert run.stop_reason == "completed"
        error = np.asarray(run.extra["hoop_estimate_error"], dtype=float).reshape(-1, 7)
        rms[measured] = np.sqrt(np.mean(error[run.t > 0.5] ** 2, axis=0))
    bounds = {1: 4e-4, 2: 1e-4, 6: 6e-3}  # psi, z_o, psi_dot
    for i, bound in bounds.items():
        assert rms[True][i] < bound < rms[False][i], (i, rms[True][i], rms[False][i])


def test_the_arms_loop_reacts_to_a_degraded_estimate() -> None:
    """A 3 s blackout from 0.2 s: the estimate turns degraded (at 2.67 s); with the
    degraded reaction (the arm loop's default, here its hold after 0.1 s) the tick hands
    over to the safe hold and the run stops saying so; without it (degraded_policy None)
    the same run goes on on the coasting estimate."""
    camera = CameraConfig(blackout_start=0.2, blackout_duration=3.0)
    held = run_arm_closed_loop(SCENARIO, 3.0, _start(), estimator="camera", camera=camera,
                               degraded_policy=DegradedPolicy(hold_after=0.1)).run
    assert held.stop_reason.startswith("safe hold: hoop estimate degraded"), held.stop_reason
    degraded = np.asarray(held.extra["degraded"], dtype=bool)
    assert degraded.any() and 2.0 < held.t[degraded].min() < held.t[-1] < 3.0
    free = run_arm_closed_loop(SCENARIO, 3.0, _start(), estimator="camera", camera=camera,
                               degraded_policy=None).run
    assert free.stop_reason == "completed"
    assert np.asarray(free.extra["degraded"], dtype=bool).any()
