"""hoop_control's warm-up (issue #16), ROS-free: the dry ticks on the spare run the tick's
paths (the law, the camera filter's updates, the arm's shaping) and leave the real tick's
commands bit for bit those without them."""

from __future__ import annotations

import functools

import numpy as np
import pytest
import yaml
from hoop_graph.params import COMMON_SPECS, check_config, default_config_files

from hoop_control import control_node
from hoop_control.warmup import TickParts, warm_up
from hoop_core.scenario import initial_state

pytestmark = pytest.mark.slow
TICKS = 30


def _settings(**changes: object) -> control_node.ControlSettings:
    """hoop_control's settings from its default files with `changes`."""
    values: dict = {}
    for path in default_config_files("hoop_control"):
        for block in yaml.safe_load(path.read_text()).values():
            values.update(block["ros__parameters"])
    values.update(changes)
    return control_node.ControlSettings.from_params(
        check_config([*COMMON_SPECS, *control_node.SPECS], values))


@functools.cache
def _case(name: str):
    """(settings, prior, measured joints (q, v)): the main configuration (the arm on the
    camera, handed the orbit, its joints on the orbit's start), the ideal pole on truth
    samples or on the camera (no prior) at the paper's start."""
    if name == "arm-camera":
        s = _settings(plant="talos_arm", mode="realtime")
        q, nu = s.arm.orbit_start(s.arm.make_arm())
        return s, s.arm.orbit_prior(), (q[5:], nu[2:])
    s = _settings(estimator=name.removeprefix("ideal-").replace("truth", "truth_samples"),
                  mode="realtime")
    q, nu = initial_state(s.model)
    return s, None, (q[5:], nu[2:])


@pytest.fixture(scope="module", params=["arm-camera", "ideal-truth"])
def case(request):
    return _case(request.param)


def _commands(s: control_node.ControlSettings, parts: TickParts,
              hoop: tuple[np.ndarray, np.ndarray], q: np.ndarray, v: np.ndarray
              ) -> list[np.ndarray]:
    """The efforts the node would publish over TICKS ticks (the arm's torques, or u) with
    the joints held at (q, v) and, on truth samples, the nominal hoop sampled."""
    out = []
    for k in range(TICKS):
        if parts.arm is not None:
            parts.arm.wrench(k, np.zeros(6))
            q_p, qp_dot = parts.arm.joints(k, q, v)
        else:
            q_p, qp_dot = q, v
        parts.estimator.pole(k, q_p)
        if k % s.ticks_per_frame == 0:
            parts.estimator.sample(k, *hoop)
        result = parts.tick.step(k, q_p, qp_dot)
        effort = result.out.u
        if parts.arm is not None:
            shaped = parts.arm.torques(k, effort)
            parts.tick.applied(shaped.u_applied)
            effort = shaped.tau
        out.append(np.array(effort))
    return out


def test_the_warm_up_leaves_the_commands_bit_for_bit(case):
    s, prior, (q, v) = case
    spare, nominal = control_node.spare_parts(s, prior)
    cold = _commands(s, s.tick_parts(prior), nominal, q, v)
    real = s.tick_parts(prior)
    warm_up(spare, nominal, q, v, s.ticks_per_frame)
    warm = _commands(s, real, nominal, q, v)
    assert any(np.abs(u).max() > 0.0 for u in warm)
    for k, (a, b) in enumerate(zip(cold, warm, strict=True)):
        assert np.array_equal(a, b), k


@pytest.mark.parametrize("name", ["arm-camera", "ideal-camera"])
def test_the_warm_up_runs_the_law_and_the_camera_filter(name):
    """The spare ran the law (xi defined) on an estimate that fused its frames: handed the
    orbit on the arm; on the ideal pole without a prior, the camera's start from two
    frames first (the path the real run takes)."""
    s, prior, (q, v) = _case(name)
    spare, nominal = control_node.spare_parts(s, prior)
    warm_up(spare, nominal, q, v, s.ticks_per_frame)
    assert np.isfinite(spare.tick.last_out.xi).all()
    assert spare.estimator.core.counters.as_dict()["fused"] >= 5


def test_a_negative_warm_up_is_refused(case):
    s, prior, (q, v) = case
    spare, nominal = control_node.spare_parts(s, prior)
    with pytest.raises(ValueError, match="warm-up ticks"):
        warm_up(spare, nominal, q, v, s.ticks_per_frame, -1)
