"""The camera filter's prediction over a control period (`hoop_core.estimation.hoop_motion`)
against the plant itself (issue #18)."""

from __future__ import annotations

import numpy as np
import pytest

from hoop_core import HoopPoleModel, Params
from hoop_core.closed_loop import LoopTiming, run_closed_loop
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.estimation.hoop_motion import (
    HeldInputMotion,
    hermite_pole_acceleration,
    hermite_pole_state,
)
from hoop_core.scenario import initial_state

MODEL = HoopPoleModel(Params.paper(), "xy_rxry")
T = 0.005


def test_hermite_pole_state_is_exact_for_a_cubic() -> None:
    """The interpolation reproduces a cubic q(s), its derivative and its second derivative
    (`hermite_pole_acceleration`) from the two ends."""
    c = np.array([[0.1, -0.2], [2.0, 0.5], [-30.0, 4.0], [700.0, -90.0]])  # q = sum c_i s^i

    def q(s: float) -> tuple[np.ndarray, np.ndarray]:
        return (c[0] + c[1] * s + c[2] * s**2 + c[3] * s**3,
                c[1] + 2 * c[2] * s + 3 * c[3] * s**2)

    for s in (0.0, 0.0013, 0.0025, 0.004, T):
        got = hermite_pole_state(q(0.0), q(T), T, s)
        np.testing.assert_allclose(got[0], q(s)[0], rtol=0, atol=1e-13)
        np.testing.assert_allclose(got[1], q(s)[1], rtol=0, atol=1e-10)
        np.testing.assert_allclose(hermite_pole_acceleration(q(0.0), q(T), T, s),
                                   2 * c[2] + 6 * c[3] * s, rtol=0, atol=1e-7)


@pytest.fixture(scope="module")
def steady_run():
    """2 s of the paper's loop on the truth samples (ticks with u, pole states)."""
    gamma_dot_d = paper_gamma_dot_d(MODEL.params.r_p, MODEL.params.l_h)
    controller = HoopController(MODEL, ControllerConfig.preset("default", gamma_dot_d))
    return run_closed_loop(MODEL, controller, *initial_state(MODEL), 2.0, LoopTiming(),
                           record_contact=False)


def test_held_input_motion_follows_the_plant(steady_run) -> None:
    """From the true state of a tick, under the tick's u and the pole's measured states at
    both ends, the predicted hoop state one tick later is the plant's (its Dormand-Prince
    step of the same model) to 1e-5 rad/s in psi_dot, 1e-7 in the rest (the former
    trapezoid of the accelerations at both ends was biased by about 1.5e-4 rad/s per
    tick, docs/vision.md), and so is a period split in two parts (`after`)."""
    run = steady_run
    psi_dot_errors = []
    for k in range(40, len(run.t) - 1, 17):
        x = np.concatenate([run.q[k, :5], run.nu[k, :2]])
        start, end = (run.q[k, 5:], run.nu[k, 2:]), (run.q[k + 1, 5:], run.nu[k + 1, 2:])
        motion = HeldInputMotion(MODEL, run.u[k], start, end, T)
        predicted = motion.end(x, T)
        true = np.concatenate([run.q[k + 1, :5], run.nu[k + 1, :2]])
        np.testing.assert_allclose(predicted[:5], true[:5], rtol=0, atol=1e-7)
        psi_dot_errors.append(predicted[6] - true[6])
        assert abs(predicted[5] - true[5]) < 1e-7
        split = motion.after(0.002).end(motion.end(x, 0.002), 0.003)
        np.testing.assert_allclose(split[:6], true[:6], rtol=0, atol=1e-7)
        psi_dot_errors.append(split[6] - true[6])
        np.testing.assert_allclose(motion.acceleration(x), MODEL.forward_dynamics(
            run.q[k], run.nu[k], run.u[k])[:2], rtol=1e-12)
    assert np.abs(psi_dot_errors).max() < 1e-5


def test_acceleration_jacobian_matches_central_differences(steady_run) -> None:
    """`acceleration_jacobian` (forward differences, the gamma column left at zero) against
    central differences of `acceleration` with 1000x larger steps, at states of the
    loop, including a split period (`after`); the gamma column is zero because the hoop's
    dynamics do not depend on gamma (a ring): a shift of 1 rad moves qh_dd by < 1e-10."""
    run = steady_run
    steps = np.array([1e-4, 1e-4, 3e-5, 1e-4, 1e-4, 1e-4, 1e-4])
    for k in range(40, len(run.t) - 1, 61):
        x = np.concatenate([run.q[k, :5], run.nu[k, :2]])
        start, end = (run.q[k, 5:], run.nu[k, 2:]), (run.q[k + 1, 5:], run.nu[k + 1, 2:])
        for motion in (HeldInputMotion(MODEL, run.u[k], start, end, T),
                       HeldInputMotion(MODEL, run.u[k], start, end, T).after(0.002),
                       HeldInputMotion(MODEL, run.u[k], start, end, T, measured_pole=True),
                       HeldInputMotion(MODEL, run.u[k], start, end, T,
                                       measured_pole=True).after(0.002)):
            numeric = np.empty((2, 7))
            for j, h in enumerate(steps):
                dx = np.zeros(7)
                dx[j] = h
                numeric[:, j] = (motion.acceleration(x + dx)
                                 - motion.acceleration(x - dx)) / (2 * h)
            jacobian = motion.acceleration_jacobian(x)
            np.testing.assert_allclose(jacobian, numeric, rtol=1e-4, atol=1e-5)
            assert np.abs(jacobian).max() > 1.0  # not a vacuous comparison
            assert (jacobian[:, 0] == 0.0).all()
            shifted = x.copy()
            shifted[0] += 1.0
            np.testing.assert_allclose(motion.acceleration(shifted), motion.acceleration(x),
                                       rtol=0, atol=1e-10)


def test_measured_pole_motion_follows_the_pole_whatever_moved_it(steady_run) -> None:
    """With measured_pole the hoop is predicted under the pole's measured motion (the hoop
    rows (1) with the Hermite cubic's qp_dd): from the true state of a tick it gives the
    plant's hoop state one tick later to 1e-6 rad/s in the rates, 1e-7 in the
    coordinates, and it does so with u replaced by another input (an actuator that does
    not realize the model's pole under u: TALOS's arm under its joint bounds), where the
    prediction under that u is off by more than 1e-3 rad/s (docs/vision.md, "The arm's
    psi error")."""
    run = steady_run
    wrong_u_errors = []
    for k in range(40, len(run.t) - 1, 17):
        x = np.concatenate([run.q[k, :5], run.nu[k, :2]])
        start, end = (run.q[k, 5:], run.nu[k, 2:]), (run.q[k + 1, 5:], run.nu[k + 1, 2:])
        true = np.concatenate([run.q[k + 1, :5], run.nu[k + 1, :2]])
        other_u = run.u[k] + np.array([40.0, -40.0, 5.0, 5.0])
        for u in (run.u[k], other_u):
            measured = HeldInputMotion(MODEL, u, start, end, T, measured_pole=True)
            predicted = measured.end(x, T)
            np.testing.assert_allclose(predicted[:5], true[:5], rtol=0, atol=1e-7)
            np.testing.assert_allclose(predicted[5:], true[5:], rtol=0, atol=1e-6)
        wrong_u_errors.append(np.abs(HeldInputMotion(MODEL, other_u, start, end, T)
                                     .end(x, T)[5:] - true[5:]).max())
    assert min(wrong_u_errors) > 1e-3
