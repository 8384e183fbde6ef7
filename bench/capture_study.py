"""Capture study (issue #14, SPEC §8): seeded draws of the launch set L, one closed loop
each, judged by SPEC §8's verdict; the rate with its Wilson 95 % interval.

    .venv/bin/python bench/capture_study.py --plant ideal --law capture -n 40 --duration 30
    .venv/bin/python bench/capture_study.py --plant arm --law capture -n 20
    .venv/bin/python bench/capture_study.py --plant mujoco --law capture -n 20
    .venv/bin/python bench/capture_study.py --plant arm --arm-strategy -n 8 \
        --estimator camera --cold-start                     # the camera from a cold start

Draw i of seed s is `hoop_core.launch_set.launch_draw(model, gamma_dot_d, s, i)`; `--paper`
runs the paper's own start (SPEC §4; on the arm with the scenario's spin) instead. On the
arm, `--arm-strategy` takes the arm's strategy `ARM_CAPTURE` (with the `--set` changes)
instead of `CaptureConfig`'s defaults, and `--estimator camera --cold-start` runs the
camera estimator handed nothing (`run_arm_closed_loop(handover=False)`: the pole held
until the estimate is good, then the law; seed `--camera-seed`).
Writes one JSON line per trial (the start, the verdict's figures, time to capture, the
guard's counters, on the arm the peak limit ratios) to `--out`, prints the rate.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from hoop_core.closed_loop import LoopTiming, run_closed_loop
from hoop_core.control.capture import CaptureConfig
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.integrate import Trajectory
from hoop_core.launch_set import launch_draw
from hoop_core.model import HoopPoleModel
from hoop_core.params import Params
from hoop_core.report.capture import capture_verdict, time_to_capture, wilson_interval
from hoop_core.report.metrics import jsonable
from hoop_core.scenario import initial_state

LAWS = ("default", "capture", "paper")


def controller_config(law: str, gamma_dot_d: float, z_od: float,
                      capture: CaptureConfig) -> ControllerConfig:
    """The law under study: `default` (the working law), `capture` (the working law with
    the capture strategy) or `paper`."""
    variant = "paper" if law == "paper" else "default"
    config = ControllerConfig.preset(variant, gamma_dot_d, z_od)
    return dataclasses.replace(config, capture=capture) if law == "capture" else config


def run_ideal(config: ControllerConfig, q0: np.ndarray, nu0: np.ndarray, duration: float,
              physics: str) -> tuple[Trajectory, HoopController]:
    """The paper's scenario on the ideal pole: the model plant or MuJoCo's contact world."""
    model = HoopPoleModel(Params.paper(), "xy_rxry")
    controller = HoopController(model, config)
    plant: object = model
    if physics == "mujoco":
        from hoop_core.contact_world.plant import MujocoPlant

        plant = MujocoPlant(model.params, model.pole_dofs)
    return run_closed_loop(plant, controller, q0, nu0, duration, LoopTiming()), controller


def main(argv: list[str] | None = None) -> int:
    """Run the study; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--plant", choices=("ideal", "mujoco", "arm"), default="ideal")
    parser.add_argument("--law", choices=LAWS, default="capture")
    parser.add_argument("-n", type=int, default=40, help="number of draws of L")
    parser.add_argument("--first", type=int, default=0, help="index of the first draw")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--paper", action="store_true", help="the paper's start only")
    parser.add_argument("--set", nargs="*", default=[], metavar="NAME=VALUE",
                        help="CaptureConfig fields (floats; 'none' for None)")
    parser.add_argument("--out", type=Path, default=None, help="JSON lines of the trials")
    parser.add_argument("--arm-strategy", action="store_true",
                        help="arm: ARM_CAPTURE with the --set changes")
    parser.add_argument("--estimator", choices=("truth_samples", "camera"),
                        default="truth_samples", help="arm: the hoop estimator")
    parser.add_argument("--cold-start", action="store_true",
                        help="arm, camera: nothing handed over (the cold start)")
    parser.add_argument("--camera-seed", type=int, default=0)
    args = parser.parse_args(argv)
    changes = {}
    for item in args.set:
        name, _, text = item.partition("=")
        field_type = CaptureConfig.__dataclass_fields__[name].type
        changes[name] = (None if text == "none" else text == "true" if field_type == "bool"
                         else int(text) if field_type == "int" else float(text))
    capture = CaptureConfig(**changes)
    if args.plant == "arm":
        from hoop_core.arm.closed_loop import run_arm_closed_loop
        from hoop_core.arm.feasibility import ARM_CAPTURE, ARM_SCENARIOS, DEFAULT_ARM_SCENARIO

        if args.arm_strategy:
            capture = dataclasses.replace(ARM_CAPTURE, **changes)

        scenario = ARM_SCENARIOS[DEFAULT_ARM_SCENARIO]
        gamma_dot_d, z_od = scenario.gamma_dot_d, scenario.z_od
        model = HoopPoleModel(scenario.params, "xy_rxry")
    else:
        params = Params.paper()
        gamma_dot_d, z_od = paper_gamma_dot_d(params.r_p, params.l_h), 0.3
        model = HoopPoleModel(params, "xy_rxry")
    config = controller_config(args.law, gamma_dot_d, z_od, capture)
    out = open(args.out, "a") if args.out else None  # noqa: SIM115
    captured = 0
    indices = [-1] if args.paper else range(args.first, args.first + args.n)
    for i in indices:
        if i < 0:
            q0, nu0 = (scenario.initial_state(model) if args.plant == "arm"
                       else initial_state(model))
        else:
            q0, nu0 = launch_draw(model, gamma_dot_d, args.seed, i)
        started = time.perf_counter()
        record: dict[str, object] = {"index": i, "plant": args.plant, "law": args.law,
                                     "estimator": args.estimator,
                                     "cold_start": args.cold_start,
                                     "q0": q0[:5].tolist(), "nu0": nu0[:2].tolist()}
        if args.plant == "arm":
            arm_run = run_arm_closed_loop(scenario, args.duration, start=(q0, nu0),
                                          controller_config=config, estimator=args.estimator,
                                          seed=args.camera_seed,
                                          handover=not args.cold_start)
            run = arm_run.run
            try:
                usage = arm_run.usage()
                record["peak_effort_ratio"] = usage.peak_effort_ratio
                record["peak_velocity_ratio"] = usage.peak_velocity_ratio
                record["least_limit_margin"] = float(usage.limit_margin.min())
            except ValueError:  # stopped within two periods: no joint figures
                pass
            record["saturated_steps"] = arm_run.saturated_steps
            controller = None
        else:
            run, controller = run_ideal(config, q0, nu0, args.duration, args.plant)
        verdict = capture_verdict(run, args.duration, z_od, gamma_dot_d)
        record.update(verdict)
        record["stop_reason"] = run.stop_reason
        record["time_to_capture"] = time_to_capture(run, z_od, gamma_dot_d)
        if controller is not None and controller.guard is not None:
            guard = controller.guard
            record["guard_active_steps"] = guard.active_steps
            record["guard_infeasible_steps"] = guard.infeasible_steps
        record["wall"] = time.perf_counter() - started
        captured += bool(verdict["captured"])
        line = json.dumps(jsonable(record))
        if out:
            out.write(line + "\n")
            out.flush()
        print(f"{i:4d} captured={verdict['captured']!s:5} ttc={record['time_to_capture']:.2f} "
              f"Nmin={verdict['contact_normal_min']:.2f} "
              f"Fmax={verdict['contact_friction_ratio_max']:.2f} "
              f"guard={record.get('guard_active_steps', '-')}/"
              f"{record.get('guard_infeasible_steps', '-')} "
              f"{'; '.join(verdict['capture_failures'])[:120]} [{record['wall']:.1f} s]",
              flush=True)
    n = len(indices)
    low, high = wilson_interval(captured, n)
    print(f"captured {captured} of {n}: {captured / n:.3f}, Wilson 95 % [{low:.3f}, {high:.3f}]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
