"""Benchmark of the ROS graph on TALOS's arm (plant talos_arm, issue #5): the default arm
scenario run by hoop-launch, and the per-tick cost of the arm's parts.

  * core timings (this process, median over batches; noisy on a shared machine): the
    inertia-shaping step (`InertiaShapingController.step`, goal <= 100 us), hoop_control's
    whole arm part per tick (`ArmModeController.pole_state` + `torques`: forward
    kinematics, limits, manipulability, shaping), and hoop_sim's arm plant per 5 ms
    period (`ArmTorquePlant.advance`: 5 RK4 steps of the coupled model and the F/T
    reading), along the states of an offline run of the scenario;
  * the lockstep graph (`hoop-launch --plant talos_arm --estimator E`, E = --estimator:
    camera, the graph's default, or truth_samples) over --duration of sim time
    (default 25 s): hoop_sim's
    real-time factor while ticking (goal >= 1), the hoop objectives of summary.json, per
    joint the peak |tau| / limit, |qdot| / limit and the least margin to a position limit,
    the saturation counts, the manipulability range, the start-up (the steady orbit
    computed by hoop_sim) from hoop_sim's log, and the CPU time of each process of the
    graph (user + system, from /proc sampled every 0.2 s: [s] and [ms] per 5 ms tick of
    sim time; the 2 cores are shared, so a node's CPU per tick is what it costs);
  * optionally (--realtime-duration S > 0) the same graph paced at 1x: held ticks (the
    plant integrated without a fresh command) and late commands.

Run: .venv/bin/python bench/bench_arm_graph.py [--duration 25] [--realtime-duration 0]
     [--estimator camera|truth_samples] [--out DIR] [--domain ID]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from hoop_core.arm.arm_mode import ArmModeController, ArmSetup
from hoop_core.arm.closed_loop import run_arm_closed_loop
from hoop_core.arm.feasibility import DEFAULT_ARM_SCENARIO
from hoop_core.arm.plant import ArmTorquePlant

RTF_GOAL = 1.0
SHAPING_GOAL_US = 100.0
SUMMARY_KEYS = ("gamma_dot_err_max", "z_o_err_max", "psi_abs_max", "phi_abs_max",
                "theta_dot_min", "contact_normal_min", "pole_xy_abs_max", "pole_alpha_abs_max",
                "pole_amplitude_growth", "pole_drift_rate")


def median_us(samples: list[float]) -> tuple[float, float]:
    """(median, 90th percentile) [us] of per-call times [s]."""
    values = np.array(samples) * 1e6
    return float(statistics.median(values)), float(np.percentile(values, 90))


def core_timings(repeat: int = 3) -> None:
    """Per-call times along the states of a 2 s offline run of the default scenario."""
    offline = run_arm_closed_loop(DEFAULT_ARM_SCENARIO, 2.0)
    log, u = offline.log, offline.run.u
    setup = ArmSetup.named(DEFAULT_ARM_SCENARIO)
    controller = ArmModeController(setup)
    n = log.tau.shape[0]
    shaping, glue = [], []
    for _ in range(repeat):
        controller.shaping.reset()
        for k in range(n):
            started = time.perf_counter()
            controller.shaping.step(log.q[k], log.v[k], u[k], log.wrist_wrench[k])
            shaping.append(time.perf_counter() - started)
        controller.shaping.reset()
        for k in range(n):
            started = time.perf_counter()
            controller.pole_state(log.q[k], log.v[k])
            controller.torques(log.q[k], log.v[k], u[k], log.wrist_wrench[k])
            glue.append(time.perf_counter() - started)
    plant = ArmTorquePlant(setup.scenario.params, controller.arm)
    start = setup.orbit_start(plant.arm)
    advance = []
    for _ in range(repeat):
        plant.reset(*start)
        for k in range(n):
            started = time.perf_counter()
            plant.advance(log.tau[k], setup.scenario.control_period)
            advance.append(time.perf_counter() - started)
    for label, samples, goal in (
            ("inertia-shaping step", shaping, SHAPING_GOAL_US),
            ("hoop_control arm part per tick (FK, limits, manipulability, shaping)", glue, None),
            ("hoop_sim arm plant per 5 ms period (RK4 1 ms + F/T reading)", advance, None)):
        p50, p90 = median_us(samples)
        goal_text = f" (goal <= {goal:g} us)" if goal else ""
        print(f"  {label}: median {p50:.0f} us, p90 {p90:.0f} us over {len(samples)} calls"
              f"{goal_text}")


def _process_cpu(pid: int) -> tuple[str, float] | None:
    """(name, user + system CPU time [s]) of a process from /proc: its `python -m`
    module, or None if it is gone or not a Python module process."""
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    if b"-m" not in argv[:-1]:
        return None
    name = argv[argv.index(b"-m") + 1].decode()
    return name, (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _children(pid: int) -> list[int]:
    """The direct children of a process (/proc/PID/task/*/children)."""
    found: list[int] = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            found += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            continue
    return found


def launch(out: Path, domain_id: int, estimator: str, *args: str
           ) -> tuple[dict, float, dict[str, float]]:
    """Run hoop-launch; (summary.json, wall time of the launch [s], CPU time [s] per
    process: the launcher and its node processes by module, sampled every 0.2 s)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    started = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "hoop_bringup.launch", "--quiet", "--out",
                             str(out), "--plant", "talos_arm", "--estimator", estimator,
                             *args], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    cpu: dict[str, float] = {}

    def sample() -> None:
        while proc.poll() is None:
            for pid in (proc.pid, *_children(proc.pid)):
                figures = _process_cpu(pid)
                if figures is not None:
                    cpu[figures[0]] = max(cpu.get(figures[0], 0.0), figures[1])
            time.sleep(0.2)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    stdout, stderr = proc.communicate()
    wall = time.perf_counter() - started
    sampler.join()
    if proc.returncode != 0:
        sys.exit(f"hoop-launch failed ({proc.returncode}):\n{stdout}\n{stderr}")
    return json.loads((out / "summary.json").read_text()), wall, cpu


def print_cpu(cpu: dict[str, float], wall: float, sim_time: float, period: float) -> None:
    """CPU time per process [s], per tick of sim time [ms] and as a share of the wall
    time of the launch."""
    ticks = sim_time / period
    print(f"  CPU per process over the launch ({wall:.1f} s wall, {ticks:.0f} ticks; "
          f"start-up included): " + "; ".join(
              f"{name.split('.')[-1]} {seconds:.1f} s = {1e3 * seconds / ticks:.2f} ms/tick "
              f"({100 * seconds / wall:.0f} %)" for name, seconds in
              sorted(cpu.items(), key=lambda item: -item[1])))


def startup_seconds(out: Path) -> str:
    """hoop_sim's logged time to compute the steady orbit."""
    match = re.search(r"steady orbit computed in ([0-9.]+) s",
                      (out / "logs" / "hoop_sim.log").read_text())
    return match.group(1) if match else "?"


def print_graph(summary: dict, wall: float, out: Path) -> None:
    """The lockstep run's figures."""
    rtf = summary["realtime_factor"]
    print(f"  real-time factor {rtf:.2f} (goal >= {RTF_GOAL:g}); launch wall time {wall:.1f} s "
          f"(steady orbit at start-up {startup_seconds(out)} s); command wait p50 "
          f"{summary['command_wait_ms_p50']:.2f} ms, p99 {summary['command_wait_ms_p99']:.2f} "
          f"ms; stop reason: {summary['stop_reason']}")
    print("  " + ", ".join(f"{key} {summary[key]:.3g}" for key in SUMMARY_KEYS
                           if isinstance(summary.get(key), float)))
    arm = summary["arm"]
    print(f"  arm ({arm['scenario']}): peak |tau|/limit {arm['peak_effort_ratio']:.3f}, peak "
          f"|qdot|/limit {arm['peak_velocity_ratio']:.3f} (binding: velocity "
          f"{arm['binding']['velocity']}, effort {arm['binding']['effort']}), least position "
          f"margin {arm['least_limit_margin']:.3f} rad, manipulability "
          f"{arm['manipulability_min']:.4f} .. {arm['manipulability_max']:.4f} (nominal "
          f"{arm['manipulability_nominal']:.4f}); residuals |z| {arm['residual_z_abs_max']:.1e}"
          f" m, |alpha3| {arm['residual_alpha3_abs_max']:.1e} rad")
    print(f"  saturation: {arm['saturation']}; hoop_sim saturated "
          f"{arm['sim_saturated_steps']:.0f} of {arm['periods']} periods")
    print("  | joint | peak \\|tau\\|/limit | peak \\|qdot\\|/limit | least margin [rad] | "
          "saturated periods |")
    print("  |---|---|---|---|---|")
    for name, figures in arm["joints"].items():
        print(f"  | {name} | {figures['effort_ratio']:.2f} | {figures['velocity_ratio']:.2f} | "
              f"{figures['limit_margin']:.3f} | {figures['saturated_periods']} |")


def main() -> None:
    """Run the benchmark and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=25.0)
    parser.add_argument("--realtime-duration", type=float, default=0.0)
    parser.add_argument("--estimator", choices=("camera", "truth_samples"), default="camera")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--domain", type=int, default=None,
                        help="ROS_DOMAIN_ID of the lockstep graph (the realtime one's is "
                             "the next; default 150 + pid % 50)")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="bench_arm_graph_"))
    domain = args.domain if args.domain is not None else 150 + os.getpid() % 50
    setup = ArmSetup.named(DEFAULT_ARM_SCENARIO)
    print(f"core, along a 2 s offline run of {DEFAULT_ARM_SCENARIO}:")
    core_timings()
    print(f"lockstep graph, {DEFAULT_ARM_SCENARIO}, estimator {args.estimator}, "
          f"{args.duration:g} s of sim time "
          f"(run folders in {out}):")
    summary, wall, cpu = launch(out / "lockstep", domain, args.estimator, "--mode",
                                "lockstep", "--duration", str(args.duration))
    print_graph(summary, wall, out / "lockstep")
    print_cpu(cpu, wall, args.duration, setup.scenario.control_period)
    if args.realtime_duration > 0.0:
        print(f"realtime graph at 1x, {args.realtime_duration:g} s:")
        summary, wall, cpu = launch(out / "realtime", domain + 1, args.estimator, "--mode",
                                    "realtime", "--duration", str(args.realtime_duration))
        print_cpu(cpu, wall, args.realtime_duration, setup.scenario.control_period)
        periods = max(summary["timer_periods"], 1)
        print(f"  held ticks {summary['held_ticks']:.0f} of {periods:.0f} "
              f"({100 * summary['held_ticks'] / periods:.2f} %), late commands "
              f"{summary['late_commands']:.0f}, missed ticks {summary['missed_ticks']:.0f}; "
              f"real-time factor {summary['realtime_factor']:.3f}; {summary['stop_reason']}")


if __name__ == "__main__":
    main()
