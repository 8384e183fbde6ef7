"""Late commands offline (issue #16): does the loop stay inside its limits and meet SPEC §8's
objectives when a share of the ticks' commands come late, with the plant holding the last
command or extrapolating the last two (`hoop_core.late_command`)?

Each tick's command is late independently with probability `rate` (seeded); the plant then
applies the policy's command (`LateCommandPlant`, as hoop_sim in real time). Both plants
start on their steady orbit (the paper's start has a transient whose contact pulls for
45 ms even without late commands): the ideal pole (xy_rxry, the default controller,
truth samples) from the state of a 15 s run from the paper's start, and
TALOS's arm (`run_arm_closed_loop` from the default scenario's steady orbit: the late
ticks hold or extrapolate the joint torques, as /arm/effort_cmd in the graph). Verdict:
`capture_verdict` (SPEC §8: completes, tail errors, contact) and on the arm the peak
joint speed / limit. Prints a markdown table: per plant, rate and policy the runs inside
the objectives out of the seeds (Wilson 95 % interval), the worst tail errors and the
late ticks.

Run: .venv/bin/python bench/bench_late_commands.py [--plants ideal arm] [--rates 0.02 0.1]
     [--seeds 3] [--duration 30]
"""

from __future__ import annotations

import argparse

import numpy as np

from hoop_core.arm.arm_mode import ArmSetup
from hoop_core.arm.closed_loop import run_arm_closed_loop
from hoop_core.arm.feasibility import DEFAULT_ARM_SCENARIO, steady_orbit_state
from hoop_core.closed_loop import LoopTiming, run_closed_loop
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.late_command import LATE_POLICIES, LateCommandPlant
from hoop_core.model import HoopPoleModel
from hoop_core.params import Params
from hoop_core.report.capture import capture_verdict, wilson_interval
from hoop_core.scenario import initial_state

Z_OD = 0.3  # m, the ideal pole's desired height (hoop-offline's default)


SETTLE = 15.0  # s: the ideal pole's orbit is the state after this long from the paper's start


def ideal_loop() -> tuple[HoopPoleModel, HoopController, float]:
    """The ideal pole's model, controller and gamma_dot_d [rad/s]."""
    params = Params.paper()
    model = HoopPoleModel(params, "xy_rxry")
    gamma_dot_d = paper_gamma_dot_d(params.r_p, params.l_h)
    return model, HoopController(model, ControllerConfig.preset("default", gamma_dot_d,
                                                                Z_OD)), gamma_dot_d


def ideal_orbit() -> tuple[np.ndarray, np.ndarray]:
    """The ideal pole's state after SETTLE seconds from the paper's start (no late ticks)."""
    model, controller, _ = ideal_loop()
    run = run_closed_loop(model, controller, *initial_state(model, {}), SETTLE, LoopTiming())
    return run.q[-1], run.nu[-1]


def run_ideal(rate: float, seed: int, policy: str, duration: float,
              start: tuple[np.ndarray, np.ndarray]) -> dict[str, object]:
    """One ideal-pole run from `start` with late commands; the verdict and the late ticks."""
    model, controller, gamma_dot_d = ideal_loop()
    timing = LoopTiming()
    plant = LateCommandPlant(timing.model_plant(model), rate, seed, policy)
    run = run_closed_loop(plant, controller, *start, duration, timing)
    verdict = capture_verdict(run, duration, Z_OD, gamma_dot_d)
    return {**verdict, "late_ticks": plant.late_ticks, "ticks": plant.advances,
            "velocity_ratio": float("nan")}


def run_arm(rate: float, seed: int, policy: str, duration: float,
            start: tuple[np.ndarray, np.ndarray]) -> dict[str, object]:
    """One arm run from the steady orbit with late torques; the verdict, the peak joint
    speed / limit and the late ticks."""
    arm_run = run_arm_closed_loop(DEFAULT_ARM_SCENARIO, duration, start=start,
                                  late_command_rate=rate, late_seed=seed, late_policy=policy)
    scenario = arm_run.scenario
    verdict = capture_verdict(arm_run.run, duration, scenario.z_od, scenario.gamma_dot_d)
    return {**verdict, "late_ticks": arm_run.late_ticks, "ticks": len(arm_run.run.t) - 1,
            "velocity_ratio": arm_run.usage().peak_velocity_ratio}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plants", nargs="+", choices=("ideal", "arm"), default=["ideal", "arm"])
    parser.add_argument("--rates", nargs="+", type=float, default=[0.02, 0.1])
    parser.add_argument("--policies", nargs="+", choices=LATE_POLICIES, default=LATE_POLICIES)
    parser.add_argument("--seeds", type=int, default=3, help="runs per cell (seeds 0..n-1)")
    parser.add_argument("--duration", type=float, default=30.0, help="sim time per run [s]")
    args = parser.parse_args()
    print("| plant | late rate | policy | inside objectives | Wilson 95 % | worst tail "
          "gamma_dot err [rad/s] | worst tail z_o err [m] | peak qdot/limit | late ticks "
          "| failures |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for plant in args.plants:
        start = (steady_orbit_state(ArmSetup.named(DEFAULT_ARM_SCENARIO).scenario)
                 if plant == "arm" else ideal_orbit())
        for rate in args.rates:
            for policy in args.policies:
                rows = [run_ideal(rate, s, policy, args.duration, start) if plant == "ideal"
                        else run_arm(rate, s, policy, args.duration, start)
                        for s in range(args.seeds)]
                ok = sum(bool(r["captured"]) for r in rows)
                low, high = wilson_interval(ok, len(rows))
                failures = sorted({f for r in rows for f in r["capture_failures"]})
                print(f"| {plant} | {rate:g} | {policy} | {ok}/{len(rows)} | "
                      f"[{low:.2f}, {high:.2f}] | "
                      f"{max(r['tail_gamma_dot_err_max'] for r in rows):.2e} | "
                      f"{max(r['tail_z_o_err_max'] for r in rows):.2e} | "
                      f"{max(r['velocity_ratio'] for r in rows):.3f} | "
                      f"{sum(r['late_ticks'] for r in rows)}/"
                      f"{sum(r['ticks'] for r in rows)} | "
                      f"{'; '.join(failures)[:160]} |", flush=True)


if __name__ == "__main__":
    main()
