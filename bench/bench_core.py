"""Benchmarks of the ROS-free core: model evaluation, passive simulation, the periodic
Riccati design and one controller step. The 30 s offline scenario and the cost of each
piece of its ticks: bench/bench_offline.py; the convergence study behind the plant's RK4
step: bench/reproduction.py (docs/reproduction.md).

Run: .venv/bin/python bench/bench_core.py
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np

from hoop_core import HoopPoleModel, Params
from hoop_core.arm.plant import ArmCarrier, real_pole_params
from hoop_core.arm.talos import PoleMount, TalosArm, grasp_offset
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.integrate import simulate_passive
from hoop_core.scenario import initial_state


def batch_times_us(fn: Callable[[], object], number: int, repeat: int) -> list[float]:
    """The mean wall time per call of fn() [microseconds] in each of `repeat` batches of
    `number` calls (the benchmarks' timer: bench_core, arm_closed_loop, bench_sim_messages)."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - start) / number * 1e6)
    return times


def median_us(fn: Callable[[], object], repeat: int = 7, number: int = 2000) -> float:
    """Median over `repeat` batches of the mean time per call [microseconds]."""
    return statistics.median(batch_times_us(fn, number, repeat))


def main() -> None:
    argparse.ArgumentParser(description=__doc__).parse_args()
    params = Params.paper()
    model = HoopPoleModel(params, "xy_rxry")
    rng = np.random.default_rng(0)
    q = np.concatenate([[0.3, 0.05, 0.1, 1.0, -0.05], rng.normal(size=4) * 0.1])
    nu = np.concatenate([[1.0, 0.1], rng.normal(size=4) * 0.1])
    u = rng.normal(size=4)

    print("== model (xy_rxry)")
    fd = median_us(lambda: model.forward_dynamics(q, nu, u))
    print(f"forward_dynamics (Pinocchio): {fd:7.1f} us median")
    print(f"terms (Pinocchio):            {median_us(lambda: model.terms(q, nu)):7.1f} us median")
    arm = TalosArm(PoleMount(com_above_grasp=grasp_offset("near_top")))
    arm_model = HoopPoleModel(real_pole_params(params, arm), ArmCarrier(arm))
    q_arm = np.concatenate([q[:5], arm.q_nominal])
    nu_arm = np.concatenate([nu[:2], rng.normal(size=7) * 0.1])
    tau = arm.gravity_torque(arm.q_nominal)
    print(f"forward_dynamics (talos_left_arm carrier, 12 joints): "
          f"{median_us(lambda: arm_model.forward_dynamics(q_arm, nu_arm, tau)):7.1f} us median")
    from hoop_core.symbolic_model import SymbolicHoopPoleModel

    start = time.perf_counter()
    oracle = SymbolicHoopPoleModel(params, "xy_rxry")
    oracle.forward_dynamics(q, nu, u)
    print(f"sympy route: derivation {time.perf_counter() - start:.1f} s, forward_dynamics "
          f"{median_us(lambda: oracle.forward_dynamics(q, nu, u), number=300):7.1f} us median")
    q0, nu0 = initial_state(model)
    start = time.perf_counter()
    run = simulate_passive(model, q0, nu0, duration=30.0, dt=1e-3)
    print(f"passive 30 s at 1 kHz RK4: {time.perf_counter() - start:.2f} s wall "
          f"(stopped: {run.stop_reason}, simulated {run.t[-1]:.2f} s)")

    print("== controller")
    gamma_dot_d = paper_gamma_dot_d(params.r_p, params.l_h)
    start = time.perf_counter()
    controller = HoopController(model, ControllerConfig.preset("default", gamma_dot_d))
    design = time.perf_counter() - start
    solution = controller.stabilizer.solution
    print(f"linearization + periodic Riccati (newton, {solution.iterations} it): {design:.3f} s; "
          f"closed-loop |multiplier| max {abs(solution.closed_loop_multipliers[0]):.3f}, "
          f"open-loop {abs(solution.open_loop_multipliers[0]):.1f}")
    print(f"controller step: {median_us(lambda: controller.step(0.1, q, nu)):7.1f} us median")


if __name__ == "__main__":
    main()
