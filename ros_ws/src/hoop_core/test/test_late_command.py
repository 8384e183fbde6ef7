"""The late-command rule (hoop_core.late_command): hold and extrapolate on known command
sequences, the history's order, the seeded plant wrapper, and the offline loop on the
ideal pole with 10 % of the commands late staying inside SPEC §8's limits."""

from __future__ import annotations

import numpy as np
import pytest

from hoop_core.closed_loop import LoopTiming, run_closed_loop
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.integrate import COMPLETED
from hoop_core.late_command import (
    LATE_POLICIES,
    MAX_EXTRAPOLATION_TICKS,
    CommandHistory,
    LateCommandPlant,
    check_policy,
    late_command,
)
from hoop_core.model import HoopPoleModel
from hoop_core.params import Params
from hoop_core.report.capture import capture_verdict
from hoop_core.scenario import initial_state


def test_hold_is_the_newest_command() -> None:
    history = CommandHistory(np.array([9.0]))
    assert late_command("hold", history, 0).tolist() == [9.0]  # the initial one
    history.add(0, np.array([1.0]))
    history.add(1, np.array([2.0]))
    assert late_command("hold", history, 2).tolist() == [2.0]
    assert late_command("hold", history, 5).tolist() == [2.0]


def test_extrapolate_is_exact_on_a_line() -> None:
    """u(k) = 3 + 0.5 k is continued exactly, also over gaps and several late ticks, once
    three commands have come (fewer: held, the line's smoothness cannot be judged)."""
    history = CommandHistory(np.zeros(2))
    line = lambda k: np.array([3.0 + 0.5 * k, -k])  # noqa: E731
    assert late_command("extrapolate", history, 0).tolist() == [0.0, 0.0]  # nothing yet
    history.add(0, line(0))
    assert late_command("extrapolate", history, 1).tolist() == line(0).tolist()  # one: held
    history.add(1, line(1))
    assert late_command("extrapolate", history, 2).tolist() == line(1).tolist()  # two: held
    history.add(3, line(3))  # tick 2's never came
    for k in (4, 5, 8):
        np.testing.assert_allclose(late_command("extrapolate", history, k), line(k))
    # past MAX_EXTRAPOLATION_TICKS the value of the last extrapolated tick is held
    np.testing.assert_allclose(late_command("extrapolate", history, 30),
                               line(3 + MAX_EXTRAPOLATION_TICKS))


def test_a_step_is_held_not_extrapolated() -> None:
    """Where the sequence jumps (the safe hold beginning, a QP bound taking over) the
    line would continue the jump; that component is held, a smooth one still
    extrapolated: per component, the line where its estimated error is the smaller."""
    history = CommandHistory(np.zeros(2))
    for k, u in enumerate(([1.0, 1.0], [1.1, 1.1], [5.0, 1.2])):
        history.add(k, np.array(u))
    for k, ahead in ((3, 1), (4, 2)):
        np.testing.assert_allclose(late_command("extrapolate", history, k),
                                   [5.0, 1.2 + 0.1 * ahead])


def test_extrapolation_error_is_second_order() -> None:
    """On a smooth command (sin) the extrapolation's error falls as T^2, the hold's as T."""
    errors = {"hold": [], "extrapolate": []}
    for T in (0.01, 0.005):
        history = CommandHistory(np.zeros(1))
        for k in range(3):
            history.add(k, np.array([np.sin(1.0 + k * T)]))
        for policy in LATE_POLICIES:
            errors[policy].append(abs(late_command(policy, history, 3)[0]
                                      - np.sin(1.0 + 3 * T)))
    hold_ratio = errors["hold"][0] / errors["hold"][1]
    line_ratio = errors["extrapolate"][0] / errors["extrapolate"][1]
    assert 1.8 < hold_ratio < 2.2
    assert 3.6 < line_ratio < 4.4
    assert errors["extrapolate"][1] < 0.01 * errors["hold"][1]


def test_history_ignores_older_and_repeated_ticks() -> None:
    history = CommandHistory(np.zeros(1))
    history.add(3, np.array([3.0]))
    history.add(5, np.array([5.0]))
    history.add(4, np.array([40.0]))  # older than the newest: ignored
    history.add(5, np.array([50.0]))  # repeated: ignored
    assert history.newest[0] == 5 and history.newest[1].tolist() == [5.0]
    assert history.before[0] == 3
    with pytest.raises(ValueError, match="not late"):
        late_command("hold", history, 5)


def test_bad_policy_and_rate_are_named() -> None:
    with pytest.raises(ValueError, match="late-command policy 'guess'"):
        check_policy("guess")
    with pytest.raises(ValueError, match="rate must be in"):
        LateCommandPlant(object(), 1.5)


class _Recorder:
    """A plant that records what it was given."""

    def __init__(self) -> None:
        self.applied: list[float] = []
        self.extra = "mine"

    def reset(self) -> str:
        self.applied = []
        return "reset"

    def advance(self, u: np.ndarray, duration: float) -> float:
        self.applied.append(float(u[0]))
        return duration


def test_wrapper_is_seeded_and_applies_the_rule() -> None:
    inner = _Recorder()
    plant = LateCommandPlant(inner, 0.3, seed=4, policy="extrapolate")
    commands = [float(k) for k in range(200)]  # a line: extrapolation is exact
    for u in commands:
        plant.advance(np.array([u]), 0.005)
    assert plant.extra == "mine"  # attributes are the wrapped plant's
    assert plant.advances == 200 and 40 < plant.late_ticks < 80
    # every tick applies the line's value but a late one of the first three (fewer than
    # three commands received: held)
    assert all(a == c for a, c in zip(inner.applied[3:], commands[3:], strict=True))
    late_ticks = plant.late_ticks
    assert plant.reset() == "reset" and plant.late_ticks == 0
    hold = LateCommandPlant(inner, 0.3, seed=4, policy="hold")
    for u in commands:
        hold.advance(np.array([u]), 0.005)
    assert hold.late_ticks == late_ticks  # the same seeded draw
    assert sum(a != c for a, c in zip(inner.applied, commands, strict=True)) == hold.late_ticks


def test_wrapper_delays_the_commands_of_a_burst() -> None:
    """late_at: the commands of ticks 5 and 6 two ticks late, 7's one: tick 6 is
    extrapolated from 3-4 (5's not in), 7 from 4-5 two ticks ahead, as in the graph."""
    inner = _Recorder()
    plant = LateCommandPlant(inner, 0.0, late_at={5: 2, 6: 2, 7: 1})
    commands = [float(k * k) for k in range(10)]  # a parabola: the line is off by a bit
    for u in commands:
        plant.advance(np.array([u]), 0.005)
    assert plant.late_ticks == 3
    assert inner.applied[:5] == commands[:5] and inner.applied[8:] == commands[8:]
    assert inner.applied[5] == 16.0 + (16.0 - 9.0)  # from 3, 4
    assert inner.applied[6] == 16.0 + 2 * (16.0 - 9.0)  # still from 3, 4: two ahead
    assert inner.applied[7] == 25.0 + 2 * (25.0 - 16.0)  # from 4, 5 (6's not in)
    with pytest.raises(ValueError, match="late_at"):
        LateCommandPlant(inner, 0.0, late_at={3: 0})


def test_ideal_pole_with_10_percent_late_commands_tracks_as_without() -> None:
    """The paper's start, 6 s, 10 % of the commands late, extrapolated: the run completes
    (the hoop stays on the pole), and the hoop's rate and height and the contact force
    stay as they are without late commands (the start's own transient pulls for 45 ms
    anyway: SPEC §8's contact bound is judged on the orbit, the arm test below)."""
    params = Params.paper()
    model = HoopPoleModel(params, "xy_rxry")
    gamma_dot_d = paper_gamma_dot_d(params.r_p, params.l_h)
    timing = LoopTiming()
    q0, nu0 = initial_state(model, {})
    controller = HoopController(model, ControllerConfig.preset("default", gamma_dot_d, 0.3))
    verdicts = {}
    for rate in (0.0, 0.1):
        plant = LateCommandPlant(timing.model_plant(model), rate, seed=1)
        run = run_closed_loop(plant, controller, q0, nu0, 6.0, timing)
        assert run.stop_reason == COMPLETED
        verdicts[rate] = capture_verdict(run, 6.0, 0.3, gamma_dot_d)
        if rate:
            assert 70 < plant.late_ticks < 170  # about 10 % of 1200 ticks
    late, on_time = verdicts[0.1], verdicts[0.0]
    assert late["tail_gamma_dot_err_max"] <= 1.2 * on_time["tail_gamma_dot_err_max"]
    assert late["tail_z_o_err_max"] <= 1.2 * on_time["tail_z_o_err_max"]
    assert late["contact_normal_min"] >= on_time["contact_normal_min"] - 0.05


def test_arm_with_10_percent_late_torques_stays_inside_limits_and_objectives() -> None:
    """TALOS's arm from the steady orbit, 3 s, 10 % of the joint torques late: with the
    extrapolation the run completes inside every joint limit and meets SPEC §8's
    objectives over it; holding instead stays inside the limits too (the torque QP's
    disturbance observer absorbs the held torques: without it holding reached 0.898 of
    the velocity limit against 0.867; with it both about 0.78)."""
    from hoop_core.arm.arm_mode import ArmSetup
    from hoop_core.arm.closed_loop import run_arm_closed_loop
    from hoop_core.arm.feasibility import DEFAULT_ARM_SCENARIO, steady_orbit_state

    scenario = ArmSetup.named(DEFAULT_ARM_SCENARIO).scenario
    start = steady_orbit_state(scenario)
    runs = {policy: run_arm_closed_loop(scenario, 3.0, start=start, late_command_rate=0.1,
                                        late_seed=3, late_policy=policy)
            for policy in LATE_POLICIES}
    extrapolated = runs["extrapolate"]
    assert 40 < extrapolated.late_ticks < 90  # about 10 % of 600 ticks
    verdict = capture_verdict(extrapolated.run, 3.0, scenario.z_od, scenario.gamma_dot_d)
    assert verdict["captured"], verdict["capture_failures"]
    usage = extrapolated.usage()
    assert usage.peak_velocity_ratio < 1.0
    assert runs["hold"].usage().peak_velocity_ratio < 1.0
