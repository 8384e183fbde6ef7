"""The arm parts of the graph's nodes (hoop_core.arm.arm_mode): the setup both nodes build
from, and hoop_control's arm part with its events."""

from __future__ import annotations

import numpy as np
import pytest

from hoop_core.arm.arm_mode import ArmModeController, ArmSetup
from hoop_core.arm.feasibility import ARM_SCENARIOS, DEFAULT_ARM_SCENARIO
from hoop_core.arm.talos import grasp_offset


@pytest.fixture(scope="module")
def controller() -> ArmModeController:
    return ArmModeController(ArmSetup.named(DEFAULT_ARM_SCENARIO))


def test_setup_builds_the_scenarios_arm_and_shaping() -> None:
    setup = ArmSetup.named("spin2_lh045_400hz", "com", 0.3)
    assert setup.scenario is ARM_SCENARIOS["spin2_lh045_400hz"]
    arm = setup.make_arm()
    assert arm.mount.mass == 0.3 and arm.mount.com_above_grasp == grasp_offset("com")
    shaping = setup.make_shaping(arm)
    assert shaping.arm is arm and shaping.lookahead == pytest.approx(0.00125)
    assert shaping.body.mass == 10.0  # Table I's apparent pole
    with pytest.raises(ValueError, match="unknown arm scenario"):
        ArmSetup.named("nope")
    with pytest.raises(ValueError, match="unknown grasp"):
        ArmSetup.named(DEFAULT_ARM_SCENARIO, "elbow")
    with pytest.raises(ValueError, match="mass"):
        ArmSetup.named(DEFAULT_ARM_SCENARIO, pole_mass=0.0)


def test_pole_state_is_the_forward_kinematics_and_quiet_at_the_nominal_posture(
        controller: ArmModeController) -> None:
    arm = controller.arm
    v = np.linspace(-0.2, 0.2, 7)
    pole = controller.pole_state(arm.q_nominal, v)
    reference = arm.pole_state(arm.q_nominal, v)
    np.testing.assert_array_equal(pole.s, reference.s)
    np.testing.assert_array_equal(pole.s_dot, reference.s_dot)
    assert controller.events() == [] and not controller.warning
    values = controller.diagnostic_values()
    assert values["arm_limit_ticks"] == 0 and values["arm_singular_ticks"] == 0
    assert values["arm_manipulability"] == pytest.approx(values["arm_manipulability_nominal"])


def test_limit_singular_and_saturation_events_are_counted_and_logged_once() -> None:
    # the unconstrained shaping's events (the QP's: test_qp_shaping)
    controller = ArmModeController(ArmSetup.named(DEFAULT_ARM_SCENARIO,
                                                  shaping="unconstrained"))
    arm = controller.arm
    q = arm.q_nominal.copy()
    q[6] = arm.lower[6] - 0.01  # beyond arm_left_7's lower limit
    for _ in range(2):
        controller.pole_state(q, np.zeros(7))
    events = controller.events()
    assert len(events) == 1 and "arm_left_7_joint" in events[0]
    assert controller.limit_ticks == 2 and controller.warning
    assert controller.diagnostic_values()["arm_least_limit_margin"] == pytest.approx(-0.01)
    straight = arm.q_nominal.copy()
    straight[3] = -1e-3  # the elbow stretched: a singular posture
    controller.pole_state(straight, np.zeros(7))
    assert controller.singular_ticks == 1
    assert "singular posture" in controller.events()[0]
    out = controller.torques(arm.q_nominal, np.zeros(7), np.array([5000.0, 0.0, 0.0, 0.0]),
                             np.zeros(6))
    assert out.saturated.any() and np.all(np.abs(out.tau) <= arm.effort_limit)
    assert "torque saturated" in controller.events()[0]
    values = controller.diagnostic_values()
    assert values["arm_saturated_steps"] == 1
    assert sum(values[f"arm_saturated_steps {n}"] for n in arm.joint_names) == int(
        out.saturated.sum())
    assert values["arm_last_event"].startswith("torque saturated")
