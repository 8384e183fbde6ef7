"""`hoop-offline --plant talos_arm`: the arm loop offline (`run_arm_closed_loop`, the
graph's code path), with the run folder of hoop-offline and the `arm` section of
hoop-launch's summary.json (`ArmLoopRun.arm_section`).

The arm scenario (`--arm-scenario`, default `spin1.5_lh045`) fixes the hoop, the targets
and the rates. Without `--init` the run starts on the scenario's steady orbit (as the
graph does); with `--init` from the scenario's initial state (the paper's start, its
gamma_dot scaled by the scenario's spin) with the overrides, the pole at rest in its
nominal pose unless the overrides move it: a launch state (SPEC §8). summary.json adds the
capture verdict of SPEC §8 (`capture`). The working law (`--controller default`) runs with
the arm's capture strategy (`feasibility.with_arm_capture`, docs/capture.md) unless
`--capture off`; `--controller paper` is the law as printed (`--capture on` adds the
governor and guard to it).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time

import numpy as np

from hoop_core.arm.arm_mode import ArmSetup
from hoop_core.arm.closed_loop import run_arm_closed_loop
from hoop_core.arm.feasibility import (
    DEFAULT_ARM_SCENARIO,
    DEFAULT_GRASP,
    steady_orbit_state,
    with_arm_capture,
)
from hoop_core.estimation.loop_estimators import estimation_summary
from hoop_core.model import HoopPoleModel
from hoop_core.offline import (
    build_parser,
    camera_from_args,
    config_from_args,
    run_folder_and_log,
)
from hoop_core.report.capture import capture_verdict
from hoop_core.report.metrics import jsonable
from hoop_core.scenario import initial_state, parse_assignments
from hoop_core.timeseries import save_timeseries


def _check_args(args: argparse.Namespace, setup: ArmSetup) -> None:
    """ValueError for the options the arm does not take (module docstring)."""
    defaults = build_parser().parse_args([])
    scenario = setup.scenario
    if args.physics != "model":
        raise ValueError("--plant talos_arm runs on the model plant only (--physics model)")
    if args.pole_dofs != "xy_rxry":
        raise ValueError("--plant talos_arm controls the xy_rxry pole (--pole-dofs xy_rxry)")
    for name, value in (("control_period", scenario.control_period),
                        ("vision_period", scenario.vision_period)):
        given = getattr(args, name)
        if given not in (getattr(defaults, name), value):
            raise ValueError(f"--{name.replace('_', '-')} {given}: the arm scenario "
                             f"{scenario.name} fixes it at {value} s")
    if not (math.isfinite(args.duration) and args.duration > 0.0):
        raise ValueError(f"--duration must be positive, got {args.duration}")


def arm_start(setup: ArmSetup, init: dict[str, float]
              ) -> tuple[np.ndarray, np.ndarray]:
    """The xy_rxry start (q0, nu0): the steady orbit without overrides, else the scenario's
    initial state with them (module docstring)."""
    scenario = setup.scenario
    if not init:
        return steady_orbit_state(scenario)
    model = HoopPoleModel(scenario.params, "xy_rxry")
    gamma_dot = float(scenario.initial_state(model)[1][0])
    return initial_state(model, {"gamma_dot": gamma_dot, **init})


def main_arm(args: argparse.Namespace) -> int:
    """hoop-offline on TALOS's arm for the parsed `args`; returns the exit code."""
    try:
        setup = ArmSetup.named(args.arm_scenario or DEFAULT_ARM_SCENARIO,
                               args.grasp or DEFAULT_GRASP, args.pole_mass)
        _check_args(args, setup)
        scenario = setup.scenario
        config = config_from_args(args, scenario.params, scenario.gamma_dot_d)
        if args.controller == "default" and args.capture != "off":
            # the arm's working law carries the arm's capture strategy (--capture on
            # included) unless --capture off
            config = with_arm_capture(config)
        q0, nu0 = arm_start(setup, parse_assignments(args.init))
        camera = camera_from_args(args)
    except ValueError as error:
        print(f"hoop-offline: error: {error}", file=sys.stderr)
        return 2
    out, log = run_folder_and_log(args, "offline-arm")
    started = time.perf_counter()

    def progress(t: float) -> None:
        elapsed = time.perf_counter() - started
        log(f"  t = {t:6.2f} / {args.duration:.2f} s   real-time factor {t / elapsed:5.1f}")

    try:
        arm_run = run_arm_closed_loop(scenario, args.duration, start=(q0, nu0),
                                      grasp=setup.grasp, pole_mass=setup.pole_mass,
                                      progress=None if args.quiet else progress,
                                      estimator=args.estimator, camera=camera, seed=args.seed,
                                      handover=not args.cold_start,
                                      controller_config=config)
    except ValueError as error:  # e.g. a start the arm cannot take
        print(f"hoop-offline: error: {error}", file=sys.stderr)
        return 2
    run = arm_run.run
    gamma_dot_d, z_od = config.backstepping.gamma_dot_d, config.backstepping.z_od
    summary = arm_run.summary()
    summary.update({"controller": config.variant, "nullspace": config.nullspace,
                    "capture_strategy": config.capture is not None, "plant": "talos_arm",
                    "physics": "model", "estimator": args.estimator,
                    "estimation": estimation_summary(run),
                    "capture": capture_verdict(run, args.duration, z_od, gamma_dot_d),
                    "arm": arm_run.arm_section()})
    save_timeseries(out / "timeseries.npz", run, "xy_rxry")
    (out / "summary.json").write_text(json.dumps(jsonable(summary), indent=2) + "\n")
    (out / "config.json").write_text(json.dumps(
        {"params": dataclasses.asdict(scenario.params),
         "controller": dataclasses.asdict(config),
         "timing": dataclasses.asdict(scenario.timing), "pole_dofs": "xy_rxry",
         "plant": "talos_arm", "arm_scenario": scenario.name, "grasp": setup.grasp,
         "pole_mass": setup.pole_mass, "initial_q": q0.tolist(), "initial_nu": nu0.tolist(),
         "duration": args.duration, "estimator": args.estimator,
         "camera": dataclasses.asdict(camera), "seed": args.seed},
        indent=2) + "\n")
    if not args.no_figures:
        from hoop_core.arm.figures import plot_arm_joints
        from hoop_core.report.figures import write_figures

        write_figures([(config.variant, run)], scenario.params, "xy_rxry", gamma_dot_d, z_od,
                      out)
        try:
            plot_arm_joints(arm_run, out / "arm_joints.png")
        except ValueError as error:  # too short for the joint figures
            log(f"no arm figure: {error}")
    print(f"run folder: {out}")
    print(f"stop reason: {run.stop_reason}")
    arm = summary["arm"]
    for key in ("gamma_dot_err_max", "z_o_err_max", "psi_abs_max", "phi_abs_max",
                "theta_dot_min", "arm_contact_normal_min", "realtime_factor"):
        print(f"  {key:24s} {summary[key]}")
    for key in ("peak_effort_ratio", "peak_velocity_ratio", "least_limit_margin"):
        print(f"  {key:24s} {arm.get(key)}")
    print(f"  {'captured':24s} {summary['capture']['captured']}")
    return 0
