"""The arm's single cases of issue #14 (SPEC §8's verdict on each): the steady orbit with
and without the arm's capture strategy (what it costs in steady state), the orbit with 2 %
of the commands late (the previous torques held, `run_arm_closed_loop`'s
late_command_rate) and with the real pole's mass 20 % off in the plant (plant_changes),
and the paper's start with the scenario's spin.

    .venv/bin/python bench/capture_arm_cases.py [--duration 30] [--cases orbit late ...]
        [--set eta2_scale=5 ...] [--out bench/results/capture_arm_cases.jsonl]

Each case is one deterministic run (scenario spin1.5_lh045, near-top grasp, truth
samples, the torque QP); one JSON line per case: the verdict's figures, the time to
capture, the peak limit ratios, the QP's bound counts, the steady-state figures of the
summary (the last 10 s of `hoop_core.report.metrics.summarize`). --set changes the arm's
capture strategy `ARM_CAPTURE` for the cases that have it (recorded as `changes`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
import time
from pathlib import Path

from capture_arm_screen import capture_changes  # bench/ is on sys.path when this script runs

from hoop_core.arm.closed_loop import run_arm_closed_loop
from hoop_core.arm.feasibility import (
    ARM_CAPTURE,
    ARM_SCENARIOS,
    DEFAULT_ARM_SCENARIO,
    steady_orbit_state,
    with_arm_capture,
)
from hoop_core.model import HoopPoleModel
from hoop_core.report.capture import capture_verdict, time_to_capture
from hoop_core.report.metrics import jsonable

SCENARIO = ARM_SCENARIOS[DEFAULT_ARM_SCENARIO]
# name: (start, run_arm_closed_loop keywords, the arm's capture strategy on)
CASES = {
    "orbit_working_law": ("orbit", {}, False),
    "orbit": ("orbit", {}, True),
    "late_2pct": ("orbit", {"late_command_rate": 0.02, "late_seed": 0}, True),
    "pole_mass_plus20": ("orbit", {"plant_changes": {"pole_mass": 0.6}}, True),
    "pole_mass_minus20": ("orbit", {"plant_changes": {"pole_mass": 0.4}}, True),
    "paper_start": ("paper", {}, True),
}
STEADY = ("gamma_dot_err_max", "z_o_err_max", "psi_abs_max", "phi_abs_max",
          "arm_contact_normal_min")


def main(argv: list[str] | None = None) -> int:
    """Run the cases; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--cases", nargs="*", default=list(CASES), choices=list(CASES))
    parser.add_argument("--set", nargs="*", default=[], metavar="NAME=VALUE",
                        help="ARM_CAPTURE fields changed (floats; 'none' for None)")
    parser.add_argument("--out", type=Path, default=None, help="JSON lines of the cases")
    args = parser.parse_args(argv)
    try:
        changes = capture_changes(args.set)
    except ValueError as error:
        parser.error(str(error))
    strategy = with_arm_capture(SCENARIO.controller_config(capture=False),
                                dataclasses.replace(ARM_CAPTURE, **changes))
    logging.getLogger("hoop_core.arm").setLevel(logging.ERROR)
    model = HoopPoleModel(SCENARIO.params, "xy_rxry")
    orbit = steady_orbit_state(SCENARIO)
    out = open(args.out, "a") if args.out else None  # noqa: SIM115
    for name in args.cases:
        start_name, keywords, capture = CASES[name]
        start = orbit if start_name == "orbit" else SCENARIO.initial_state(model)
        started = time.process_time()
        arm_run = run_arm_closed_loop(SCENARIO, args.duration, start=start,
                                      controller_config=(
                                          strategy if capture
                                          else SCENARIO.controller_config(capture=False)),
                                      **keywords)
        run = arm_run.run
        record: dict[str, object] = {"case": name, "duration": args.duration,
                                     "changes": changes if capture else {},
                                     "stop_reason": run.stop_reason,
                                     "late_ticks": arm_run.late_ticks,
                                     "bound_periods": arm_run.bound_steps}
        record.update(capture_verdict(run, args.duration, SCENARIO.z_od, SCENARIO.gamma_dot_d))
        record["time_to_capture"] = time_to_capture(run, SCENARIO.z_od, SCENARIO.gamma_dot_d)
        try:
            usage = arm_run.usage()
            record.update(peak_effort_ratio=usage.peak_effort_ratio,
                          peak_velocity_ratio=usage.peak_velocity_ratio,
                          least_limit_margin=float(usage.limit_margin.min()))
        except ValueError:  # stopped within two periods
            pass
        summary = arm_run.summary(realtime_factor=0.0)
        record.update({key: summary[key] for key in STEADY})
        record["cpu_time"] = time.process_time() - started
        line = json.dumps(jsonable(record))
        if out:
            out.write(line + "\n")
            out.flush()
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
