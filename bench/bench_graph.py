"""Benchmark of the ROS graph (hoop_sim, hoop_control, hoop_vision_emu, hoop_recorder) run
by hoop-launch on the paper's scenario.

  * lockstep: the real-time factor of the whole graph (sim time / wall time while ticking,
    as hoop_sim measures it), over --lockstep-duration of sim time (default 20 s), and
    the wall time of the whole launch (start-up and shut-down included);
  * realtime at 200 Hz: hoop_sim's tick period jitter (period - 5 ms) p1 / p50 / p99, the
    missed-tick fraction (timer periods skipped), the held-tick fraction (ticks
    integrated with a held command) and the late commands, over --realtime-duration
    (default 60 s).

Goals: lockstep real-time factor >= 2; realtime jitter p99 < 1 ms, < 0.5 % missed ticks.
Each run gets a DDS domain of its own (hoop-launch's: ROS_DOMAIN_ID if set, else a free
one); the run folders go to --out (default a temporary folder). Figures depend on the
machine and its load.

Run: .venv/bin/python bench/bench_graph.py [--lockstep-duration S]
     [--realtime-duration S (0: none)] [--repeat N] [--out DIR] [--skip-lockstep] [--timeout S]
     [--launch-arg=ARG ...]   (passed to hoop-launch, e.g. --launch-arg=--no-rt,
     --launch-arg=--plant=talos_arm, --launch-arg=--config=FILE)
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LOCKSTEP_GOAL_RTF = 2.0
JITTER_GOAL_MS = 1.0
MISSED_GOAL = 0.005


def launch(out: Path, *args: str, timeout: float | None = None) -> tuple[dict, float]:
    """Run hoop-launch (killed after timeout [s] of wall time, if given: its nodes then
    get SIGTERM); (summary.json, wall time of the launch [s])."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    started = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "hoop_bringup.launch", "--quiet", "--out",
                           str(out), *args], env=env, capture_output=True, text=True,
                          timeout=timeout)
    wall = time.perf_counter() - started
    if proc.returncode != 0:
        sys.exit(f"hoop-launch failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return json.loads((out / "summary.json").read_text()), wall


def main() -> None:
    """Run the benchmark and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--lockstep-duration", type=float, default=20.0)
    parser.add_argument("--realtime-duration", type=float, default=60.0,
                        help="0: no realtime run")
    parser.add_argument("--repeat", type=int, default=1, help="lockstep runs")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--skip-lockstep", action="store_true")
    parser.add_argument("--timeout", type=float, default=None,
                        help="wall-time bound of each launch [s]")
    parser.add_argument("--launch-arg", action="append", default=[],
                        help="an option for hoop-launch (repeatable)")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="bench_graph_"))

    print(f"lockstep, {args.lockstep_duration:g} s of sim time (run folders in {out}):")
    for i in range(0 if args.skip_lockstep else args.repeat):
        summary, wall = launch(out / f"lockstep{i}", "--mode", "lockstep",
                               "--duration", str(args.lockstep_duration), *args.launch_arg,
                               timeout=args.timeout)
        rtf = summary["realtime_factor"]
        print(f"  real-time factor {rtf:5.2f} (goal >= {LOCKSTEP_GOAL_RTF:g})   "
              f"command wait p50 {summary['command_wait_ms_p50']:.3f} ms, "
              f"p99 {summary['command_wait_ms_p99']:.3f} ms   launch wall time {wall:5.1f} s "
              f"({summary['stop_reason']})")

    if args.realtime_duration <= 0.0:
        return
    print(f"realtime, 200 Hz, {args.realtime_duration:g} s:")
    summary, wall = launch(out / "realtime", "--mode", "realtime", "--duration",
                           str(args.realtime_duration), *args.launch_arg,
                           timeout=args.timeout)
    periods = summary["timer_periods"]
    missed = summary["missed_ticks"] / max(periods, 1)
    held = summary["held_ticks"] / max(periods, 1)
    print(f"  tick period jitter [ms]: p1 {summary['tick_jitter_ms_p1']:+.3f}  "
          f"p50 {summary['tick_jitter_ms_p50']:+.3f}  p99 {summary['tick_jitter_ms_p99']:+.3f}"
          f"  (goal p99 < {JITTER_GOAL_MS:g} ms)")
    print(f"  missed ticks {summary['missed_ticks']:.0f} of {periods:.0f} "
          f"({100 * missed:.2f} %, goal < {100 * MISSED_GOAL:g} %)")
    print(f"  held ticks {summary['held_ticks']:.0f} ({100 * held:.2f} %), late commands "
          f"{summary['late_commands']:.0f}; real-time factor {summary['realtime_factor']:.3f}; "
          f"{summary['stop_reason']}")


if __name__ == "__main__":
    main()
