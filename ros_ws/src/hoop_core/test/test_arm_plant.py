"""The coupled arm + pole + hoop plant (HoopPoleModel on the TALOS arm carrier) and the
closed loop on it (issue #5, ROS-free)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from hoop_core import HoopPoleModel, Params
from hoop_core.arm.arm_mode import ArmSetup
from hoop_core.arm.closed_loop import build_arm_loop, run_arm_closed_loop
from hoop_core.arm.feasibility import (
    ARM_SCENARIOS,
    DEFAULT_ARM_SCENARIO,
    DEFAULT_GRASP,
    steady_orbit_state,
)
from hoop_core.arm.plant import (
    DIAGNOSTICS,
    TALOS_LEFT_ARM,
    TORQUE_DIAGNOSTICS,
    ArmCarrier,
    ArmTorquePlant,
    JointFriction,
    arm_state,
    coupled_state,
    hoop_reading,
    joint_limit_violation,
    model_state,
    real_pole_params,
)
from hoop_core.arm.talos import PoleMount, TalosArm, grasp_offset
from hoop_core.integrate import simulate_passive
from hoop_core.kinematics import contact_frame, hoop_rotation_in_pole
from hoop_core.plant import model_acceleration

SCENARIO = ARM_SCENARIOS[DEFAULT_ARM_SCENARIO]


@pytest.fixture(scope="module")
def arm() -> TalosArm:
    return TalosArm(PoleMount(com_above_grasp=grasp_offset(DEFAULT_GRASP)))


@pytest.fixture(scope="module")
def coupled(arm: TalosArm) -> HoopPoleModel:
    return HoopPoleModel(real_pole_params(SCENARIO.params, arm), ArmCarrier(arm))


@pytest.fixture(scope="module")
def orbit() -> tuple[np.ndarray, np.ndarray]:
    """The default arm scenario's steady orbit, xy_rxry model state."""
    return steady_orbit_state(SCENARIO)


def random_state(model: HoopPoleModel, arm: TalosArm, rng: np.random.Generator
                 ) -> tuple[np.ndarray, np.ndarray]:
    """A hoop state inside the domain on an arm near its nominal posture, with rates."""
    q = np.concatenate([[rng.uniform(-np.pi, np.pi), rng.uniform(-0.4, 0.4),
                         rng.uniform(-0.3, 0.3), rng.uniform(-np.pi, np.pi),
                         rng.uniform(-0.4, 0.4)],
                        arm.q_nominal + 0.1 * rng.standard_normal(7)])
    nu = np.concatenate([[rng.uniform(0.5, 2.0), rng.normal()], rng.normal(size=7)])
    return q, nu


# ---- the coupled model -----------------------------------------------------------------
def test_carrier_gives_the_arm_joints_and_hangs_the_contact_chain_on_the_pole_frame(
        coupled: HoopPoleModel, arm: TalosArm) -> None:
    assert coupled.pole_dofs == TALOS_LEFT_ARM
    assert coupled.pole_names == arm.joint_names and (coupled.nq, coupled.nv) == (12, 9)
    np.testing.assert_array_equal(coupled.pin_model.effortLimit[:7], arm.effort_limit)
    rng = np.random.default_rng(1)
    for _ in range(10):
        q, _ = random_state(coupled, arm, rng)
        pole = arm.forward_kinematics(q[5:])  # in base_link
        R_wp, o_p = coupled.pole_pose_world(q)  # in the hoop model's world (origin o_ref)
        np.testing.assert_allclose(R_wp, pole.rotation, atol=1e-14)
        np.testing.assert_allclose(o_p, pole.translation - arm.reference.translation,
                                   atol=1e-14)
        s = arm.coordinates(pole)
        np.testing.assert_allclose(o_p, s[:3], atol=1e-14)  # o_p - o_ref = (x, y, z)
        R_wh, o_h = coupled.hoop_pose_world(q)
        frame = contact_frame(q[:5], coupled.params)
        np.testing.assert_allclose(o_h, o_p + R_wp @ frame.o_h, atol=1e-14)
        np.testing.assert_allclose(R_wh, R_wp @ hoop_rotation_in_pole(q[:5], coupled.params),
                                   atol=1e-14)


def test_hoop_rolls_without_slipping_and_without_spin_on_the_arm(
        coupled: HoopPoleModel, arm: TalosArm) -> None:
    """The hoop's material point at the contact is at rest relative to the pole held by
    the moving arm; the relative angular velocity has no component along the normal."""
    rng = np.random.default_rng(2)
    pm, data = coupled.pin_model, coupled.pin_data
    hoop, phi = pm.getJointId("gamma"), pm.getJointId("phi")
    pole = pm.getJointId("arm_left_7_joint")
    for _ in range(10):
        q, nu = random_state(coupled, arm, rng)
        q_pin = q[coupled._pin_from_q]
        pin.forwardKinematics(pm, data, q_pin, coupled.qdot(q, nu)[coupled._pin_from_q])
        rel = pin.getVelocity(pm, data, hoop, pin.WORLD) - pin.getVelocity(
            pm, data, pole, pin.WORLD)
        contact = data.oMi[phi]
        scale = 1.0 + np.linalg.norm(nu)
        assert np.linalg.norm(rel.linear + np.cross(rel.angular, contact.translation)) < (
            1e-12 * scale)
        assert abs(rel.angular @ contact.rotation[:, 0]) < 1e-12 * scale


def test_energy_is_conserved_with_zero_torque(coupled: HoopPoleModel, arm: TalosArm,
                                              orbit: tuple[np.ndarray, np.ndarray]) -> None:
    """From the steady orbit with tau = 0 (joint limits ignored) the arm falls: 0.15 s
    at 1 ms RK4 (the wrist then at 10 rad/s) keeps the total energy to 1e-8; halving the
    step divides the drift by about 16."""
    q_arm, v_arm = arm_state(arm, orbit[0][5:], orbit[1][2:])
    q0 = np.concatenate([orbit[0][:5], q_arm])
    nu0 = np.concatenate([orbit[1][:2], v_arm])
    e0 = coupled.energy(q0, nu0)
    drifts = []
    for dt in (2e-3, 1e-3):
        run = simulate_passive(coupled, q0, nu0, duration=0.15, dt=dt)
        assert run.stop_reason == "completed"
        energy = np.array([coupled.energy(q, nu) for q, nu in zip(run.q, run.nu, strict=True)])
        drifts.append(np.abs(energy - e0).max())
    assert np.abs(run.nu[:, 2:]).max() > 5.0  # the arm really falls
    assert drifts[1] / abs(e0) < 1e-8
    assert 12.0 < drifts[0] / drifts[1] < 20.0


def test_arm_block_is_the_arm_and_pole_when_the_hoop_vanishes(arm: TalosArm) -> None:
    """m_h = 1e-9: the pole block of the reduced dynamics is TalosArm's (crba, nle, aba),
    up to the vanishing hoop's own load (1e-9 kg at up to ~600 m/s^2 here)."""
    model = HoopPoleModel(real_pole_params(SCENARIO.params.with_changes(m_h=1e-9), arm),
                          ArmCarrier(arm))
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, nu = random_state(model, arm, rng)
        tau = rng.normal(size=7) * 5.0
        _, _, T_h, M_p, c_p = model.terms(q, nu)
        q_arm, v_arm = q[5:], nu[2:]
        np.testing.assert_allclose(M_p, pin.crba(arm.model, arm.data, q_arm), atol=1e-8)
        np.testing.assert_allclose(c_p, pin.nonLinearEffects(arm.model, arm.data, q_arm, v_arm),
                                   atol=1e-6)
        assert np.abs(T_h).max() < 1e-8
        np.testing.assert_allclose(model.forward_dynamics(q, nu, tau)[2:],
                                   arm.forward_dynamics(q_arm, v_arm, tau), rtol=1e-6, atol=1e-5)


def test_coupled_motion_is_the_arm_under_the_hoops_wrench(coupled: HoopPoleModel,
                                                          arm: TalosArm) -> None:
    """Newton-Euler on the arm alone: its ABA under the torques and the hoop's wrench on
    the pole (the wrist F/T reading, hoop_wrench_on_pole) gives the coupled model's joint
    accelerations."""
    rng = np.random.default_rng(4)
    for _ in range(10):
        q, nu = random_state(coupled, arm, rng)
        tau = arm.gravity_torque(q[5:]) + rng.normal(size=7)
        nu_dot = coupled.forward_dynamics(q, nu, tau)
        wrench = coupled.hoop_wrench_on_pole(q, nu, nu_dot)
        np.testing.assert_allclose(arm.forward_dynamics(q[5:], nu[2:], tau, wrench), nu_dot[2:],
                                   rtol=1e-9, atol=1e-9)
        force = -coupled.contact_wrench(q, nu, nu_dot).force_world
        np.testing.assert_allclose(wrench[:3], force, atol=1e-12)


def test_carrier_needs_the_mounted_pole_in_the_params(arm: TalosArm) -> None:
    with pytest.raises(ValueError, match=r"params.m_p"):
        HoopPoleModel(SCENARIO.params, ArmCarrier(arm))
    with pytest.raises(ValueError, match=r"params.r_p"):
        HoopPoleModel(real_pole_params(SCENARIO.params, arm).with_changes(r_p=0.03),
                      ArmCarrier(arm))


# ---- the map between the model's pole and the arm ----------------------------------
def test_arm_state_puts_the_pole_at_the_model_coordinates(
        arm: TalosArm, orbit: tuple[np.ndarray, np.ndarray]) -> None:
    q_p, qp_dot = orbit[0][5:], orbit[1][2:]
    q, v = arm_state(arm, q_p, qp_dot)
    pole = arm.pole_state(q, v)
    np.testing.assert_allclose(pole.q_p, q_p, atol=1e-9)
    np.testing.assert_allclose(pole.qp_dot, qp_dot, atol=1e-9)
    np.testing.assert_allclose(pole.residual, 0.0, atol=1e-9)
    np.testing.assert_allclose(pole.residual_dot, 0.0, atol=1e-9)
    with pytest.raises(ValueError, match="not reached"):
        arm_state(arm, np.array([2.0, 0.0, 0.0, 0.0]), np.zeros(4))


def test_joint_limit_violations_name_the_joint(arm: TalosArm) -> None:
    assert joint_limit_violation(arm, arm.q_nominal, np.zeros(7)) is None
    q, v = arm.q_nominal.copy(), np.zeros(7)
    q[6] = arm.lower[6] - 0.01
    v[5] = 1.1 * arm.velocity_limit[5]
    message = joint_limit_violation(arm, q, v)
    assert "arm_left_7_joint at" in message and "arm_left_6_joint at" in message
    assert "rad/s" in message


# ---- the closed loop ---------------------------------------------------------------
def test_short_closed_loop_on_the_arm_from_the_steady_orbit(
        orbit: tuple[np.ndarray, np.ndarray]) -> None:
    result = run_arm_closed_loop(SCENARIO, duration=1.5, start=orbit)
    run, log, arm = result.run, result.log, result.arm
    assert run.stop_reason == "completed"
    np.testing.assert_allclose(run.q[0], orbit[0], atol=1e-9)  # read back by kinematics
    assert np.abs(run.q[:, 2] - SCENARIO.z_od).max() < 2e-3
    assert np.abs(run.nu[:, 0] - SCENARIO.gamma_dot_d).max() < 5e-3
    assert np.abs(run.q[:, 1]).max() < 5e-3  # psi
    usage = result.usage()
    assert usage.peak_velocity_ratio < 1.0 and usage.peak_effort_ratio <= 1.0
    assert usage.limit_margin.min() > 0.0
    assert np.all((log.q >= arm.lower) & (log.q <= arm.upper))
    assert np.abs(run.extra["arm_residual_z"]).max() < 1e-4
    assert np.abs(run.extra["arm_residual_alpha3"]).max() < 5e-3
    assert np.nanmin(run.extra["arm_contact_normal"]) > 0.0
    # saturation is counted consistently (none expected on the default scenario)
    assert result.saturated_steps == int(log.saturated.any(axis=1).sum())
    np.testing.assert_array_equal(result.saturated_joint_steps, log.saturated.sum(axis=0))
    assert log.tau.shape == (300, 7) and log.q.shape == (301, 7)
    assert result.summary()["stop_reason"] == "completed"


def test_first_reading_is_the_wrench_under_the_gravity_torque(
        orbit: tuple[np.ndarray, np.ndarray]) -> None:
    """The F/T reading the first torques use is the hoop's wrench with the arm holding its
    posture (the gravity torque held before the start); the next one is that of the
    first torques."""
    plant, controller = build_arm_loop(SCENARIO)
    step = plant.reset(*orbit)
    assert set(step.diagnostics) == set(DIAGNOSTICS)
    q, nu = plant.state
    gravity = plant.arm.gravity_torque(q[5:])
    expected, normal = hoop_reading(plant.coupled, q, nu, gravity)
    assert step.diagnostics["arm_contact_normal"] == normal > 0.0
    u = controller.step(0.0, step.q, step.nu).u
    plant.advance(u, SCENARIO.control_period)
    log = plant.log()
    np.testing.assert_array_equal(log.wrist_wrench[0], expected)
    q1, nu1 = plant.state
    after, _ = hoop_reading(plant.coupled, q1, nu1, log.tau[0])
    np.testing.assert_array_equal(plant.torque_plant.wrist_wrench, after)
    assert np.linalg.norm(expected[:3]) > 1.0  # the hoop's centripetal load, several N


def test_saturation_is_counted_and_a_joint_limit_stops_the_plant(
        orbit: tuple[np.ndarray, np.ndarray]) -> None:
    """A huge u saturates the unconstrained shaping's torques (counted) and throws the
    wrist past its velocity limit within the period: the step says which joint, and keeps
    the last valid state. (The QP shaping keeps it inside: test_qp_shaping.)"""
    plant, _ = build_arm_loop(SCENARIO, shaping="unconstrained")
    start = plant.reset(*orbit)
    step = plant.advance(np.array([2000.0, 0.0, 0.0, 0.0]), SCENARIO.control_period)
    assert step.violation.startswith("joint limit: arm_left_5_joint at")
    np.testing.assert_allclose(step.q, start.q, atol=1e-12)
    with pytest.raises(RuntimeError, match="stopped"):
        plant.advance(np.zeros(4), SCENARIO.control_period)
    assert step.diagnostics["arm_saturated_joints"] >= 1
    assert step.diagnostics["arm_peak_effort_ratio"] > 1.0
    assert plant.shaping.saturated_steps == 1
    assert np.all(np.abs(plant.log().tau[0]) <= plant.arm.effort_limit)


def test_bad_inputs_are_rejected(orbit: tuple[np.ndarray, np.ndarray]) -> None:
    plant, _ = build_arm_loop(SCENARIO)
    with pytest.raises(RuntimeError, match="reset"):
        plant.advance(np.zeros(4), 0.005)
    q0, nu0 = orbit
    plant.reset(q0, nu0)
    for u, match in ((np.zeros(7), "u must have"), (np.full(4, math.nan), "u contains")):
        with pytest.raises(ValueError, match=match):
            plant.advance(u, 0.005)
    with pytest.raises(ValueError, match="duration"):
        plant.advance(np.zeros(4), 0.0)
    outside = q0.copy()
    outside[2] = 0.5  # past the pole's upper end
    with pytest.raises(ValueError, match="domain"):
        plant.reset(outside, nu0)
    with pytest.raises(ValueError, match="q must have"):
        plant.reset(np.zeros(12), np.zeros(9))
    with pytest.raises(ValueError, match="unknown arm scenario"):
        run_arm_closed_loop("nope", duration=0.1, start=orbit)
    with pytest.raises(ValueError, match="dt"):
        type(plant)(Params.paper(), plant.shaping, dt=0.0)


# ---- the torque-driven plant (hoop_sim's plant: talos_arm) -------------------------------
@pytest.fixture(scope="module")
def arm_start(arm: TalosArm, orbit: tuple[np.ndarray, np.ndarray]
              ) -> tuple[np.ndarray, np.ndarray]:
    """The steady orbit on the arm: the coupled model's state."""
    return coupled_state(arm, HoopPoleModel(SCENARIO.params, "xy_rxry"), *orbit)


def test_torque_plant_saturates_counts_and_stops_at_a_joint_limit(
        arm: TalosArm, arm_start: tuple[np.ndarray, np.ndarray]) -> None:
    plant = ArmTorquePlant(SCENARIO.params, arm)
    start = plant.reset(*arm_start)
    assert set(start.diagnostics) == set(TORQUE_DIAGNOSTICS)
    gravity = arm.gravity_torque(arm_start[0][5:])
    step = plant.advance(gravity, 0.005)  # inside the limits: nothing counted
    assert step.violation is None and plant.saturated_steps == 0
    tau = gravity.copy()
    tau[0] = -3.0 * arm.effort_limit[0]  # the shoulder, far beyond its 44.6 N m
    step = plant.advance(tau, 0.005)
    assert step.violation is None and step.diagnostics["arm_saturated_joints"] == 1.0
    assert plant.applied[0] == -arm.effort_limit[0]  # saturated, not the command
    assert plant.saturated_steps == 1 and plant.saturated_joint_steps.tolist() == [
        1, 0, 0, 0, 0, 0, 0]
    assert plant.peak_effort_ratio == pytest.approx(3.0)
    for _ in range(200):  # held at the limit, the arm speeds up past a limit
        last = plant.state
        step = plant.advance(tau, 0.005)
        if step.violation is not None:
            break
    assert step.violation.startswith("joint limit: arm_left_")
    np.testing.assert_array_equal(step.q, last[0])  # the last state inside
    assert math.isnan(step.diagnostics["arm_contact_normal"])
    assert plant.stopped == step.violation
    with pytest.raises(RuntimeError, match="stopped"):
        plant.advance(gravity, 0.005)
    with pytest.raises(ValueError, match="tau must have"):
        plant.reset(*arm_start)
        plant.advance(np.zeros(4), 0.005)
    q_out = arm_start[0].copy()
    q_out[5 + 6] = arm.upper[6] + 0.01
    with pytest.raises(ValueError, match="arm_left_7_joint"):
        plant.reset(q_out, arm_start[1])


def test_acceleration_is_under_the_torques_the_plant_applies(
        arm: TalosArm, arm_start: tuple[np.ndarray, np.ndarray]) -> None:
    """The contact-loss check's acceleration (model_acceleration) on the torque plant is
    that under the saturated torques plus the joint friction, not under the command."""
    q, nu = arm_start
    tau = arm.gravity_torque(q[5:])
    tau[0] = 3.0 * arm.effort_limit[0]
    saturated = np.clip(tau, -arm.effort_limit, arm.effort_limit)
    friction = JointFriction(damping=0.5, coulomb=0.05)
    for plant_friction, held in ((JointFriction(), saturated),
                                 (friction, saturated + friction.torque(nu[2:]))):
        plant = ArmTorquePlant(SCENARIO.params, arm, friction=plant_friction)
        plant.reset(q, nu)
        nu_dot = model_acceleration(plant, q, nu, tau)
        np.testing.assert_allclose(nu_dot, plant.model.forward_dynamics(q, nu, held),
                                   rtol=1e-12, atol=1e-12)
        assert not np.allclose(nu_dot, plant.model.forward_dynamics(q, nu, tau))


def test_joint_friction_does_the_work_it_should(
        arm: TalosArm, arm_start: tuple[np.ndarray, np.ndarray]) -> None:
    """Under a constant torque tau and joint friction, the energy of arm, pole and hoop
    changes by the work of tau plus that of the friction, integrated along the motion."""
    tau = arm.gravity_torque(arm_start[0][5:])
    for friction in (JointFriction(), JointFriction(damping=0.5, coulomb=0.05)):
        plant = ArmTorquePlant(SCENARIO.params, arm, dt=2.5e-4, friction=friction)
        q, nu = arm_start
        plant.reset(q, nu)
        energy = [plant.model.energy(q, nu)]
        power = [float(nu[2:] @ (tau + friction.torque(nu[2:])))]
        friction_power = [float(nu[2:] @ friction.torque(nu[2:]))]
        for _ in range(20):
            step = plant.advance(tau, 0.001)
            assert step.violation is None
            v = step.nu[2:]
            energy.append(plant.model.energy(step.q, step.nu))
            power.append(float(v @ (tau + friction.torque(v))))
            friction_power.append(float(v @ friction.torque(v)))
        work = float(np.trapezoid(power, dx=0.001))
        dissipated = -float(np.trapezoid(friction_power, dx=0.001))
        change = energy[-1] - energy[0]
        if friction.active:
            assert dissipated > 1e-3
            assert abs(change - work) < 0.02 * dissipated
        else:
            assert dissipated == 0.0
            assert abs(change - work) < 1e-4 * abs(work) + 1e-7


def test_wrench_noise_is_seeded_and_of_the_given_size(
        arm: TalosArm, arm_start: tuple[np.ndarray, np.ndarray]) -> None:
    sigma = (0.5, 0.05)
    readings = {}
    for seed in (1, 1, 2):
        plant = ArmTorquePlant(SCENARIO.params, arm, wrench_noise=sigma, seed=seed)
        plant.reset(*arm_start)
        noise = [plant.wrist_wrench - plant.hoop_wrench]
        tau = arm.gravity_torque(arm_start[0][5:])
        for _ in range(60):
            plant.advance(tau, 0.001)
            noise.append(plant.wrist_wrench - plant.hoop_wrench)
        readings.setdefault(seed, []).append(np.array(noise))
    np.testing.assert_array_equal(readings[1][0], readings[1][1])
    assert not np.allclose(readings[1][0], readings[2][0])
    noise = np.concatenate([readings[1][0], readings[2][0]])
    assert noise[:, :3].std() == pytest.approx(sigma[0], rel=0.15)
    assert noise[:, 3:].std() == pytest.approx(sigma[1], rel=0.15)
    exact = ArmTorquePlant(SCENARIO.params, arm)
    exact.reset(*arm_start)
    np.testing.assert_array_equal(exact.wrist_wrench, exact.hoop_wrench)
    with pytest.raises(ValueError, match="wrench_noise"):
        ArmTorquePlant(SCENARIO.params, arm, wrench_noise=(-1.0, 0.0))
    with pytest.raises(ValueError, match="friction"):
        JointFriction(damping=-0.1)


def test_offline_arm_plant_is_the_shaping_on_the_torque_plant(
        arm: TalosArm, orbit: tuple[np.ndarray, np.ndarray]) -> None:
    """ArmPlant = the inertia shaping (fed the torque plant's reading) driving an
    ArmTorquePlant: stepping the two parts by hand gives the same states, bit for bit."""
    plant, controller = build_arm_loop(SCENARIO)
    setup = ArmSetup(SCENARIO)
    shaping = setup.make_shaping(setup.make_arm())
    torque = ArmTorquePlant(SCENARIO.params, shaping.arm, dt=plant.dt)
    step = plant.reset(*orbit)
    torque.reset(*coupled_state(shaping.arm, plant.model, *orbit))
    for k in range(20):
        u = controller.step(k * 0.005, step.q, step.nu).u
        q, nu = torque.state
        tau = shaping.step(q[5:], nu[2:], u, torque.wrist_wrench).tau
        torque.advance(tau, 0.005)
        step = plant.advance(u, 0.005)
        np.testing.assert_array_equal(plant.state[0], torque.state[0])
        np.testing.assert_array_equal(plant.state[1], torque.state[1])
        q_model, nu_model, _ = model_state(shaping.arm, *torque.state)
        np.testing.assert_array_equal(step.q, q_model)
        np.testing.assert_array_equal(step.nu, nu_model)
