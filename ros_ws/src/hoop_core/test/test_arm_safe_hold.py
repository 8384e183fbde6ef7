"""The safe hold on TALOS's arm (issue #16): engaged from the fast orbit, or from a state
moving faster, it brakes the arm inside every joint limit on every tick and holds the
pole still at its pose, also when its first commands come late in the burst that a
real-time soak had (the hold's first two commands two ticks late, the third tick's one
late: the plant extrapolated the line through the law's last torques and the hold's
first, two ticks ahead, to the wrist's effort limits, and `arm_left_5_joint` went from
0.06 to 4.27 rad/s in one period). The hold's torques go through the arm's torque QP as
the law's do (`ArmPlant` offline, `ArmModeController.torques` in hoop_control); what
bypassed the QP's bounds was the plant's late-command line (`hoop_core.late_command`),
which now holds where the command sequence is not smooth."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hoop_core.arm.arm_mode import ArmSetup
from hoop_core.arm.closed_loop import build_arm_loop
from hoop_core.arm.feasibility import DEFAULT_ARM_SCENARIO, steady_orbit_state
from hoop_core.closed_loop import run_closed_loop
from hoop_core.control.safe_hold import HOLD_FREQUENCY_HZ
from hoop_core.estimation.camera_estimator import HoopEstimate
from hoop_core.estimation.estimators import TruthSamples
from hoop_core.estimation.loop_estimators import TruthSampleEstimator
from hoop_core.integrate import COMPLETED
from hoop_core.late_command import CommandHistory, LateCommandPlant, late_command
from hoop_core.model import HoopPoleModel

pytestmark = pytest.mark.slow
SCENARIO = ArmSetup.named(DEFAULT_ARM_SCENARIO).scenario
T = SCENARIO.control_period
HOLD_AFTER = 0.05  # [s] of a stale estimate before the safe hold
HELD = 1.5  # [s] of the hold simulated
MODEL = HoopPoleModel(SCENARIO.params, "xy_rxry")  # the controller's


class _SilentAfter(TruthSamples):
    """The true hoop samples up to tick k_stop, then none: the estimate is propagated and
    reported stale (age from k_stop), so that the control tick's safe hold begins
    HOLD_AFTER later, at a known tick."""

    def __init__(self, k_stop: int) -> None:
        super().__init__(MODEL, T, SCENARIO.timing.ticks_per_frame)
        self.k_stop = k_stop

    def sample(self, k: int, q_c: np.ndarray, nu_h: np.ndarray) -> None:
        if k < self.k_stop:
            super().sample(k, q_c, nu_h)

    def step(self, k: int, v_p: np.ndarray, command: object = None) -> HoopEstimate | None:
        estimate = super().step(k, v_p, command)
        if estimate is not None and k >= self.k_stop:
            self.estimate = estimate = dataclasses.replace(
                estimate, stale=True, age=(k - self.k_stop + 1) * T)
        return estimate


def _hold_run(k_stop: int, burst: bool, speed: float = 1.0):
    """The arm loop from the steady orbit (its pole rates times `speed`), the hoop
    estimate stale from k_stop, so the safe hold from k_hold = k_stop + HOLD_AFTER / T;
    burst: the soak's late commands at k_hold, k_hold + 1 (two ticks late) and k_hold + 2
    (one). Returns (run, plant, k_hold)."""
    plant, controller = build_arm_loop(SCENARIO)
    k_hold = k_stop + round(HOLD_AFTER / T)
    late = {k_hold: 2, k_hold + 1: 2, k_hold + 2: 1} if burst else {}
    plant.torque_plant = LateCommandPlant(plant.torque_plant, 0.0, late_at=late)
    sensors = TruthSampleEstimator(controller.model, T, SCENARIO.timing.ticks_per_frame)
    sensors.estimator = _SilentAfter(k_stop)
    q0, nu0 = steady_orbit_state(SCENARIO)
    nu0 = np.concatenate([nu0[:2], speed * nu0[2:]])
    run = run_closed_loop(plant, controller, q0, nu0, k_hold * T + HELD, SCENARIO.timing,
                          record_contact=False, estimator=sensors, hold_after=HOLD_AFTER)
    return run, plant, k_hold


@pytest.mark.parametrize(("k_stop", "burst", "speed"), [
    (1, False, 1.0), (1, True, 1.0), (200, True, 1.0), (290, False, 1.0), (290, True, 1.0),
    (1, True, 1.25), (200, True, 1.25)])
def test_safe_hold_on_the_arm_brakes_inside_every_limit_and_holds_the_pole(
        k_stop: int, burst: bool, speed: float) -> None:
    run, plant, k_hold = _hold_run(k_stop, burst, speed)
    assert run.stop_reason == COMPLETED  # the plant checks every joint limit every period
    hold = np.isnan(np.asarray(run.extra["xi"])).any(axis=1)  # the hold's output: xi NaN
    assert hold.argmax() == k_hold and hold[k_hold:].all()
    if burst:
        assert plant.torque_plant.late_ticks == 3
    log, arm = plant.log(), plant.arm
    assert (np.abs(log.v) < arm.velocity_limit).all()
    assert (np.abs(log.tau) <= arm.effort_limit).all()
    assert ((log.q > arm.lower) & (log.q < arm.upper)).all()
    # The pole held still at its pose: within 2 cm / 0.02 rad of it from one period of
    # the hold's frequency on (its critically damped PD has settled), its rates small
    # (the released hoop still rolls on it and pushes).
    settled = np.arange(len(run.t)) >= k_hold + round(1.0 / HOLD_FREQUENCY_HZ / T)
    q_hold = run.q[k_hold, 5:]
    assert np.abs(run.q[settled, 5:] - q_hold).max() < 0.02
    assert np.abs(run.nu[settled, 2:]).max() < 0.25


def test_the_soak_sequence_is_held_not_extrapolated() -> None:
    """The arm's torques of the soak (ticks 9450-9452 of its bag, N m: the law's last two
    then the hold's first), late two ticks: the line would be 3 u_hold - 2 u_law, past
    the wrist's effort limits (-11.6, -8.3, 10.9 N m for arm_left_5..7, limits 3, 6.6,
    6.6); the rule holds the hold's command on every joint whose sequence jumped."""
    law_1 = np.array([1.07, 9.53, 5.24, -6.64, 1.41, 1.44, -0.87])
    law_2 = np.array([0.74, 9.25, 5.52, -6.90, 1.33, 1.53, -0.67])
    hold = np.array([1.77, 22.32, 8.62, 0.33, -3.00, -1.76, 3.18])
    history = CommandHistory(np.zeros(7))
    for k, u in enumerate((law_1, law_2, hold)):
        history.add(k, u)
    line = hold + 2.0 * (hold - law_2)
    assert np.abs(line[4:]).max() > 8.0
    applied = late_command("extrapolate", history, 4)
    jumped = np.abs(hold - law_2) > 3.0 * np.abs(law_2 - law_1)
    assert jumped[1:].all()
    np.testing.assert_array_equal(applied[jumped], hold[jumped])
    limit = ArmSetup.named(DEFAULT_ARM_SCENARIO).make_arm().effort_limit
    assert (np.abs(applied) <= limit).all()
