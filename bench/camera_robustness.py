"""The camera loop through a real camera's faults (issue #18): the paper's scenario (SPEC
§4, default controller), 30 s offline on the camera estimator, per seed, under four
conditions, each against SPEC §7.5's objectives (`hoop_core.sweep.criteria.failures`:
over the last 10 s |gamma_dot - gamma_dot_d| <= 0.01 rad/s, |z_o - z_od| <= 2 mm,
|psi|, |phi| <= 5 mrad, theta_dot above sqrt(g0 / l_h) throughout, run completed):

- noise3: 3 px pixel noise;
- drop40: 40 % of the frames lost independently;
- burst: Gilbert-Elliott occlusions of mean 250 ms covering 20 % of the time;
- blackout: one 1 s outage starting at a time drawn uniformly in [1, 28] s from the seed
  (numpy default_rng((seed, 1))), so that it can fall in the spin-up or in the last 10 s.

Everything else is the default camera (0.5 px, 10 ms latency, no drops).

`--plant arm`: TALOS's arm in its default scenario (`spin1.5_lh045`, near-top grasp,
0.5 kg pole) on the camera instead, started on the scenario's steady orbit with the
camera estimator handed the orbit's hoop state (`run_arm_closed_loop`'s default: the
capture from a launch is the capture issue's), judged by SPEC §8's captured criteria
(`capture_verdict`: completed, the last 5 s within 5 mm, 0.02 rad/s, 0.01 rad, the
constraints held). The arm's loop does not take the degraded reaction (its run_closed_loop
call passes none). Each run's
result is appended as one JSON line to <out>/runs.jsonl (a rerun skips the (condition,
seed) pairs already there, so the study can be stopped and resumed); at the end
<out>/summary.md gives per condition the rate meeting the objectives with its Wilson
95 % interval (`hoop_core.report.capture.wilson_interval`) and what the failing seeds
fail on.

Run (one process: the machine is shared):
    nice -n 10 .venv/bin/python bench/camera_robustness.py --seeds 0-19 --out runs/camera-robustness
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from hoop_core.arm.closed_loop import run_arm_closed_loop
from hoop_core.closed_loop import LoopTiming, run_closed_loop
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.control.degraded import DegradedReaction
from hoop_core.estimation.loop_estimators import CameraLoopEstimator, estimation_summary
from hoop_core.model import HoopPoleModel
from hoop_core.params import Params
from hoop_core.report.capture import CaptureCriteria, capture_verdict, wilson_interval
from hoop_core.report.metrics import summarize
from hoop_core.scenario import initial_state
from hoop_core.sweep.criteria import OBJECTIVES, failures
from hoop_core.vision.sensor import CameraConfig

BLACKOUT_WINDOW = (1.0, 28.0)  # [s]: where the 1 s blackout may start


def parse_seeds(text: str) -> tuple[int, ...]:
    """Seeds as 'A-B' (inclusive) or 'N'."""
    first, dash, last = text.partition("-")
    try:
        seeds = tuple(range(int(first), int(last if dash else first) + 1))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seeds like 3 or 0-19, got {text!r}") from None
    if not seeds or seeds[0] < 0:
        raise argparse.ArgumentTypeError(f"empty or negative seed range {text!r}")
    return seeds


def run_point(camera: CameraConfig, duration: float, seed: int,
              degraded_reaction: bool = True) -> dict:
    """One closed-loop run of the paper's scenario on `camera`: the summary's objective
    metrics, the failures (SPEC §7.5), the estimation RMS (last 10 s), the estimator's
    frame counters and the fraction of the ticks whose estimate was degraded;
    degraded_reaction: the controller's reaction to a degraded estimate
    (`hoop_core.control.degraded`), else it ignores the flag."""
    params = Params.paper()
    model = HoopPoleModel(params, "xy_rxry")
    gamma_dot_d = paper_gamma_dot_d(params.r_p, params.l_h)
    config = ControllerConfig.preset("default", gamma_dot_d)
    reaction = DegradedReaction(config.backstepping) if degraded_reaction else None
    timing = LoopTiming()
    estimator = CameraLoopEstimator(model, timing.control_period, timing.ticks_per_frame,
                                    camera, seed)
    run = run_closed_loop(model, HoopController(model, config), *initial_state(model),
                          duration, timing, record_contact=False, estimator=estimator,
                          reaction=reaction)
    summary = summarize(run, params, "xy_rxry", gamma_dot_d, 0.3, math.nan)
    estimation = estimation_summary(run)
    return {
        "stop_reason": summary["stop_reason"],
        "duration": summary["duration"],
        **{key: summary[key] for key in (*OBJECTIVES, "theta_dot_min")},
        "failures": failures(summary),
        "gamma_dot_est_rms": estimation["gamma_rate_tail_rms"],
        "psi_est_rms": estimation["psi_tail_rms"],
        "psi_dot_est_rms": estimation["psi_rate_tail_rms"],
        "frames": dataclasses.asdict(estimator.estimator.core.counters),
        "pnp_failures": estimator.sensor.pnp_failures,
        "degraded_fraction": float(run.extra["degraded"].mean()),
    }
def run_arm_point(camera: CameraConfig, duration: float, seed: int) -> dict:
    """One run of TALOS's arm (module docstring, `--plant arm`) on `camera`: SPEC §8's
    verdict (failures: the criteria missed), its tail figures, the estimation RMS (last
    10 s) and the frame counters."""
    arm_run = run_arm_closed_loop(duration=duration, estimator="camera", camera=camera,
                                  seed=seed)
    s = arm_run.scenario
    verdict = capture_verdict(arm_run.run, duration, s.z_od, s.gamma_dot_d, CaptureCriteria())
    estimation = estimation_summary(arm_run.run)
    return {
        "stop_reason": arm_run.run.stop_reason,
        "failures": verdict.pop("capture_failures"),
        **{k: v for k, v in verdict.items() if k != "captured"},
        "gamma_dot_est_rms": estimation["gamma_rate_tail_rms"],
        "psi_est_rms": estimation["psi_tail_rms"],
        "psi_dot_est_rms": estimation["psi_rate_tail_rms"],
    }


CONDITIONS = ("noise3", "drop40", "burst", "blackout")


def camera_for(condition: str, seed: int) -> CameraConfig:
    """The camera of a condition (module docstring) for a seed."""
    if condition == "noise3":
        return CameraConfig(pixel_noise=3.0)
    if condition == "drop40":
        return CameraConfig(drop_rate=0.4)
    if condition == "burst":
        return CameraConfig(burst_mean=0.25, burst_fraction=0.2)
    if condition == "blackout":
        start = float(np.random.default_rng((seed, 1)).uniform(*BLACKOUT_WINDOW))
        return CameraConfig(blackout_start=round(start, 3), blackout_duration=1.0)
    raise ValueError(f"unknown condition {condition!r}; expected one of {CONDITIONS}")


def summary_table(rows: list[dict]) -> str:
    """The Markdown summary: per condition the rate meeting the objectives with its
    Wilson 95 % interval, then the failing runs."""
    lines = ["| condition | seeds | meet | rate | Wilson 95 % |", "|---|---|---|---|---|"]
    for condition in CONDITIONS:
        runs = [r for r in rows if r["condition"] == condition]
        if not runs:
            continue
        met = sum(not r["failures"] for r in runs)
        lo, hi = wilson_interval(met, len(runs))
        lines.append(f"| {condition} | {len(runs)} | {met} | {met / len(runs):.2f} | "
                     f"{lo:.2f}-{hi:.2f} |")
    lines += ["", "| condition | seed | camera | fails on |", "|---|---|---|---|"]
    for r in rows:
        if r["failures"]:
            fails = "; ".join(r["failures"]).replace("|", "\\|")
            lines.append(f"| {r['condition']} | {r['seed']} | {r['camera_note']} | {fails} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=parse_seeds, default=tuple(range(20)),
                        help="N, A-B or a comma list")
    parser.add_argument("--conditions", nargs="+", choices=CONDITIONS, default=CONDITIONS)
    parser.add_argument("--summary-only", action="store_true",
                        help="rewrite summary.md from runs.jsonl without running")
    parser.add_argument("--duration", type=float, default=30.0, help="sim time per run [s]")
    parser.add_argument("--out", type=Path, default=Path("runs/camera-robustness"))
    parser.add_argument("--plant", choices=("ideal", "arm"), default="ideal",
                        help="the paper's ideal pole, or TALOS's arm from its orbit")
    parser.add_argument("--no-degraded-reaction", action="store_true",
                        help="the controller ignores the estimate's degraded flag")
    args = parser.parse_args(argv)
    seeds = args.seeds
    args.out.mkdir(parents=True, exist_ok=True)
    log_path = args.out / "runs.jsonl"
    rows = [json.loads(line) for line in log_path.read_text().splitlines()] \
        if log_path.exists() else []
    done = {(r["condition"], r["seed"]) for r in rows}
    for condition in () if args.summary_only else args.conditions:
        for seed in seeds:
            if (condition, seed) in done:
                continue
            camera = camera_for(condition, seed)
            started = time.perf_counter()
            point = (run_arm_point(camera, args.duration, seed) if args.plant == "arm" else
                     run_point(camera, args.duration, seed,
                               degraded_reaction=not args.no_degraded_reaction))
            row = {"condition": condition, "seed": seed, "duration_s": args.duration,
                   "plant": args.plant, **point}
            row["wall_time"] = time.perf_counter() - started
            row["camera"] = dataclasses.asdict(camera)
            row["degraded_reaction"] = not args.no_degraded_reaction
            row["camera_note"] = (f"blackout from {camera.blackout_start:.3f} s"
                                  if camera.blackout_duration else "")
            rows.append(row)
            with log_path.open("a") as log:
                log.write(json.dumps(row) + "\n")
            verdict = "meets" if not row["failures"] else "FAILS: " + "; ".join(row["failures"])
            print(f"{condition} seed {seed}: {verdict} ({row['wall_time']:.0f} s)",
                  file=sys.stderr, flush=True)
    table = summary_table(rows)
    (args.out / "summary.md").write_text(table)
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
