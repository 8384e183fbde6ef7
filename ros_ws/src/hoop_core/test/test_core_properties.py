"""Property-based tests (hypothesis) of the core's public functions (issue #8): for any
input they return finite values or raise their documented errors (ValueError and its
subclasses, numpy's LinAlgError for a singular configuration); no NaN comes out."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hoop_core import HoopPoleModel, Params
from hoop_core.contact_monitor import ContactMonitor
from hoop_core.control.backstepping import HoopControlDomainError
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.scenario import initial_state, parse_assignments

DOCUMENTED = (ValueError, np.linalg.LinAlgError)
any_float = st.floats(allow_nan=True, allow_infinity=True, width=64)
moderate = st.floats(-50.0, 50.0, allow_nan=False, width=64)


@pytest.fixture(scope="module")
def model() -> HoopPoleModel:
    return HoopPoleModel(Params.paper(), "xy_rxry")


@pytest.fixture(scope="module")
def controller(model) -> HoopController:
    p = model.params
    return HoopController(model, ControllerConfig.preset(
        "default", paper_gamma_dot_d(p.r_p, p.l_h), 0.3))


def _state(model: HoopPoleModel, values: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """(q, nu) of model from the first nq + nv values."""
    return np.array(values[:model.nq]), np.array(values[model.nq:model.nq + model.nv])


@settings(max_examples=200, deadline=None)
@given(data=st.data())
def test_forward_dynamics_is_finite_or_refuses(model, data):
    n = model.nq + model.nv + model.m
    size = data.draw(st.sampled_from([n, n - 1, n + 1]))
    values = data.draw(st.lists(st.one_of(moderate, any_float), min_size=size, max_size=size))
    q, nu = _state(model, values)
    u = np.array(values[model.nq + model.nv:])
    try:
        nu_dot = model.forward_dynamics(q, nu, u)
    except DOCUMENTED:
        return
    assert size == n and np.isfinite(values).all()
    assert nu_dot.shape == (model.nv,) and np.isfinite(nu_dot).all()


@settings(max_examples=100, deadline=None)
@given(values=st.lists(moderate, min_size=17, max_size=17),
       friction=st.floats(0.01, 10.0))
def test_contact_monitor_reports_finite_forces_or_refuses(model, values, friction):
    q, nu = _state(model, values)
    u = np.array(values[13:])
    monitor = ContactMonitor(model, friction)
    try:
        event = monitor.check(0.0, q, nu, model.forward_dynamics(q, nu, u))
    except DOCUMENTED:
        return
    assert math.isfinite(monitor.normal)
    assert (event is not None) == (monitor.normal <= 0.0 or monitor.friction_ratio > friction)
    assert monitor.summary()["contact_loss_events"] == (event is not None)


@settings(max_examples=60, deadline=None)
@given(values=st.lists(st.one_of(moderate, any_float), min_size=13, max_size=13),
       t=st.one_of(st.floats(0.0, 100.0), any_float))
def test_controller_step_gives_a_finite_input_or_refuses(model, controller, values, t):
    q, nu = _state(model, values)
    try:
        out = controller.step(t, q, nu)
    except (HoopControlDomainError, *DOCUMENTED):
        return
    assert np.isfinite(values).all() and math.isfinite(t)
    assert out.u.shape == (model.m,) and np.isfinite(out.u).all()


@settings(max_examples=200, deadline=None)
@given(items=st.lists(st.text(alphabet="gamzo_psithex=0123456789.-nf", max_size=12),
                      max_size=4))
def test_initial_state_overrides_parse_or_refuse(model, items):
    try:
        q0, nu0 = initial_state(model, parse_assignments(items))
    except ValueError:
        return
    assert np.isfinite(q0).all() and np.isfinite(nu0).all()
    assert model.domain_violation(q0) is None


@settings(max_examples=200, deadline=None)
@given(field=st.sampled_from(["m_h", "l_h", "r_p", "l_p", "m_p", "g0"]), value=any_float)
def test_params_are_valid_or_refused(field, value):
    try:
        params = Params.paper().with_changes(**{field: value})
    except ValueError:
        return
    assert math.isfinite(getattr(params, field))
    assert params.l_h > params.r_p and params.g0 >= 0.0
