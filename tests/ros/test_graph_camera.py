"""The default graph (the camera: hoop_vision_emu's PnP poses, hoop_control's camera
estimator) in lockstep on the paper's scenario, one 20 s run: it follows the offline
closed loop on the camera (hoop_core.estimation.loop_estimators.CameraLoopEstimator,
the same seed; only the quaternions of the pose messages differ), converges towards the
hoop objectives, and reports the estimation errors and the frame counters."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hoop_bringup.run_data import GraphRun
from hoop_core.closed_loop import LoopTiming, run_closed_loop
from hoop_core.estimation.loop_estimators import CameraLoopEstimator
from hoop_core.scenario import initial_state

DURATION = 20.0
T = 0.005
FIRST = 6  # the tick of the first estimate
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def camera_run(tmp_path_factory, launch):
    result = launch(tmp_path_factory.mktemp("camera") / "run", "--duration", str(DURATION),
                    "--seed", "3")
    assert result.returncode == 0, result.stdout + result.stderr
    return result


def test_camera_graph_follows_the_offline_camera_loop(camera_run, paper_reference):
    model, make_controller = paper_reference
    run = GraphRun.read(camera_run.bag, model, T, with_contact=False).trajectory
    offline = run_closed_loop(model, make_controller(), *initial_state(model), DURATION,
                              LoopTiming(), record_contact=False,
                              estimator=CameraLoopEstimator(model, T, 4, seed=3))
    assert run.t.size == offline.t.size == round(DURATION / T) + 1
    assert np.abs(run.q - offline.q).max() < 1e-6
    assert np.abs(run.u - offline.u).max() < 1e-3 * np.abs(offline.u).max()
    # no estimate until the rates are known: the second frame (exposed at 0.02 s, 10 ms late)
    assert (run.u[:FIRST] == 0.0).all() and (run.u[FIRST] != 0.0).any()


def test_camera_graph_converges_and_reports_the_estimation(camera_run, paper_reference):
    model = paper_reference[0]
    summary = camera_run.summary
    assert summary["stop_reason"] == "completed" and summary["estimator"] == "camera"
    run = GraphRun.read(camera_run.bag, model, T, with_contact=False).trajectory
    gamma_dot_d = 4.0 * math.pi * model.params.r_p / model.params.l_h
    last = run.t >= DURATION - 3.0  # the objectives' bounds, on the last 3 s
    assert np.abs(run.nu[last, 0] - gamma_dot_d).max() <= 0.01
    assert np.abs(run.q[last, 1]).max() <= 0.005 and np.abs(run.q[last, 4]).max() <= 0.005
    assert np.abs(run.q[last, 2] - 0.3).max() <= 0.002  # z_o settles in about 15 s
    assert summary["theta_dot_min"] > summary["theta_dot_contact_min"]
    est = summary["estimation"]
    assert est["pairs"] == round(DURATION / T) + 1 - FIRST
    assert est["first_estimate_time"] == FIRST * T
    bounds = {"gamma": 5e-4, "psi": 2e-3, "z_o": 1e-4, "theta": 3e-3, "phi": 5e-4,
              "gamma_rate": 3e-3, "psi_rate": 3e-2}  # rad, m, rad/s over the last 10 s
    for name, bound in bounds.items():
        assert 0.0 < est[f"{name}_tail_rms"] < bound, name
    control = GraphRun.read(camera_run.bag, model, T, with_contact=False).status["hoop_control"]
    assert control.values["estimator_stale"] == "false" and control.level == 0
    # (its last recorded status, up to a diagnostics period before the end)
    assert 0.9 * DURATION / 0.02 < control.number("frames_fused") <= DURATION / 0.02
    assert control.number("frames_fused") <= control.number("frames_received")  # not due yet
    assert control.number("frames_missing") == control.number("frames_duplicates") == 0
    assert control.number("hold_ticks") == FIRST
