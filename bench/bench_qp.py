"""Timing of the arm's QP shaping (issue #14, hoop_core.arm.qp_shaping): the ProxQP solve
per control tick and the whole shaping step, and the offline arm loop's real-time factor.

1. Records the shaping's inputs (q, v, u, wrench) at every tick of offline arm loops
   with the QP shaping (`run_arm_closed_loop(..., shaping="qp")`): from the steady orbit
   (no bound binds) and from a start off it (the hoop 1 cm high: bounds bind in most
   ticks of the first seconds).
2. Replays them through a fresh `QPShapingController` (the ticks in order, so ProxQP's
   warm start sees the sequence the loop gave it): per tick the wall time of
   `QPShapingController.solve_qp` (ProxQP's update and solve, warm-started; forced on
   every tick, also where the unconstrained answer is feasible and `step` would not
   solve), of `step` (the terms, the bounds, the QP only where needed) and, for
   comparison, of `InertiaShapingController.step`.
3. Times `run_arm_closed_loop` on the orbit with each shaping, interleaved.

Prints the medians and 99th percentiles [us] and `uptime` (the machine is shared).

Run: .venv/bin/python bench/bench_qp.py [--duration 2] [--loop 5] [--repeat 2]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from hoop_core.arm.arm_mode import ArmSetup
from hoop_core.arm.closed_loop import run_arm_closed_loop
from hoop_core.arm.feasibility import ARM_SCENARIOS, DEFAULT_ARM_SCENARIO, steady_orbit_state
from hoop_core.arm.inertia_shaping import InertiaShapingController
from hoop_core.arm.qp_shaping import QPShapingController

SCENARIO = ARM_SCENARIOS[DEFAULT_ARM_SCENARIO]


class Recorder:
    """A shaping controller that records its inputs (the loop's plant calls `step`)."""

    def __init__(self, shaping: QPShapingController) -> None:
        self.inner = shaping
        self.inputs: list[tuple[np.ndarray, ...]] = []

    def __getattr__(self, name: str) -> object:
        return getattr(self.inner, name)

    def step(self, q: np.ndarray, v: np.ndarray, u: np.ndarray, wrench: np.ndarray) -> object:
        self.inputs.append((q.copy(), v.copy(), u.copy(), wrench.copy()))
        return self.inner.step(q, v, u, wrench)


def record(start: tuple[np.ndarray, np.ndarray], duration: float) -> list[tuple]:
    """The shaping inputs of every tick of a QP-shaping arm loop from `start`."""
    recorders: list[Recorder] = []
    original = ArmSetup.make_shaping

    def make_shaping(setup: ArmSetup, arm: object) -> Recorder:
        recorders.append(Recorder(original(setup, arm)))
        return recorders[-1]

    ArmSetup.make_shaping = make_shaping  # type: ignore[method-assign]
    try:
        run = run_arm_closed_loop(SCENARIO, duration, start, shaping="qp")
    finally:
        ArmSetup.make_shaping = original  # type: ignore[method-assign]
    print(f"  recorded {len(recorders[0].inputs)} ticks ({run.run.stop_reason}); "
          f"{run.saturation}")
    return recorders[0].inputs


def percentiles(samples: list[float]) -> str:
    us = 1e6 * np.array(samples)
    return (f"median {np.median(us):6.1f} us, p99 {np.percentile(us, 99):6.1f} us "
            f"(n = {us.size})")


def replay(inputs: list[tuple]) -> None:
    """Time solve_qp (forced), QP step and the unconstrained step along the inputs."""
    setup = ArmSetup(SCENARIO, shaping="qp")
    arm = setup.make_arm()
    qp = setup.make_shaping(arm)
    plain = ArmSetup(SCENARIO).make_shaping(arm)
    assert isinstance(qp, QPShapingController)
    assert isinstance(plain, InertiaShapingController)
    solve, solve_bound, step, step_plain = [], [], [], []
    for q, v, u, w in inputs:  # solve_qp on every tick, warm-started along the sequence
        terms = qp.shaping.terms(q, v, u, w)
        box = qp.box(q, v)
        started = time.perf_counter()
        solution = qp.solve_qp(terms, box)
        elapsed = time.perf_counter() - started
        solve.append(elapsed)
        if solution.effort.any() or solution.lower.any() or solution.upper.any():
            solve_bound.append(elapsed)
        qp.shaping.qdd_applied = solution.qdd
    qp.reset()
    for q, v, u, w in inputs:
        started = time.perf_counter()
        qp.step(q, v, u, w)
        step.append(time.perf_counter() - started)
        started = time.perf_counter()
        plain.step(q, v, u, w)
        step_plain.append(time.perf_counter() - started)
    print(f"  solve_qp (ProxQP update + solve, every tick): {percentiles(solve)}")
    if solve_bound:
        print(f"  solve_qp, ticks with a bound active:          {percentiles(solve_bound)}")
    print(f"  QPShapingController.step:                     {percentiles(step)}; "
          f"{qp.qp_solves} QP solves, {qp.qp_iterations / max(qp.qp_solves, 1):.1f} "
          f"iterations each, {qp.qp_cold_starts} cold starts")
    print(f"  InertiaShapingController.step:                {percentiles(step_plain)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0, help="recorded loops [s]")
    parser.add_argument("--loop", type=float, default=5.0, help="timed loops [s]")
    parser.add_argument("--repeat", type=int, default=2, help="timed loops per shaping")
    args = parser.parse_args()
    print(f"uptime: {os.popen('uptime').read().strip()}")
    orbit = steady_orbit_state(SCENARIO)
    high = (orbit[0].copy(), orbit[1].copy())
    high[0][2] += 0.01
    for name, start in (("orbit", orbit), ("hoop 1 cm high", high)):
        print(f"{name}:")
        replay(record(start, args.duration))
    print(f"offline arm loop, {args.loop:g} s from the orbit (interleaved):")
    factors: dict[str, list[float]] = {"unconstrained": [], "qp": []}
    for _ in range(args.repeat):
        for shaping, values in factors.items():
            run = run_arm_closed_loop(SCENARIO, args.loop, orbit, shaping=shaping)
            values.append(run.realtime_factor)
    for shaping, values in factors.items():
        print(f"  {shaping}: real-time factor " + ", ".join(f"{f:.2f}" for f in values))
    print(f"uptime: {os.popen('uptime').read().strip()}")


if __name__ == "__main__":
    main()
