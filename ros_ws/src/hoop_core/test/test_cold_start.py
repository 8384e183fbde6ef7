"""The cold start (issue #14, hoop_core.control.cold_start) in the shared control tick:
the pole held until the hoop estimate is good, then the law with the capture strategy's
governor restarted from the hoop as estimated; on TALOS's arm offline, the hold against
u = 0 and a camera start with nothing handed over from a launch state."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hoop_core.arm.arm_mode import ArmSetup
from hoop_core.arm.closed_loop import build_arm_loop, run_arm_closed_loop
from hoop_core.arm.offline import arm_start
from hoop_core.closed_loop import run_closed_loop
from hoop_core.control.capture import CaptureConfig
from hoop_core.control.cold_start import COLD_START_STD, ColdStart, ColdStartConfig
from hoop_core.control.controller import ControllerConfig, HoopController
from hoop_core.control.safe_hold import SafeHold
from hoop_core.control.tick import ControlTick
from hoop_core.estimation.camera_estimator import HoopEstimate
from hoop_core.estimation.loop_estimators import make_loop_estimator
from hoop_core.model import HoopPoleModel
from hoop_core.params import Params
from hoop_core.vision.sensor import CameraConfig

T = 0.005
SETUP = ArmSetup.named("spin1.5_lh045")
# A launch state of SPEC §8's L (z_o, psi, phi, theta, gamma_dot / gamma_dot_d = 1.127,
# psi_dot inside their ranges), the pole at rest in its nominal pose.
LAUNCH = {"psi": -0.018, "z_o": 0.29, "theta": 0.1, "phi": -0.037, "gamma_dot": 1.18,
          "psi_dot": 0.41}


def estimate(gamma_dot: float, std: float | None) -> HoopEstimate:
    """A hoop estimate at z_o 0.25 m with the given gamma_dot [rad/s] and every standard
    deviation `std` (None: no covariance, as truth samples)."""
    cov = None if std is None else np.eye(7) * std**2
    return HoopEstimate(q_c=np.array([0.0, 0.01, 0.25, 0.3, 0.0]),
                        nu_h=np.array([gamma_dot, 0.0]), covariance=cov, stale=False, age=0.0)


class Scripted:
    """A hoop estimator giving a scripted estimate per tick (the HoopEstimator protocol's
    part the tick uses)."""

    name = "scripted"

    def __init__(self, estimates: list[HoopEstimate | None]) -> None:
        self.estimates = estimates
        self.estimate = None
        self.commands: list[object] = []

    def step(self, k: int, v_p: np.ndarray, command: object = None) -> HoopEstimate | None:
        self.commands.append(command)
        self.estimate = self.estimates[min(k, len(self.estimates) - 1)]
        return self.estimate


@pytest.fixture(scope="module")
def ideal() -> tuple[HoopPoleModel, ControllerConfig]:
    model = HoopPoleModel(Params.paper(), "xy_rxry")
    config = ControllerConfig.preset("default", 2.0, 0.3)
    return model, dataclasses.replace(config, capture=CaptureConfig())


def test_cold_start_settings_are_checked() -> None:
    with pytest.raises(ValueError, match="std_max"):
        ColdStartConfig(std_max=(1.0,) * 6)
    with pytest.raises(ValueError, match="std_max"):
        ColdStartConfig(std_max=(1.0,) * 6 + (0.0,))
    with pytest.raises(ValueError, match="hold_frequency"):
        ColdStartConfig(hold_frequency=math.nan)
    with pytest.raises(ValueError, match="z_rest"):
        ColdStart(HoopPoleModel(Params.paper(), "xy_rxry"), z_rest=math.inf)
    # the default bounds: the camera estimate's "no longer degraded" level
    assert COLD_START_STD[1:3] == pytest.approx((0.005, 0.002))
    assert math.isinf(COLD_START_STD[0]) and math.isinf(COLD_START_STD[3])


def test_an_estimate_is_good_inside_every_bound(ideal) -> None:
    cold = ColdStart(ideal[0])
    assert not cold.good(None)
    assert cold.good(estimate(1.0, None))  # truth samples: no covariance
    assert cold.good(estimate(1.0, 1e-3))
    assert not cold.good(estimate(1.0, 0.02))
    one_wide = estimate(1.0, 1e-3)
    one_wide.covariance[5, 5] = 0.011**2  # gamma_dot's 0.011 rad/s > 0.01
    assert not cold.good(one_wide)
    unchecked = estimate(1.0, 1e-3)
    unchecked.covariance[3, 3] = 100.0  # theta: not checked
    assert cold.good(unchecked)


def test_the_tick_holds_until_good_then_starts_the_law_with_the_governor_restarted(ideal):
    """Ticks 0-1 without an estimate and 2-3 with a wide one: the pole is held (the safe
    hold's PD at 5 Hz at the first pose; the model's terms at the estimate, or at a
    resting hoop before it), xi NaN, the hold's v_p the hoop acceleration under its u;
    tick 4's estimate is good: the law, its governor started afresh from the estimated
    gamma_dot (not from the references it had before)."""
    model, config = ideal
    controller = HoopController(model, config)
    controller.governor.update(0.0, 0.5, 0.2)  # a governor that ran before
    script = [None, None, estimate(1.5, 0.05), estimate(1.5, 0.05), estimate(1.5, 1e-3)]
    tick = ControlTick(model, controller, Scripted(script), T, cold_start=ColdStartConfig())
    q_hold = np.array([0.01, -0.02, 0.03, 0.0])
    hold = SafeHold(model, q_hold, "", 0.0, 2.0 * math.pi * 5.0)
    rest = np.array([0.0, 0.0, 0.3, 0.0, 0.0])
    q_p, qp_dot = q_hold.copy(), np.zeros(4)
    for k in range(4):
        result = tick.step(k, q_p, qp_dot)
        out = result.out
        hoop_q, hoop_nu = ((rest, np.zeros(2)) if script[k] is None
                           else (script[k].q_c, script[k].nu_h))
        q, nu = np.concatenate([hoop_q, q_p]), np.concatenate([hoop_nu, qp_dot])
        np.testing.assert_array_equal(out.u, hold.u(q, nu))
        assert np.isnan(out.xi).all() and np.isnan(out.eta).all()
        if script[k] is None:
            assert result.estimate is None and (out.v_p == 0.0).all()
        else:
            np.testing.assert_array_equal(out.v_p, model.forward_dynamics(q, nu, out.u)[:2])
            np.testing.assert_array_equal(result.q_est, q)
        assert tick.cold_start.holding and math.isnan(tick.cold_start.law_start)
        q_p = q_p + np.array([1e-3, 0.0, 0.0, 0.0])  # the pole moves: held at the first pose
    result = tick.step(4, q_p, qp_dot)
    assert not tick.cold_start.holding and tick.cold_start.law_start == 4 * T
    assert tick.cold_start.ticks == 4 and tick.hold_ticks == 0
    assert np.isfinite(result.out.xi).all()
    assert controller.governor.gamma_dot_ref == 1.5  # restarted from the estimate
    fresh = HoopController(model, config)  # the law on the same state, never held before
    np.testing.assert_array_equal(result.out.u,
                                  fresh.step(4 * T, result.q_est, result.nu_est).u)
    tick.step(5, q_p, qp_dot)
    assert tick.cold_start.ticks == 4  # over for good


def test_without_cold_start_the_tick_commands_zero_until_the_first_estimate(ideal):
    model, config = ideal
    tick = ControlTick(model, HoopController(model, config),
                       Scripted([None, estimate(1.5, 0.05)]), T)
    assert (tick.step(0, np.zeros(4), np.zeros(4)).out.u == 0.0).all()
    assert np.isfinite(tick.step(1, np.zeros(4), np.zeros(4)).out.xi).all()
    assert tick.cold_start is None and tick.hold_ticks == 1


def _arm_without_frames(cold_start: ColdStartConfig | None, duration: float):
    """The arm loop from LAUNCH with a camera that loses every frame (no estimate ever)."""
    plant, controller = build_arm_loop(SETUP.scenario)
    timing = SETUP.scenario.timing

    def poses():
        q = plant.state[0]
        return (*plant.coupled.hoop_pose_world(q), *plant.coupled.pole_pose_world(q))

    hoop = make_loop_estimator("camera", controller.model, timing.control_period,
                               timing.ticks_per_frame, CameraConfig(drop_rate=1.0), 0, None,
                               poses)
    run = run_closed_loop(plant, controller, *arm_start(SETUP, LAUNCH), duration, timing,
                          record_contact=False, estimator=hoop, cold_start=cold_start)
    return run, plant.log()


@pytest.mark.slow
def test_on_the_arm_the_hold_keeps_the_pole_where_u_zero_lets_it_tilt():
    """No frame for 0.4 s from a launch state (the hoop spinning on the pole at rest):
    the cold start's hold keeps the pole within 1 mm and 6 mrad of its nominal pose and
    the arm well inside its velocity limits; u = 0 lets the pole tilt ten times further
    (the apparent 10 kg body free under the hoop's push), measured: 5 mrad against 0.15
    rad."""
    held, held_log = _arm_without_frames(ColdStartConfig(), 0.4)
    free, free_log = _arm_without_frames(None, 0.4)
    assert held.stop_reason == free.stop_reason == "completed"
    assert np.isnan(held.extra["xi"]).all()  # no estimate: held throughout
    assert np.abs(held.q[:, 5:7]).max() < 1e-3 and np.abs(held.q[:, 7:]).max() < 6e-3
    assert np.abs(free.q[:, 7:]).max() > 10.0 * np.abs(held.q[:, 7:]).max()
    arm = SETUP.make_arm()
    assert np.abs(held_log.v / arm.velocity_limit).max() < 0.3
    assert np.abs(held_log.q - held_log.q[0]).max() < 0.03  # [rad]: the posture held


@pytest.mark.slow
def test_the_arm_captures_on_the_camera_from_a_cold_start_offline():
    """run_arm_closed_loop with the camera and nothing handed over, from LAUNCH: held until
    the estimate is good (at least two frames: the second is due at 0.03 s), then the law
    with the capture strategy, inside every joint limit over 1 s."""
    config = dataclasses.replace(SETUP.scenario.controller_config(), capture=CaptureConfig())
    arm_run = run_arm_closed_loop(SETUP.scenario, 1.0, start=arm_start(SETUP, LAUNCH),
                                  estimator="camera", handover=False, controller_config=config)
    run = arm_run.run
    assert run.stop_reason == "completed"
    law = np.isfinite(run.extra["xi"]).all(axis=1)
    first = int(np.argmax(law))
    assert law[first:].all() and 0.03 - 1e-9 <= run.t[first] <= 0.1
    held = slice(0, first + 1)
    assert np.abs(run.q[held, 5:7]).max() < 1e-3 and np.abs(run.q[held, 7:]).max() < 5e-3
    usage = arm_run.usage()
    assert usage.peak_velocity_ratio < 1.0 and usage.peak_effort_ratio <= 1.0 + 1e-9


def test_hoop_offline_cold_start_holds_the_pole_where_the_default_commands_zero(tmp_path):
    """hoop-offline --cold-start on the ideal pole (camera, the paper's start): the ticks
    before the first good estimate hold the pole (u: the PD's gravity and coupling terms,
    not 0), then the law; without it those ticks command u = 0."""
    from hoop_core.offline import main
    from hoop_core.timeseries import load_timeseries

    runs = {}
    for name, extra in (("cold", ["--cold-start"]), ("zero", [])):
        out = tmp_path / name
        assert main(["--estimator", "camera", "--duration", "0.1", "--quiet", "--no-figures",
                     "--out", str(out), *extra]) == 0
        runs[name], _ = load_timeseries(out / "timeseries.npz")
    cold, zero = runs["cold"], runs["zero"]
    waited = ~np.isfinite(zero.extra["xi"]).all(axis=1)
    held = ~np.isfinite(cold.extra["xi"]).all(axis=1)
    assert waited[:6].all() and (zero.u[waited] == 0.0).all()
    assert held[:6].all() and (np.abs(cold.u[held]).max(axis=1) > 0.0).all()
    assert not held[-1] and not waited[-1]
