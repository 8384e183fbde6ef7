"""`hoop-vision-sweep`: how robust the closed loop on the camera is (issue #6).

The paper's scenario (SPEC §4, the default controller) runs offline with the camera
estimator (`hoop_core.estimation.loop_estimators.CameraLoopEstimator`: emulated frames,
PnP, inverse kinematics, the delayed-frame filter). From the default camera (0.5 px,
10 ms, no drops) one quantity at a time is raised through its levels, the others kept
at their defaults, until the loop fails the hoop objectives (the controller issue's):
over the last 10 s |gamma_dot - gamma_dot_d| <= 0.01 rad/s, |z_o - z_od| <= 2 mm,
|psi|, |phi| <= 0.005 rad; theta_dot > sqrt(g0 / l_h) throughout; the run completed.
The first failing level ends that quantity's sweep for that seed.

Each seed of `--seeds` (the camera's pixel noise and frame drops) sweeps every quantity
on its own, so the failing level is a distribution over the seeds: per quantity its
min / median / max (the median is the lower middle value for an even number of seeds,
a level of the grid; a seed that meets every level counts as failing beyond the last
one), and per level the fraction of the seeds that meet the objectives (a seed that
failed a lower level counts as failing: the sweep assumes a seed failing a level fails
the higher ones, which it does not run). The (quantity, seed) sweeps are independent
and run in `--jobs` worker processes; every run is seeded, so the results do not
depend on the number of workers (only the wall times do).

Writes <out>/sweep.json and <out>/sweep.md (one row per run: the level, the seed,
whether it meets the objectives, the metrics, which objectives fail or why the run
stopped, the estimation RMS of gamma_dot and psi_dot; the per-seed first failing levels;
the distribution per quantity and per level); progress on stderr.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import multiprocessing
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from hoop_core.closed_loop import LoopTiming, run_closed_loop
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.control.degraded import DegradedReaction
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
              progress: Callable[[float], None] | None = None,
              degraded_reaction: bool = True) -> dict:
    """One closed-loop run on `camera`: the summary's objective metrics, the failures,
    the estimation RMS (last 10 s), the estimator's frame counters and the fraction of
    the ticks whose estimate was degraded; degraded_reaction: the controller softens its
    gains on a degraded estimate (`hoop_core.control.degraded`), else it ignores the
    flag."""
    params = Params.paper()
    model = HoopPoleModel(params, "xy_rxry")
    gamma_dot_d = paper_gamma_dot_d(params.r_p, params.l_h)
    config = ControllerConfig.preset("default", gamma_dot_d)
    controller = HoopController(model, config)
    reaction = DegradedReaction(config.backstepping) if degraded_reaction else None
    timing = LoopTiming()
    estimator = CameraLoopEstimator(model, timing.control_period, timing.ticks_per_frame,
                                    camera, seed)
    run = run_closed_loop(model, controller, *initial_state(model), duration, timing,
                          progress=progress, record_contact=False, estimator=estimator,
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
        "frames": dataclasses.asdict(estimator.estimator.counters),
        "pnp_failures": estimator.sensor.pnp_failures,
        "degraded_fraction": float(run.extra["degraded"].mean()),
    }


def log_stderr(message: str) -> None:
    """The progress log: one line on stderr (module level, so worker processes can use
    it)."""
    print(message, file=sys.stderr, flush=True)


def sweep_axis(name: str, levels: Sequence[float], duration: float, seed: int,
               log: Callable[[str], None] = log_stderr) -> list[dict]:
    """Axis `name` for one seed, from its first level up until the first failing level
    (module docstring); rows in run order. `duration` is the sim time per run [s]."""
    field, unit, _ = AXES[name]
    rows = []
    for level in levels:
        camera = dataclasses.replace(CameraConfig(), **{field: level})
        started = time.perf_counter()
        prefix = f"{name} = {level:g} {unit}".rstrip() + f", seed {seed}"

        def progress(t: float, prefix: str = prefix) -> None:
            if round(t / 0.005) % 2000 == 0:  # every 10 s of sim time
                log(f"{prefix}: t = {t:.0f} s")

        row = {"axis": name, "level": level, "unit": unit, "seed": seed,
               **run_point(camera, duration, seed, progress)}
        row["ok"] = not row["failures"]
        row["wall_time"] = time.perf_counter() - started
        rows.append(row)
        log(f"{prefix}: {'meets the objectives' if row['ok'] else 'FAILS: '}"
            f"{'; '.join(row['failures'])} ({row['wall_time']:.0f} s)")
        if not row["ok"]:
            break
    return rows


def sweep(axes: dict[str, Sequence[float]], duration: float, seeds: Sequence[int],
          jobs: int = 1, log: Callable[[str], None] = log_stderr) -> list[dict]:
    """Every axis for every seed (`sweep_axis`), in `jobs` worker processes (1: in this
    process; more: `log` must be picklable, a module-level function); rows ordered by
    axis, seed, level whatever the number of workers."""
    tasks = [(name, levels, duration, seed) for name, levels in axes.items() for seed in seeds]
    results: list[list[dict]] = []
    if jobs == 1:
        for i, task in enumerate(tasks):
            results.append(sweep_axis(*task, log))
            log(f"[{i + 1}/{len(tasks)} axis sweeps done]")
    else:
        # spawn: no fork of a process that may hold BLAS / OpenMP threads
        with ProcessPoolExecutor(min(jobs, len(tasks)),
                                 multiprocessing.get_context("spawn")) as pool:
            futures = [pool.submit(sweep_axis, *task, log) for task in tasks]
            try:
                for i, future in enumerate(as_completed(futures)):
                    future.result()  # a worker's exception ends the sweep here
                    log(f"[{i + 1}/{len(tasks)} axis sweeps done]")
            except BaseException:
                pool.shutdown(cancel_futures=True)  # do not start the sweeps left
                raise
            results = [future.result() for future in futures]
    return [row for axis_rows in results for row in axis_rows]


def _failing_order(level: float | None) -> float:
    """Sort key of a first failing level (None: every level met, beyond the grid)."""
    return math.inf if level is None else level


def per_seed(rows: Sequence[dict], axes: dict[str, Sequence[float]],
             seeds: Sequence[int]) -> list[dict]:
    """Per axis and seed: the last level met, the first failing level (None for both
    when there is none) and what that level fails on."""
    table = []
    for name in axes:
        for seed in seeds:
            runs = [r for r in rows if r["axis"] == name and r["seed"] == seed]
            met = [r["level"] for r in runs if r["ok"]]
            failing = next((r for r in runs if not r["ok"]), None)
            table.append({"axis": name, "seed": seed,
                          "last_met": met[-1] if met else None,
                          "first_failing": None if failing is None else failing["level"],
                          "failures": [] if failing is None else failing["failures"]})
    return table


def distribution(rows: Sequence[dict], seed_table: Sequence[dict],
                 axes: dict[str, Sequence[float]], seeds: Sequence[int]) -> dict[str, dict]:
    """Per axis: the first failing level's min / median / max over the seeds (the
    median is the lower middle value; None: beyond the last level), how many seeds fail
    within the levels, and per level how many seeds ran it, met the objectives and the
    fraction of all seeds that met them (module docstring)."""
    summary = {}
    for name, levels in axes.items():
        failing = sorted((p["first_failing"] for p in seed_table if p["axis"] == name),
                         key=_failing_order)
        per_level = []
        for level in levels:
            runs = [r for r in rows if r["axis"] == name and r["level"] == level]
            met = sum(r["ok"] for r in runs)
            per_level.append({"level": level, "run": len(runs), "met": met,
                              "fraction_met": met / len(seeds)})
        summary[name] = {"unit": AXES[name][1], "seeds": len(seeds),
                         "first_failing_min": failing[0],
                         "first_failing_median": failing[(len(failing) - 1) // 2],
                         "first_failing_max": failing[-1],
                         "failing_seeds": sum(level is not None for level in failing),
                         "levels": per_level}
    return summary


def _format_seeds(seeds: Sequence[int]) -> str:
    """'seed 0' or 'seeds 0, 1, 2'."""
    return f"seed{'s' if len(seeds) > 1 else ''} {', '.join(map(str, seeds))}"


def markdown(rows: Sequence[dict], seed_table: Sequence[dict], summary: dict[str, dict],
             axes: dict[str, Sequence[float]], duration: float,
             seeds: Sequence[int]) -> str:
    """The tables of sweep.md: the distribution per axis and per level, the first
    failing level per seed, every run."""

    def cell(value: object) -> str:
        return "-" if value is None or (isinstance(value, float) and math.isnan(value)) \
            else f"{value:.3g}"

    def level_text(name: str, level: float | None) -> str:
        unit = AXES[name][1]
        text = f"> {axes[name][-1]:g}" if level is None else f"{level:g}"
        return f"{text} {unit}".rstrip()

    def fails_on(texts: Sequence[str]) -> str:
        return "; ".join(texts).replace("|", chr(92) + "|") or "-"

    lines = [f"Closed loop on the camera, paper scenario, {duration:g} s, "
             f"{_format_seeds(seeds)}; one quantity raised at a time from the default "
             "(0.5 px, 10 ms, no drops) until the first failing level (per seed). "
             "Metrics over the last 10 s; est. RMS: estimation errors over the last 10 s.",
             "",
             "First failing level per seed and over the seeds (median: the lower middle "
             "value; > last level: meets every level):",
             "",
             "| varied | " + " | ".join(f"seed {seed}" for seed in seeds)
             + " | min | median | max | seeds failing |",
             "|---|" + "---|" * (len(seeds) + 4)]
    for name, s in summary.items():
        lines.append(f"| {name} | "
                     + " | ".join([level_text(name, p["first_failing"])
                                   for p in seed_table if p["axis"] == name]
                                  + [level_text(name, s[f"first_failing_{k}"])
                                     for k in ("min", "median", "max")])
                     + f" | {s['failing_seeds']} of {s['seeds']} |")
    lines += ["", "Per level (a seed that failed a lower level is not run and counts as "
              "failing):", "",
              "| varied | level | seeds run | meet | fraction of seeds meeting |",
              "|---|---|---|---|---|"]
    for name, s in summary.items():
        lines += [f"| {name} | {level_text(name, p['level'])} | {p['run']} | {p['met']} | "
                  f"{p['fraction_met']:.2f} |" for p in s["levels"] if p["run"]]
    lines += ["", "Per seed:", "",
              "| varied | seed | last level met | first failing level | fails on |",
              "|---|---|---|---|---|"]
    for p in seed_table:
        last_met = "-" if p["last_met"] is None else level_text(p["axis"], p["last_met"])
        lines.append(f"| {p['axis']} | {p['seed']} | {last_met} | "
                     f"{level_text(p['axis'], p['first_failing'])} | "
                     f"{fails_on(p['failures'])} |")
    lines += ["", "Every run:", "",
              "| varied | level | seed | meets | gamma_dot err max [rad/s] | z_o err max "
              "[m] | psi max [rad] | phi max [rad] | theta_dot min [rad/s] | gamma_dot est. "
              "RMS [rad/s] | psi_dot est. RMS [rad/s] | fails on |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['axis']} | {level_text(r['axis'], r['level'])} | {r['seed']}"
            + f" | {'yes' if r['ok'] else 'no'} | "
            + " | ".join(cell(r[k]) for k in (*OBJECTIVES, "theta_dot_min",
                                               "gamma_dot_est_rms", "psi_dot_est_rms"))
            + f" | {fails_on(r['failures'])} |")
    return "\n".join(lines) + "\n"


def _levels(text: str) -> tuple[float, ...]:
    """Comma-separated levels, increasing."""
    try:
        levels = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected numbers separated by commas, got {text!r}"
                                         ) from None
    if any(not b > a for a, b in zip(levels, levels[1:], strict=False)):
        raise argparse.ArgumentTypeError(f"levels must increase (the sweep raises a "
                                         f"quantity until it fails), got {text!r}")
    return levels


def _seeds(text: str) -> tuple[int, ...]:
    """Seeds as 'N', 'A-B' (inclusive) or a comma-separated list of both, e.g. '0-2,7';
    non-negative, each once, in the order given."""
    seeds: list[int] = []
    for part in text.split(","):
        first, dash, last = part.strip().partition("-")
        try:
            span = range(int(first), int(last if dash else first) + 1)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected seeds like 3, 0-4 or 0,1,2 (non-negative integers), got {text!r}"
            ) from None
        if not span:
            raise argparse.ArgumentTypeError(f"empty seed range {part.strip()!r} in {text!r}")
        seeds += span
    if len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"a seed is given twice in {text!r}")
    return tuple(seeds)


def _seed(text: str) -> tuple[int, ...]:
    """--seed N: the single seed N."""
    seeds = _seeds(text)
    if len(seeds) != 1:
        raise argparse.ArgumentTypeError(f"--seed takes one seed (--seeds takes several), "
                                         f"got {text!r}")
    return seeds


def _jobs(text: str) -> int:
    """A positive number of worker processes."""
    try:
        jobs = int(text)
    except ValueError:
        jobs = 0
    if jobs < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return jobs


def build_parser() -> argparse.ArgumentParser:
    """The command line (module docstring)."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=30.0, help="sim time per run [s]")
    seeds = parser.add_mutually_exclusive_group()
    seeds.add_argument("--seeds", type=_seeds, default=(0,), metavar="SEEDS",
                       help="camera noise and drop seeds: N, A-B (inclusive) or a comma "
                            "list, e.g. 0-4 (default 0)")
    seeds.add_argument("--seed", type=_seed, dest="seeds", metavar="N",
                       help="a single seed (same as --seeds N)")
    parser.add_argument("--jobs", type=_jobs, default=1, metavar="N",
                        help="worker processes running the (quantity, seed) sweeps in "
                             "parallel (default 1; one run uses one core; results do not "
                             "depend on it)")
    for name, (_, unit, levels) in AXES.items():
        parser.add_argument(f"--{name.replace('_', '-')}-levels", type=_levels,
                            default=levels, metavar="A,B,...",
                            help=f"increasing levels of {name} [{unit or '-'}] (default "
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
    rows = sweep(axes, args.duration, args.seeds, args.jobs)
    seed_table = per_seed(rows, axes, args.seeds)
    summary = distribution(rows, seed_table, axes, args.seeds)
    (out / "sweep.json").write_text(json.dumps(jsonable(
        {"duration": args.duration, "seeds": args.seeds, "levels": axes,
         "objectives": OBJECTIVES, "summary": summary, "per_seed": seed_table,
         "rows": rows}), indent=2) + "\n")
    table = markdown(rows, seed_table, summary, axes, args.duration, args.seeds)
    (out / "sweep.md").write_text(table)
    print(table)
    print(f"written: {out / 'sweep.md'}, {out / 'sweep.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
