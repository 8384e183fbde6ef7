"""Closed loop on the arm plant (issue #5): the paper's controller on TALOS's left arm
carrying the real 0.5 kg pole and the hoop, the default arm scenario, offline.

From the scenario's steady orbit (the ideal plant's state after 15 s, put onto the arm by
inverse kinematics) the loop runs on the coupled arm + pole + hoop model
(`hoop_core.arm.closed_loop.run_arm_closed_loop`) and, for comparison, on the ideal plant
(the 10 kg apparent pole itself) from the same state. Prints, as markdown: the hoop
objectives and the pole motion (`hoop_core.report.metrics.summarize` on the model's pole
coordinates) side by side, the pole's periodicity, per joint the peak torque and speed
against the limits, the margins to the position limits and the saturation counts, the
manipulability, and the real-time factor and the coupled dynamics' evaluation time.
Writes docs/figures/arm/closed_loop_joints.png and closed_loop_hoop.png (under --out).

Run: .venv/bin/python bench/arm_closed_loop.py [--duration 25] [--out docs]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import matplotlib
from bench_core import median_us  # bench/ is on sys.path when this script runs

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hoop_core.arm.closed_loop import ArmLoopRun, build_arm_loop, run_arm_closed_loop  # noqa: E402
from hoop_core.arm.feasibility import (  # noqa: E402
    ARM_SCENARIOS,
    DEFAULT_ARM_SCENARIO,
    run_scenario,
    steady_orbit_state,
)
from hoop_core.arm.figures import plot_arm_joints  # noqa: E402
from hoop_core.arm.plant import arm_state  # noqa: E402
from hoop_core.integrate import Trajectory  # noqa: E402
from hoop_core.params import Params  # noqa: E402
from hoop_core.report.metrics import summarize, theta_dot  # noqa: E402

WINDOW = 5.0  # s: the periodicity is measured over the run's last WINDOW seconds
SUMMARY_KEYS = (
    ("gamma_dot_err_max", "max \\|gamma_dot - gamma_dot_d\\| (last 10 s) [rad/s]", "{:.1e}"),
    ("z_o_err_max", "max \\|z_o - z_od\\| (last 10 s) [m]", "{:.1e}"),
    ("psi_abs_max", "max \\|psi\\| (last 10 s) [rad]", "{:.1e}"),
    ("phi_abs_max", "max \\|phi\\| (last 10 s) [rad]", "{:.1e}"),
    ("theta_dot_min", "min theta_dot [rad/s]", "{:.2f}"),
    ("pole_xy_abs_max", "max \\|x\\|, \\|y\\| [m]", "{:.4f}"),
    ("pole_alpha_abs_max", "max \\|alpha1\\|, \\|alpha2\\| [rad]", "{:.4f}"),
    ("pole_xy_amplitude", "xy amplitude, last 5 s [m]", "{:.4f}"),
    ("pole_alpha_amplitude", "alpha amplitude, last 5 s [rad]", "{:.4f}"),
    ("pole_amplitude_growth", "amplitude growth (last 5 s / the 5 s before)", "{:.4f}"),
    ("pole_drift_rate", "pole drift rate [m/s]", "{:.1e}"),
    ("realtime_factor", "real-time factor", "{:.2f}"),
)


def period_deviation(run: Trajectory, params: Params, window: float
                     ) -> tuple[float, np.ndarray]:
    """(orbit period [s], max |q_p(t) - q_p(t - period)| (4) over the last `window` s): the
    period from the mean theta_dot there (3)."""
    t, q, nu = run.t, run.q, run.nu
    last = t >= t[-1] - window
    period = 2.0 * math.pi / float(theta_dot(q, nu, params)[last].mean())
    shifted = np.column_stack([np.interp(t[last] - period, t, q[:, 5 + i]) for i in range(4)])
    return period, np.abs(q[last, 5:] - shifted).max(axis=0)


def print_summaries(arm_run: ArmLoopRun, ideal: Trajectory) -> None:
    """The hoop objectives and pole motion, ideal plant and arm plant side by side."""
    scenario = arm_run.scenario
    params = scenario.params
    ideal_summary = summarize(ideal, params, "xy_rxry", scenario.gamma_dot_d, scenario.z_od,
                              float(ideal.t[-1]) / float(ideal.extra["wall_time"]))
    arm_summary = arm_run.summary()
    print("\n| metric | ideal plant (10 kg pole) | arm plant |")
    print("|---|---|---|")
    for key, label, fmt in SUMMARY_KEYS:
        print(f"| {label} | {fmt.format(ideal_summary[key])} | {fmt.format(arm_summary[key])} |")
    print("| max \\|u\\| (x, y, alpha1, alpha2) [N, N m] | "
          + ", ".join(f"{v:.1f}" for v in ideal_summary["u_abs_max"]) + " | "
          + ", ".join(f"{v:.1f}" for v in arm_summary["u_abs_max"]) + " |")
    print(f"| stop reason | {ideal_summary['stop_reason']} | {arm_summary['stop_reason']} |")
    print(f"\narm residuals: max |z| {arm_summary['residual_z_abs_max']:.1e} m, max |alpha3| "
          f"{arm_summary['residual_alpha3_abs_max']:.1e} rad; least hoop normal force on the "
          f"arm plant {arm_summary['arm_contact_normal_min']:.2f} N")
    arm_traj = arm_run.run
    n = min(arm_traj.t.size, ideal.t.size)
    gap = np.abs(arm_traj.q[:n, 5:] - ideal.q[:n, 5:]).max(axis=0)
    print("max |q_p(arm) - q_p(ideal)| over the run (x, y, alpha1, alpha2): "
          + ", ".join(f"{v:.1e}" for v in gap))
    for label, run in (("ideal", ideal), ("arm", arm_traj)):
        period, deviation = period_deviation(run, params, WINDOW)
        amplitude = np.abs(run.q[run.t >= run.t[-1] - WINDOW, 5:]).max(axis=0)
        print(f"periodicity ({label}): orbit period {period:.4f} s; over the last {WINDOW:g} s "
              "max |q_p(t) - q_p(t - period)| / max |q_p| = "
              + ", ".join(f"{d / a:.1e}" for d, a in zip(deviation, amplitude, strict=True)))


def print_joints(arm_run: ArmLoopRun) -> None:
    """Per joint: peak torque and speed against the limits, margins, saturation."""
    arm, log = arm_run.arm, arm_run.log
    usage = arm_run.usage()
    demand = np.abs(log.tau_command).max(axis=0) / arm.effort_limit
    print("\n| joint | peak \\|tau\\|/limit | peak \\|tau demand\\|/limit | peak \\|qdot\\|/limit "
          "| least margin to a position limit [rad] | saturated periods |")
    print("|---|---|---|---|---|---|")
    for j, name in enumerate(arm.joint_names):
        print(f"| {name} | {usage.effort_ratio[j]:.2f} | {demand[j]:.2f} | "
              f"{usage.velocity_ratio[j]:.2f} | {usage.limit_margin[j]:.3f} | "
              f"{arm_run.saturated_joint_steps[j]} |")
    low, high = usage.manipulability_range
    print(f"manipulability {low:.4f} .. {high:.4f} (nominal {usage.manipulability_nominal:.4f})")
    print(arm_run.saturation)


def plot_hoop(arm_run: ArmLoopRun, ideal: Trajectory, path: Path) -> None:
    """Hoop errors over the run and the pole's last second, arm plant against ideal."""
    scenario, run = arm_run.scenario, arm_run.run
    fig, axes = plt.subplots(3, 2, figsize=(11, 8))
    for label, traj, style in (("ideal plant", ideal, "--"), ("arm plant", run, "-")):
        axes[0, 0].plot(traj.t, 1e3 * (traj.q[:, 2] - scenario.z_od), style, label=label)
        axes[0, 1].plot(traj.t, traj.nu[:, 0] - scenario.gamma_dot_d, style, label=label)
        axes[1, 0].plot(traj.t, traj.q[:, 1], style, label=f"psi, {label}")
        axes[1, 0].plot(traj.t, traj.q[:, 4], style, label=f"phi, {label}")
        last = traj.t >= traj.t[-1] - 1.0
        for i, name in enumerate(("x", "y")):
            axes[1, 1].plot(traj.t[last], 1e3 * traj.q[last, 5 + i], style,
                            label=f"{name}, {label}")
        for i, name in enumerate(("alpha1", "alpha2")):
            axes[2, 0].plot(traj.t[last], traj.q[last, 7 + i], style, label=f"{name}, {label}")
    axes[2, 1].plot(run.t, 1e3 * run.extra["arm_residual_z"], label="z [mm]")
    axes[2, 1].plot(run.t, 1e3 * run.extra["arm_residual_alpha3"], label="alpha3 [mrad]")
    titles = ("z_o - z_od [mm]", "gamma_dot - gamma_dot_d [rad/s]", "psi, phi [rad]",
              "pole x, y [mm], last second", "pole alpha1, alpha2 [rad], last second",
              "arm residuals (not in the model)")
    for ax, title in zip(axes.flat, titles, strict=True):
        ax.set_title(title, fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    _save(fig, path)


def _save(fig: plt.Figure, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"  wrote {path}")


def dynamics_timing(orbit: tuple[np.ndarray, np.ndarray]) -> None:
    """Median time of the coupled model's forward dynamics and state derivative."""
    plant, _ = build_arm_loop(ARM_SCENARIOS[DEFAULT_ARM_SCENARIO])
    q_arm, v_arm = arm_state(plant.arm, orbit[0][5:], orbit[1][2:])
    q = np.concatenate([orbit[0][:5], q_arm])
    nu = np.concatenate([orbit[1][:2], v_arm])
    tau = plant.arm.gravity_torque(q_arm)
    y = np.concatenate([q, nu])
    coupled, ideal = plant.coupled, plant.model
    print(f"\ncoupled model (arm carrier, 12 joints): forward_dynamics "
          f"{median_us(lambda: coupled.forward_dynamics(q, nu, tau), repeat=5):.0f} us, rhs "
          f"{median_us(lambda: coupled.rhs(y, tau), repeat=5):.0f} us median; xy_rxry model: rhs "
          f"{median_us(lambda: ideal.rhs(np.concatenate(orbit), np.zeros(4)), repeat=5):.0f} us")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=25.0, help="simulated time [s]")
    parser.add_argument("--out", type=Path, default=Path("docs"), help="docs folder")
    args = parser.parse_args()
    scenario = ARM_SCENARIOS[DEFAULT_ARM_SCENARIO]
    figures = args.out / "figures" / "arm"
    figures.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    orbit = steady_orbit_state(scenario)
    print(f"{scenario.name}: steady orbit (ideal plant, 15 s) in "
          f"{time.perf_counter() - started:.1f} s wall")
    _, ideal = run_scenario(scenario, args.duration, start=orbit)
    arm_run = run_arm_closed_loop(scenario, args.duration, start=orbit)
    print(f"arm plant: {args.duration:g} s simulated in {arm_run.wall_time:.1f} s wall, "
          f"{arm_run.realtime_factor:.2f}x real time ({arm_run.run.stop_reason}); ideal "
          f"plant {float(ideal.extra['wall_time']):.1f} s wall")
    print_summaries(arm_run, ideal)
    print_joints(arm_run)
    dynamics_timing(orbit)
    print(f"  wrote {plot_arm_joints(arm_run, figures / 'closed_loop_joints.png')}")
    plot_hoop(arm_run, ideal, figures / "closed_loop_hoop.png")


if __name__ == "__main__":
    main()
