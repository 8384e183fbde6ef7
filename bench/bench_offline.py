"""Benchmark of the offline paper scenario (`hoop-offline` with its defaults: 30 s, default
controller, model plant, contact force recorded) on one core: wall time and real-time
factor of `run_closed_loop`, then the cost of each piece of a control tick measured at
states of that run.

The scenario is built by hoop-offline's own functions (`offline.build_parser`,
`config_from_args`, `build_plant`), so this is the code path of `hoop-offline`. The
process pins itself to one core (CPU 0, like `taskset -c 0`) when the OS allows it. The
machine may be shared: each figure is the best of --repeat runs, and the CPU time is
printed beside the wall time (a wall time well above it means the core was busy).

Run: .venv/bin/python bench/bench_offline.py [--repeat 3] [--duration 30] [--plant-dt DT]
                                             [--plant-method rk4|dopri5]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
from collections.abc import Callable

import numpy as np

from hoop_core.closed_loop import LoopTiming, run_closed_loop
from hoop_core.control.controller import HoopController
from hoop_core.estimation.loop_estimators import TruthSampleEstimator
from hoop_core.integrate import METHODS
from hoop_core.model import HoopPoleModel
from hoop_core.offline import build_parser, build_plant, config_from_args
from hoop_core.params import Params
from hoop_core.plant import PLANT_DT, PLANT_METHOD
from hoop_core.scenario import initial_state

SAMPLES = 300  # control ticks of the run at which the pieces are timed


def pin_to_one_core() -> str:
    """Restrict the process to CPU 0 if possible; returns a description."""
    if not hasattr(os, "sched_setaffinity"):
        return "not pinned (no sched_setaffinity)"
    try:
        os.sched_setaffinity(0, {0})
    except OSError as error:
        return f"not pinned ({error})"
    return f"pinned to CPU {sorted(os.sched_getaffinity(0))}"


def per_call_us(pieces: dict[str, list[Callable[[], object]]], repeat: int
                ) -> dict[str, float]:
    """Per piece, the median over its calls of the best of `repeat` timings of each
    [microseconds]. The pieces are timed interleaved, call i of every piece in turn, so
    that a change of the machine's speed (a shared machine) affects them alike."""
    best: dict[str, list[float]] = {name: [] for name in pieces}
    for i in range(len(next(iter(pieces.values())))):
        times = {name: math.inf for name in pieces}
        for _ in range(repeat):
            for name, calls in pieces.items():
                start = time.perf_counter()
                calls[i]()
                times[name] = min(times[name], time.perf_counter() - start)
        for name, value in times.items():
            best[name].append(value)
    return {name: statistics.median(values) * 1e6 for name, values in best.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3, help="runs of the scenario")
    parser.add_argument("--duration", type=float, default=30.0, help="simulated time [s]")
    parser.add_argument("--plant-dt", type=float, default=PLANT_DT,
                        help="integration step of the model plant [s]")
    parser.add_argument("--plant-method", choices=sorted(METHODS), default=PLANT_METHOD.name,
                        help="Runge-Kutta method of the model plant")
    args = parser.parse_args()
    print(f"process {pin_to_one_core()}; load average {os.getloadavg()[0]:.2f} "
          f"(1 min) on {os.cpu_count()} CPUs")

    offline_args = build_parser().parse_args(
        ["--duration", str(args.duration), "--plant-dt", str(args.plant_dt),
         "--plant-method", args.plant_method])
    params = Params.paper()
    model = HoopPoleModel(params, offline_args.pole_dofs)
    timing = LoopTiming(offline_args.control_period, offline_args.vision_period,
                        offline_args.plant_dt, offline_args.plant_method)
    q0, nu0 = initial_state(model)
    start = time.perf_counter()
    controller = HoopController(model, config_from_args(offline_args, params))
    print(f"controller design (linearization + periodic Riccati): "
          f"{time.perf_counter() - start:.3f} s")
    steps = max(1, round(timing.control_period / timing.plant_dt))
    method = timing.method
    evaluations = len(method.b) * steps  # per tick, the first one shared with the contact
    print(f"== {args.duration:.0f} s scenario: plant {method.name} at "
          f"{timing.plant_dt * 1e3:.3f} ms ({steps} steps per "
          f"{timing.control_period * 1e3:.0f} ms tick, {evaluations} evaluations of the "
          f"dynamics), contact recorded")
    walls = []
    for i in range(args.repeat):
        plant, _ = build_plant("model", model, timing)
        cpu = time.process_time()
        run = run_closed_loop(plant, controller, q0, nu0, offline_args.duration, timing)
        cpu = time.process_time() - cpu
        wall = float(run.extra["wall_time"])
        walls.append(wall)
        print(f"  run {i + 1}: {wall:.3f} s wall ({cpu:.3f} s CPU), "
              f"{run.t[-1] / wall:.1f}x real time, {run.stop_reason}")
    best = min(walls)
    ticks = run.t.size
    print(f"  best of {args.repeat}: {best:.3f} s wall = {run.t[-1] / best:.1f}x real time; "
          f"{best / ticks * 1e6:.0f} us per tick")

    print(f"== pieces of a tick, at {SAMPLES} ticks of the run (median of the best of 5, "
          f"interleaved)")
    picks = np.linspace(0, ticks - 2, SAMPLES).astype(int)
    T = timing.control_period
    plant = timing.model_plant(model)
    estimator = TruthSampleEstimator(model, T, timing.ticks_per_frame)

    def controller_step(k: int) -> Callable[[], object]:
        return lambda: controller.step(run.t[k], run.q[k], run.nu[k])

    def plant_tick(k: int) -> Callable[[], object]:
        def call() -> None:
            plant.reset(run.q[k], run.nu[k])
            plant.acceleration(run.u[k])
            plant.advance(run.u[k], T)
        return call

    def plant_reset(k: int) -> Callable[[], object]:
        return lambda: plant.reset(run.q[k], run.nu[k])

    def contact(k: int) -> Callable[[], object]:
        nu_dot = model.forward_dynamics(run.q[k], run.nu[k], run.u[k])
        return lambda: model.contact_wrench(run.q[k], run.nu[k], nu_dot)

    def estimate(k: int) -> Callable[[], object]:
        def call() -> None:
            estimator.deliver(k, run.q[k], run.nu[k])
            estimator.estimator.step(k, run.extra["v_p"][k])
        return call

    def rhs(k: int) -> Callable[[], object]:
        y = np.concatenate([run.q[k], run.nu[k]])
        return lambda: model.rhs(y, run.u[k])

    estimator.deliver(0, run.q[0], run.nu[0])  # a first measurement for predict
    estimator.estimator.step(0, np.zeros(2))
    makers = {
        "controller.step (terms, NPFL, backstepping, LQR)": controller_step,
        "plant: acceleration + advance (reset excluded)": plant_tick,
        "plant reset": plant_reset,
        "contact_wrench": contact,
        "estimator estimate + predict": estimate,
        "one model.rhs": rhs,
    }
    costs = per_call_us({name: [make(k) for k in picks] for name, make in makers.items()}, 5)
    costs["plant: acceleration + advance (reset excluded)"] -= costs.pop("plant reset")
    rhs_cost = costs.pop("one model.rhs")
    per_tick = best / ticks * 1e6
    for name, cost in costs.items():
        print(f"  {name:52s} {cost:7.1f} us")
    total = sum(costs.values())
    print(f"  {'sum':52s} {total:7.1f} us; the loop's best run: {per_tick:.0f} us per tick, "
          f"{args.duration / (total * 1e-6 * ticks):.1f}x real time at the sum")
    print("  (the difference: loop bookkeeping and recording, and the pieces running with "
          "cold caches or on a busier core)")
    print(f"  one model.rhs evaluation: {rhs_cost:.1f} us; the plant makes "
          f"{evaluations} per tick ({evaluations * rhs_cost:.0f} us)")


if __name__ == "__main__":
    main()
