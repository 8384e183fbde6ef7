"""`hoop-vision-sweep`: how robust the closed loop on the camera is (issue #6).

The paper's scenario (SPEC §4, the default controller) runs offline with the camera
estimator (`hoop_core.estimation.loop_estimators.CameraLoopEstimator`: emulated frames,
PnP, inverse kinematics, the delayed-frame filter). From the default camera (0.5 px,
10 ms, no drops) one quantity at a time is raised through its levels, the others kept
at their defaults, until the loop fails the hoop objectives (the controller issue's):
over the last 10 s |gamma_dot - gamma_dot_d| <= 0.01 rad/s, |z_o - z_od| <= 2 mm,
|psi|, |phi| <= 0.005 rad; theta_dot > sqrt(g0 / l_h) throughout; the run completed.
The first failing level ends that quantity's sweep.

Writes <out>/sweep.json and <out>/sweep.md (one row per run: the level, whether it
meets the objectives, the metrics, which objectives fail or why the run stopped, the
estimation RMS of gamma_dot and psi); progress on stderr.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from hoop_core.closed_loop import LoopTiming, run_closed_loop
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.estimation.loop_estimators import CameraLoopEstimator, estimation_summary
from hoop_core.integrate import COMPLETED
from hoop_core.model import HoopPoleModel
from hoop_core.params import Params
from hoop_core.report.metrics import jsonable, summarize
from hoop_core.scenario import initial_state
from hoop_core.vision.sensor import CameraConfig

PROG = "hoop-vision-sweep"
# name: (CameraConfig field, unit, default levels)
AXES = {
    "pixel_noise": ("pixel_noise", "px", (0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0)),
    "latency": ("latency", "s", (0.01, 0.02, 0.04, 0.06, 0.08, 0.1, 0.15, 0.2, 0.3)),
    "drop_rate": ("drop_rate", "", (0.0, 0.2, 0.4, 0.6, 0.8, 0.9, 0.95, 0.98)),
}
# summary key: (bound, description) of the hoop objectives (over the last 10 s).
OBJECTIVES = {
    "gamma_dot_err_max": (0.01, "|gamma_dot - gamma_dot_d| <= 0.01 rad/s"),
    "z_o_err_max": (0.002, "|z_o - z_od| <= 2 mm"),
    "psi_abs_max": (0.005, "|psi| <= 0.005 rad"),
    "phi_abs_max": (0.005, "|phi| <= 0.005 rad"),
}


def failures(summary: dict) -> list[str]:
    """The objectives the run's summary fails (empty: it meets them all)."""
    if summary["stop_reason"] != COMPLETED:
        return [f"stopped: {summary['stop_reason']}"]
    failed = [f"{text} (got {summary[key]:.3g})" for key, (bound, text) in OBJECTIVES.items()
              if not summary[key] <= bound]
    if not summary["theta_dot_min"] > summary["theta_dot_contact_min"]:
        failed.append(f"theta_dot > sqrt(g0/l_h) = {summary['theta_dot_contact_min']:.3g} "
                      f"(min {summary['theta_dot_min']:.3g})")
    return failed


def run_point(camera: CameraConfig, duration: float, seed: int,
              progress: Callable[[float], None] | None = None) -> dict:
    """One closed-loop run on `camera`: the summary's objective metrics, the failures,
    the estimation RMS (last 10 s) and the estimator's frame counters."""
    params = Params.paper()
    model = HoopPoleModel(params, "xy_rxry")
    gamma_dot_d = paper_gamma_dot_d(params.r_p, params.l_h)
    controller = HoopController(model, ControllerConfig.preset("default", gamma_dot_d))
    timing = LoopTiming()
    estimator = CameraLoopEstimator(model, timing.control_period, timing.ticks_per_frame,
                                    camera, seed)
    run = run_closed_loop(model, controller, *initial_state(model), duration, timing,
                          progress=progress, record_contact=False, estimator=estimator)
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
        "frames": dataclasses.asdict(estimator.estimator.counters),
        "pnp_failures": estimator.sensor.pnp_failures,
    }


def sweep(axes: dict[str, Sequence[float]], duration: float, seed: int,
          log: Callable[[str], None]) -> list[dict]:
    """Every axis from its first level up until the first failing level (module
    docstring); rows in run order."""
    rows = []
    total = sum(len(levels) for levels in axes.values())
    done = 0
    for name, levels in axes.items():
        field, unit, _ = AXES[name]
        for level in levels:
            done += 1
            camera = dataclasses.replace(CameraConfig(), **{field: level})
            started = time.perf_counter()
            prefix = f"[{done}/{total}] {name} = {level:g} {unit}"

            def progress(t: float, prefix: str = prefix) -> None:
                if round(t / 0.005) % 2000 == 0:  # every 10 s of sim time
                    log(f"{prefix}: t = {t:.0f} s")

            row = {"axis": name, "level": level, "unit": unit,
                   **run_point(camera, duration, seed, progress)}
            row["ok"] = not row["failures"]
            row["wall_time"] = time.perf_counter() - started
            rows.append(row)
            log(f"{prefix}: {'meets the objectives' if row['ok'] else 'FAILS: '}"
                f"{'; '.join(row['failures'])} ({row['wall_time']:.0f} s)")
            if not row["ok"]:
                break
    return rows


def markdown(rows: Sequence[dict], duration: float, seed: int) -> str:
    """The table of sweep.md."""
    lines = [f"Closed loop on the camera, paper scenario, {duration:g} s, seed {seed}; one "
             "quantity raised at a time from the default (0.5 px, 10 ms, no drops). "
             "Metrics over the last 10 s; est. RMS: estimation errors over the last 10 s.",
             "",
             "| varied | level | meets | gamma_dot err max [rad/s] | z_o err max [m] | "
             "psi max [rad] | phi max [rad] | theta_dot min [rad/s] | gamma_dot est. RMS "
             "[rad/s] | psi_dot est. RMS [rad/s] | fails on |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]

    def cell(value: object) -> str:
        return "-" if value is None or (isinstance(value, float) and math.isnan(value)) \
            else f"{value:.3g}"

    for r in rows:
        lines.append(
            f"| {r['axis']} | {r['level']:g} {r['unit']}".rstrip()
            + f" | {'yes' if r['ok'] else 'no'} | "
            + " | ".join(cell(r[k]) for k in (*OBJECTIVES, "theta_dot_min",
                                               "gamma_dot_est_rms", "psi_dot_est_rms"))
            + f" | {'; '.join(r['failures']).replace('|', chr(92) + '|') or '-'} |")
    return "\n".join(lines) + "\n"


def _levels(text: str) -> tuple[float, ...]:
    """Comma-separated levels."""
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected numbers separated by commas, got {text!r}"
                                         ) from None


def build_parser() -> argparse.ArgumentParser:
    """The command line (module docstring)."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=30.0, help="sim time per run [s]")
    parser.add_argument("--seed", type=int, default=0, help="camera noise and drop seed")
    for name, (_, unit, levels) in AXES.items():
        parser.add_argument(f"--{name.replace('_', '-')}-levels", type=_levels,
                            default=levels, metavar="A,B,...",
                            help=f"levels of {name} [{unit or '-'}] (default "
                                 f"{','.join(f'{v:g}' for v in levels)})")
    parser.add_argument("--axes", nargs="+", choices=list(AXES), default=list(AXES),
                        help="the quantities to sweep")
    parser.add_argument("--out", type=Path, default=None,
                        help="output folder (default runs/vision-sweep-<date>-<time>)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the sweep; returns the exit code (2 on bad options)."""
    args = build_parser().parse_args(argv)
    if not (math.isfinite(args.duration) and args.duration > 0.0):
        print(f"{PROG}: error: --duration must be positive, got {args.duration}",
              file=sys.stderr)
        return 2
    axes = {name: getattr(args, f"{name}_levels") for name in args.axes}
    try:
        for name, levels in axes.items():
            for level in levels:
                dataclasses.replace(CameraConfig(), **{AXES[name][0]: level}).emulator(
                    Params.paper())
    except ValueError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    out = args.out or Path("runs") / time.strftime("vision-sweep-%Y%m%d-%H%M%S")
    out.mkdir(parents=True, exist_ok=True)
    rows = sweep(axes, args.duration, args.seed, lambda msg: print(msg, file=sys.stderr,
                                                                  flush=True))
    (out / "sweep.json").write_text(json.dumps(jsonable(
        {"duration": args.duration, "seed": args.seed, "objectives": OBJECTIVES,
         "rows": rows}), indent=2) + "\n")
    table = markdown(rows, args.duration, args.seed)
    (out / "sweep.md").write_text(table)
    print(table)
    print(f"written: {out / 'sweep.md'}, {out / 'sweep.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
