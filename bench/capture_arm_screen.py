"""Screen a variant of the arm's capture strategy on chosen trials of a hoop-sweep study
(docs/capture.md, "Why they failed"): the trials' launch states (`hoop_core.sweep.trial.draw`,
so trial i is the study's trial i), `run_arm_closed_loop` with `ARM_CAPTURE` changed by
`--set` (and the torque QP's settings by `--qp`), shorter runs than the study's for a quick
comparison.

    .venv/bin/python bench/capture_arm_screen.py --name S02 --duration 15 \
        --set climb_saturation_start=0.2 --trials 43,3,10 \
        --out bench/results/capture_arm_screen_v3.jsonl

One JSON line per trial: the variant, the trial, whether it stopped (and why), the hoop's
z_o and psi at the end, the time to capture so far (`time_to_capture`: NaN if not on the
tail bounds at the end), SPEC §8's verdict on the hoop for a run of this duration
(`captured`: the study's own needs 30 s and judges the contact too), the QP's bound counts
and the CPU time. A trial "on track" ends at z_o within the tail bound of z_od.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
import time
from pathlib import Path

from hoop_core.arm.arm_mode import ArmSetup
from hoop_core.arm.closed_loop import run_arm_closed_loop
from hoop_core.arm.feasibility import (
    ARM_CAPTURE,
    ARM_SCENARIOS,
    DEFAULT_ARM_SCENARIO,
    with_arm_capture,
)
from hoop_core.arm.qp_shaping import QPSettings, QPShapingController
from hoop_core.arm.talos import TalosArm
from hoop_core.control.capture import CaptureConfig
from hoop_core.model import HoopPoleModel
from hoop_core.report.capture import capture_verdict, time_to_capture
from hoop_core.report.metrics import jsonable
from hoop_core.sweep.spec import init_names, load_spec
from hoop_core.sweep.trial import draw


def _value(name: str, text: str) -> object:
    """A CaptureConfig field's value from text ('none' for None)."""
    if text == "none":
        return None
    if CaptureConfig.__dataclass_fields__[name].type == "bool":
        return text == "true"
    return float(text)


def capture_changes(items: list[str]) -> dict[str, object]:
    """CaptureConfig changes from NAME=VALUE items (floats; 'none' for None; true/false for
    the flags); ValueError naming an unknown field."""
    changes = {}
    for item in items:
        name, _, text = item.partition("=")
        if name not in CaptureConfig.__dataclass_fields__:
            raise ValueError(f"unknown CaptureConfig field {name!r}")
        changes[name] = _value(name, text)
    return changes


def main(argv: list[str] | None = None) -> int:
    """Run the screen; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", type=Path, default=Path("studies/arm_capture.yaml"))
    parser.add_argument("--trials", required=True, help="comma-separated trial indices")
    parser.add_argument("--duration", type=float, default=15.0)
    parser.add_argument("--name", default="variant", help="the variant's name in the lines")
    parser.add_argument("--set", nargs="*", default=[], metavar="NAME=VALUE",
                        help="ARM_CAPTURE fields changed (floats; 'none' for None)")
    parser.add_argument("--qp", nargs="*", default=[], metavar="NAME=VALUE",
                        help="the torque QP's QPSettings fields changed (floats; those read "
                        "per tick: the margins and decelerations are fixed at construction)")
    parser.add_argument("--out", type=Path, default=None, help="JSON lines (appended)")
    args = parser.parse_args(argv)
    try:
        changes = capture_changes(args.set)
    except ValueError as error:
        parser.error(str(error))
    qp_changes = {}
    for item in args.qp:
        name, _, text = item.partition("=")
        if name not in QPSettings.__dataclass_fields__:
            parser.error(f"unknown QPSettings field {name!r}")
        qp_changes[name] = float(text)
    if qp_changes:  # every shaping the loop builds gets them
        make_shaping = ArmSetup.make_shaping

        def changed_shaping(setup: ArmSetup, arm: TalosArm) -> QPShapingController:
            shaping = make_shaping(setup, arm)
            shaping.settings = dataclasses.replace(shaping.settings, **qp_changes)
            return shaping

        ArmSetup.make_shaping = changed_shaping
    logging.getLogger("hoop_core.arm").setLevel(logging.ERROR)
    spec = load_spec(args.study)
    scenario = ARM_SCENARIOS[DEFAULT_ARM_SCENARIO]
    model = HoopPoleModel(scenario.params, "xy_rxry")
    config = with_arm_capture(scenario.controller_config(capture=False),
                              dataclasses.replace(ARM_CAPTURE, **changes))
    out = open(args.out, "a") if args.out else None  # noqa: SIM115
    for index in (int(i) for i in args.trials.split(",")):
        values = draw(spec, index).values
        init = {k: v for k, v in values.items() if k in init_names()}  # the launch state
        started = time.process_time()
        arm_run = run_arm_closed_loop(scenario, args.duration,
                                      start=scenario.initial_state(model, init),
                                      controller_config=config)
        run = arm_run.run
        record = {"variant": args.name, "changes": changes, "qp_changes": qp_changes,
                  "trial": index, **init,
                  "duration": args.duration, "stopped": run.stop_reason != "completed",
                  "stop_reason": run.stop_reason, "t_end": float(run.t[-1]),
                  "z_o_end": float(run.q[-1, 2]), "psi_end": float(run.q[-1, 1]),
                  "time_to_capture": time_to_capture(run, scenario.z_od, scenario.gamma_dot_d),
                  "captured": capture_verdict(run, args.duration, scenario.z_od,
                                              scenario.gamma_dot_d)["captured"],
                  "bound_periods": arm_run.bound_steps,
                  "cpu_time": time.process_time() - started}
        line = json.dumps(jsonable(record))
        print(line, flush=True)
        if out is not None:
            out.write(line + "\n")
            out.flush()
    if out is not None:
        out.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
