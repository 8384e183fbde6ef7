"""The camera loop through a real camera's faults (issue #18): the paper's scenario (SPEC
§4, default controller), 30 s offline on the camera estimator, per seed, under four
conditions, each against SPEC §7.5's objectives (`hoop_core.vision_sweep.failures`:
over the last 10 s |gamma_dot - gamma_dot_d| <= 0.01 rad/s, |z_o - z_od| <= 2 mm,
|psi|, |phi| <= 5 mrad, theta_dot above sqrt(g0 / l_h) throughout, run completed):

- noise3: 3 px pixel noise;
- drop40: 40 % of the frames lost independently;
- burst: Gilbert-Elliott occlusions of mean 250 ms covering 20 % of the time;
- blackout: one 1 s outage starting at a time drawn uniformly in [1, 28] s from the seed
  (numpy default_rng((seed, 1))), so that it can fall in the spin-up or in the last 10 s.

Everything else is the default camera (0.5 px, 10 ms latency, no drops). Each run's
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
import sys
import time
from pathlib import Path

import numpy as np

from hoop_core.report.capture import wilson_interval
from hoop_core.vision.sensor import CameraConfig
from hoop_core.vision_sweep import _seeds as parse_seeds  # the sweep's --seeds syntax
from hoop_core.vision_sweep import run_point

BLACKOUT_WINDOW = (1.0, 28.0)  # [s]: where the 1 s blackout may start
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
            row = {"condition": condition, "seed": seed, "duration_s": args.duration,
                   **run_point(camera, args.duration, seed,
                                degraded_reaction=not args.no_degraded_reaction)}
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
