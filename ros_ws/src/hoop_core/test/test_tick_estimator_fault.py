"""The control tick when its estimator raises (issue #16: the camera estimator's start
raised `ValueError: non-finite accelerations` and hoop_control died with exit code 1):
the safe hold, latched, the reason kept, the estimator not called again."""

from __future__ import annotations

import numpy as np
import pytest

from hoop_core.control.controller import ControllerConfig, HoopController
from hoop_core.control.safe_hold import SafeHold
from hoop_core.control.tick import ControlTick
from hoop_core.estimation.camera_estimator import HoopEstimate
from hoop_core.model import HoopPoleModel
from hoop_core.params import Params

T = 0.005
GOOD = HoopEstimate(q_c=np.array([0.0, 0.01, 0.25, 0.3, 0.0]), nu_h=np.array([2.0, 0.0]),
                    covariance=None, stale=False, age=0.0)


class FailsAt:
    """An estimator giving GOOD (None before tick `first`) and raising from tick `fails`."""

    name = "failing"

    def __init__(self, first: int, fails: int) -> None:
        self.first, self.fails, self.calls = first, fails, 0
        self.estimate = None

    def step(self, k: int, v_p: np.ndarray, command: object = None) -> HoopEstimate | None:
        self.calls += 1
        if k >= self.fails:
            raise ValueError("non-finite accelerations [nan]")
        self.estimate = GOOD if k >= self.first else None
        return self.estimate


@pytest.fixture(scope="module")
def ideal() -> tuple[HoopPoleModel, ControllerConfig]:
    return HoopPoleModel(Params.paper(), "xy_rxry"), ControllerConfig.preset("default", 2.0, 0.3)


def test_an_estimator_error_begins_the_safe_hold_on_the_last_estimate(ideal) -> None:
    model, config = ideal
    estimator = FailsAt(first=0, fails=3)
    tick = ControlTick(model, HoopController(model, config), estimator, T)
    q_p, qp_dot = np.array([0.01, -0.02, 0.03, 0.0]), np.zeros(4)
    for k in range(3):
        assert np.isfinite(tick.step(k, q_p, qp_dot).out.xi).all()
    result = tick.step(3, q_p, qp_dot)
    reason = "estimator: non-finite accelerations [nan] at t = 0.015 s"
    assert result.out is not None and result.stop_reason is None
    assert result.safe_hold_began == reason == tick.estimator_error == tick.safe_hold.reason
    assert result.estimate.stale and (result.estimate.q_c == GOOD.q_c).all()
    # The hold law of the safe hold from tick 3 at q_p, on the last estimate's hoop.
    hold = SafeHold(model, q_p, reason, 3 * T, period=T)
    q, nu = np.concatenate([GOOD.q_c, q_p]), np.concatenate([GOOD.nu_h, qp_dot])
    np.testing.assert_allclose(result.out.u, hold.u(q, nu, 3 * T), rtol=1e-12)
    later = tick.step(4, q_p, qp_dot)
    assert later.out is not None and later.safe_hold_began is None and estimator.calls == 4
    np.testing.assert_allclose(later.out.u, hold.u(q, nu, 4 * T), rtol=1e-12)


def test_an_estimator_error_before_any_estimate_commands_zero(ideal) -> None:
    model, config = ideal
    tick = ControlTick(model, HoopController(model, config), FailsAt(first=5, fails=1), T)
    zeros = np.zeros(4)
    assert tick.step(0, zeros, zeros).safe_hold_began is None
    result = tick.step(1, zeros, zeros)
    assert result.estimate is None and (result.out.u == 0.0).all()
    assert result.safe_hold_began.startswith("estimator: non-finite") and tick.hold_ticks == 2
