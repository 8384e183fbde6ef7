"""The model plant's RK4 step and its fast paths: the convergence study behind PLANT_DT,
the plant's acceleration reused as the first RK4 stage, the in-place right-hand side and
the one-call finiteness tests."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.integrate import rk4_advance
from hoop_core.model import HoopPoleModel, check_vector
from hoop_core.params import Params
from hoop_core.plant import PLANT_DT, ModelPlant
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


def test_plant_step_meets_the_convergence_bound_at_fourth_order(
        model: HoopPoleModel, controller: HoopController) -> None:
    """The paper's scenario over its first 3 s (the error peaks at about 2 s): PLANT_DT
    within 1e-6 of the 0.25 ms reference, two steps per period (2.5 ms) not; the errors
    shrink at 4th order, so they are RK4's truncation error and the reference converged."""
    coarse, fine = 2.5e-3, 1.25e-3
    errors = plant_step_errors(model, controller, *initial_state(model), 3.0,
                               (coarse, PLANT_DT, fine))
    assert errors[PLANT_DT] < ERROR_BOUND < errors[coarse]
    for big, small in ((coarse, PLANT_DT), (PLANT_DT, fine)):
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
    reference = rk4_advance(model, reused.q, reused.nu, other, 0.005, PLANT_DT)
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
    """A duck-typed model for rk4_advance: dy/dt = rate (one coordinate pair)."""

    nq = 1

    def __init__(self, rate: float) -> None:
        self.rate = rate

    def rhs(self, y: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.full(y.size, self.rate)

    def geometric_violation(self, y: np.ndarray) -> str | None:
        return None


def test_rk4_advance_tells_a_huge_state_from_a_non_finite_one() -> None:
    q, nu = np.array([1.5e308]), np.array([1.5e308])  # finite; q + nu overflows
    q1, nu1, violation = rk4_advance(_Constant(1e305), q, nu, np.zeros(0), 0.01, 0.01)
    assert violation is None and q1[0] == nu1[0] == pytest.approx(1.5e308 + 1e303)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # numpy: inf * 0 in the stages
        q1, _, violation = rk4_advance(_Constant(np.inf), q, nu, np.zeros(0), 0.01, 0.01)
    assert violation == "non-finite state" and q1[0] == 1.5e308
