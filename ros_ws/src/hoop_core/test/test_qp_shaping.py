"""The arm's torques from a constrained problem (issue #14, hoop_core.arm.qp_shaping): the
QP respects every bound it is given, answers an infeasible demand with the nearest
feasible motion, equals the unconstrained shaping when no bound is active, reports what
was applied (anti-wind-up), and closes the loop on the arm."""

from __future__ import annotations

import logging

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.optimize import lsq_linear

from hoop_core.arm.arm_mode import ArmModeController, ArmSetup
from hoop_core.arm.closed_loop import run_arm_closed_loop
from hoop_core.arm.feasibility import ARM_SCENARIOS, DEFAULT_ARM_SCENARIO, steady_orbit_state
from hoop_core.arm.inertia_shaping import ApparentBody, InertiaShapingController
from hoop_core.arm.qp_shaping import (
    BOUND_KINDS,
    JointBox,
    QPSettings,
    QPShapingController,
    viability_upper,
)
from hoop_core.arm.talos import MODEL_INDEX, TalosArm
from hoop_core.integrate import COMPLETED

SCENARIO = ARM_SCENARIOS[DEFAULT_ARM_SCENARIO]
SETUP = ArmSetup(SCENARIO)
BODY = ApparentBody.from_params(SCENARIO.params)
T = SCENARIO.control_period
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
# For ticks at unrelated states (not a plant's sequence): no disturbance measured or fed
INDEPENDENT_SETTINGS = {"velocity_feedforward": 0.0, "acceleration_feedback": 0.0}
INDEPENDENT = QPSettings(**INDEPENDENT_SETTINGS)
unit = st.floats(0.0, 1.0, allow_nan=False)
signed = st.floats(-1.0, 1.0, allow_nan=False)


@pytest.fixture(scope="module")
def arm() -> TalosArm:
    return SETUP.make_arm()


def qp_controller(arm: TalosArm, **settings: float) -> QPShapingController:
    """The QP shaping on the measured state (no lookahead: the terms' state is the
    state the bounds are for)."""
    return QPShapingController(arm, BODY, control_period=T, settings=QPSettings(**settings))


def joint_torque(arm: TalosArm, q: np.ndarray, v: np.ndarray, qdd: np.ndarray,
                 wrench: np.ndarray) -> np.ndarray:
    """The torque of qdd by Pinocchio's RNEA, independently of the controller's terms."""
    data = arm.model.createData()
    J = pin.computeFrameJacobian(arm.model, data, q, arm.pole_frame, _LWA)
    return pin.rnea(arm.model, data, q, v, qdd) - J.T @ wrench


def viable(controller: QPShapingController, q: np.ndarray, v: np.ndarray) -> bool:
    """(q, v) can stop before either position bound decelerating at D (and is inside)."""
    D, upper, lower = controller.deceleration, controller.upper_bound, controller.lower_bound
    up, down = np.maximum(v, 0.0), np.maximum(-v, 0.0)
    return bool(((q < upper) & (q > lower) & (up * up < 2.0 * D * (upper - q))
                 & (down * down < 2.0 * D * (q - lower))).all())


def random_state(arm: TalosArm, q_frac: np.ndarray, v_frac: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """q anywhere between the position limits (1 cm inside), v up to 0.9 of its limits."""
    q = arm.lower + 0.01 + q_frac * (arm.upper - arm.lower - 0.02)
    return q, 0.9 * v_frac * arm.velocity_limit


def random_demand(u_frac: np.ndarray, w_frac: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """u up to 300 N (x, y) and 30 N m (tilts, the orbit's are 90 N and 11 N m); a hoop
    wrench up to 20 N and 5 N m."""
    return (u_frac * np.array([300.0, 300.0, 30.0, 30.0]),
            w_frac * np.array([20.0, 20.0, 20.0, 5.0, 5.0, 5.0]))


# ---- the bounds ------------------------------------------------------------------------


def test_viability_bound_is_the_largest_acceleration_that_can_still_stop() -> None:
    D, q_max = np.array([20.0]), np.array([1.0])
    def stops(q: float, v: float, acc: float) -> bool:
        """After one period at acc, braking at D = 20 stops the joint before q_max = 1."""
        q1, v1 = q + T * v + 0.5 * T * T * acc, v + T * acc
        return q1 <= 1.0 + 1e-12 and (v1 <= 0.0 or v1 * v1 <= 2.0 * 20.0 * (1.0 - q1) + 1e-9)

    for q, v in ((0.9, 1.0), (0.99, 0.3), (0.5, -2.0), (0.95, 0.0)):
        a = viability_upper(np.array([q]), np.array([v]), q_max, D, T)[0]
        assert stops(q, v, a) and not stops(q, v, a + 1e-3)


def test_box_puts_the_velocity_limits_over_the_period(arm: TalosArm) -> None:
    controller = qp_controller(arm)
    q, v = arm.q_nominal, 0.5 * arm.velocity_limit
    box = controller.box(q, v)
    np.testing.assert_allclose(box.upper, (0.97 * arm.velocity_limit - v) / T)
    np.testing.assert_allclose(box.lower, (-0.97 * arm.velocity_limit - v) / T)
    assert not (box.upper_is_position.any() or box.lower_is_position.any())


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(arrays(float, 7, elements=unit), arrays(float, 7, elements=signed),
       arrays(float, 4, elements=signed), arrays(float, 6, elements=signed))
def test_qp_respects_every_bound_it_is_given(arm: TalosArm, q_frac: np.ndarray,
                                             v_frac: np.ndarray, u_frac: np.ndarray,
                                             w_frac: np.ndarray) -> None:
    controller = qp_controller(arm)
    q, v = random_state(arm, q_frac, v_frac)
    assume(viable(controller, q, v))
    u, wrench = random_demand(u_frac, w_frac)
    out = controller.step(q, v, u, wrench)
    qdd = controller.shaping.qdd_applied
    if controller.bound_step_counts["infeasible"]:
        # the torques cannot brake the joints hard enough: no motion meets every bound.
        # ProxQP's closest feasible point still keeps the hard effort rows and the box
        # as near as it can; the property is about feasible ticks, counted separately.
        assume(False)
    # effort (the torque by RNEA, not the controller's M qdd + h): inside the limits
    tau = joint_torque(arm, q, v, qdd, wrench)
    np.testing.assert_array_less(np.abs(tau), arm.effort_limit * (1.0 + 1e-7) + 1e-9)
    np.testing.assert_allclose(out.tau, tau, atol=1e-6 * arm.effort_limit.max())
    # the box it was given, and what the box means for the next state
    box = controller.box(q, v)
    np.testing.assert_array_less(box.lower - 1e-7 * (1.0 + np.abs(box.lower)), qdd)
    np.testing.assert_array_less(qdd, box.upper + 1e-7 * (1.0 + np.abs(box.upper)))
    v1 = v + T * qdd
    q1 = q + T * v + 0.5 * T * T * qdd
    np.testing.assert_array_less(np.abs(v1), controller.velocity_bound + 1e-8)
    np.testing.assert_array_less(q1, controller.upper_bound + 1e-10)
    np.testing.assert_array_less(controller.lower_bound - 1e-10, q1)
    D = controller.deceleration
    up, down = np.maximum(v1, 0.0), np.maximum(-v1, 0.0)
    np.testing.assert_array_less(up * up, 2.0 * D * (controller.upper_bound - q1) + 1e-7)
    np.testing.assert_array_less(down * down, 2.0 * D * (q1 - controller.lower_bound) + 1e-7)


def test_box_is_shifted_by_the_measured_disturbance(arm: TalosArm) -> None:
    controller = qp_controller(arm)
    q, v = arm.q_nominal, 0.5 * arm.velocity_limit
    d = np.linspace(-20.0, 20.0, 7)  # [rad/s^2]
    plain, shifted = controller.box(q, v), controller.box(q, v, d)
    np.testing.assert_allclose(shifted.upper, plain.upper - d)
    np.testing.assert_allclose(shifted.lower, plain.lower - d)
    # the step measures it: the velocity reached minus the one the last qdd predicts
    controller.step(q, v, np.zeros(4), np.zeros(6))
    qdd = controller.shaping.qdd_applied.copy()
    v_next = v + T * qdd + T * d
    controller.step(q + T * v, v_next, np.zeros(4), np.zeros(6))
    np.testing.assert_allclose(controller.disturbance, d, atol=1e-9)
    controller.reset()
    assert not controller.disturbance.any()


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(arrays(float, 7, elements=unit), arrays(float, 7, elements=signed),
       arrays(float, 7, elements=signed), arrays(float, 4, elements=signed),
       arrays(float, 6, elements=signed))
def test_qp_bounds_the_realized_velocity_under_a_measured_disturbance(
        arm: TalosArm, q_frac: np.ndarray, v_frac: np.ndarray, d_frac: np.ndarray,
        u_frac: np.ndarray, w_frac: np.ndarray) -> None:
    """A plant that adds the same acceleration error d (up to 30 rad/s^2, the velocity kept
    within 0.95 of its bound) in two successive periods: on the second, the QP's qdd plus d
    keeps the velocity inside its bound at the period's end (the box on the realized
    acceleration), and the torques inside theirs."""
    controller = qp_controller(arm)
    q, v = random_state(arm, q_frac, v_frac)
    assume(viable(controller, q, v))
    u, wrench = random_demand(u_frac, w_frac)
    controller.step(q, v, np.zeros(4), wrench)
    qdd0 = controller.shaping.qdd_applied
    bound = 0.95 * controller.velocity_bound
    v1 = np.clip(v + T * (qdd0 + 30.0 * d_frac), -bound, bound)
    d = (v1 - v) / T - qdd0
    q1 = q + T * v + 0.5 * T * T * (qdd0 + d)
    assume(viable(controller, q1, v1))
    out = controller.step(q1, v1, u, wrench)
    np.testing.assert_allclose(controller.disturbance, d, atol=1e-6)
    assume(not controller.bound_step_counts["infeasible"])  # feasible ticks (as above)
    qdd = controller.shaping.qdd_applied
    np.testing.assert_array_less(np.abs(v1 + T * (qdd + d)), controller.velocity_bound + 1e-7)
    np.testing.assert_array_less(np.abs(out.tau), arm.effort_limit * (1.0 + 1e-7) + 1e-9)


def test_crossed_bounds_are_resolved_for_the_position_and_counted(arm: TalosArm) -> None:
    controller = qp_controller(arm)
    q, v = arm.q_nominal.copy(), np.zeros(7)
    q[6] = controller.upper_bound[6] + 0.002  # past the bound (not the limit), moving on
    v[6] = 0.99 * arm.velocity_limit[6]  # above the velocity bound (0.97 of the limit)
    box = controller.box(q, v)
    assert box.upper_is_position[6] and box.upper[6] < (-controller.velocity_bound[6] - v[6]) / T
    assert box.conflict[6] and box.lower[6] == box.upper[6]
    controller.step(q, v, np.zeros(4), np.zeros(6))
    assert controller.bound_step_counts["conflict"] == 1
    assert controller.bound_joint_steps["conflict"][6] == 1


def test_task_rows_map_joint_accelerations_to_the_coordinate_accelerations(
        arm: TalosArm) -> None:
    # Js qdd + (the terms' s_dd* - Js qdd*) is s_dd of talos.pole_acceleration
    controller = qp_controller(arm)
    rng = np.random.default_rng(11)
    q, v = arm.q_nominal + 0.2 * rng.standard_normal(7), 0.5 * rng.standard_normal(7)
    terms = controller.shaping.terms(q, v, np.array([5.0, -3.0, 0.4, 0.2]), np.zeros(6))
    Js, weights = controller.task_matrices(terms)
    qdd = 5.0 * rng.standard_normal(7)
    np.testing.assert_allclose(terms.s_dd + Js @ (qdd - terms.qdd),
                               arm.pole_acceleration(q, v, qdd), atol=1e-9)
    np.testing.assert_allclose(weights[[0, 1, 3, 4]],
                               np.diag(BODY.mass_matrix(terms.pole.q_p)))


# ---- the nearest feasible motion -------------------------------------------------------


def kkt_residual(controller: QPShapingController, q: np.ndarray, v: np.ndarray,
                 u: np.ndarray, wrench: np.ndarray) -> float | None:
    """Solve the tick's QP and check its optimality conditions with numpy: stationarity
    H (qdd - qdd*) + M z_tau + z_box = 0, each multiplier signed by its side and zero off
    its bound. Returns the relative stationarity residual (None if the bounds admit no
    motion: the arm cannot hold itself there, say)."""
    terms = controller.shaping.terms(q, v, u, wrench)
    box = controller.box(q, v)
    solution = controller.solve_qp(terms, box)
    if solution.infeasible:
        return None
    n = 7
    z_tau, z_box = solution.multipliers[:n], solution.multipliers[n:]
    H = controller.hessian(terms)
    gradient = H @ (solution.qdd - terms.qdd)
    stationarity = gradient + terms.M @ z_tau + z_box
    tau = terms.M @ solution.qdd + terms.nle - terms.J.T @ terms.wrench
    limit = arm_limit = controller.arm.effort_limit
    scale = np.abs(H @ terms.qdd).max() + 1.0  # the cost's gradient at qdd = 0
    for z, value, low, high in ((z_tau, tau, -limit, arm_limit),
                                (z_box, solution.qdd, box.lower, box.upper)):
        slack = 1e-6 * (1.0 + np.abs(value))
        assert (z[z > 1e-9 * scale] > 0).all()
        np.testing.assert_array_less(high[z > 1e-6 * scale] - slack[z > 1e-6 * scale],
                                     value[z > 1e-6 * scale])  # upper side: at its bound
        np.testing.assert_array_less(value[z < -1e-6 * scale],
                                     low[z < -1e-6 * scale] + slack[z < -1e-6 * scale])
    return float(np.abs(stationarity).max() / scale)


@settings(max_examples=60, deadline=None)
@given(arrays(float, 7, elements=unit), arrays(float, 7, elements=signed),
       arrays(float, 4, elements=signed), st.floats(3.0, 30.0))
def test_infeasible_demand_gets_the_optimum_of_the_constrained_task(
        arm: TalosArm, q_frac: np.ndarray, v_frac: np.ndarray, u_frac: np.ndarray,
        scale: float) -> None:
    # demands up to 30 times the orbit's: the optimality conditions (sufficient for a
    # strictly convex QP) hold at ProxQP's answer
    controller = qp_controller(arm)
    q, v = random_state(arm, q_frac, v_frac)
    assume(viable(controller, q, v))
    u = scale * u_frac * np.array([90.0, 90.0, 11.0, 11.0])
    residual = kkt_residual(controller, q, v, u, np.zeros(6))
    assume(residual is not None)
    assert residual < 1e-5


OPEN_BOX = JointBox(np.full(7, -1e6), np.full(7, 1e6), *(np.zeros(7, dtype=bool),) * 3)


@pytest.mark.parametrize("factor", [3.0, 10.0, 30.0])
def test_effort_bound_demand_matches_an_independent_bounded_least_squares(
        arm: TalosArm, factor: float) -> None:
    # With the box open only the effort rows bind; in the torques the QP is a bounded
    # least squares, min |L M^-1 (tau - h + J^T w) - L qdd*|^2 s.t. |tau| <= tau_max with
    # H = L^T L, which scipy's lsq_linear solves by another method.
    controller = qp_controller(arm)
    rng = np.random.default_rng(int(factor))
    q, v = arm.q_nominal + 0.05 * rng.standard_normal(7), 0.3 * rng.standard_normal(7)
    u = factor * np.array([90.0, -80.0, 11.0, -9.0])
    wrench = np.array([3.0, -2.0, 1.0, 0.3, -0.2, 0.1])
    terms = controller.shaping.terms(q, v, u, wrench)
    solution = controller.solve_qp(terms, OPEN_BOX)
    assert solution.effort.any() and not solution.infeasible
    offset = terms.nle - terms.J.T @ wrench
    tau = terms.M @ solution.qdd + offset
    L = np.linalg.cholesky(controller.hessian(terms)).T
    reference = lsq_linear(L @ terms.M_inv, L @ (terms.qdd + terms.M_inv @ offset),
                           bounds=(-arm.effort_limit, arm.effort_limit), tol=1e-14,
                           lsmr_tol="auto", max_iter=1000)
    assert reference.success
    np.testing.assert_allclose(tau, reference.x, atol=1e-5 * arm.effort_limit.max())
    np.testing.assert_array_equal(solution.effort,
                                  np.abs(reference.x) > arm.effort_limit * (1.0 - 1e-6))


# ---- no bound active: the unconstrained shaping ---------------------------------------


def test_without_active_bounds_it_is_the_unconstrained_shaping(arm: TalosArm) -> None:
    rng = np.random.default_rng(3)
    # independent states, not a plant's sequence: no period's error to measure
    qp = QPShapingController(arm, BODY, lookahead=0.5 * T, control_period=T,
                             settings=INDEPENDENT)
    plain = InertiaShapingController(arm, BODY, lookahead=0.5 * T)
    for _ in range(20):
        q, v = arm.q_nominal + 0.02 * rng.standard_normal(7), 0.1 * rng.standard_normal(7)
        q[6] += 0.15  # off arm_left_7's limit (0.1 rad from the nominal posture)
        u = rng.uniform(-1.0, 1.0, 4) * np.array([20.0, 20.0, 2.0, 2.0])
        wrench = rng.uniform(-1.0, 1.0, 6) * np.array([3.0, 3.0, 3.0, 0.5, 0.5, 0.5])
        a, b = qp.step(q, v, u, wrench), plain.step(q, v, u, wrench)
        for name in ("tau", "tau_command", "qp_dd_des", "qp_dd_applied", "u_applied"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        np.testing.assert_array_equal(a.u_applied, u)
        # the QP itself, solved anyway on the open box: the same motion
        terms = qp.shaping.terms(q, v, u, wrench)
        solution = qp.solve_qp(terms, OPEN_BOX)
        # to ProxQP's accuracy: eps_abs 1e-9 on the residuals, over the null space's
        # curvature eps M (about 3e-5), so 1e-4 rad/s^2 (1e-5 N m of torque) in qdd; the
        # task itself to 1e-8
        np.testing.assert_allclose(solution.qdd, terms.qdd, rtol=0.0, atol=1e-4)
        assert solution.task_error < 1e-8
        assert not (solution.effort.any() or solution.lower.any() or solution.upper.any())
    assert qp.steps == 20 and not any(qp.bound_steps().values())
    assert plain.saturated_steps == 0


# ---- anti-wind-up: what was applied ----------------------------------------------------


@pytest.mark.parametrize("kind", ["qp", "unconstrained"])
def test_u_applied_is_what_the_realized_acceleration_corresponds_to(
        arm: TalosArm, kind: str) -> None:
    rng = np.random.default_rng(5)
    controller = (qp_controller(arm, **INDEPENDENT_SETTINGS) if kind == "qp"
                  else InertiaShapingController(arm, BODY))
    q, v = arm.q_nominal + 0.05 * rng.standard_normal(7), 0.2 * rng.standard_normal(7)
    wrench = np.array([2.0, -4.0, 6.0, 0.5, -0.4, 0.2])
    small = np.array([20.0, -15.0, 2.0, -1.5])
    out = controller.step(q, v, small, wrench)
    np.testing.assert_array_equal(out.u_applied, small)  # feasible: exactly u
    huge = 30.0 * np.array([90.0, -90.0, 11.0, 11.0])
    out = controller.step(q, v, huge, wrench)
    assert out.saturated.any()
    # the plant's answer to the torques: ABA, then the pole's acceleration
    a = arm.forward_dynamics(q, v, out.tau, wrench)
    qp_dd = arm.pole_acceleration(q, v, a)[MODEL_INDEX]
    np.testing.assert_allclose(out.qp_dd_applied, qp_dd, rtol=1e-6, atol=1e-6)
    pole = arm.pole_state(q, v)
    expected = BODY.force(pole.q_p, pole.qp_dot, qp_dd, wrench)
    np.testing.assert_allclose(out.u_applied, expected, rtol=1e-6, atol=1e-4)
    assert np.abs(out.u_applied - huge).max() > 0.1 * np.abs(huge).max()
    # and it reproduces the realized acceleration through the apparent body
    np.testing.assert_allclose(BODY.acceleration(pole.q_p, pole.qp_dot, out.u_applied, wrench),
                               qp_dd, rtol=1e-6, atol=1e-6)


@settings(max_examples=100, deadline=None)
@given(arrays(float, 4, elements=signed), arrays(float, 4, elements=signed),
       arrays(float, 4, elements=signed), arrays(float, 6, elements=signed))
def test_apparent_force_inverts_the_apparent_acceleration(
        q_frac: np.ndarray, rate_frac: np.ndarray, u_frac: np.ndarray, w_frac: np.ndarray
        ) -> None:
    q_p, qp_dot = 0.3 * q_frac, 2.0 * rate_frac
    u, wrench = random_demand(u_frac, w_frac)
    qp_dd = BODY.acceleration(q_p, qp_dot, u, wrench)
    np.testing.assert_allclose(BODY.force(q_p, qp_dot, qp_dd, wrench), u, rtol=1e-12,
                               atol=1e-9)


# ---- counting, settings, the setup -----------------------------------------------------


def test_active_bounds_are_counted_by_kind_and_logged_once(
        arm: TalosArm, caplog: pytest.LogCaptureFixture) -> None:
    controller = qp_controller(arm, **INDEPENDENT_SETTINGS)  # the same state twice
    q, v = arm.q_nominal, 0.9 * arm.velocity_limit * np.array([0, 0, 0, 0, 0, 1.0, 0])
    with caplog.at_level(logging.WARNING, logger="hoop_core.arm.qp_shaping"):
        for _ in range(2):
            controller.step(q, v, 20.0 * np.array([90.0, 90.0, 11.0, 11.0]), np.zeros(6))
    counts = controller.bound_steps()
    assert set(counts) == set(BOUND_KINDS)
    assert counts["effort"] == 2 and counts["velocity"] == 2 and counts["task"] == 2
    assert controller.saturated_steps == 2
    np.testing.assert_array_equal(controller.saturated_joint_steps,
                                  controller.bound_joint_steps["effort"])
    assert controller.bound_joint_steps["velocity"].max() == 2
    assert controller.peak_effort_ratio > 1.0 and controller.peak_task_error > 0.1
    assert controller.qp_solves == 2 and controller.qp_iterations > 0
    report = controller.saturation_report()
    assert "effort 2 (" in report and "velocity 2 (" in report and "of 2 steps" in report
    firsts = [r.message for r in caplog.records if "first tick" in r.message]
    assert len(firsts) == len({m.split(" with ")[1].split(" active")[0] for m in firsts}) >= 3
    controller.reset()
    assert not any(controller.bound_steps().values()) and controller.qp_solves == 0


def test_bad_input_and_settings_are_rejected(arm: TalosArm) -> None:
    controller = qp_controller(arm)
    with pytest.raises(ValueError, match="u"):
        controller.step(arm.q_nominal, np.zeros(7), np.zeros(3), np.zeros(6))
    with pytest.raises(ValueError, match="q"):
        controller.step(np.full(7, np.nan), np.zeros(7), np.zeros(4), np.zeros(6))
    assert controller.steps == 0
    with pytest.raises(ValueError, match="velocity_margin"):
        QPSettings(velocity_margin=1.0)
    with pytest.raises(ValueError, match="null_space_weight"):
        QPSettings(null_space_weight=0.0)
    with pytest.raises(ValueError, match="control_period"):
        QPShapingController(arm, BODY, control_period=0.0)
    with pytest.raises(ValueError, match="deceleration"):
        QPShapingController(arm, BODY, deceleration=np.zeros(7))
    with pytest.raises(ValueError, match="unknown shaping"):
        ArmSetup(SCENARIO, shaping="magic")


def test_arm_mode_reports_the_qp_bounds() -> None:
    controller = ArmModeController(ArmSetup(SCENARIO, shaping="qp"))
    arm = controller.arm
    assert isinstance(controller.shaping, QPShapingController)
    assert controller.shaping.lookahead == pytest.approx(0.5 * T)
    controller.pole_state(arm.q_nominal, np.zeros(7))
    out = controller.torques(arm.q_nominal, np.zeros(7), 30.0 * np.array([90, 90, 11, 11.0]),
                             np.zeros(6))
    assert out.saturated.any()
    values = controller.diagnostic_values()
    assert values["arm_bound_steps effort"] == 1 and "QP shaping" in values["arm_saturation"]
    assert any("torque saturated" in e for e in controller.events())


# ---- the closed loop -------------------------------------------------------------------


@pytest.fixture(scope="module")
def orbit() -> tuple[np.ndarray, np.ndarray]:
    return steady_orbit_state(SCENARIO)


def test_orbit_closed_loop_with_the_qp_is_the_unconstrained_one(
        orbit: tuple[np.ndarray, np.ndarray]) -> None:
    """On the orbit no bound binds: the QP's torques are §2's but for the disturbance
    observer's compensation M c (`acceleration_feedback`; the first tick exactly §2's),
    which keeps the run within a fraction of a millimetre of §2's."""
    qp = run_arm_closed_loop(SCENARIO, duration=1.0, start=orbit, shaping="qp")
    plain = run_arm_closed_loop(SCENARIO, duration=1.0, start=orbit, shaping="unconstrained")
    assert qp.run.stop_reason == COMPLETED
    assert not any(qp.bound_steps.values()) and "QP shaping" in qp.saturation
    np.testing.assert_array_equal(qp.log.tau[0], plain.log.tau[0])
    assert not np.array_equal(qp.log.tau, plain.log.tau)  # the observer acts
    np.testing.assert_allclose(qp.run.q[:, 2], plain.run.q[:, 2], atol=2e-4)  # z_o [m]
    np.testing.assert_allclose(qp.run.q[:, 5:], plain.run.q[:, 5:], atol=2e-3)  # the pole


def test_a_fast_hoop_is_kept_inside_the_limits_by_the_qp(
        orbit: tuple[np.ndarray, np.ndarray]) -> None:
    # gamma_dot 5 % fast: the unconstrained shaping asks 2x the torque limits and drives
    # a wrist joint past its velocity limit at once; the QP keeps every joint inside
    q, nu = orbit[0].copy(), orbit[1].copy()
    nu[0] *= 1.05
    plain = run_arm_closed_loop(SCENARIO, duration=1.0, start=(q, nu),
                                shaping="unconstrained")
    assert plain.run.stop_reason.startswith("plant: joint limit")
    qp = run_arm_closed_loop(SCENARIO, duration=1.0, start=(q, nu))  # the default
    assert qp.run.stop_reason == COMPLETED
    usage = qp.usage()
    assert usage.peak_velocity_ratio < 1.0 and usage.peak_effort_ratio <= 1.0 + 1e-9
    assert (usage.limit_margin > 0.0).all() and qp.saturated_steps > 0
