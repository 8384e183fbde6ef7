"""The starts of issue #14's "Measured on main" table on the arm, with the QP shaping
(hoop_core.arm.qp_shaping) against the unconstrained one: does the arm stay inside its
limits now?

Default arm scenario (`spin1.5_lh045`), offline arm loop (`run_arm_closed_loop`, truth
samples), from the steady orbit and six perturbations of it: the hoop 1 cm high, 2 cm
low, psi + 0.01 rad, gamma_dot + 5 %, gamma_dot - 10 %, theta + 0.5 rad, the pole's x +
5 mm (the hoop law is the paper's, unchanged: capturing is not the torque layer's job).
Prints a markdown table per shaping: the stop reason, the peak applied |tau|/limit, the
peak demand (the unconstrained shaping's torques) / limit, the peak |qdot|/limit, the
least position margin [rad], the ticks with a bound active per kind, and over the run's
last 2 s the hoop's max |z_o - z_od| [m] and |gamma_dot - gamma_dot_d| [rad/s] and the
least contact normal force [N].

With --figures DIR, writes the joint figure (`plot_arm_joints`: torque, speed and margin
envelopes against the limits) of each run to DIR/qp_start_<n>_<shaping>.png.

Run: .venv/bin/python bench/arm_qp_starts.py [--duration 10] [--shaping qp unconstrained]
     [--starts NAME ...] [--figures docs/figures/arm]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

from hoop_core.arm.closed_loop import run_arm_closed_loop
from hoop_core.arm.feasibility import ARM_SCENARIOS, DEFAULT_ARM_SCENARIO, steady_orbit_state
from hoop_core.arm.figures import plot_arm_joints

SCENARIO = ARM_SCENARIOS[DEFAULT_ARM_SCENARIO]
# name -> (index in q or nu, "q" | "nu", change: ("add", value) or ("scale", factor))
STARTS: dict[str, tuple[str, int, str, float]] = {
    "the steady orbit": ("q", 0, "add", 0.0),
    "hoop 1 cm high": ("q", 2, "add", 0.01),
    "hoop 2 cm low": ("q", 2, "add", -0.02),
    "psi + 0.01 rad": ("q", 1, "add", 0.01),
    "gamma_dot + 5 %": ("nu", 0, "scale", 1.05),
    "gamma_dot - 10 %": ("nu", 0, "scale", 0.90),
    "theta + 0.5 rad (phase)": ("q", 3, "add", 0.5),
    "pole x + 5 mm": ("q", 5, "add", 0.005),
}


def start_state(orbit: tuple[np.ndarray, np.ndarray], name: str
                ) -> tuple[np.ndarray, np.ndarray]:
    """The orbit's state (q: gamma, psi, z_o, theta, phi, x, y, alpha1, alpha2; nu:
    gamma_dot, psi_dot, pole rates) changed as STARTS[name] says."""
    q, nu = orbit[0].copy(), orbit[1].copy()
    which, index, how, value = STARTS[name]
    vector = q if which == "q" else nu
    vector[index] = vector[index] + value if how == "add" else vector[index] * value
    return q, nu


def row(name: str, orbit: tuple[np.ndarray, np.ndarray], duration: float,
        shaping: str, figures: Path | None) -> str:
    result = run_arm_closed_loop(SCENARIO, duration, start_state(orbit, name),
                                 shaping=shaping)
    run, log, arm = result.run, result.log, result.arm
    if figures is not None and log.tau.shape[0] >= 2:
        figures.mkdir(parents=True, exist_ok=True)
        number = list(STARTS).index(name)
        plot_arm_joints(result, figures / f"qp_start_{number}_{shaping}.png",
                        title=f"{name}, {shaping} shaping: {run.stop_reason}")
    reason = run.stop_reason if run.stop_reason == "completed" else run.stop_reason[7:]
    if log.tau.shape[0] < 2:
        return f"| {name} | {reason} | - | - | - | - | - | - | - | - |"
    usage = result.usage()
    demand = float((np.abs(log.tau_command) / arm.effort_limit).max())
    counts = result.bound_steps
    bounds = ", ".join(f"{kind} {count}" for kind, count in counts.items() if count) or "none"
    last = run.t >= run.t[-1] - 2.0
    z_err = float(np.abs(run.q[last, 2] - SCENARIO.z_od).max())
    gd_err = float(np.abs(run.nu[last, 0] - SCENARIO.gamma_dot_d).max())
    normal = float(np.nanmin(run.extra["arm_contact_normal"]))
    return (f"| {name} | {reason} | {usage.peak_effort_ratio:.2f} | {demand:.2f} | "
            f"{usage.peak_velocity_ratio:.2f} | {usage.limit_margin.min():.3f} | {bounds} "
            f"(of {log.tau.shape[0]}) | {z_err:.1e} | {gd_err:.1e} | {normal:.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--shaping", nargs="+", default=["qp", "unconstrained"])
    parser.add_argument("--starts", nargs="+", default=list(STARTS), choices=list(STARTS))
    parser.add_argument("--figures", type=Path, default=None)
    args = parser.parse_args()
    print(f"uptime: {os.popen('uptime').read().strip()}")
    orbit = steady_orbit_state(SCENARIO)
    for shaping in args.shaping:
        print(f"\nshaping {shaping}, {args.duration:g} s, truth samples:\n")
        print("| start | stop | peak \\|tau\\|/limit | peak demand/limit | peak \\|qdot\\|/limit"
              " | least margin [rad] | ticks with a bound active | last 2 s max "
              "\\|z_o - z_od\\| [m] | last 2 s max \\|gamma_dot - gamma_dot_d\\| [rad/s] "
              "| min normal force [N] |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for name in args.starts:
            print(row(name, orbit, args.duration, shaping, args.figures), flush=True)


if __name__ == "__main__":
    main()
