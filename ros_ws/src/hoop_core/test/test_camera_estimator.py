"""The camera estimator (issue #6) without ROS: frames due by exposure + latency, and the
frames that come twice, out of order, late, never, or as "no estimate"; the vision
sensor's determinism; the offline closed loop on the camera."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hoop_core import HoopPoleModel, Params
from hoop_core.closed_loop import run_closed_loop
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.estimation.camera_estimator import (
    HANDOVER_STD,
    START_RATE_STD,
    CameraHoopEstimator,
    handover_prior,
    latency_ticks,
)
from hoop_core.estimation.loop_estimators import CameraLoopEstimator, estimation_summary
from hoop_core.integrate import Trajectory
from hoop_core.report.metrics import summarize
from hoop_core.scenario import initial_state
from hoop_core.sweep.criteria import failures
from hoop_core.vision.sensor import DROPPED, OK, CameraConfig, CameraPoseSensor

PARAMS = Params.paper()
T, TPF = 0.005, 4
POSE_COVARIANCE = np.diag([1e-8] * 3 + [1e-6] * 3)  # 0.1 mm, 1 mrad
FIRST = TPF + 2  # the first estimate: the second frame (exposed at tick 4), 2 ticks late


@pytest.fixture(scope="module")
def truth_run() -> tuple[HoopPoleModel, Trajectory]:
    """0.6 s of the default loop on the truth samples: the true states frames come from."""
    model = HoopPoleModel(PARAMS, "xy_rxry")
    config = ControllerConfig.preset("default", paper_gamma_dot_d(PARAMS.r_p, PARAMS.l_h))
    run = run_closed_loop(model, HoopController(model, config), *initial_state(model), 0.6,
                          record_contact=False)
    return model, run


def exact_frame(model: HoopPoleModel, run: Trajectory, k: int):
    """The true hoop pose of tick k with POSE_COVARIANCE."""
    return (*model.hoop_pose_world(run.q[k]), POSE_COVARIANCE)


def drive(model: HoopPoleModel, run: Trajectory, schedule: dict[int, list[tuple[int, object]]],
          latency: float = 0.01, ticks: int | None = None):
    """Run the estimator over the run's ticks; schedule[k] lists the (exposure tick, frame)
    delivered just before tick k is computed ('exact' for the true pose, None for no
    estimate). Returns (estimator, estimates per tick)."""
    est = CameraHoopEstimator(model, T, TPF, latency)
    estimates = []
    for k in range(ticks or run.t.size):
        est.advance(k, run.extra["v_p"][k - 1] if k else np.zeros(2),
                    None if k == 0 else (run.u[k - 1], run.q[k, 5:], run.nu[k, 2:]))
        est.pole(k, run.q[k, 5:])
        for k_e, frame in schedule.get(k, []):
            est.add_frame(k_e, exact_frame(model, run, k_e) if frame == "exact" else frame)
        estimates.append(est.fuse(k))
    return est, estimates


def on_time(ticks: int, lag: int, skip: tuple[int, ...] = ()) -> dict:
    """Every vision tick's frame delivered `lag` ticks after its exposure (skip: never)."""
    return {k_e + lag: [(k_e, "exact")] for k_e in range(0, ticks, TPF) if k_e not in skip}


def test_latency_in_ticks() -> None:
    assert latency_ticks(0.0, T) == 0
    assert latency_ticks(0.01, T) == 2
    assert latency_ticks(0.011, T) == 3
    assert latency_ticks(0.005 * 3, T) == 3  # not 4 from rounding
    with pytest.raises(ValueError, match="non-negative"):
        latency_ticks(-0.01, T)


def test_frames_are_due_at_exposure_plus_latency_and_tracked(truth_run) -> None:
    model, run = truth_run
    est = CameraHoopEstimator(model, T, TPF, 0.01)
    assert est.awaited(0) == [] and est.awaited(1) == [] and est.awaited(2) == [0]
    est, estimates = drive(model, run, on_time(run.t.size, 2))
    # the first frame is late, and has no rates: the estimate waits for the second
    assert all(e is None for e in estimates[:FIRST])
    assert all(e is not None for e in estimates[FIRST:])
    c = est.counters
    assert c.fused == c.received == len(range(0, run.t.size - 2, TPF))
    assert c.missing == c.late == c.duplicates == c.discarded == c.gated == 0
    errors = [e.q_c - run.q[k, :5] for k, e in enumerate(estimates) if k > 40]
    errors = np.array(errors)
    errors[:, [0, 1, 3, 4]] = (errors[:, [0, 1, 3, 4]] + np.pi) % (2 * np.pi) - np.pi
    assert np.abs(errors).max(axis=0) @ np.ones(5) < 0.02  # exact frames: small errors
    assert not estimates[-1].stale


def test_duplicate_frames_are_counted_and_ignored(truth_run) -> None:
    model, run = truth_run
    plain = drive(model, run, on_time(60, 2), ticks=60)[1]
    schedule = on_time(60, 2)
    schedule[22] = [(20, "exact"), (20, "exact")]  # twice at once
    schedule[30] = schedule.get(30, []) + [(20, "exact")]  # and again later
    est, twice = drive(model, run, schedule, ticks=60)
    assert est.counters.duplicates == 2
    assert all(np.array_equal(a.q_c, b.q_c) for a, b in zip(plain[FIRST:], twice[FIRST:],
                                                            strict=True))


def test_out_of_order_frames_are_fused_in_exposure_order(truth_run) -> None:
    model, run = truth_run
    plain = drive(model, run, on_time(60, 2), ticks=60)[1]
    schedule = on_time(60, 2)
    del schedule[26], schedule[30]
    schedule[26] = [(28, "exact"), (24, "exact")]  # 28 arrives first, both by tick 26
    schedule[30] = []
    # 28 is due only at 30: it waits although it came early
    est, swapped = drive(model, run, schedule, ticks=60)
    assert est.counters.out_of_order == 1 and est.counters.discarded == 0
    assert all(np.array_equal(a.q_c, b.q_c) for a, b in zip(plain[FIRST:], swapped[FIRST:],
                                                            strict=True))


def test_missing_then_late_frames(truth_run) -> None:
    model, run = truth_run
    schedule = on_time(80, 2, skip=(20, 40))
    schedule[29] = [(20, "exact")]  # late but still fusable? no: 24 was fused at 26
    schedule[43] = [(40, "exact")]  # late, and nothing newer fused yet: fused
    est, estimates = drive(model, run, schedule, ticks=80)
    c = est.counters
    assert c.missing == 2 and c.late == 2
    assert c.discarded == 1  # 20 came after 24 had been fused
    assert c.fused == len(range(0, 78, TPF)) - 1
    assert all(e is not None for e in estimates[FIRST:])
    with pytest.raises(ValueError, match="not a vision tick"):
        est.add_frame(81, None)


def test_no_estimate_frames_release_lockstep_and_make_the_estimate_stale(truth_run) -> None:
    model, run = truth_run
    schedule = on_time(120, 2)
    lost = range(40, 80, TPF)  # 10 frames in a row: "no estimate"
    for k_e in lost:
        schedule[k_e + 2] = [(k_e, None)]
    est = CameraHoopEstimator(model, T, TPF, 0.01)
    stale = []
    for k in range(120):
        est.advance(k, run.extra["v_p"][k - 1] if k else np.zeros(2),
                    None if k == 0 else (run.u[k - 1], run.q[k, 5:], run.nu[k, 2:]))
        est.pole(k, run.q[k, 5:])
        for k_e, frame in schedule.get(k, []):
            est.add_frame(k_e, exact_frame(model, run, k_e) if frame == "exact" else frame)
        assert est.awaited(k) == []  # every exposure due by k is announced
        e = est.fuse(k)
        stale.append(e is None or e.stale)
    assert est.counters.no_estimate == len(lost)
    assert est.counters.missing == est.counters.gated == 0
    # stale once no frame was fused for more than 5 frame periods plus the latency
    # (rounded up to a frame): the last exposure fused is 36, stale from 36 + 6 * 4 + 1
    assert stale.index(True, FIRST) == 61
    assert stale[61:82] == [True] * 21  # until the frame of 80, fused at 82
    assert not any(stale[82:])


@pytest.mark.parametrize("seed", [0, 3])
def test_the_estimate_waits_for_its_rates_and_they_match_their_covariance(seed) -> None:
    """Cold start of the closed loop on the camera (paper's initial state, u = 0 held
    meanwhile, under which the hoop's psi_dd is -26 rad/s^2): no estimate from the first
    frame alone (no rates); from the second on, rates within 3 standard deviations of
    the truth, those below START_RATE_STD. (Before: the first frame's rates were the
    prior's 0, 0.8 rad/s off in gamma_dot; predicting the hold with v_p = 0 left
    psi_dot 0.27 rad/s off at the second frame against a claimed 0.03.)"""
    model = HoopPoleModel(PARAMS, "xy_rxry")
    config = ControllerConfig.preset("default", paper_gamma_dot_d(PARAMS.r_p, PARAMS.l_h))
    camera = CameraLoopEstimator(model, T, TPF, CameraConfig(), seed=seed)
    first: list[tuple[np.ndarray, np.ndarray]] = []

    class Watch:  # the estimator, recording the filter's rate std at the first estimate
        def __init__(self) -> None:
            self.estimator = self

        def deliver(self, k, q, nu):
            camera.deliver(k, q, nu)
            self._nu_h = nu[:2]

        def step(self, k, v_p, command=None):
            hoop = camera.estimator.step(k, v_p, command)
            if hoop is not None and not first:
                cov = camera.estimator.core.filter.covariance
                first.append((hoop.nu_h - self._nu_h, np.sqrt(np.diag(cov)[5:])))
            return hoop

    run = run_closed_loop(model, HoopController(model, config), *initial_state(model),
                          FIRST * T, record_contact=False, estimator=Watch())
    assert (run.u[:FIRST] == 0.0).all() and (run.u[FIRST] != 0.0).any()
    error, std = first[0]
    assert (std < np.array(START_RATE_STD)).all()
    assert (np.abs(error) < 3.0 * std).all(), (error, std)
    assert camera.estimator.core.counters.fused == 2
    assert camera.estimator.core.counters.gated == 0


@pytest.fixture(scope="module")
def swinging_run() -> tuple[HoopPoleModel, Trajectory]:
    """2.1 s of the paper's start with u = 0 held throughout (no estimate: the first
    frames lost in a burst): the hoop, left alone, swings (|psi| to 0.5 rad, psi_dot to
    3 rad/s: the bursts study's failed starts, docs/vision.md)."""
    model = HoopPoleModel(PARAMS, "xy_rxry")
    config = ControllerConfig.preset("default", paper_gamma_dot_d(PARAMS.r_p, PARAMS.l_h))

    class Blind:  # no hoop estimate ever: the loop holds u = 0
        def __init__(self) -> None:
            self.estimator = self

        def deliver(self, k, q, nu) -> None:
            pass

        def step(self, k, v_p, command=None):
            return None

    run = run_closed_loop(model, HoopController(model, config), *initial_state(model), 2.1,
                          record_contact=False, estimator=Blind())
    assert (run.u == 0.0).all() and np.abs(run.nu[200:, 1]).max() > 1.0
    return model, run


def test_a_late_start_on_a_swinging_hoop_gives_consistent_rates(swinging_run) -> None:
    """The first frames at 1.0 s, the hoop swinging (psi_dot 2.1 rad/s, psi_dd about 30
    rad/s^2): the estimate from the second frame on has rates within 3 standard
    deviations of the truth, and so at every tick after it (the start's Gauss-Newton
    step: its prediction linearized at the estimated rates, not at the prior's 0; the
    plain filter was 0.3-0.6 rad/s off in psi_dot against a claimed 0.045, 7-15
    deviations, in the bursts study's failed starts)."""
    model, run = swinging_run
    schedule = {k_e + 2: [(k_e, "exact")] for k_e in range(200, 220, TPF)}
    est, estimates = drive(model, run, schedule, ticks=220)
    first = next(k for k, e in enumerate(estimates) if e is not None)
    assert first == 206  # the second frame (exposed at tick 204), 2 ticks late
    for k in range(first, 220):
        e = estimates[k]
        std = np.sqrt(np.diag(e.covariance)[5:])
        assert (np.abs(e.nu_h - run.nu[k, :2]) < 3.0 * std).all(), (k, e.nu_h, run.nu[k, :2])
    assert est.counters.gated == 0 and est.counters.start_restarts == 0


def test_the_rates_start_from_frames_close_together(swinging_run) -> None:
    """A frame at 1.0 s, then none until 1.06 s (3 frame periods later): the second frame
    restarts the start (no rates from a pair so far apart: `start_restarts`), the third
    (one period later) gives the rates, within 3 deviations; a candidate of the
    re-acquisition is extended only by frames as close (the same rule)."""
    model, run = swinging_run
    schedule = {k_e + 2: [(k_e, "exact")] for k_e in (200, 212, 216)}
    est, estimates = drive(model, run, schedule, ticks=220)
    assert est.counters.start_restarts == 1 and est.counters.fused == 3
    assert all(e is None for e in estimates[:218])
    e = estimates[218]
    std = np.sqrt(np.diag(e.covariance)[5:])
    assert (np.abs(e.nu_h - run.nu[218, :2]) < 3.0 * std).all()
    with pytest.raises(ValueError, match="start_max_gap_frames"):
        CameraHoopEstimator(model, T, TPF, 0.01, start_max_gap_frames=0)


def test_a_handover_prior_gives_the_estimate_from_the_first_tick(truth_run) -> None:
    """A prior (a run started on its orbit): the estimate at tick 0 is the prior, fresh;
    the frames correct it as usual; an unsure prior (rates +- 1 rad/s) waits for frames."""
    model, run = truth_run
    prior = handover_prior(run.q[0, :5], run.nu[0, :2])
    est = CameraHoopEstimator(model, T, TPF, 0.01, prior=prior)
    est.advance(0, np.zeros(2))
    est.pole(0, run.q[0, 5:])
    first = est.fuse(0)
    assert first is not None and not first.stale and first.age == 0.0
    np.testing.assert_array_equal(np.concatenate([first.q_c, first.nu_h]), prior[0])
    np.testing.assert_allclose(np.sqrt(np.diag(first.covariance)), HANDOVER_STD)
    est.add_frame(0, exact_frame(model, run, 0))
    for k in range(1, 3):
        est.advance(k, run.extra["v_p"][k - 1], (run.u[k - 1], run.q[k, 5:], run.nu[k, 2:]))
        est.pole(k, run.q[k, 5:])
        estimate = est.fuse(k)
    assert est.counters.fused == 1 and estimate.age == pytest.approx(2 * T)
    np.testing.assert_allclose(estimate.nu_h, run.nu[2, :2], atol=2e-3)
    unsure = handover_prior(run.q[0, :5], run.nu[0, :2], HANDOVER_STD[:5] + (1.0, 1.0))
    est = CameraHoopEstimator(model, T, TPF, 0.01, prior=unsure)
    est.advance(0, np.zeros(2))
    assert est.fuse(0) is None
    with pytest.raises(ValueError, match="7 positive std"):
        handover_prior(run.q[0, :5], run.nu[0, :2], HANDOVER_STD[:6])


def test_sensor_frames_are_seeded_and_announce_drops() -> None:
    model = HoopPoleModel(PARAMS, "xy_rxry")
    q, _ = initial_state(model)
    poses = (*model.hoop_pose_world(q), *model.pole_pose_world(q))
    emulator = CameraConfig(drop_rate=0.5).emulator(PARAMS)
    runs = []
    for _ in range(2):
        sensor = CameraPoseSensor(emulator, np.random.default_rng(3))
        runs.append([sensor.frame(*poses, 0.02 * i) for i in range(40)])
    statuses = [f.status for f in runs[0]]
    assert statuses == [f.status for f in runs[1]]
    assert set(statuses) == {OK, DROPPED} and 8 < statuses.count(DROPPED) < 32
    for a, b in zip(runs[0], runs[1], strict=True):
        assert (a.o_h is None and b.o_h is None) or np.array_equal(a.o_h, b.o_h)
    assert all(f.covariance is None for f in runs[0] if f.status == DROPPED)
    ok = next(f for f in runs[0] if f.ok)
    assert np.linalg.norm(ok.o_h - poses[1]) < 2e-3 and ok.visible >= 13


@pytest.mark.slow
def test_closed_loop_on_the_camera_meets_the_objectives() -> None:
    """The paper's 30 s offline on the default camera (0.5 px, 10 ms latency, seed 0):
    the hoop objectives over the last 10 s, the estimation errors there."""
    model = HoopPoleModel(PARAMS, "xy_rxry")
    gamma_dot_d = paper_gamma_dot_d(PARAMS.r_p, PARAMS.l_h)
    config = ControllerConfig.preset("default", gamma_dot_d)
    estimator = CameraLoopEstimator(model, T, TPF, CameraConfig(), seed=0)
    run = run_closed_loop(model, HoopController(model, config), *initial_state(model), 30.0,
                          record_contact=False, estimator=estimator)
    summary = summarize(run, PARAMS, "xy_rxry", gamma_dot_d, 0.3, math.nan)
    assert failures(summary) == []
    rms = estimation_summary(run)
    assert rms["gamma_rate_tail_rms"] < 3e-3 and rms["psi_tail_rms"] < 2e-3
    assert rms["z_o_tail_rms"] < 1e-4
    assert estimator.estimator.core.counters.fused == run.t.size // TPF  # the last one not due
    held = slice(0, FIRST)  # no estimate until the rates are known: u = 0
    assert np.isnan(run.extra["xi"][held]).all() and (run.u[held] == 0.0).all()
    assert not np.isnan(run.extra["xi"][FIRST]).any()



def test_a_start_from_a_long_late_batch_uses_the_recent_frames(swinging_run) -> None:
    """Issue #16's real-time start on the ideal pole: the node computed ticks 0 and 1,
    then (its frames late) none until tick K, with the K / 4 frames exposed meanwhile all
    received. Predicted to K in one RK4 step of the whole gap, the filter diverged
    (`ValueError: non-finite accelerations` at K = 400, the hoop swinging under u = 0 for
    2 s) and the history (counted in the filter's nodes) let frames seconds old in. Now
    one prediction per tick: the frames older than the history are rejected as such, the
    start uses the recent ones and its rates are within 3 standard deviations."""
    model, run = swinging_run
    K = run.t.size - 1
    est = CameraHoopEstimator(model, T, TPF, 0.01)
    for k in (0, 1):
        est.advance(k, np.zeros(2), None if k == 0 else (run.u[0], run.q[1, 5:], run.nu[1, 2:]))
        est.pole(k, run.q[k, 5:])
        assert est.fuse(k) is None
    for k in range(2, K + 1):
        est.pole(k, run.q[k, 5:])
    frames = range(0, K - 1, TPF)
    for k_e in frames:
        est.add_frame(k_e, exact_frame(model, run, k_e))
    est.advance(K, np.zeros(2), (run.u[K - 1], run.q[K, 5:], run.nu[K, 2:]))
    e = est.fuse(K)
    in_history = [k_e for k_e in frames if k_e >= K - est.filter.config.history / T - 1e-9]
    c = est.counters
    assert c.history_rejected == len(frames) - len(in_history) > 0
    assert c.fused == len(in_history) and c.gated == 0
    std = np.sqrt(np.diag(e.covariance)[5:])
    assert (np.abs(e.nu_h - run.nu[K, :2]) < 3.0 * std).all(), (e.nu_h, run.nu[K, :2], std)
