"""The camera loop through bursts of lost frames (issue #18): the occlusion model, the
innovation gate, the re-acquisition rule, the degraded flag and the controller's
reaction to it."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.stats import chi2

from hoop_core.closed_loop import run_closed_loop
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.control.degraded import (
    DegradedHold,
    DegradedPolicy,
    DegradedReaction,
    tick_policy,
)
from hoop_core.estimation.camera_estimator import REACQUIRE_FRAMES, CameraHoopEstimator
from hoop_core.estimation.camera_replay import contact_error
from hoop_core.estimation.loop_estimators import TruthSampleEstimator
from hoop_core.model import HoopPoleModel
from hoop_core.params import Params
from hoop_core.scenario import initial_state
from hoop_core.sweep.spec import parse_spec
from hoop_core.sweep.trial import draw
from hoop_core.vision.occlusion import Occlusion, OcclusionConfig
from hoop_core.vision.pnp import so3_exp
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


# ---- the estimator through a burst (open loop along a recorded run) ---------------------

T, TPF = 0.005, 4


@pytest.fixture(scope="module")
def truth_run():
    """3 s of the default loop on the truth samples (the paper's start): the true states
    the frames are taken of."""
    model = HoopPoleModel(PARAMS, "xy_rxry")
    config = ControllerConfig.preset("default", paper_gamma_dot_d(PARAMS.r_p, PARAMS.l_h))
    run = run_closed_loop(model, HoopController(model, config), *initial_state(model), 3.0,
                          record_contact=False)
    return model, run


def _rotated_about_pole(model: HoopPoleModel, q: np.ndarray, angle: float):
    """The true hoop pose of q turned by `angle` [rad] about the pole's axis: another
    contact configuration (the pole is a cylinder), gamma moved by about `angle`."""
    R_wh, o_h = model.hoop_pose_world(q)
    R_wp, o_p = model.pole_pose_world(q)
    turn = so3_exp(angle * R_wp[:, 2])
    return turn @ R_wh, o_p + turn @ (o_h - o_p)


def _replay(model, run, camera: CameraConfig, seed: int = 0, frame_edit=None,
            v_p_bias=None):
    """The camera estimator along the run (as camera_replay, with the sensor of
    `camera`); frame_edit(k, q) -> a pose (R_wh, o_h) replacing the true one of tick k
    (None: keep it); v_p_bias(t) -> an acceleration error added to the prediction's
    v_p, the filter predicting with v_p alone where it is not None (the prediction then
    drifts away from the truth). Returns (estimator, per tick (t, error, P, degraded))."""
    sensor = camera.sensor(model.params, seed)
    est = CameraHoopEstimator(model, T, TPF, camera.latency)
    log = []
    for k in range(run.t.size):
        q, nu = run.q[k], run.nu[k]
        v_p = run.extra["v_p"][k - 1] if k else np.zeros(2)
        bias = None if v_p_bias is None else v_p_bias(run.t[k])
        if bias is not None:
            est.advance(k, v_p + bias)
        else:
            est.advance(k, v_p, None if k == 0 else (run.u[k - 1], q[5:], nu[2:]))
        est.pole(k, q[5:])
        if k % TPF == 0:
            pose = (frame_edit(k, q) if frame_edit else None) or model.hoop_pose_world(q)
            f = sensor.frame(*pose, *model.pole_pose_world(q), run.t[k])
            est.add_frame(k, (f.R_wh, f.o_h, f.covariance) if f.ok else None)
        e = est.fuse(k)
        if e is not None:
            truth = np.concatenate([q[:5], nu[:2]])
            log.append((run.t[k], contact_error(np.concatenate([e.q_c, e.nu_h]), truth),
                        e.covariance, e.degraded))
    return est, log


def _at(log, t: float):
    return next(row for row in log if abs(row[0] - t) < 1e-9)


def test_covariance_grows_while_no_frame_comes(truth_run) -> None:
    """Through a 1 s blackout the uncertainty grows at every tick: log det P (the volume
    of the uncertainty ellipsoid) and the deviations of gamma and theta (the coordinates
    along the orbit, which nothing restores). The other deviations oscillate with the
    hoop's wobble (the model's state Jacobian turns uncertainty between coordinates),
    so they are not monotone; the last frame before the blackout is exposed at 0.98 s
    and fused at 0.99 s."""
    model, run = truth_run
    _, log = _replay(model, run, CameraConfig(blackout_start=1.0, blackout_duration=1.0))
    spell = [row for row in log if 0.99 < row[0] < 2.0095]  # the frame of 2.0 s: at 2.01
    logdet = [np.linalg.slogdet(P)[1] for _, _, P, _ in spell]
    assert all(np.diff(logdet) > 0.0)
    for i in (0, 3):
        std = [math.sqrt(P[i, i]) for _, _, P, _ in spell]
        assert all(np.diff(std) >= 0.0)
    grown = np.sqrt(np.diag(spell[-1][2]) / np.diag(spell[0][2]))
    assert (grown > 1.5).all()  # every deviation grew by half at least (z_o: 1.9x)


def test_nees_over_a_burst_is_not_overconfident(truth_run) -> None:
    """Over 8 pixel-noise seeds, the normalized estimation error squared e^T P^-1 e at
    the end of a 0.5 s blackout (the worst point of a burst twice the 250 ms mean) is
    within the chi-square bound of a consistent filter: its sum over the seeds is below
    the 99.9 % quantile of chi-square with 7 x 8 degrees of freedom (an overconfident
    covariance, as the one without the state Jacobian after 1 s, fails this). The
    filter is conservative there (docs/vision.md: mean NEES about 2 for 7), which this
    bound allows: it is the side that keeps the gate from rejecting good frames."""
    model, run = truth_run
    camera = CameraConfig(blackout_start=1.0, blackout_duration=0.5)
    nees = []
    for seed in range(8):
        _, log = _replay(model, run, camera, seed)
        _, error, P, _ = _at(log, 1.5)
        nees.append(float(error @ np.linalg.solve(P, error)))
    assert sum(nees) < chi2.isf(1e-3, 7 * len(nees))


def test_gate_rejects_an_outlier_and_accepts_consistent_frames(truth_run) -> None:
    """A single frame turned by 50 mrad about the pole (a contact configuration, so the
    inverse kinematics takes it; gamma's deviation is 0.3 mrad) is gated; the frames
    around it are fused, no re-acquisition starts from one outlier, and the estimate
    does not move."""
    model, run = truth_run
    outlier = 200  # tick 200, t = 1 s

    def edit(k, q):
        return _rotated_about_pole(model, q, 0.05) if k == outlier else None

    est, log = _replay(model, run, CameraConfig(), frame_edit=edit)
    c = est.counters
    assert c.gated == 1 and c.reacquired == 0
    assert c.ik_rejected == 0
    assert c.fused == c.received - 2  # the outlier, and the frame of 3 s due after the end
    assert max(abs(row[1][0]) for row in log if row[0] >= 1.0) < 2e-3


def test_reacquisition_after_a_burst_where_the_truth_moved_away(truth_run) -> None:
    """During a 0.3 s blackout the filter predicts with a 3 rad/s^2 error on gamma_dd
    (its model wrong: the truth moves away from the prediction by about 0.13 rad in
    gamma and 0.9 rad/s in gamma_dot, far outside its covariance). The frames after the
    burst are gated; REACQUIRE_FRAMES of them, consistent among themselves, restart the
    filter on them, and the estimate is back on the truth."""
    model, run = truth_run

    def bias(t: float):
        return np.array([3.0, 0.0]) if 1.0 <= t < 1.3 else None

    est, log = _replay(model, run, CameraConfig(blackout_start=1.0, blackout_duration=0.3),
                       v_p_bias=bias)
    c = est.counters
    assert c.reacquired == 1 and c.gated >= REACQUIRE_FRAMES
    assert abs(_at(log, 1.3)[1][0]) > 0.1  # the prediction was off when frames came back
    after = [row for row in log if row[0] >= 1.5]
    assert max(abs(row[1][0]) for row in after) < 2e-3
    assert max(abs(row[1][5]) for row in after) < 0.05


def test_degraded_rises_in_a_long_blackout_and_clears_after(truth_run) -> None:
    """A 1.5 s blackout from 1 s: the flag is down before, rises while the frames are
    missing, and is down again within 0.2 s of their return (the first frames bring the
    deviations back under DEGRADED_CLEAR x DEGRADED_STD)."""
    model, run = truth_run
    _, log = _replay(model, run, CameraConfig(blackout_start=1.0, blackout_duration=1.5))
    assert not any(d for t, _, _, d in log if t < 1.0)
    rising = [t for t, _, _, d in log if d]
    assert rising and 1.0 < rising[0] < 2.5
    assert not any(d for t, _, _, d in log if t >= 2.7)
    assert all(d for t, _, _, d in log if rising[0] <= t < 2.5)  # latched through the spell


# ---- the controller's reaction ------------------------------------------------------------

def test_degraded_reaction_softens_ramps_back_and_holds() -> None:
    """Degraded: the backstepping gains scaled by gain_scale; good again: back to the
    nominal gains linearly over `recovery`; degraded for longer than hold_after: the
    safe hold's turn (DegradedHold, saying since when)."""
    nominal = ControllerConfig.preset("default", 1.0).backstepping
    reaction = DegradedReaction(nominal, DegradedPolicy(gain_scale=0.5, recovery=0.5,
                                                        hold_after=1.0, start_scale=1.0))
    assert reaction.gains(0.0, False) is nominal
    soft = reaction.gains(0.005, True)
    assert soft.k_eta1 == 0.5 * nominal.k_eta1 and soft.k_eta2 == 0.5 * nominal.k_eta2
    assert soft.k_xi == tuple(0.5 * k for k in nominal.k_xi)
    assert (soft.gamma_dot_d, soft.z_od, soft.xi1_saturation) == (
        nominal.gamma_dot_d, nominal.z_od, nominal.xi1_saturation)
    t, scales = 0.005, []
    while reaction.scale < 1.0:
        t += 0.005
        scales.append(reaction.gains(t, False).k_eta1 / nominal.k_eta1)
    assert np.all(np.diff(scales) > 0.0) and t == pytest.approx(0.505)
    assert reaction.gains(t + 0.005, False) is nominal
    reaction.gains(1.0, True)
    reaction.gains(1.9, True)
    with pytest.raises(DegradedHold, match="since t = 1.000 s"):
        reaction.gains(2.01, True)
    for bad in ({"gain_scale": 0.0}, {"gain_scale": 1.5}, {"recovery": -1.0},
                {"hold_after": 0.0}, {"start_scale": 0.0}, {"start_recovery": math.inf},
                {"late_start": -0.1}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            DegradedPolicy(**bad)


def test_degraded_reaction_starts_soft_when_late_and_a_degraded_spell_pauses_the_ramp() -> None:
    """The soft start turned on (late_start 0.1 s): a first estimate on time gets the
    nominal gains; a late one (0.4 s) start_scale (0.3) times them, climbing linearly to
    them over start_recovery (1 s); a degraded tick during the climb pauses it (no lower
    gains: gain_scale 1); after it, the nominal gains. The default policy has it off."""
    nominal = ControllerConfig.preset("default", 1.0).backstepping
    soft = DegradedPolicy(late_start=0.1)
    assert DegradedReaction(nominal, soft).gains(0.03, False) is nominal
    assert DegradedReaction(nominal).gains(5.0, False) is nominal  # off by default
    reaction = DegradedReaction(nominal, soft)
    assert reaction.gains(0.4, False).k_eta1 == pytest.approx(0.3 * nominal.k_eta1)
    assert reaction.gains(0.9, False).k_xi[0] == pytest.approx(0.65 * nominal.k_xi[0])
    assert reaction.gains(1.0, True).k_eta2 == pytest.approx(0.65 * nominal.k_eta2)
    assert reaction.gains(1.2, False).k_eta1 == pytest.approx(0.79 * nominal.k_eta1)
    assert reaction.gains(1.49, False).k_eta1 < nominal.k_eta1
    assert reaction.gains(1.51, False) is nominal
    assert reaction.gains(5.0, True) is nominal  # gain_scale 1: the law as it is


class _FlaggedTruth(TruthSampleEstimator):
    """The truth samples, their estimates flagged degraded over [start, end) [s] and
    stale over [stale_start, stale_end) [s] (their age counted from stale_start: a burst
    of lost frames)."""

    def __init__(self, model, start: float, end: float, stale_start: float = math.inf,
                 stale_end: float = math.inf) -> None:
        super().__init__(model, T, TPF)
        truth = self.estimator

        class Flagged:
            sample = truth.sample

            def step(self, k, v_p, command=None):
                estimate = truth.step(k, v_p, command)
                t = k * T
                stale = stale_start <= t < stale_end
                return None if estimate is None else dataclasses.replace(
                    estimate, degraded=start <= t < end, stale=stale,
                    age=t - stale_start if stale else estimate.age)

        self.estimator = Flagged()


def test_closed_loop_reacts_to_the_flag() -> None:
    """run_closed_loop with a reaction: while the estimate is flagged the hoop law runs
    on the softened gains (v_p differs from the loop without a reaction), the default
    policy keeps the nominal gains (the same v_p), the flag is recorded, and a flag that
    lasts stops the run in the safe hold with the reason."""
    model = HoopPoleModel(PARAMS, "xy_rxry")
    config = ControllerConfig.preset("default", paper_gamma_dot_d(PARAMS.r_p, PARAMS.l_h))

    def loop(reaction, start=0.3, end=0.5, duration=0.6):
        return run_closed_loop(model, HoopController(model, config), *initial_state(model),
                               duration, record_contact=False,
                               estimator=_FlaggedTruth(model, start, end), reaction=reaction)

    plain = loop(None)
    soft = loop(DegradedReaction(config.backstepping, DegradedPolicy(gain_scale=0.5,
                                                                     start_scale=1.0)))
    t = soft.t
    flagged = (t >= 0.3 - 1e-9) & (t < 0.5 - 1e-9)
    assert np.array_equal(soft.extra["degraded"], flagged)
    before = t < 0.3 - 1e-9
    np.testing.assert_array_equal(soft.extra["v_p"][before], plain.extra["v_p"][before])
    assert not np.allclose(soft.extra["v_p"][flagged], plain.extra["v_p"][flagged])
    kept = loop(DegradedReaction(config.backstepping))  # its first estimate on time
    np.testing.assert_array_equal(kept.extra["v_p"], plain.extra["v_p"])
    held = loop(DegradedReaction(config.backstepping, DegradedPolicy(hold_after=0.1)),
                end=1.0)
    assert held.stop_reason.startswith("safe hold: hoop estimate degraded for 0.10")
    assert 0.39 < held.t[-1] < 0.405  # the last tick recorded: the one before the hold


def test_tick_policy_rides_a_burst_on_the_camera_and_holds_a_lasting_degraded_spell() -> None:
    """hoop_control's tick (`tick_policy`, through ControlTick as run_closed_loop builds
    it): on the camera a 250 ms stale spell (a burst of the mean length) is the degraded
    rule's to judge, the loop keeps the law (the same u as without the spell), where the
    truth samples' 0.2 s stale rule enters the safe hold (the pole held: another u); a
    degraded spell longer than the reaction's 3 s ends the run with "safe hold: ..."."""
    model = HoopPoleModel(PARAMS, "xy_rxry")
    config = ControllerConfig.preset("default", paper_gamma_dot_d(PARAMS.r_p, PARAMS.l_h))

    def loop(estimator, duration=0.8, **flags):
        stale_hold, reaction = tick_policy(estimator, config.backstepping, 0.2)
        return run_closed_loop(model, HoopController(model, config), *initial_state(model),
                               duration, record_contact=False,
                               estimator=_FlaggedTruth(model, **flags), hold_after=stale_hold,
                               reaction=reaction)

    plain = loop("camera", start=math.inf, end=math.inf)
    burst = {"start": math.inf, "end": math.inf, "stale_start": 0.3, "stale_end": 0.55}
    np.testing.assert_array_equal(loop("camera", **burst).u, plain.u)
    held = loop("truth_samples", **burst)
    after = held.t > 0.5 + 1e-9
    assert np.array_equal(held.u[~after], plain.u[~after])
    assert not np.allclose(held.u[after], plain.u[after])
    assert tick_policy("camera", config.backstepping, 5.0)[0] == 5.0
    lasting = loop("camera", duration=3.6, start=0.3, end=math.inf)
    assert lasting.stop_reason.startswith("safe hold: hoop estimate degraded for 3.00")


def test_sweep_specs_take_the_burst_losses() -> None:
    """hoop-sweep's camera names include the bursts and the blackout: checked before any
    trial (a bad fraction named, the camera estimator required), drawn per trial and
    handed to the camera."""
    spec = {"name": "b", "plant": "ideal", "estimator": "camera", "duration": 1.0,
            "trials": 2, "seed": 0, "criteria": "vision",
            "fixed": {"burst_mean": 0.25, "blackout_duration": 1.0},
            "vary": {"blackout_start": {"uniform": [1.0, 28.0]}}}
    values = draw(parse_spec(spec), 1).values
    assert values["burst_mean"] == 0.25 and 1.0 <= values["blackout_start"] <= 28.0
    with pytest.raises(ValueError, match="burst_fraction"):
        parse_spec({**spec, "fixed": {"burst_fraction": 1.5}})
    with pytest.raises(ValueError, match="need estimator: camera"):
        parse_spec({**spec, "estimator": "truth_samples"})

