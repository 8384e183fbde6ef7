"""The capture strategy (hoop_core.control.capture, issue #14): reference governor, contact
guard, the paper's law untouched, launch states captured inside the contact constraints,
and `hoop-offline --plant talos_arm`."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from hoop_core.arm.closed_loop import run_arm_closed_loop
from hoop_core.arm.feasibility import ARM_SCENARIOS, DEFAULT_ARM_SCENARIO, steady_orbit_state
from hoop_core.closed_loop import run_closed_loop
from hoop_core.control.backstepping import BacksteppingGains, backstepping_law
from hoop_core.control.capture import (
    CaptureConfig,
    ContactGuard,
    LqrHandover,
    ReferenceGovernor,
)
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.control.npfl import npfl_u_p, pole_input, projector, reduce_hoop_dynamics
from hoop_core.control.tick import ControlTick
from hoop_core.estimation.camera_estimator import HoopEstimate
from hoop_core.integrate import COMPLETED
from hoop_core.launch_set import LaunchSet, launch_draw
from hoop_core.model import HoopPoleModel
from hoop_core.offline import main
from hoop_core.params import Params
from hoop_core.report.capture import CaptureCriteria, capture_verdict
from hoop_core.sweep.spec import init_names, load_spec
from hoop_core.sweep.trial import draw

PARAMS = Params.paper()
GAMMA_DOT_D = paper_gamma_dot_d(PARAMS.r_p, PARAMS.l_h)
CAPTURE = CaptureConfig()


@pytest.fixture(scope="module")
def model() -> HoopPoleModel:
    return HoopPoleModel(PARAMS, "xy_rxry")


def _config(variant: str = "default", capture: CaptureConfig | None = CAPTURE
            ) -> ControllerConfig:
    return dataclasses.replace(ControllerConfig.preset(variant, GAMMA_DOT_D, 0.3),
                               capture=capture)


def test_launch_draws_lie_in_the_launch_set_and_repeat(model: HoopPoleModel) -> None:
    launch = LaunchSet()
    for i in range(50):
        q0, nu0 = launch_draw(model, GAMMA_DOT_D, 3, i)
        assert launch.z_o[0] <= q0[2] <= launch.z_o[1]
        assert abs(q0[1]) <= 0.04 and abs(q0[4]) <= 0.04 and 0.0 <= q0[3] < 2 * math.pi
        assert 0.8 * GAMMA_DOT_D <= nu0[0] <= 1.2 * GAMMA_DOT_D and abs(nu0[1]) <= 0.5
        assert q0[0] == 0.0 and not q0[5:].any() and not nu0[2:].any()  # pole at rest
    again = launch_draw(model, GAMMA_DOT_D, 3, 7)
    assert all((a == b).all() for a, b in zip(again, launch_draw(model, GAMMA_DOT_D, 3, 7),
                                              strict=True))
    with pytest.raises(ValueError, match="z_o"):
        LaunchSet(z_o=(0.3, 0.2))


@pytest.mark.parametrize("seed", range(5))
def test_governor_moves_monotonically_and_bounded_towards_the_targets(seed: int) -> None:
    rng = np.random.default_rng(seed)
    config = CaptureConfig(gamma_dot_rate=rng.uniform(0.1, 2.0), z_rate=rng.uniform(0.01, 0.1))
    gd_target, z_target = rng.uniform(0.5, 2.0), rng.uniform(0.1, 0.3)
    governor = ReferenceGovernor(gd_target, z_target, config, xi1_saturation=0.02)
    gd0, z0 = rng.uniform(0.5, 2.0), rng.uniform(0.1, 0.3)
    t, refs = 0.0, [governor.update(0.0, gd0, z0)]
    assert refs[0] == (gd0, z0)  # starts at the launch state
    assert governor.delta == config.xi1_saturation_start
    deltas = [governor.delta]
    needed = max(abs(gd_target - gd0) / config.gamma_dot_rate, abs(z_target - z0) / config.z_rate,
                 (0.02 - config.xi1_saturation_start) / config.xi1_saturation_rate)
    while t < needed + 0.05:
        dt = rng.uniform(0.0, 0.02)
        t += dt
        # the measurements after the first update do not move the references
        refs.append(governor.update(t, rng.uniform(0, 3), rng.uniform(0, 1)))
        (gd_a, z_a), (gd_b, z_b) = refs[-2], refs[-1]
        assert abs(gd_b - gd_a) <= config.gamma_dot_rate * dt + 1e-12
        assert abs(z_b - z_a) <= config.z_rate * dt + 1e-12
        # monotone towards the target, never past it
        assert (gd_target - gd_b) * (gd_target - gd0) >= 0.0
        assert abs(gd_target - gd_b) <= abs(gd_target - gd_a)
        assert (z_target - z_b) * (z_target - z0) >= 0.0
        assert abs(z_target - z_b) <= abs(z_target - z_a)
        deltas.append(governor.delta)
        assert 0.0 <= deltas[-1] - deltas[-2] <= config.xi1_saturation_rate * dt + 1e-12
        assert deltas[-1] <= 0.02
    assert governor.settled and governor.delta == 0.02  # reached once the rates allowed it
    with pytest.raises(ValueError, match="back"):
        governor.update(t - 1.0, 1.0, 0.2)


def test_governor_without_z_rate_targets_z_od_at_once() -> None:
    governor = ReferenceGovernor(1.0, 0.3, CaptureConfig(z_rate=None))
    assert governor.update(0.0, 0.8, 0.22) == (0.8, 0.3)
    assert governor.delta is None  # the law as printed stays unsaturated


def test_governor_holds_its_references_over_a_limited_period() -> None:
    governor = ReferenceGovernor(1.0, 0.3, CaptureConfig(), xi1_saturation=0.02)
    governor.update(0.0, 0.8, 0.25)
    moved = governor.update(0.005, 0.0, 0.0), governor.delta
    governor.hold()  # the actuators limited the last input: the next period waits
    assert (governor.update(0.010, 0.0, 0.0), governor.delta) == moved
    assert governor.held_updates == 1
    after = governor.update(0.015, 0.0, 0.0)  # one period's hold only, then it moves on
    assert after[0] == pytest.approx(moved[0][0] + 0.5 * 0.005) and governor.delta > moved[1]
    free = ReferenceGovernor(1.0, 0.3, CaptureConfig(hold_on_limit=False), xi1_saturation=0.02)
    free.update(0.0, 0.8, 0.25)
    free.hold()
    assert free.update(0.005, 0.0, 0.0)[0] > 0.8 and free.held_updates == 0


def test_governor_widens_the_climb_saturation_then_removes_it() -> None:
    """The climb saturation S starts at its start, widens at its rate (monotone, bounded
    steps, held with the references), and is removed (None: the law's f_psi) once it
    reaches its end; a start on the orbit has none at all."""
    config = CaptureConfig(climb_saturation_start=0.2, climb_saturation_rate=0.5,
                           climb_saturation_end=1.0)
    governor = ReferenceGovernor(1.0, 0.3, config, xi1_saturation=0.02)
    governor.update(0.0, 0.9, 0.25)
    climbs, t = [governor.climb], 0.0
    assert climbs[0] == 0.2
    governor.hold()
    governor.update(0.01, 0.0, 0.0)
    assert governor.climb == 0.2  # held over a limited period
    t = 0.01
    while governor.climb is not None:
        t += 0.01
        governor.update(t, 0.0, 0.0)
        if governor.climb is not None:
            assert 0.0 < governor.climb - climbs[-1] <= 0.5 * 0.01 + 1e-12
            assert governor.climb < 1.0
            climbs.append(governor.climb)
    assert t == pytest.approx(0.01 + 0.8 / 0.5, abs=0.011)
    orbit = ReferenceGovernor(1.0, 0.3, config, xi1_saturation=0.02)
    orbit.update(0.0, 1.0, 0.3, on_orbit=True)
    assert orbit.climb is None and orbit.settled


def test_climb_saturation_bounds_the_height_terms_of_f_psi() -> None:
    """With S, the height terms of f_psi's numerator (19), k_xi1 xi_1 + k_xi2 xi_2, are
    S tanh(./S): at most S whatever the height and phi errors, the psi loop's k_xi3 xi_3
    untouched; near the orbit (small errors) f_psi is the law's."""
    l_h = PARAMS.l_h
    law = BacksteppingGains(GAMMA_DOT_D, 0.3)
    climb = dataclasses.replace(law, climb_saturation=0.2)
    rng = np.random.default_rng(4)
    for _ in range(20):
        psi, phi = rng.uniform(-0.3, 0.3, 2)
        q_c = np.array([0.0, psi, rng.uniform(0.0, 0.6), 0.0, phi])
        nu_h = np.array([rng.uniform(0.8, 1.5), rng.uniform(-1.0, 1.0)])
        out = backstepping_law(q_c, nu_h, climb, l_h)
        numerator = -out.f_psi * l_h * math.cos(phi) * math.cos(psi) / nu_h[0]
        height = numerator - l_h * math.sin(phi) * math.sin(psi) ** 2 - 4.0 * out.xi[2]
        assert abs(height) <= 0.2 + 1e-12
        unsaturated = backstepping_law(q_c, nu_h, law, l_h)
        np.testing.assert_array_equal(out.xi, unsaturated.xi)
    near = np.array([0.0, 1e-4, 0.3 + 1e-4, 0.0, -1e-4]), np.array([GAMMA_DOT_D, 1e-3])
    assert backstepping_law(*near, climb, l_h).f_psi == pytest.approx(
        backstepping_law(*near, law, l_h).f_psi, rel=1e-3)  # S tanh(x / S) - x ~ x^3 / 3 S^2


def test_lqr_handover_waits_on_the_orbit_then_ramps_monotonically() -> None:
    config = CaptureConfig(lqr_gamma_scale=0.1, handover_settle=1.0, handover_time=2.0)
    handover = LqrHandover(1.0, 0.3, config)
    q, nu = np.zeros(9), np.zeros(6)
    q[2], nu[0] = 0.3 + 0.004, 1.0 - 0.015  # inside the band (5 mm, 0.02 rad/s)
    off = q.copy()
    off[1] = 0.02  # psi outside the band
    weights = [handover.update(0.0, off, nu)]  # launched off the orbit
    for k in range(1, 1000):  # 5 s at 200 Hz; off the orbit once at 0.5 s: the settling restarts
        t = 0.005 * k
        weights.append(handover.update(t, off if k == 100 else q, nu))
    w, t = np.array(weights), 0.005 * np.arange(1000)
    assert (w[t < 1.5] == 0.0).all() and w[t >= 1.51].min() > 0.0  # settled 1 s from 0.505 s
    assert (np.diff(w) >= 0.0).all() and w[-1] == 1.0
    np.testing.assert_allclose(w[(t > 1.6) & (t < 3.4)], (t[(t > 1.6) & (t < 3.4)] - 1.505) / 2.0)
    assert handover.update(5.0, off, nu) == 1.0  # once handed over it stays
    handover.reset()
    assert handover.weight == 0.0
    assert handover.update(0.0, q, nu) == 1.0  # a start on the orbit: the law's at once
    handover.reset()
    with pytest.raises(ValueError, match="back"):
        handover.update(1.0, q, nu), handover.update(0.5, q, nu)


def test_controller_blends_the_capture_lqr_into_the_laws(model: HoopPoleModel) -> None:
    """u_q is the capture design's before the hand-over and the law's after it."""
    capture = CaptureConfig(lqr_gamma_scale=0.1, handover_settle=0.0, handover_time=0.0,
                            guard=False)
    q0, nu0 = launch_draw(model, GAMMA_DOT_D, 0, 3)
    controller = HoopController(model, _config(capture=capture))
    law = HoopController(model, _config(capture=dataclasses.replace(capture,
                                                                    lqr_gamma_scale=None)))
    x = np.concatenate([q0[5:], nu0[2:]])
    x[:2] = 0.01  # the pole off its rest
    q, nu = q0.copy(), nu0.copy()
    q[5:], nu[2:] = x[:4], x[4:]
    soft = controller.capture_stabilizer.u_q(x, 0.0, q[3])
    assert not np.allclose(soft, controller.stabilizer.u_q(x, 0.0, q[3]))
    before = controller.step(0.0, q, nu).u  # w = 0: the law with the capture's LQR design
    expected = HoopController(model, dataclasses.replace(
        _config(capture=dataclasses.replace(capture, lqr_gamma_scale=None)),
        lqr=dataclasses.replace(_config().lqr, gamma_scale=0.1))).step(0.0, q, nu).u
    np.testing.assert_allclose(before, expected, rtol=1e-9, atol=1e-9)
    on = q.copy()
    on[1] = on[4] = 0.0
    on[2], nu_on = 0.3, nu.copy()
    nu_on[0] = GAMMA_DOT_D
    controller.step(0.005, on, nu_on)  # on the orbit, no settling, no ramp: handed over
    assert controller.handover.weight == 1.0
    law.step(0.0, q, nu), law.step(0.005, on, nu_on)  # the same governor history
    np.testing.assert_allclose(controller.step(0.01, q, nu).u, law.step(0.01, q, nu).u,
                               rtol=1e-9, atol=1e-9)


def test_controller_stiffens_the_psi_loop_until_the_hand_over(model: HoopPoleModel) -> None:
    """With eta2_scale, k_eta2 of (22) is the law's times the scale before the hand-over
    (the same u as a law whose k_eta2 is scaled, with the capture's LQR) and the law's
    once handed over (w = 1: the same u as without the scale)."""
    capture = CaptureConfig(lqr_gamma_scale=0.1, eta2_scale=2.0, handover_settle=0.0,
                            handover_time=0.0, guard=False)
    q, nu = launch_draw(model, GAMMA_DOT_D, 0, 3)
    controller = HoopController(model, _config(capture=capture))
    plain = dataclasses.replace(capture, eta2_scale=None)
    stiff = HoopController(model, _config(capture=plain).with_backstepping(
        k_eta2=2.0 * _config().backstepping.k_eta2))
    law = HoopController(model, _config(capture=plain))
    before = controller.step(0.0, q, nu)
    np.testing.assert_allclose(before.u, stiff.step(0.0, q, nu).u, rtol=1e-12, atol=1e-12)
    assert not np.allclose(before.u, law.step(0.0, q, nu).u)
    on, nu_on = q.copy(), nu.copy()
    on[1] = on[4] = 0.0
    on[2], nu_on[0] = 0.3, GAMMA_DOT_D
    controller.step(0.005, on, nu_on)  # on the orbit, no settling, no ramp: handed over
    law.step(0.005, on, nu_on)
    assert controller.handover.weight == 1.0
    np.testing.assert_allclose(controller.step(0.01, q, nu).u, law.step(0.01, q, nu).u,
                               rtol=1e-12, atol=1e-12)


class _FixedEstimate:
    """An estimator that always gives the same fresh estimate (the tick's interface)."""

    def __init__(self, q: np.ndarray, nu: np.ndarray) -> None:
        self.estimate = HoopEstimate(q[:5].copy(), nu[:2].copy(), None, False, 0.0)

    def step(self, k: int, v_p: np.ndarray, command: object) -> HoopEstimate:
        return self.estimate


def test_the_tick_holds_the_governor_when_the_actuators_limit(model: HoopPoleModel) -> None:
    """ControlTick.applied with an input other than the command (the arm's QP at a limit):
    the next tick's references stay where they were; an applied command moves them."""
    q0, nu0 = launch_draw(model, GAMMA_DOT_D, 0, 1)
    controller = HoopController(model, _config())
    tick = ControlTick(model, controller, _FixedEstimate(q0, nu0), 0.005)
    governor = controller.governor
    out = tick.step(0, q0[5:], nu0[2:]).out
    tick.step(1, q0[5:], nu0[2:])
    refs = (governor.gamma_dot_ref, governor.delta)
    tick.applied(0.5 * tick.last_out.u)  # limited
    tick.step(2, q0[5:], nu0[2:])
    assert (governor.gamma_dot_ref, governor.delta) == refs and tick.limited_ticks == 1
    tick.applied(tick.last_out.u)  # applied as commanded: no hold
    tick.step(3, q0[5:], nu0[2:])
    assert governor.gamma_dot_ref != refs[0] and governor.delta > refs[1]
    assert out is not None


def test_capture_config_rejects_bad_values() -> None:
    for bad in ({"gamma_dot_rate": 0.0}, {"normal_min": -1.0}, {"z_rate": math.nan},
                {"facets": 2}, {"friction_max": math.inf}, {"climb_saturation_start": 0.0},
                {"climb_saturation_rate": -1.0}, {"climb_saturation_end": math.nan},
                {"eta2_scale": 0.0}, {"eta2_scale": 2.0, "lqr_gamma_scale": None}):
        with pytest.raises(ValueError, match="capture"):
            CaptureConfig(**bad)


def _pulling_tick(model: HoopPoleModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A state of the unguarded working law's run from launch draw 2 (seed 0) where its u
    makes the contact pull (measured: normal force -0.58 N at 0.2 s)."""
    q0, nu0 = launch_draw(model, GAMMA_DOT_D, 0, 2)
    controller = HoopController(model, _config(capture=None))
    run = run_closed_loop(model, controller, q0, nu0, 0.25)
    k = int(np.argmin(run.extra["contact_normal"]))
    assert run.extra["contact_normal"][k] < 0.0
    return run.q[k], run.nu[k], run.u[k]


def test_contact_guard_keeps_the_contact_pushing_where_the_law_would_pull(
        model: HoopPoleModel) -> None:
    q, nu, u = _pulling_tick(model)
    config = CaptureConfig()
    guard = ContactGuard(model, config)
    result = guard.apply(q, nu, u)
    assert result.active and guard.active_steps == 1
    wrench = model.contact_wrench(q, nu, model.forward_dynamics(q, nu, result.u))
    # Independent of the guard's own prediction: the model's force under the guarded u.
    assert wrench.normal == pytest.approx(result.normal, abs=1e-6)
    assert wrench.normal >= CaptureCriteria().normal_min
    assert wrench.friction_ratio <= CaptureCriteria().friction_max
    # A u that already satisfies the bounds is applied unchanged.
    again = guard.apply(q, nu, result.u + 0.0)
    assert not again.active or np.allclose(again.u, result.u, atol=1e-6)


def test_guarded_controller_reports_the_applied_parts(model: HoopPoleModel) -> None:
    """With the guard active, v_p is the hoop acceleration the applied u gives (11) and
    (10) holds for the reported u_p, u_q."""
    q, nu, _ = _pulling_tick(model)
    controller = HoopController(model, _config())
    out = controller.step(0.0, q, nu)
    assert controller.guard.active_steps == 1
    nu_dot = model.forward_dynamics(q, nu, out.u)
    assert np.allclose(nu_dot[:2], out.v_p, atol=1e-8)
    _, _, T_h, M_p, _ = model.terms(q, nu)
    proj = projector(T_h)
    assert np.allclose(pole_input(M_p, proj, out.u_p, out.u_q), out.u, atol=1e-8)


def test_without_capture_the_laws_are_the_unmodified_composition(model: HoopPoleModel) -> None:
    """capture=None (the paper's preset, and the working law's) steps exactly as (10), (14),
    (16)-(22), (44) composed by hand: bit for bit at the states of a short closed loop."""
    for variant in ("paper", "default"):
        config = ControllerConfig.preset(variant, GAMMA_DOT_D, 0.3)
        assert config.capture is None
        controller = HoopController(model, config)
        assert controller.governor is None and controller.guard is None
        q0, nu0 = launch_draw(model, GAMMA_DOT_D, 0, 0)
        run = run_closed_loop(model, controller, q0, nu0, 0.05)
        for k in range(run.t.size):
            q, nu, t = run.q[k], run.nu[k], run.t[k]
            M_h, c_h, T_h, M_p, c_p = model.terms(q, nu)
            proj = projector(T_h)
            hoop = backstepping_law(q[:5], nu[:2], config.backstepping, PARAMS.l_h)
            u_p = npfl_u_p(proj, reduce_hoop_dynamics(M_h, c_h, T_h, M_p, c_p), hoop.v_p)
            u_q = controller.stabilizer.u_q(np.concatenate([q[5:], nu[2:]]), t, q[3])
            out = controller.step(t, q, nu)
            assert (pole_input(M_p, proj, u_p, u_q) == out.u).all()
            assert (hoop.v_p == out.v_p).all() and (u_p == out.u_p).all()


CAPTURE_DURATION = 10.0  # [s]: the measured time to capture is 2.5-5 s (docs/capture.md)


@pytest.mark.slow
@pytest.mark.parametrize("index", [2, 5])
def test_launch_states_captured_inside_the_contact_constraints(model: HoopPoleModel,
                                                               index: int) -> None:
    """Launch draws whose unguarded run pulls on the contact (-2.6 N and -2.0 N, measured)
    are captured by the capture strategy within 10 s, the contact pushing >= 0.5 N with a
    friction ratio <= 0.5 on every tick (the model's force under the applied u, the true
    state)."""
    q0, nu0 = launch_draw(model, GAMMA_DOT_D, 0, index)
    controller = HoopController(model, _config())
    run = run_closed_loop(model, controller, q0, nu0, CAPTURE_DURATION)
    verdict = capture_verdict(run, CAPTURE_DURATION, 0.3, GAMMA_DOT_D,
                              CaptureCriteria(tail=3.0))
    assert verdict["captured"], verdict["capture_failures"]
    assert controller.guard.active_steps > 0  # the guard did work


ARM = ARM_SCENARIOS[DEFAULT_ARM_SCENARIO]
STUDIES = Path(__file__).resolve().parents[4] / "studies"


@pytest.mark.slow
@pytest.mark.parametrize("index", [0, 4])
def test_arm_launch_states_converge_inside_every_limit(index: int) -> None:
    """Launch draws of L (seed 0) on TALOS's arm with the scenario's controller (the arm's
    capture strategy, `with_arm_capture`) and the torque QP: 5 s inside every joint limit
    (the plant stops a run at one) with the contact pushing, and over the last second
    inside SPEC §8's tail bounds (measured: inside from 2.5-3 s on, docs/capture.md)."""
    model = HoopPoleModel(ARM.params, "xy_rxry")
    q0, nu0 = launch_draw(model, ARM.gamma_dot_d, 0, index)
    arm_run = run_arm_closed_loop(ARM, 5.0, start=(q0, nu0))
    run = arm_run.run
    assert run.stop_reason == COMPLETED
    usage = arm_run.usage()
    assert usage.peak_velocity_ratio < 1.0 and usage.peak_effort_ratio <= 1.0 + 1e-9
    assert (usage.limit_margin > 0.0).all()
    verdict = capture_verdict(run, 5.0, ARM.z_od, ARM.gamma_dot_d, CaptureCriteria(tail=1.0))
    assert verdict["captured"], verdict["capture_failures"]
    assert arm_run.summary()["arm_contact_normal_min"] > 0.5


@pytest.mark.slow
def test_arm_captures_a_launch_that_v3_lost() -> None:
    """Trial 132 of studies/arm_capture.yaml (z_o 0.254 m, phi +0.013, psi +0.033 rad, the
    hoop low and sinking: v3's strategy lost it, a wrist past its velocity limit once the
    hoop had fallen) with v4's `ARM_CAPTURE` (the stiffer psi loop): 12 s inside every
    joint limit, inside SPEC §8's tail bounds over the last 2 s (measured: captured at
    8.1 s in the 30 s run, docs/capture.md "v4")."""
    model = HoopPoleModel(ARM.params, "xy_rxry")
    values = draw(load_spec(STUDIES / "arm_capture.yaml"), 132).values
    init = {k: v for k, v in values.items() if k in init_names()}
    arm_run = run_arm_closed_loop(ARM, 12.0, start=ARM.initial_state(model, init))
    run = arm_run.run
    assert run.stop_reason == COMPLETED
    assert arm_run.usage().peak_velocity_ratio < 1.0
    verdict = capture_verdict(run, 12.0, ARM.z_od, ARM.gamma_dot_d, CaptureCriteria(tail=2.0))
    assert verdict["captured"], verdict["capture_failures"]


def test_arm_strategy_from_the_orbit_is_the_working_law_bit_for_bit() -> None:
    """A run that starts on the orbit has nothing to capture: the arm's strategy (its
    governor at the targets, the law's LQR, the idle guard) commands what the working law
    alone does, torque for torque (0.5 s)."""
    start = steady_orbit_state(ARM)
    runs = [run_arm_closed_loop(ARM, 0.5, start=start,
                                controller_config=ARM.controller_config(capture))
            for capture in (True, False)]
    np.testing.assert_array_equal(runs[0].log.tau, runs[1].log.tau)
    np.testing.assert_array_equal(runs[0].run.u, runs[1].run.u)


def test_offline_arm_run_writes_the_arm_section(tmp_path) -> None:
    out = tmp_path / "arm"
    code = main(["--plant", "talos_arm", "--init", "z_o=0.3", "gamma_dot=1.0472",
                 "psi=0", "phi=0", "--duration", "0.1", "--quiet", "--no-figures",
                 "--out", str(out)])
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    arm = summary["arm"]
    assert arm["scenario"] == "spin1.5_lh045" and len(arm["joints"]) == 7
    assert {"peak_effort_ratio", "peak_velocity_ratio", "least_limit_margin",
            "residual_z_abs_max"} <= arm.keys()
    assert "captured" in summary["capture"] and summary["plant"] == "talos_arm"
    config = json.loads((out / "config.json").read_text())
    assert config["initial_q"][2] == 0.3 and config["initial_q"][5:] == [0.0] * 4


def test_offline_arm_refuses_what_it_cannot_run(tmp_path, capsys) -> None:
    assert main(["--plant", "talos_arm", "--physics", "mujoco", "--out", str(tmp_path)]) == 2
    assert "physics" in capsys.readouterr().err
    assert main(["--plant", "talos_arm", "--control-period", "0.001",
                 "--out", str(tmp_path)]) == 2
    assert "control-period" in capsys.readouterr().err
