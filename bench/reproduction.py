"""Reproduction report: confirm or refute each point of SPEC §7 with the project's code.

Runs the offline closed loop (hoop_core, no ROS) in the variants that isolate each point
and writes docs/reproduction_results.json and figures into docs/figures/. The prose of
docs/reproduction.md quotes these numbers.

Run: .venv/bin/python bench/reproduction.py [--out docs]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from hoop_core import HoopPoleModel, Params
from hoop_core.closed_loop import LoopTiming, run_closed_loop
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.control.periodic_lqr import controllability_rank, floquet_multipliers
from hoop_core.control.proposition import proposition_3_1, zeta_norm
from hoop_core.control.zero_dynamics import linearize_zero_dynamics
from hoop_core.integrate import Trajectory
from hoop_core.plant import PLANT_DT, PLANT_METHOD
from hoop_core.plant_convergence import ERROR_BOUND, REFERENCE_DT, plant_step_errors
from hoop_core.report.figures import write_figures
from hoop_core.report.metrics import jsonable, summarize
from hoop_core.scenario import initial_state

PARAMS = Params.paper()
GAMMA_DOT_D = paper_gamma_dot_d(PARAMS.r_p, PARAMS.l_h)
Z_OD = 0.3
# The convergence study of the plant's integration, per method: steps per 5 ms period
# 1, 2, 4 (Dormand-Prince 5th order, the plant's) and 2, 3, 4, 5 (RK4).
CONVERGENCE_HORIZON = 10.0  # [s]; the error peaks at about 2 s
PLANT_STEPS = {"dopri5": (5e-3, 2.5e-3, 1.25e-3), "rk4": (2.5e-3, 5e-3 / 3, 1.25e-3, 1e-3)}


def run(model: HoopPoleModel, config: ControllerConfig, duration: float,
        init: dict[str, float] | None = None) -> tuple[Trajectory, dict]:
    """One offline run and its summary."""
    controller = HoopController(model, config)
    q0, nu0 = initial_state(model, init)
    traj = run_closed_loop(model, controller, q0, nu0, duration, LoopTiming())
    wall = float(traj.extra["wall_time"])
    summary = summarize(traj, PARAMS, model.pole_dofs, GAMMA_DOT_D, Z_OD,
                        realtime_factor=traj.t[-1] / wall)
    return traj, summary


def settling(traj: Trajectory) -> dict[str, float]:
    """z_o climb rate over its linear phase [m/s] and the time to within 2 mm of z_od."""
    t, z = traj.t, traj.q[:, 2]
    climb = (t > 1.0) & (t < 6.0)
    rate = float(np.polyfit(t[climb], z[climb], 1)[0]) if climb.sum() > 10 else math.nan
    outside = np.nonzero(np.abs(z - Z_OD) > 0.002)[0]
    settle = float(t[outside[-1] + 1]) if outside.size and outside[-1] + 1 < t.size else math.nan
    return {"z_o_climb_rate": rate, "z_o_settle_time": settle}


def steady_wobble(traj: Trajectory) -> dict[str, float]:
    """Steady amplitudes over the last 5 s: pole, inputs."""
    last = traj.t > traj.t[-1] - 5.0
    q, u = traj.q[last], traj.u[last]
    return {
        "x_y_abs_max": float(np.abs(q[:, 5:7] - q[:, 5:7].mean(axis=0)).max()),
        "alpha_abs_max": float(np.abs(q[:, 7:9]).max()),
        "force_abs_max": float(np.abs(u[:, :2]).max()),
        "torque_abs_max": float(np.abs(u[:, 2:]).max()),
    }


def physical_tilt_estimate() -> float:
    """asin(g0 / (l_h theta_dot w_hoop)) (SPEC §7.3), theta_dot = (l_h/r_p) gamma_dot_d and
    w_hoop = theta_dot - gamma_dot_d the hoop's spin about the vertical."""
    theta_dot = PARAMS.l_h / PARAMS.r_p * GAMMA_DOT_D
    return math.asin(PARAMS.g0 / (PARAMS.l_h * theta_dot * (theta_dot - GAMMA_DOT_D)))


def growth_rate(traj: Trajectory) -> float:
    """Exponential rate [1/s] of the pole's excursion, fitted where it is 0.1 .. 10 (m, rad)."""
    size = np.abs(traj.q[:, 5:]).max(axis=1)
    mask = (size > 0.1) & (size < 10.0)
    if mask.sum() < 10:
        return math.nan
    return float(np.polyfit(traj.t[mask], np.log(size[mask]), 1)[0])


def phase_drift(traj: Trajectory, at: float) -> float:
    """theta - theta(0) - theta_dot_d t at time `at` [rad]: how far a time-based gain
    lookup is off the measured phase."""
    theta_dot_d = PARAMS.l_h / PARAMS.r_p * GAMMA_DOT_D
    k = min(int(np.searchsorted(traj.t, at)), traj.t.size - 1)
    return float(traj.q[k, 3] - traj.q[0, 3] - theta_dot_d * traj.t[k])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("docs"))
    args = parser.parse_args()
    figures = args.out / "figures"
    model = HoopPoleModel(PARAMS, "xy_rxry")
    default = ControllerConfig.preset("default", GAMMA_DOT_D, Z_OD)
    paper = ControllerConfig.preset("paper", GAMMA_DOT_D, Z_OD)
    results: dict[str, object] = {}
    runs: dict[str, Trajectory] = {}

    print("default controller, 30 s")
    runs["default"], results["default"] = run(model, default, 30.0)
    results["default"].update(settling(runs["default"]))
    results["default"]["steady"] = steady_wobble(runs["default"])
    results["physical_tilt_estimate"] = physical_tilt_estimate()

    print("paper controller (as printed)")
    runs["paper"], results["paper"] = run(model, paper, 5.0)

    print("7.1: printed f_psi (xi_1 unsaturated) with the working LQR, from the paper's start")
    printed_bs = default.with_backstepping(xi1_saturation=None)
    runs["printed_fpsi"], results["printed_fpsi"] = run(model, printed_bs, 5.0)
    print("7.1: printed f_psi from z_o = 0.25")
    runs["printed_fpsi_near"], results["printed_fpsi_near"] = run(
        model, printed_bs, 30.0, {"z_o": 0.25})
    q0, nu0 = initial_state(model)
    results["zeta0_norm"] = zeta_norm(q0[:5], nu0[:2], paper.backstepping, PARAMS.l_h)
    results["proposition_3_1"] = proposition_3_1(paper.backstepping, PARAMS.l_h).as_dict()

    print("7.2: linearizations and the LQR designed on the printed one")
    for variant in ("printed", "exact"):
        lin = linearize_zero_dynamics(model, GAMMA_DOT_D, Z_OD, variant)
        results[f"open_loop_multipliers_{variant}"] = [
            float(abs(x)) for x in floquet_multipliers(lin.A_grid, lin.period)]
        results[f"drift_max_{variant}"] = np.abs(lin.drift).max(axis=0).tolist()
    lqr_printed = default.with_lqr(zero_dynamics="printed", gamma_scale=1.0)
    runs["printed_lqr"], results["printed_lqr"] = run(model, lqr_printed, 30.0)
    controller = HoopController(model, default)
    solution = controller.stabilizer.solution
    results["closed_loop_multipliers_default"] = [
        float(abs(x)) for x in solution.closed_loop_multipliers]
    results["riccati"] = {"method": solution.method, "iterations": solution.iterations,
                          "periodicity_residual": solution.periodicity_residual,
                          "riccati_residual": solution.riccati_residual}

    print("7.3: no null-space term")
    nonull = dataclasses.replace(default, nullspace=False)
    runs["no_nullspace"], results["no_nullspace"] = run(model, nonull, 5.0)
    nominal = {"z_o": Z_OD, "psi": 0.0, "phi": 0.0, "gamma_dot": GAMMA_DOT_D, "theta": 0.0}
    runs["no_nullspace_nominal"], results["no_nullspace_nominal"] = run(
        model, nonull, 3.0, nominal)
    results["no_nullspace_nominal"]["growth_rate"] = growth_rate(runs["no_nullspace_nominal"])

    print("7.4: gain looked up by time, 40 s")
    by_time = default.with_lqr(schedule="time")
    runs["time_schedule"], results["time_schedule"] = run(model, by_time, 40.0)
    results["default"]["phase_drift_26s"] = phase_drift(runs["default"], 26.0)

    print("plant step: convergence against a 0.25 ms reference, 10 s")
    results["plant_step_convergence"] = {
        "horizon": CONVERGENCE_HORIZON, "reference_dt": REFERENCE_DT, "plant_dt": PLANT_DT,
        "plant_method": PLANT_METHOD.name, "bound": ERROR_BOUND, "max_state_error": {},
    }
    for method, steps in PLANT_STEPS.items():
        errors = plant_step_errors(model, controller, q0, nu0, CONVERGENCE_HORIZON, steps,
                                   method=method)
        results["plant_step_convergence"]["max_state_error"][method] = {
            f"{dt * 1e3:.4g} ms": error for dt, error in errors.items()}

    print("7.6: controllability")
    for dofs in ("xyz", "xy_rxry"):
        other = HoopPoleModel(PARAMS, dofs)
        lin = linearize_zero_dynamics(other, GAMMA_DOT_D, Z_OD, "printed")
        rank, _ = controllability_rank(lin.A_grid, lin.B_grid, lin.period)
        results[f"controllability_rank_{dofs}"] = [rank, 2 * other.m]

    write_figures([("default", runs["default"]), ("paper", runs["paper"])], PARAMS,
                  "xy_rxry", GAMMA_DOT_D, Z_OD, figures / "default_vs_paper")
    write_figures([("default", runs["default"]), ("u_q = 0", runs["no_nullspace"])], PARAMS,
                  "xy_rxry", GAMMA_DOT_D, Z_OD, figures / "default_vs_no_nullspace")
    write_figures([("theta lookup", runs["default"]), ("time lookup", runs["time_schedule"])],
                  PARAMS, "xy_rxry", GAMMA_DOT_D, Z_OD, figures / "theta_vs_time_lookup")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "reproduction_results.json"
    path.write_text(json.dumps(jsonable(results), indent=2) + "\n")
    print(json.dumps(jsonable(results), indent=2))
    print(f"wrote {path} and figures under {figures}")


if __name__ == "__main__":
    main()
