"""Timing of the arm's QP shaping (issue #14, hoop_core.arm.qp_shaping): the ProxQP solve
per control tick and the whole shaping step, and the offline arm loop's real-time factor.

1. Records the shaping's inputs (q, v, u, wrench) at every tick of offline arm loops
   with the QP shaping (`run_arm_closed_loop(..., shaping="qp")`): from the steady orbit
   (no bound binds) and from a start off it (the hoop 1 cm high: bounds bind in most
   ticks of the first seconds).
2. Replays them through a fresh `QPShapingController` (the ticks in order, so ProxQP's
   warm start sees the sequence the loop gave it): per tick the wall and thread CPU time
   (the CPU time is less sensitive to the other processes of a shared machine) of
   `QPShapingController.solve_qp` (ProxQP's update and solve, warm-started; forced on
   every tick, also where the unconstrained answer is feasible and `step` would not
   solve), of `step` (the terms, the bounds, the QP only where needed) and, for
   comparison, of `InertiaShapingController.step`.
3. Times `run_arm_closed_loop` on the orbit with each shaping, interleaved.

Prints the medians and 99th percentiles [us] and `uptime` (the machine is shared), and
the loops' real-time factors (wall clock) and CPU-time factors (simulated time per
process CPU second).

Run: .venv/bin/python bench/bench_qp.py [--duration 2] [--loop 5] [--repeat 2] [--launch 0]
(timing figures: under `chrt -f 50`, docs/arm.md §8)
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import numpy as np

from hoop_core.arm.arm_mode import ArmSetup
from hoop_core.arm.closed_loop import run_arm_closed_loop
from hoop_core.arm.feasibility import ARM_SCENARIOS, DEFAULT_ARM_SCENARIO, steady_orbit_state
from hoop_core.arm.inertia_shaping import InertiaShapingController
from hoop_core.arm.qp_shaping import QPShapingController
from hoop_core.launch_set import launch_draw
from hoop_core.model import HoopPoleModel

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


def percentiles(wall: list[float], cpu: list[float]) -> str:
    """Median and 99th percentile of wall and thread CPU times [us]."""
    w, c = 1e6 * np.array(wall), 1e6 * np.array(cpu)
    return (f"wall median {np.median(w):6.1f}, p99 {np.percentile(w, 99):7.1f} us; "
            f"CPU median {np.median(c):6.1f}, p99 {np.percentile(c, 99):7.1f} us "
            f"(n = {w.size})")


def timed(fn: Callable[[], object], wall: list[float], cpu: list[float]) -> object:
    """fn(), its wall and thread CPU times appended [s]."""
    started, started_cpu = time.perf_counter(), time.thread_time()
    result = fn()
    wall.append(time.perf_counter() - started)
    cpu.append(time.thread_time() - started_cpu)
    return result


def replay(inputs: list[tuple]) -> None:
    """Time solve_qp (forced), QP step and the unconstrained step along the inputs."""
    setup = ArmSetup(SCENARIO, shaping="qp")
    arm = setup.make_arm()
    qp = setup.make_shaping(arm)
    plain = ArmSetup(SCENARIO, shaping="unconstrained").make_shaping(arm)
    assert isinstance(qp, QPShapingController)
    assert isinstance(plain, InertiaShapingController)
    times: dict[str, tuple[list[float], list[float]]] = {
        name: ([], []) for name in ("solve", "solve_bound", "step", "plain")}
    for q, v, u, w in inputs:  # solve_qp on every tick, warm-started along the sequence
        terms = qp.shaping.terms(q, v, u, w)
        box = qp.box(q, v)
        wall, cpu = times["solve"]
        solution = timed(lambda terms=terms, box=box: qp.solve_qp(terms, box), wall, cpu)
        if solution.effort.any() or solution.lower.any() or solution.upper.any():
            times["solve_bound"][0].append(wall[-1])
            times["solve_bound"][1].append(cpu[-1])
        qp.shaping.qdd_applied = solution.qdd
    qp.reset()
    for q, v, u, w in inputs:
        timed(lambda q=q, v=v, u=u, w=w: qp.step(q, v, u, w), *times["step"])
        timed(lambda q=q, v=v, u=u, w=w: plain.step(q, v, u, w), *times["plain"])
    print(f"  solve_qp (H, ProxQP update + solve; every tick): {percentiles(*times['solve'])}")
    if times["solve_bound"][0]:
        print(f"  solve_qp, ticks with a bound active:             "
              f"{percentiles(*times['solve_bound'])}")
    print(f"  QPShapingController.step:                        {percentiles(*times['step'])}"
          f"; {qp.qp_solves} QP solves, {qp.qp_iterations / max(qp.qp_solves, 1):.1f} "
          f"iterations each, {qp.qp_cold_starts} cold starts")
    print(f"  InertiaShapingController.step:                   {percentiles(*times['plain'])}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0, help="recorded loops [s]")
    parser.add_argument("--loop", type=float, default=5.0, help="timed loops [s]")
    parser.add_argument("--repeat", type=int, default=2, help="timed loops per shaping")
    parser.add_argument("--launch", type=int, default=None, metavar="INDEX",
                        help="also time the QP loop from launch draw INDEX of SPEC §8's L "
                             "(seed 0: the capture transient, the QP solving)")
    args = parser.parse_args()
    print(f"uptime: {os.popen('uptime').read().strip()}")
    orbit = steady_orbit_state(SCENARIO)
    high = (orbit[0].copy(), orbit[1].copy())
    high[0][2] += 0.01
    for name, start in (("orbit", orbit), ("hoop 1 cm high", high)):
        print(f"{name}:")
        replay(record(start, args.duration))
    print(f"offline arm loop, {args.loop:g} s from the orbit (interleaved):")
    factors: dict[str, list[tuple[float, float]]] = {"unconstrained": [], "qp": []}
    for _ in range(args.repeat):
        for shaping, values in factors.items():
            started = time.process_time()
            run = run_arm_closed_loop(SCENARIO, args.loop, orbit, shaping=shaping)
            cpu = time.process_time() - started  # with the loop's set-up (a few 0.1 s)
            values.append((run.realtime_factor, float(run.run.t[-1]) / cpu))
    if args.launch is not None:
        model = HoopPoleModel(SCENARIO.params, "xy_rxry")
        launch = launch_draw(model, SCENARIO.gamma_dot_d, 0, args.launch)
        factors[f"qp, launch draw {args.launch}"] = values = []
        for _ in range(args.repeat):
            started = time.process_time()
            run = run_arm_closed_loop(SCENARIO, args.loop, launch)
            cpu = time.process_time() - started
            values.append((run.realtime_factor, float(run.run.t[-1]) / cpu))
    for shaping, values in factors.items():
        print(f"  {shaping}: real-time factor " + ", ".join(f"{f:.2f}" for f, _ in values)
              + "; CPU-time factor " + ", ".join(f"{c:.2f}" for _, c in values))
    print(f"uptime: {os.popen('uptime').read().strip()}")


if __name__ == "__main__":
    main()
