"""The model plant's integration and its fast paths: the Runge-Kutta methods' orders, the
convergence study behind PLANT_DT and PLANT_METHOD, the plant's acceleration reused as
the first stage, the in-place right-hand side and the one-call finiteness tests."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.integrate import DOPRI5, METHODS, RK4, rk_advance
from hoop_core.model import HoopPoleModel, check_vector
from hoop_core.params import Params
from hoop_core.plant import PLANT_DT, PLANT_METHOD, ModelPlant
from hoop_core.plant_convergence import ERROR_BOUND, plant_step_errors
from hoop_core.scenario import initial_state

PARAMS = Params.paper()


@pytest.fixture(scope="module")
def model() -> HoopPoleModel:
    return HoopPoleModel(PARAMS, "xy_rxry")


@pytest.fixture(scope="module")
def controller(model: HoopPoleModel) -> HoopController:
    gamma_dot_d = paper_gamma_dot_d(PARAMS.r_p, PARAMS.l_h)
    return HoopController(model, ControllerConfig.preset("default", gamma_dot_d))


class _Oscillator:
    """A duck-typed model for rk_advance: the harmonic oscillator q'' = -q (q, nu one each),
    exact solution q = cos t from (1, 0)."""

    nq = 1

    def rhs(self, y: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.array([y[1], -y[0]])

    def geometric_violation(self, y: np.ndarray) -> str | None:
        return None


@pytest.mark.parametrize("method", METHODS.values(), ids=list(METHODS))
def test_each_method_converges_at_its_order(method) -> None:
    """Global error at t = 2 of the oscillator, halving the step: it shrinks as h^order."""
    errors = []
    for h in (0.2, 0.1, 0.05):
        q, nu, _ = rk_advance(_Oscillator(), np.array([1.0]), np.array([0.0]), np.zeros(0),
                              2.0, h, None, method)
        errors.append(math.hypot(q[0] - math.cos(2.0), nu[0] + math.sin(2.0)))
    orders = [math.log2(a / b) for a, b in zip(errors, errors[1:], strict=False)]
    assert all(abs(order - method.order) < 0.2 for order in orders), (method.name, orders)


def test_plant_step_meets_the_convergence_bound_at_fifth_order(
        model: HoopPoleModel, controller: HoopController) -> None:
    """The paper's scenario over its first 3 s (the error peaks at about 2 s): the plant's
    one Dormand-Prince step per period within 1e-6 of the 0.25 ms reference; the errors
    shrink at 5th order (about; the finest is near 1e-11), so they are the method's
    truncation error and the reference converged."""
    assert PLANT_METHOD is DOPRI5 and PLANT_DT == 0.005
    steps = (PLANT_DT, PLANT_DT / 2, PLANT_DT / 4)
    errors = plant_step_errors(model, controller, *initial_state(model), 3.0, steps)
    assert errors[PLANT_DT] < ERROR_BOUND / 10
    for big, small in zip(steps, steps[1:], strict=False):
        order = math.log(errors[big] / errors[small]) / math.log(big / small)
        assert 4.5 < order < 6.0, (big, small, order)


def test_rk4_needs_three_steps_per_period(
        model: HoopPoleModel, controller: HoopController) -> None:
    """The alternative: RK4 meets the bound at three steps per period (5/3 ms), not at
    two (2.5 ms); its errors shrink at 4th order."""
    coarse, chosen, fine = 2.5e-3, 0.005 / 3, 1.25e-3
    errors = plant_step_errors(model, controller, *initial_state(model), 3.0,
                               (coarse, chosen, fine), method=RK4.name)
    assert errors[chosen] < ERROR_BOUND < errors[coarse]
    for big, small in ((coarse, chosen), (chosen, fine)):
        order = math.log(errors[big] / errors[small]) / math.log(big / small)
        assert 3.6 < order < 4.4, (big, small, order)


def _state(model: HoopPoleModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(3)
    q = np.concatenate([[0.3, 0.05, 0.1, 1.0, -0.05], rng.normal(size=model.m) * 0.1])
    nu = np.concatenate([[12.0, 0.1], rng.normal(size=model.m) * 0.1])
    return q, nu, rng.normal(size=model.m) * 5.0


def test_plant_acceleration_is_forward_dynamics_and_its_first_stage(
        model: HoopPoleModel) -> None:
    q, nu, u = _state(model)
    plant, fresh = ModelPlant(model), ModelPlant(model)
    plant.reset(q, nu)
    fresh.reset(q, nu)
    nu_dot = plant.acceleration(u)
    assert np.array_equal(nu_dot, model.forward_dynamics(q, nu, u))
    nu_dot[:] = 0.0  # the caller's copy: the plant's slope is unaffected
    reused, direct = plant.advance(u, 0.005), fresh.advance(u, 0.005)
    assert np.array_equal(reused.q, direct.q) and np.array_equal(reused.nu, direct.nu)
    # Another input than the acceleration's: the slope is recomputed, not reused.
    other = u + 1.0
    plant.acceleration(u)
    stale, fresh_step = plant.advance(other, 0.005), fresh.advance(other, 0.005)
    reference = rk_advance(model, reused.q, reused.nu, other, 0.005, PLANT_DT, None,
                           PLANT_METHOD)
    for step in (stale, fresh_step):
        assert np.array_equal(step.q, reference[0]) and np.array_equal(step.nu, reference[1])
    with pytest.raises(RuntimeError, match="reset"):
        ModelPlant(model).acceleration(u)


def test_rhs_in_place_equals_the_rates_and_accelerations(model: HoopPoleModel) -> None:
    q, nu, u = _state(model)
    y = np.concatenate([q, nu])
    out = np.full(y.size, np.nan)
    assert model.rhs(y, u, out) is out
    assert np.array_equal(out, model.rhs(y, u))
    assert np.array_equal(out, np.concatenate([model.qdot(q, nu),
                                               model.forward_dynamics(q, nu, u)]))


def test_finiteness_checks_tell_overflow_from_non_finite() -> None:
    huge = np.array([1.5e308, 1.5e308, 3.0])  # finite, but its sum overflows
    assert check_vector(huge, 3, "v") is huge
    for bad in (np.inf, -np.inf, np.nan):
        with pytest.raises(ValueError, match="non-finite"):
            check_vector(np.array([1.0, bad, 2.0]), 3, "v")


class _Constant:
    """A duck-typed model for rk_advance: dy/dt = rate (one coordinate pair)."""

    nq = 1

    def __init__(self, rate: float) -> None:
        self.rate = rate

    def rhs(self, y: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.full(y.size, self.rate)

    def geometric_violation(self, y: np.ndarray) -> str | None:
        return None


def test_rk4_advance_tells_a_huge_state_from_a_non_finite_one() -> None:
    q, nu = np.array([1.5e308]), np.array([1.5e308])  # finite; q + nu overflows
    q1, nu1, violation = rk_advance(_Constant(1e305), q, nu, np.zeros(0), 0.01, 0.01)
    assert violation is None and q1[0] == nu1[0] == pytest.approx(1.5e308 + 1e303)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # numpy: inf * 0 in the stages
        q1, _, violation = rk_advance(_Constant(np.inf), q, nu, np.zeros(0), 0.01, 0.01)
    assert violation == "non-finite state" and q1[0] == 1.5e308
