"""TALOS's arm holding the pole (SPEC §5): model, kinematics, inertia shaping, feasibility."""

from __future__ import annotations

import logging

import numpy as np
import pinocchio as pin
import pytest

from hoop_core import HoopPoleModel, Params
from hoop_core.arm.feasibility import (
    ARM_SCENARIOS,
    DEFAULT_ARM_SCENARIO,
    DEFAULT_GRASP,
    Wobble,
    arm_along_wobble,
    feasibility,
    hoop_wrench_on_pole,
    steady_orbit_state,
    steady_wobble,
)
from hoop_core.arm.inertia_shaping import (
    ApparentBody,
    InertiaShapingController,
    ShapingGains,
    simulate_arm,
)
from hoop_core.arm.talos import (
    ARM_JOINTS,
    GRIPPER_FRAME,
    MODEL_INDEX,
    RESIDUAL_INDEX,
    SPEC_POSTURE,
    PoleMount,
    TalosArm,
    euler_xyz,
    grasp_offset,
)
from hoop_core.integrate import Trajectory
from hoop_core.kinematics import pole_pose

PAPER = Params.paper()
BODY = ApparentBody.from_params(PAPER)
# u on [x, y, alpha1, alpha2] [N, N, N m, N m]: 1 m/s^2, -0.5 m/s^2, ~1.2 and -0.7 rad/s^2.
U_STEP = np.array([10.0, -5.0, 0.5, -0.3])


@pytest.fixture(scope="module", params=["lower_end", "near_top"])
def arm(request: pytest.FixtureRequest) -> TalosArm:
    return TalosArm(PoleMount(com_above_grasp=grasp_offset(request.param)))


def near_nominal(arm: TalosArm, rng: np.random.Generator, spread: float = 0.15
                 ) -> tuple[np.ndarray, np.ndarray]:
    """A random arm state near the nominal posture: (q [rad], v [rad/s])."""
    return arm.q_nominal + spread * rng.standard_normal(7), rng.standard_normal(7)


# ---- the model ---------------------------------------------------------------------
def test_model_has_the_seven_arm_joints_and_the_urdf_limits(arm: TalosArm) -> None:
    assert arm.model.nq == arm.model.nv == 7
    assert arm.joint_names == ARM_JOINTS
    np.testing.assert_allclose(arm.effort_limit, [44.64, 22.32, 17.86, 17.86, 3.0, 6.6, 6.6])
    np.testing.assert_allclose(arm.velocity_limit, [2.7, 3.66, 4.58, 4.58, 1.95, 1.76, 1.76])
    assert np.all(arm.lower < arm.q_nominal) and np.all(arm.q_nominal < arm.upper)
    np.testing.assert_allclose(arm.lower[4:], [-2.53072742, -1.3962634, -0.6981317])


def test_nominal_posture_makes_the_pole_vertical_with_the_model_axes(arm: TalosArm) -> None:
    assert np.abs(arm.q_nominal - np.array(SPEC_POSTURE)).max() < 1e-3
    gripper = arm.gripper_placement(arm.q_nominal)
    np.testing.assert_allclose(gripper.rotation[:, 2], [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(arm.reference.rotation, np.eye(3), atol=1e-12)
    # The pole's centre of mass lies com_above_grasp above the grasp along z_g.
    np.testing.assert_allclose(
        arm.reference.translation - gripper.translation,
        [0.0, 0.0, arm.mount.com_above_grasp], atol=1e-12)
    state = arm.pole_state(arm.q_nominal, np.zeros(7))
    np.testing.assert_allclose(state.s, np.zeros(6), atol=1e-12)


def test_pole_mass_is_in_the_model() -> None:
    light, heavy = TalosArm(PoleMount(mass=0.5)), TalosArm(PoleMount(mass=1.5))
    total = [sum(i.mass for i in a.model.inertias) for a in (light, heavy)]
    assert total[1] - total[0] == pytest.approx(1.0)


# ---- kinematics -----------------------------------------------------------------------
def test_forward_kinematics_matches_pinocchio_frame_placement(arm: TalosArm) -> None:
    rng = np.random.default_rng(0)
    data = arm.model.createData()
    gripper_to_pole = arm.gripper_placement(arm.q_nominal).actInv(arm.reference)
    for _ in range(10):
        q, _ = near_nominal(arm, rng, 0.5)
        pin.framesForwardKinematics(arm.model, data, q)
        pole = arm.forward_kinematics(q)
        np.testing.assert_allclose(pole.homogeneous, data.oMf[arm.pole_frame].homogeneous,
                                   atol=1e-12)
        gripper = data.oMf[arm.model.getFrameId(GRIPPER_FRAME)]
        np.testing.assert_allclose((gripper * gripper_to_pole).homogeneous, pole.homogeneous,
                                   atol=1e-12)
        # Coordinates and the model's pole_pose ("full") invert each other.
        s = arm.coordinates(pole)
        R, o = pole_pose(s, "full")
        np.testing.assert_allclose(R, pole.rotation, atol=1e-12)
        np.testing.assert_allclose(o + arm.reference.translation, pole.translation, atol=1e-12)
        np.testing.assert_allclose(arm.placement(s).homogeneous, pole.homogeneous, atol=1e-12)


def test_pole_rates_and_accelerations_match_finite_differences(arm: TalosArm) -> None:
    rng = np.random.default_rng(1)
    h = 1e-6
    for _ in range(5):
        q, v = near_nominal(arm, rng)
        a = rng.standard_normal(7)
        state = arm.pole_state(q, v)
        s_plus, s_minus = arm.pole_state(q + h * v, v).s, arm.pole_state(q - h * v, v).s
        np.testing.assert_allclose(state.s_dot, (s_plus - s_minus) / (2 * h), atol=1e-7)
        rate_plus = arm.pole_state(q + h * v, v + h * a).s_dot
        rate_minus = arm.pole_state(q - h * v, v - h * a).s_dot
        np.testing.assert_allclose(arm.pole_acceleration(q, v, a),
                                   (rate_plus - rate_minus) / (2 * h), atol=1e-6)
        np.testing.assert_array_equal(state.q_p, state.s[MODEL_INDEX])
        np.testing.assert_array_equal(state.residual, state.s[RESIDUAL_INDEX])


def test_euler_angles_round_trip() -> None:
    rng = np.random.default_rng(2)
    for _ in range(20):
        angles = rng.uniform(-1.2, 1.2, 3)
        R, _ = pole_pose(np.concatenate([np.zeros(3), angles]), "full")
        np.testing.assert_allclose(euler_xyz(R), angles, atol=1e-12)


def test_inverse_kinematics_reaches_a_wobble_pose(arm: TalosArm) -> None:
    target = arm.placement(np.array([0.05, -0.03, 0.0, 0.1, -0.08, 0.0]))
    result = arm.inverse_kinematics(target, arm.q_nominal)
    assert result.error < 1e-9
    np.testing.assert_allclose(arm.forward_kinematics(result.q).homogeneous,
                               target.homogeneous, atol=1e-8)
    assert arm.manipulability(result.q) > 0.5 * arm.manipulability(arm.q_nominal)


def test_grasp_offsets_and_mount_validation() -> None:
    assert grasp_offset("lower_end") == pytest.approx(0.35)
    assert grasp_offset("com") == 0.0
    assert grasp_offset("near_top") == pytest.approx(-0.35)  # 5 cm above z_o = 0.3 m
    with pytest.raises(ValueError, match="unknown grasp"):
        grasp_offset("elbow")
    with pytest.raises(ValueError, match="within half the pole length"):
        PoleMount(com_above_grasp=0.4)
    with pytest.raises(ValueError, match="mass"):
        PoleMount(mass=-1.0)


# ---- the apparent body ------------------------------------------------------------------
def test_apparent_body_matches_a_pinocchio_cylinder_on_xy_rxry() -> None:
    tree = pin.Model()
    parent = 0
    for joint in (pin.JointModelPX, pin.JointModelPY, pin.JointModelRX, pin.JointModelRY):
        parent = tree.addJoint(parent, joint(), pin.SE3.Identity(), f"j{parent}")
    inertia = np.diag([BODY.transverse_inertia] * 2 + [BODY.axial_inertia])
    tree.appendBodyToJoint(parent, pin.Inertia(BODY.mass, np.zeros(3), inertia),
                           pin.SE3.Identity())
    data = tree.createData()
    rng = np.random.default_rng(3)
    for _ in range(10):
        q, v, u, w = (rng.standard_normal(n) for n in (4, 4, 4, 6))
        np.testing.assert_allclose(BODY.mass_matrix(q), pin.crba(tree, data, q), atol=1e-12)
        np.testing.assert_allclose(BODY.bias(q, v), pin.rnea(tree, data, q, v, np.zeros(4)),
                                   atol=1e-12)
        pin.computeJointJacobians(tree, data, q)
        J = pin.getJointJacobian(tree, data, parent, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(BODY.generalized_force(q, w), J.T @ w, atol=1e-12)
        tau = u + J.T @ w
        np.testing.assert_allclose(BODY.acceleration(q, v, u, w),
                                   pin.aba(tree, data, q, v, tau), atol=1e-10)


def test_hoop_wrench_on_the_pole_closes_the_apparent_body_balance() -> None:
    """M_a qp_dd + c_a = u + J_a^T w_hoop on the ideal plant: the wrench the arm must take."""
    model = HoopPoleModel(PAPER, "xy_rxry")
    rng = np.random.default_rng(4)
    for _ in range(10):
        q = np.concatenate([[rng.uniform(-3, 3), rng.uniform(-0.3, 0.3), rng.uniform(-0.2, 0.3),
                             rng.uniform(-3, 3), rng.uniform(-0.3, 0.3)],
                            rng.uniform(-0.2, 0.2, 4)])
        nu = rng.standard_normal(6) * [2.0, 1.0, 0.5, 0.5, 0.5, 0.5]
        u = rng.standard_normal(4) * 20.0
        nu_dot = model.forward_dynamics(q, nu, u)
        w = hoop_wrench_on_pole(model, q, nu, nu_dot)
        q_p, qp_dot = q[5:], nu[2:]
        balance = BODY.mass_matrix(q_p) @ nu_dot[2:] + BODY.bias(q_p, qp_dot) - u
        np.testing.assert_allclose(BODY.generalized_force(q_p, w), balance, atol=1e-9)


# ---- inertia shaping --------------------------------------------------------------------
def test_shaping_gives_the_apparent_body_acceleration_at_any_state(arm: TalosArm) -> None:
    """Instantaneous check with full velocity terms: ABA of the arm under the shaping torque
    (and the hoop wrench on the plant's pole) gives the apparent body's qp_dd and the
    residuals' impedance."""
    controller = InertiaShapingController(arm, BODY, ShapingGains(limit_margin=0.0))
    rng = np.random.default_rng(5)
    for _ in range(10):
        q, v = near_nominal(arm, rng, 0.05)
        v *= 0.3
        u, w = rng.standard_normal(4) * [5.0, 5.0, 0.2, 0.2], rng.standard_normal(6)
        out = controller.step(q, v, u, w)
        # tau_command: the random states put z and alpha3 off, the impedance pulls hard.
        s_dd = arm.pole_acceleration(q, v, arm.forward_dynamics(q, v, out.tau_command, w))
        np.testing.assert_allclose(s_dd[MODEL_INDEX], out.qp_dd_des, atol=1e-9)
        np.testing.assert_allclose(s_dd[RESIDUAL_INDEX], out.s_dd_des[RESIDUAL_INDEX], atol=1e-9)
        state = out.pole
        np.testing.assert_allclose(
            out.qp_dd_des, BODY.acceleration(state.q_p, state.qp_dot, u, w), atol=1e-12)


@pytest.mark.parametrize(("control_period", "mean_over_period"), [(0.005, True), (0.001, False)])
def test_wrench_step_gives_the_apparent_body_acceleration_on_the_arm_plant(
        arm: TalosArm, control_period: float, mean_over_period: bool) -> None:
    """A step in u from rest, the arm plant integrated (ABA, RK4) with torques held: the
    pole accelerates as u / m_p and u / I_tilt within 5 %; z and the spin stay put. At
    200 Hz (torques computed half a period ahead) the mean acceleration over each period
    is compared; at 1 kHz every plant sample."""
    controller = InertiaShapingController(arm, BODY, lookahead=0.5 * control_period)
    substeps = 5
    run = simulate_arm(controller, arm.q_nominal, np.zeros(7), lambda t: (U_STEP, None),
                       0.25, control_period, control_period / substeps)
    target = U_STEP / [BODY.mass, BODY.mass, BODY.transverse_inertia, BODY.transverse_inertia]
    if mean_over_period:
        rates = np.array([arm.pole_state(q, v).s_dot
                          for q, v in zip(run.q[::substeps], run.v[::substeps], strict=True)])
        accel = np.diff(rates, axis=0)[:, MODEL_INDEX] / control_period
    else:
        accel = run.s_dd[:, MODEL_INDEX]
    relative = np.abs(accel - target).max(axis=0) / np.abs(target)
    assert np.all(relative < 0.05), f"max relative error per coordinate {relative}"
    assert np.abs(run.s[:, RESIDUAL_INDEX]).max() < 1e-4  # z [m], alpha3 [rad]
    assert controller.saturated_steps == 0 and not run.saturated.any()
    # and the pole went where the apparent body goes: s = a t^2 / 2.
    t_end = run.t[-1]
    np.testing.assert_allclose(run.s[-1, MODEL_INDEX], 0.5 * target * t_end**2, rtol=0.05)


def test_hoop_wrench_on_the_plant_is_compensated(arm: TalosArm) -> None:
    """A constant hoop wrench on the plant's pole: the pole still follows the apparent
    body, now under u + J_a^T w."""
    wrench = np.array([3.0, -2.0, -5.0, 0.2, -0.1, 0.3])
    controller = InertiaShapingController(arm, BODY, lookahead=0.0005)
    run = simulate_arm(controller, arm.q_nominal, np.zeros(7), lambda t: (U_STEP, wrench),
                       0.15, 0.001, 0.0002)
    np.testing.assert_allclose(run.s_dd[:, MODEL_INDEX], run.qp_dd_des, rtol=0.05, atol=0.01)
    assert np.abs(run.s[:, RESIDUAL_INDEX]).max() < 1e-4


def test_saturation_is_detected_counted_and_reported(
        arm: TalosArm, caplog: pytest.LogCaptureFixture) -> None:
    controller = InertiaShapingController(arm, BODY)
    with caplog.at_level(logging.WARNING, logger="hoop_core.arm.inertia_shaping"):
        out = controller.step(arm.q_nominal, np.zeros(7), 100.0 * U_STEP)
        controller.step(arm.q_nominal, np.zeros(7), 100.0 * U_STEP)
    assert out.saturated.any()
    np.testing.assert_array_less(np.abs(out.tau), arm.effort_limit + 1e-12)
    np.testing.assert_allclose(np.abs(out.tau[out.saturated]), arm.effort_limit[out.saturated])
    assert controller.saturated_steps == 2 and controller.steps == 2
    np.testing.assert_array_equal(controller.saturated_joint_steps, 2 * out.saturated)
    assert controller.peak_effort_ratio > 1.0
    assert "torque saturation in 2 of 2 steps" in controller.saturation_report()
    assert sum("saturated" in r.message for r in caplog.records) == 1  # once, then counted
    controller.reset()
    controller.step(arm.q_nominal, np.zeros(7), U_STEP)
    assert controller.saturated_steps == 0
    assert "in 0 of 1 steps" in controller.saturation_report()


@pytest.mark.parametrize("bad", ["q_nan", "v_size", "u_size", "u_inf", "wrench_size",
                                 "wrench_nan"])
def test_bad_input_is_rejected(bad: str) -> None:
    arm = TalosArm()
    controller = InertiaShapingController(arm, BODY)
    args = {"q": arm.q_nominal.copy(), "v": np.zeros(7), "u": np.zeros(4),
            "hoop_wrench": np.zeros(6)}
    name, kind = bad.split("_")
    key = "hoop_wrench" if name == "wrench" else name
    if kind == "size":
        args[key] = np.zeros(args[key].size + 1)
    else:
        args[key][0] = np.nan if kind == "nan" else np.inf
    with pytest.raises(ValueError, match=key):
        controller.step(**args)
    assert controller.steps == 0


def test_bad_settings_are_rejected() -> None:
    with pytest.raises(ValueError, match="gain"):
        ShapingGains(posture_stiffness=-1.0)
    with pytest.raises(ValueError, match="lookahead"):
        InertiaShapingController(TalosArm(), BODY, lookahead=float("nan"))
    with pytest.raises(ValueError, match="posture"):
        TalosArm(posture=(0.0,) * 6)


# ---- feasibility --------------------------------------------------------------------------
def test_feasibility_at_rest_is_the_gravity_torque() -> None:
    arm = TalosArm()
    n = 3
    still = Wobble(t=np.arange(n) * 0.005, q_p=np.zeros((n, 4)), qp_dot=np.zeros((n, 4)),
                   qp_dd=np.zeros((n, 4)), hoop_wrench=np.zeros((n, 6)), theta_dot=np.zeros(n))
    motion = arm_along_wobble(arm, still)
    np.testing.assert_allclose(motion.q, np.tile(arm.q_nominal, (n, 1)), atol=1e-9)
    np.testing.assert_allclose(motion.tau[0], arm.gravity_torque(arm.q_nominal), atol=1e-9)
    result = feasibility(arm, motion)
    assert result.peak_velocity_ratio < 1e-9 and result.feasible
    assert result.manipulability_range[0] == pytest.approx(result.manipulability_nominal)


def test_feasibility_follows_a_synthetic_wobble_and_its_load() -> None:
    """A 2 Hz circular wobble with a rotating hoop force: IK reaches every pose, the
    joint velocities reproduce the pole twist, the torques balance the load."""
    arm = TalosArm(PoleMount(com_above_grasp=grasp_offset(DEFAULT_GRASP)))
    t = np.arange(0.0, 0.5, 0.005)
    w = 4.0 * np.pi
    phase = np.stack([np.cos(w * t), np.sin(w * t)], axis=1)
    q_p = np.concatenate([0.02 * phase, 0.05 * phase[:, ::-1] * [1, -1]], axis=1)
    qp_dot = np.gradient(q_p, t, axis=0, edge_order=2)
    qp_dd = -w**2 * q_p
    wrench = np.zeros((t.size, 6))
    wrench[:, :2] = 8.0 * phase
    wobble = Wobble(t=t, q_p=q_p, qp_dot=qp_dot, qp_dd=qp_dd, hoop_wrench=wrench,
                    theta_dot=np.full(t.size, 12.0))
    motion = arm_along_wobble(arm, wobble)
    assert motion.ik_error.max() < 1e-8
    for k in (10, 50):
        state = arm.pole_state(motion.q[k], motion.qdot[k])
        np.testing.assert_allclose(state.q_p, q_p[k], atol=1e-8)
        np.testing.assert_allclose(state.qp_dot, qp_dot[k], atol=1e-8)
        np.testing.assert_allclose(state.residual_dot, 0.0, atol=1e-8)
        J = arm.pole_jacobian(motion.q[k])
        balance = pin.rnea(arm.model, arm.data, motion.q[k], motion.qdot[k], motion.qdd[k])
        np.testing.assert_allclose(motion.tau[k] + J.T @ wrench[k], balance, atol=1e-9)
    result = feasibility(arm, motion)
    assert result.velocity_ratio.shape == (7,) and result.peak_effort_ratio > 0.0
    assert result.binding()[0] in ARM_JOINTS


def test_steady_wobble_rejects_unusable_runs() -> None:
    run = Trajectory(t=np.arange(0.0, 1.0, 0.005), q=np.zeros((200, 9)), nu=np.zeros((200, 6)),
                     u=np.zeros((200, 4)))
    with pytest.raises(ValueError, match="unusable"):
        steady_wobble(HoopPoleModel(PAPER), run, window=5.0)
    with pytest.raises(ValueError, match="xy_rxry"):
        steady_wobble(HoopPoleModel(PAPER, "xyz"), run)


def test_default_arm_scenario_is_defined() -> None:
    scenario = ARM_SCENARIOS[DEFAULT_ARM_SCENARIO]
    assert scenario.control_period == 0.005
    assert scenario.params.l_h == pytest.approx(0.45)
    model = HoopPoleModel(scenario.params)
    q0, nu0 = scenario.initial_state(model)
    assert nu0[0] == pytest.approx(0.8 * scenario.gamma_dot_d / (4 * np.pi * 0.025 / 0.3))
    assert ARM_SCENARIOS["spin3_400hz"].timing.control_period == 0.0025


def test_steady_orbit_state_is_the_end_of_the_ideal_run() -> None:
    q, nu = steady_orbit_state(ARM_SCENARIOS["spin2"], settle=0.1)
    assert q.shape == (9,) and nu.shape == (6,)
    assert nu[0] > 1.5  # the start's gamma_dot of spin x2: 2 x 0.8 rad/s
