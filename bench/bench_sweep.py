"""hoop-sweep's throughput (issue #15): trials per CPU-second on the ideal pole and on
TALOS's arm, the speed-up of 2 jobs over 1 on the local backend and on a local Ray
runtime, and Ray's overhead per trial.

- Trials per CPU-second: `--trials` trials of `--duration` s run one after the other in
  this process (`run_trial`), from the rows' `cpu_time` (the ideal pole's controller is
  designed once per process, the first trial's design included). On the arm, from the
  launch set (it stops at a joint limit within 0.1 s) and from its steady orbit (the
  trials run their whole duration).
- Speed-up: wall time of the same trials through `backends.run_trials` with 1 and with
  2 jobs (local: in-process vs a 2-worker spawned pool, its start-up included; ray: a
  local runtime of 1 and of 2 CPUs, `ray.init` timed apart and excluded).
- CPU accounting (local): CPU time of the sweep, this process and its waited-for
  workers (`resource.getrusage`), against the trials' own: the pool's start-up cost and
  the speed-up bound 2 x CPU(1 job) / CPU(2 jobs) that 2 idle cores would give, a
  figure the shared machine's load does not distort.
- Ray's overhead per trial: the wall time per no-op task (a trial function that does
  nothing, after a warm-up task started the worker), against a trial's time; and
  (ray wall - local wall) / trials at 1 and 2 CPUs, and as a fraction of the mean
  in-process trial.

The machine is shared: the load average (`os.getloadavg`) is printed before and after,
and wall-time figures are only as good as the load allows.

- The user's figure (`--study TRIALS`): whole `hoop-sweep` runs (a fresh process each:
  imports, pool start-up, trials, table) of a study-sized spec with --jobs 1 and 2,
  alternated `--repeats` times.

Run: nice -n 10 .venv/bin/python bench/bench_sweep.py [--trials 12] [--duration 10]
     [--arm-trials 3] [--arm-duration 2] [--no-ray] [--ray-only] [--no-rates]
     [--study 40 --duration 30 --repeats 2]
On a machine shared with other work, `chrt -f 50` before it (SCHED_FIFO, root or an
rtprio limit) keeps the other processes off its cores for the measurement.
"""

from __future__ import annotations

import argparse
import os
import resource
import time

from hoop_core.sweep.backends import run_trials, start_local_ray
from hoop_core.sweep.spec import parse_spec
from hoop_core.sweep.trial import run_trial


def spec_dict(plant: str, duration: float, trials: int, fixed: dict | None = None) -> dict:
    """The benchmark's spec (SPEC §9 mapping): SPEC §8's launch coordinates z_o and
    gamma_dot varied, or every initial value `fixed`."""
    vary = {} if fixed else {"z_o": {"uniform": [0.22, 0.33]},
                             "gamma_dot": {"uniform": [0.837758, 1.256637]}}
    return {"name": f"bench-{plant}", "plant": plant, "duration": duration,
            "trials": trials, "seed": 3, "criteria": "capture", "fixed": fixed or {},
            "vary": vary}


def spec_of(plant: str, duration: float, trials: int, fixed: dict | None = None):
    """`spec_dict` parsed."""
    return parse_spec(spec_dict(plant, duration, trials, fixed))


def arm_orbit_fixed() -> dict:
    """The arm scenario's steady orbit (`steady_orbit_state`) as fixed initial values:
    trials that run their whole duration on the arm (from the launch set the arm stops
    at a joint limit within 0.1 s)."""
    from hoop_core.arm.feasibility import ARM_SCENARIOS, DEFAULT_ARM_SCENARIO, steady_orbit_state
    from hoop_core.model import HoopPoleModel
    from hoop_core.scenario import state_names

    scenario = ARM_SCENARIOS[DEFAULT_ARM_SCENARIO]
    q, nu = steady_orbit_state(scenario)
    names = state_names(HoopPoleModel(scenario.params, "xy_rxry"))
    values = dict(zip(names, [*q, *nu], strict=True))
    return {k: float(v) for k, v in values.items()}


def cpu_rate(spec) -> str:
    """Trials per CPU-second in this process (each trial's cpu_time), and how many ran
    their whole duration."""
    rows = [run_trial(spec, i) for i in range(spec.trials)]
    cpu = sum(r["cpu_time"] for r in rows)
    done = sum(r["stop_reason"] == "completed" for r in rows)
    return (f"{spec.trials / cpu:.3f} trials per CPU-s ({cpu / spec.trials:.3f} CPU-s per "
            f"{spec.duration:g} s trial, {spec.duration * spec.trials / cpu:.1f} sim-s per "
            f"CPU-s; {done}/{spec.trials} ran their whole duration)")


def cpu_now() -> float:
    """CPU time [s] of this process and of its children waited for."""
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


def wall(spec, backend: str, jobs: int) -> float:
    """Wall time [s] of the spec's trials on the backend with `jobs` (a Ray runtime
    already up is used)."""
    return timed(spec, backend, jobs)[0]


def timed(spec, backend: str, jobs: int) -> tuple[float, float, float]:
    """(wall time [s], CPU time [s] of this process and its workers, the sum of the
    trials' own cpu_time [s]) of the spec's trials (CPU: local backend only)."""
    started, cpu = time.perf_counter(), cpu_now()
    inside = sum(row["cpu_time"] for _, row in run_trials(spec, list(range(spec.trials)),
                                                           backend, jobs))
    return time.perf_counter() - started, cpu_now() - cpu, inside


def ray_start(cpus: int) -> float:
    """Start a local Ray runtime of `cpus` CPUs (`start_local_ray`); its start-up [s]."""
    started = time.perf_counter()
    start_local_ray(cpus)
    return time.perf_counter() - started


def noop_trial(spec, index: int) -> dict:
    """A trial that does nothing: what a Ray task costs beyond its trial."""
    return {"trial": index, "cpu_time": 0.0}


def ray_wall(spec, cpus: int, noop_tasks: int = 40) -> tuple[float, float, float]:
    """(ray.init time, wall time of the trials, wall time per no-op task after a warm-up
    one) on a local runtime of `cpus` CPUs."""
    import ray

    init = ray_start(cpus)
    try:
        list(run_trials(spec, [0], "ray", cpus, fn=noop_trial))  # a worker up
        started = time.perf_counter()
        list(run_trials(spec, list(range(noop_tasks)), "ray", cpus, fn=noop_trial))
        per_task = (time.perf_counter() - started) / noop_tasks
        return init, wall(spec, "ray", cpus), per_task
    finally:
        ray.shutdown()


def study_walls(trials: int, duration: float, repeats: int) -> None:
    """The user's figure: wall time of a whole `hoop-sweep` run (a fresh process: its
    imports, the pool's start-up, the trials, the table; no figures) of `trials` ideal
    trials of `duration` s with --jobs 1 and --jobs 2, alternated `repeats` times
    (printed, with the speed-up of each pair and of the sums)."""
    import subprocess
    import sys
    import tempfile

    import yaml

    with tempfile.TemporaryDirectory() as folder:
        spec_path = os.path.join(folder, "spec.yaml")
        with open(spec_path, "w", encoding="utf-8") as f:
            yaml.safe_dump(spec_dict("ideal", duration, trials), f)
        walls: dict[int, list[float]] = {1: [], 2: []}
        for repeat in range(repeats):
            for jobs in (1, 2):
                out = os.path.join(folder, f"out-{repeat}-{jobs}")
                started = time.perf_counter()
                subprocess.run([sys.executable, "-m", "hoop_core.sweep.cli", spec_path,
                                "--jobs", str(jobs), "--out", out, "--no-figures",
                                "--quiet"], check=True, stdout=subprocess.DEVNULL)
                walls[jobs].append(time.perf_counter() - started)
            print(f"hoop-sweep, {trials} ideal trials of {duration:g} s, run {repeat + 1}: "
                  f"--jobs 1 {walls[1][-1]:.2f} s, --jobs 2 {walls[2][-1]:.2f} s, speed-up "
                  f"{walls[1][-1] / walls[2][-1]:.2f}x ({load()})", flush=True)
    print(f"hoop-sweep, {repeats} runs each: speed-up of the sums "
          f"{sum(walls[1]) / sum(walls[2]):.2f}x, per run "
          + ", ".join(f"{a / b:.2f}x" for a, b in zip(walls[1], walls[2], strict=True)))


def load() -> str:
    return "load average " + ", ".join(f"{v:.2f}" for v in os.getloadavg())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=12)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--arm-trials", type=int, default=3)
    parser.add_argument("--arm-duration", type=float, default=2.0)
    parser.add_argument("--no-ray", action="store_true")
    parser.add_argument("--no-rates", action="store_true",
                        help="skip the trials-per-CPU-second figures (timings only)")
    parser.add_argument("--ray-only", action="store_true", help="skip the CPU rates and "
                                                                "local timings")
    parser.add_argument("--study", type=int, metavar="TRIALS", default=0,
                        help="only the user's figure: whole hoop-sweep runs of TRIALS ideal "
                             "trials of --duration s, --jobs 1 against --jobs 2")
    parser.add_argument("--repeats", type=int, default=2, help="--study: runs of each")
    args = parser.parse_args()
    print(f"before: {load()}; {os.cpu_count()} CPUs")
    if args.study:
        study_walls(args.study, args.duration, args.repeats)
        print(f"after: {load()}")
        return
    ideal = spec_of("ideal", args.duration, args.trials)
    timings = None if args.ray_only else local(ideal, args)
    if not args.no_ray:
        ray_part(ideal, timings)
    print(f"after: {load()}")


def local(ideal, args) -> tuple[float, float]:
    """The CPU rates and the local backend's timings (printed); the wall times [s] of
    the ideal trials with 1 and 2 jobs."""
    if not args.no_rates:
        print(f"ideal pole, launch set: {cpu_rate(ideal)}")
    if args.arm_trials and not args.no_rates:
        launch = spec_of("talos_arm", args.arm_duration, args.arm_trials)
        print(f"TALOS arm, launch set: {cpu_rate(launch)}")
        orbit = spec_of("talos_arm", args.arm_duration, args.arm_trials, arm_orbit_fixed())
        print(f"TALOS arm, from its steady orbit: {cpu_rate(orbit)}")
    local1, cpu1, _ = timed(ideal, "local", 1)
    local2, cpu2, inside2 = timed(ideal, "local", 2)
    print(f"local, {ideal.trials} ideal trials: 1 job {local1:.2f} s, 2 jobs {local2:.2f} s "
          f"(pool start-up included), speed-up {local1 / local2:.2f}x ({load()})")
    print(f"local CPU: 1 job {cpu1:.2f} CPU-s, 2 jobs {cpu2:.2f} CPU-s for the sweep (of "
          f"which {inside2:.2f} inside the trials: the rest is the workers' start-up and "
          f"imports); on 2 idle cores the 2 jobs would take at least {cpu2 / 2:.2f} s: "
          f"speed-up bound {2 * cpu1 / cpu2:.2f}x")
    return local1, local2


def ray_part(ideal, timings: tuple[float, float] | None) -> None:
    """Ray's timings (printed), against the local wall times `timings` (1 and 2 jobs;
    None: measured here)."""
    local1, local2 = timings or (wall(ideal, "local", 1), wall(ideal, "local", 2))
    init1, ray1, task1 = ray_wall(ideal, 1)
    init2, ray2, task2 = ray_wall(ideal, 2)
    per_trial = local1 / ideal.trials
    per_30s = per_trial * 30.0 / ideal.duration  # a 30 s trial's wall time, by this bench's
    print(f"ray, no-op tasks: {task1 * 1e3:.1f} ms per task on 1 CPU, {task2 * 1e3:.1f} "
          f"ms on 2 CPUs; {task1 / per_trial:.2%} of this bench's trial (wall), "
          f"{task1 / per_30s:.2%} of a 30 s ideal trial's {per_30s:.2f} s ({load()})")
    print(f"ray, local runtime (ray.init {init1:.2f} s and {init2:.2f} s, excluded): "
          f"1 CPU {ray1:.2f} s, 2 CPUs {ray2:.2f} s, speed-up {ray1 / ray2:.2f}x; "
          f"overhead per trial vs local: 1 CPU {(ray1 - local1) / ideal.trials * 1e3:.0f} "
          f"ms ({(ray1 - local1) / ideal.trials / per_trial:.1%} of a trial), 2 CPUs "
          f"{(ray2 - local2) / ideal.trials * 1e3:.0f} ms "
          f"({(ray2 - local2) / ideal.trials / per_trial:.1%}) ({load()})")


if __name__ == "__main__":
    main()
