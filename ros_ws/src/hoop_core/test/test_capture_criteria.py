"""SPEC §8's capture verdict and the Wilson interval (hoop_core.report.capture)."""

import math

import numpy as np
import pytest

from hoop_core.integrate import COMPLETED, Trajectory
from hoop_core.report.capture import CaptureCriteria, capture_verdict, wilson_interval

Z_OD, GAMMA_DOT_D = 0.3, 1.0


def _run(z_o_err: float = 0.0, psi: float = 0.0, normal: float = 2.0, friction: float = 0.2,
         reason: str = COMPLETED, duration: float = 10.0) -> Trajectory:
    t = np.arange(0.0, duration + 1e-9, 0.005)
    q = np.zeros((t.size, 9))
    q[:, 2] = Z_OD + z_o_err
    q[:, 1] = psi
    nu = np.zeros((t.size, 6))
    nu[:, 0] = GAMMA_DOT_D
    return Trajectory(t=t, q=q, nu=nu, u=np.zeros((t.size, 4)), stop_reason=reason,
                      extra={"contact_normal": np.full(t.size, normal),
                             "contact_friction_ratio": np.full(t.size, friction)})


def test_on_target_run_is_captured() -> None:
    verdict = capture_verdict(_run(), 10.0, Z_OD, GAMMA_DOT_D)
    assert verdict["captured"] and verdict["capture_failures"] == []
    assert verdict["contact_normal_min"] == pytest.approx(2.0)


@pytest.mark.parametrize(("run", "needle"), [
    (_run(z_o_err=6e-3), "tail_z_o_err_max"),
    (_run(psi=0.02), "tail_psi_abs_max"),
    (_run(normal=0.3), "contact normal"),
    (_run(friction=0.7), "friction ratio"),
    (_run(reason="plant: arm_left_6 past its velocity limit at t = 1.000 s"), "stopped"),
    (_run(duration=5.0), "ran 5.000 s"),
])
def test_each_criterion_can_fail(run: Trajectory, needle: str) -> None:
    verdict = capture_verdict(run, 10.0, Z_OD, GAMMA_DOT_D)
    assert not verdict["captured"]
    assert any(needle in text for text in verdict["capture_failures"])


def test_error_before_the_tail_does_not_count() -> None:
    run = _run()
    run.q[: run.t.size // 2, 2] += 0.05  # off by 5 cm in the first 5 s only
    assert capture_verdict(run, 10.0, Z_OD, GAMMA_DOT_D)["captured"]


def test_wilson_interval_known_values() -> None:
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson_interval(95, 100)
    assert lo == pytest.approx(0.8883, abs=1e-4) and hi == pytest.approx(0.9785, abs=1e-4)
    with pytest.raises(ValueError):
        wilson_interval(3, 2)
    with pytest.raises(ValueError):
        CaptureCriteria(tail=-1.0)
    assert math.isfinite(wilson_interval(1, 1)[0])
