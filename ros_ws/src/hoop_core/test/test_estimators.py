"""The hoop estimators without ROS: the truth samples as the core's propagator,
what lockstep waits for, and the camera wrapper's diagnostics."""

from __future__ import annotations

import numpy as np

from hoop_core import HoopPoleModel, Params
from hoop_core.arm.arm_mode import ArmSetup
from hoop_core.arm.feasibility import DEFAULT_ARM_SCENARIO, steady_orbit_state
from hoop_core.estimation.camera_estimator import HANDOVER_STD
from hoop_core.estimation.estimators import CameraEstimator, TruthSamples, make_estimator
from hoop_core.estimation.hoop_propagator import HoopStatePropagator
from hoop_core.scenario import initial_state

MODEL = HoopPoleModel(Params.paper(), "xy_rxry")
T = 0.005


def test_truth_samples_propagate_as_the_core_and_count_missing_samples() -> None:
    est = make_estimator("truth_samples", MODEL, T, 4, 0.01)
    assert isinstance(est, TruthSamples)
    reference = HoopStatePropagator(MODEL.params)
    q, nu = initial_state(MODEL)
    v_p = np.array([0.1, -0.2])
    assert est.awaited(0) == "the hoop sample of t = 0.000 s" and est.awaited(1) is None
    est.sample(0, q[:5], nu[:2])
    est.sample(1, q[:5] + 1.0, nu[:2])  # not a vision instant: ignored
    assert est.awaited(0) is None
    reference.correct(q[:5], nu[:2])
    first = est.step(0, np.zeros(2))
    assert np.array_equal(first.q_c, reference.q_c) and not first.stale
    for k in range(1, 9):  # the sample of tick 4 never comes (realtime), 8 does
        if k == 8:
            est.sample(8, q[:5], nu[:2])
        e = est.step(k, v_p)
        reference.predict(T, v_p)
        if k == 8:
            reference.correct(q[:5], nu[:2])
        assert np.array_equal(e.q_c, reference.q_c) and np.array_equal(e.nu_h, reference.nu_h)
    assert est.values() == {"missing_samples": 1}


def test_camera_wrapper_names_the_awaited_exposures_and_reports_counters() -> None:
    est = make_estimator("camera", MODEL, T, 4, 0.02)
    assert isinstance(est, CameraEstimator)
    assert est.awaited(0) is None and est.awaited(3) is None  # exposure 0 is due at 4
    assert est.awaited(8) == "the pose estimate of the exposure t = 0.000, 0.020 s"
    est.frame(0, None)
    est.frame(0, None)
    assert est.awaited(8) == "the pose estimate of the exposure t = 0.020 s"
    assert est.ahead(0) and not est.ahead(4)
    assert est.step(0, np.zeros(2)) is None and est.stale
    values = est.values()
    assert values["frames_no_estimate"] == 1 and values["frames_duplicates"] == 1
    assert values["estimator_stale"] is True and values["measurement_age"] == float("inf")


def test_camera_on_the_arm_starts_from_the_orbit_handed_over() -> None:
    """Plant talos_arm: hoop_sim starts on the scenario's steady orbit, and the camera
    estimator is handed its hoop state (a u = 0 hold for want of rates throws the arm
    off the orbit): an estimate from tick 0, fresh; without the arm, none before frames."""
    setup = ArmSetup.named(DEFAULT_ARM_SCENARIO)
    model = HoopPoleModel(setup.scenario.params, "xy_rxry")
    est = make_estimator("camera", model, T, 4, 0.01, setup.orbit_prior())
    first = est.step(0, np.zeros(2))
    q0, nu0 = steady_orbit_state(setup.scenario)
    assert first is not None and not first.stale and not est.stale
    np.testing.assert_array_equal(first.q_c, q0[:5])
    np.testing.assert_array_equal(first.nu_h, nu0[:2])
    assert est.values()["gamma_dot_std"] == HANDOVER_STD[5]
    assert make_estimator("camera", model, T, 4, 0.01).step(0, np.zeros(2)) is None
