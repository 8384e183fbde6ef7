"""hoop_control's warm-up (issue #16), ROS-free: the dry ticks on the spare run the tick's
paths (the law, the camera filter's updates, the arm's shaping) and leave the real tick's
commands bit for bit those without them."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from hoop_graph.params import COMMON_SPECS, check_config, default_config_files

from hoop_control import control_node
from hoop_control.warmup import TickParts, warm_up
from hoop_core.estimation.camera_estimator import handover_prior
from hoop_core.model import HoopPoleModel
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


@pytest.fixture(scope="module", params=["arm-camera", "ideal-truth"])
def case(request):
    """(settings, prior, nominal hoop, measured joints (q, v)): the main configuration
    (the arm on the camera, handed the orbit, its joints on the orbit's start) or the
    ideal pole on truth samples at the paper's start."""
    if request.param == "arm-camera":
        s = _settings(plant="talos_arm", mode="realtime")
        prior = s.arm.orbit_prior()
        q, nu = s.arm.orbit_start(s.arm.make_arm())
        return s, prior, (prior[0][:5], prior[0][5:]), (q[5:], nu[2:])
    s = _settings(estimator="truth_samples", mode="realtime")
    q, nu = initial_state(s.model)
    return s, None, (q[:5], nu[:2]), (q[5:], nu[2:])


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
    s, prior, nominal, (q, v) = case
    cold = _commands(s, s.tick_parts(prior), nominal, q, v)
    real = s.tick_parts(prior)
    spare = s.tick_parts(handover_prior(*nominal),
                         HoopPoleModel(s.model.params, s.model.carrier))
    warm_up(spare, nominal, q, v, s.ticks_per_frame)
    # the spare ran the law, and on the camera fused the frames it was given
    assert np.isfinite(spare.tick.last_out.xi).all()
    if spare.estimator.name == "camera":
        assert spare.estimator.core.counters.as_dict()["fused"] >= 5
    warm = _commands(s, real, nominal, q, v)
    assert any(np.abs(u).max() > 0.0 for u in warm)
    for k, (a, b) in enumerate(zip(cold, warm, strict=True)):
        assert np.array_equal(a, b), k


def test_a_negative_warm_up_is_refused(case):
    s, prior, nominal, (q, v) = case
    with pytest.raises(ValueError, match="warm-up ticks"):
        warm_up(s.tick_parts(prior), nominal, q, v, s.ticks_per_frame, -1)
