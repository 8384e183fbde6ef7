"""Cost of the control tick on the camera estimator, and the estimate it gives (issue #18,
the speed part of issue #16): the paper's scenario in the offline closed loop
(`run_closed_loop`, the `ControlTick` hoop_control runs), the camera at --pixel-noise,
one seed; every `ControlTick.step` timed (perf_counter, the estimator's prediction and
fusion plus the law), and the filter's normalized innovation squared (NIS, 5 degrees of
freedom) of every fused frame.

The filter's acceleration Jacobian (`HoopFilterConfig.acceleration_jacobian`,
`jacobian_period`) is set by --jacobian: `off` (no Jacobian), or a reuse period [s] (0:
one Jacobian per node, reused only when a late frame re-propagates it).

Timing on a shared machine: run it under SCHED_FIFO, e.g.
    chrt -f 50 .venv/bin/python bench/bench_camera_tick.py --duration 10 --jacobian 0.02
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import time

import numpy as np

from hoop_core import HoopPoleModel, Params
from hoop_core.closed_loop import LoopTiming, run_closed_loop
from hoop_core.control.controller import HoopController
from hoop_core.control.degraded import DegradedReaction
from hoop_core.control.tick import ControlTick
from hoop_core.estimation.camera_estimator import FILTER_CONFIG
from hoop_core.estimation.loop_estimators import CameraLoopEstimator, estimation_summary
from hoop_core.offline import build_parser, camera_from_args, config_from_args
from hoop_core.report.metrics import summarize
from hoop_core.scenario import initial_state


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    parser.add_argument("--pixel-noise", type=float, default=0.5, help="[px]")
    parser.add_argument("--burst-fraction", type=float, default=0.0)
    parser.add_argument("--blackout", nargs=2, default=("0", "0"), metavar=("START", "LENGTH"),
                        help="one outage [s]")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jacobian", default="default",
                        help="off, default (FILTER_CONFIG's) or a reuse period [s]")
    args = parser.parse_args()
    offline = build_parser().parse_args(
        ["--estimator", "camera", "--pixel-noise", str(args.pixel_noise),
         "--burst-fraction", str(args.burst_fraction), "--seed", str(args.seed),
         "--blackout", *args.blackout])
    params = Params.paper()
    model = HoopPoleModel(params, offline.pole_dofs)
    config = config_from_args(offline, params)
    timing = LoopTiming(offline.control_period, offline.vision_period, offline.plant_dt,
                        offline.plant_method)
    q0, nu0 = initial_state(model, {})
    if args.jacobian == "off":
        filter_config = dataclasses.replace(FILTER_CONFIG, acceleration_jacobian=False)
    elif args.jacobian == "default":
        filter_config = FILTER_CONFIG
    else:
        filter_config = dataclasses.replace(FILTER_CONFIG,
                                            jacobian_period=float(args.jacobian))
    estimator = CameraLoopEstimator(model, timing.control_period, timing.ticks_per_frame,
                                    camera_from_args(offline), args.seed, filter_config)
    core = estimator.estimator.core
    times: list[float] = []
    nis: list[float] = []
    gamma_dot_std: list[float] = []
    psi_dot_std: list[float] = []
    step = ControlTick.step

    def timed(self: ControlTick, k: int, q_p: np.ndarray, qp_dot: np.ndarray):
        fused = core.counters.fused
        start = time.perf_counter()
        result = step(self, k, q_p, qp_dot)
        times.append(time.perf_counter() - start)
        if core.counters.fused > fused and core.counters.fused > 2:
            nis.append(core.filter.last_nis)
        if result.estimate is not None:
            gamma_dot_std.append(math.sqrt(result.estimate.covariance[5, 5]))
            psi_dot_std.append(math.sqrt(result.estimate.covariance[6, 6]))
        return result

    ControlTick.step = timed  # this process only: the bench's timer around the one tick
    controller = HoopController(model, config)
    run = run_closed_loop(model, controller, q0, nu0, args.duration, timing,
                          estimator=estimator, reaction=DegradedReaction(config.backstepping))
    ms = np.array(times[10:]) * 1e3  # the first ticks: imports and caches
    summary = summarize(run, params, offline.pole_dofs, config.backstepping.gamma_dot_d,
                        config.backstepping.z_od, realtime_factor=1.0)
    errors = estimation_summary(run)
    print(f"jacobian {args.jacobian}: {filter_config}")
    print(f"tick [ms]: n {ms.size}, mean {ms.mean():.3f}, std {ms.std():.3f}, median "
          f"{np.median(ms):.3f}, p90 {np.percentile(ms, 90):.3f}, p99 "
          f"{np.percentile(ms, 99):.3f}, max {ms.max():.3f}")
    print(f"NIS of {len(nis)} fused frames: mean {statistics.fmean(nis):.3f} (5 dof), "
          f"fraction above chi2(5) 95 % (11.07): {np.mean(np.array(nis) > 11.07):.3f}")
    print(f"stop reason: {run.stop_reason}; counters {core.counters.as_dict()}; Jacobians "
          f"evaluated by the last filter {getattr(core.filter, 'jacobian_evaluations', '-')}")
    print(f"largest claimed std of gamma_dot {max(gamma_dot_std):.3e} rad/s, psi_dot "
          f"{max(psi_dot_std):.3e} rad/s")
    print("estimate RMS error, last 10 s: " + ", ".join(
        f"{k.removesuffix('_tail_rms')} {v:.3e}" for k, v in errors.items()
        if k.endswith("_tail_rms")))
    for key in ("gamma_dot_err_max", "z_o_err_max", "psi_abs_max", "phi_abs_max"):
        print(f"  {key:20s} {summary[key]}")


if __name__ == "__main__":
    main()
