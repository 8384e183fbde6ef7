"""Arm feasibility report (SPEC §5, issue #5): can TALOS's left arm hold the hoop's pole?

For each arm scenario (hoop_core.arm.feasibility.ARM_SCENARIOS) the offline closed loop
(ideal plant) runs 20 s; along its last 5 s the arm's inverse kinematics and dynamics
(0.5 kg pole, the hoop's reaction wrench) give peak |qdot|/limit and |tau|/limit for three
grasps. Then, for the default arm scenario: a sweep of the grasp point, the per-joint
figures, the transient from the paper's start against a start on the steady orbit, the
velocity-dependent share of the torques, and the inertia-shaping controller on the arm
plant (a wrench step, a one-period replay along the wobble, the step's timing).

Prints the tables; writes PNG figures under <out>/figures/arm/. docs/arm.md quotes them.
Offline runs are cached as NPZ files in --cache (delete it after changing the loop).

Run: .venv/bin/python bench/arm_feasibility.py [--out docs] [--cache DIR]
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

from hoop_core.arm.feasibility import (  # noqa: E402
    ARM_SCENARIOS,
    DEFAULT_ARM_SCENARIO,
    DEFAULT_GRASP,
    ArmMotion,
    ArmScenario,
    Feasibility,
    Wobble,
    arm_along_wobble,
    feasibility,
    run_scenario,
    steady_orbit_state,
    steady_wobble,
)
from hoop_core.arm.inertia_shaping import (  # noqa: E402
    ApparentBody,
    InertiaShapingController,
    rk4_arm_step,
    simulate_arm,
)
from hoop_core.arm.talos import (  # noqa: E402
    GRASP_NAMES,
    MODEL_INDEX,
    RESIDUAL_INDEX,
    PoleMount,
    TalosArm,
    coordinates_to_accel,
    grasp_offset,
)
from hoop_core.integrate import COMPLETED, Trajectory  # noqa: E402
from hoop_core.model import HoopPoleModel  # noqa: E402
from hoop_core.params import Params  # noqa: E402
from hoop_core.scenario import initial_state  # noqa: E402

DURATION = 20.0  # s of each offline run
WINDOW = 5.0  # s: the steady wobble is the run's last WINDOW seconds
STEADY_GROWTH = 1.05  # a wobble growing more than this over its window is not steady
SWEEP_SCENARIOS = (DEFAULT_ARM_SCENARIO, "spin2_lh045_400hz", "spin3_400hz", "spin2")
BODY = ApparentBody.from_params(Params.paper())
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


# ---- offline runs, cached ---------------------------------------------------------------
def cached_run(scenario: ArmScenario, duration: float, cache: Path,
               start: tuple[np.ndarray, np.ndarray] | None = None
               ) -> tuple[HoopPoleModel, Trajectory]:
    """run_scenario, read from / written to an NPZ in `cache` keyed by its inputs."""
    key = repr((dataclasses.astuple(scenario), duration,
                None if start is None else np.concatenate(start).round(12).tolist()))
    path = cache / f"{scenario.name}-{hashlib.sha1(key.encode()).hexdigest()[:12]}.npz"
    model = HoopPoleModel(scenario.params, "xy_rxry")
    if path.exists():
        with np.load(path) as data:
            return model, Trajectory(t=data["t"], q=data["q"], nu=data["nu"], u=data["u"],
                                     stop_reason=str(data["stop_reason"]))
    started = time.perf_counter()
    model, run = run_scenario(scenario, duration, start)
    print(f"  ran {scenario.name} for {duration:.0f} s in {time.perf_counter() - started:.1f} s"
          f" ({run.stop_reason})")
    cache.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, t=run.t, q=run.q, nu=run.nu, u=run.u,
                        stop_reason=np.array(run.stop_reason))
    return model, run


def arm_for(grasp: str | float) -> TalosArm:
    """The arm with the pole held at a named grasp or at com_above_grasp [m]."""
    offset = grasp_offset(grasp) if isinstance(grasp, str) else grasp
    return TalosArm(PoleMount(com_above_grasp=offset))


def _log_axis(ax: plt.Axes) -> None:
    """Log y axis with plain tick labels."""
    ax.set_yscale("log")
    ax.yaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
    ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())


def _save(fig: plt.Figure, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"  wrote {path}")


# ---- 1. the scenario table -------------------------------------------------------------
def scenario_table(cache: Path) -> tuple[dict[str, Wobble], dict[str, dict[str, Feasibility]]]:
    """Every scenario x grasp; prints the table like SPEC §5's."""
    wobbles: dict[str, Wobble] = {}
    results: dict[str, dict[str, Feasibility]] = {}
    arms = {grasp: arm_for(grasp) for grasp in GRASP_NAMES}
    lines = ["| scenario | theta_dot [rad/s] | steady wobble max \\|xy\\|, \\|alpha\\| | "
             "hoop force [N] | lower-end grasp | grasp at COM | grasp near the top |",
             "|---|---|---|---|---|---|---|"]
    for name, scenario in ARM_SCENARIOS.items():
        model, run = cached_run(scenario, DURATION, cache)
        rate = f"{1.0 / scenario.control_period:.0f} Hz"
        label = f"{name} (spin x{scenario.spin:g}, l_h {scenario.l_h:g}, {rate})"
        if run.stop_reason != COMPLETED:
            lines.append(f"| {label} | - | stops: {run.stop_reason} | - | - | - | - |")
            continue
        wobble = steady_wobble(model, run, WINDOW)
        xy, alpha = wobble.amplitude
        if wobble.growth > STEADY_GROWTH:
            lines.append(f"| {label} | {wobble.theta_dot.mean():.1f} | not steady: grows x"
                         f"{wobble.growth:.2f} in {WINDOW / 2:g} s ({xy:.3f} m, {alpha:.3f} rad"
                         ") | - | - | - | - |")
            continue
        wobbles[name] = wobble
        results[name] = {g: feasibility(arm, arm_along_wobble(arm, wobble))
                         for g, arm in arms.items()}
        cells = [f"{r.peak_velocity_ratio:.2f} / {r.peak_effort_ratio:.2f}"
                 + (" **ok**" if r.feasible else "") for r in results[name].values()]
        lines.append(f"| {label} | {wobble.theta_dot.mean():.1f} | {xy:.3f} m, {alpha:.3f} rad"
                     f" | {wobble.peak_hoop_force:.1f} | " + " | ".join(cells) + " |")
    print("\npeak |qdot|/limit / |tau|/limit (ok: inside every velocity, effort and position "
          "limit)")
    print("\n".join(lines))
    return wobbles, results


def plot_table(results: dict[str, dict[str, Feasibility]], path: Path) -> None:
    """Grouped bars of the table's ratios."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), sharey=True)
    names = list(results)
    width = 0.8 / len(GRASP_NAMES)
    for ax, kind in zip(axes, ("velocity", "effort"), strict=True):
        for i, grasp in enumerate(GRASP_NAMES):
            values = [getattr(results[n][grasp], f"peak_{kind}_ratio") for n in names]
            ax.bar(np.arange(len(names)) + (i - 1) * width, values, width, label=grasp)
        ax.axhline(1.0, color="k", lw=1)
        ax.set_xticks(np.arange(len(names)), names, rotation=20, ha="right")
        _log_axis(ax)
        ax.set_title(f"peak |{'qdot' if kind == 'velocity' else 'tau'}| / limit (max over "
                     "joints)")
        ax.grid(True, axis="y", which="both", alpha=0.3)
    axes[0].legend()
    _save(fig, path)


# ---- 2. the grasp sweep -------------------------------------------------------------------
def grasp_sweep(wobbles: dict[str, Wobble], path: Path) -> None:
    """Peak ratios against the grasp point, for the steady scenarios of SWEEP_SCENARIOS."""
    offsets = np.linspace(0.35, -0.35, 15)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharex=True)
    print("\ngrasp sweep: com_above_grasp [m] -> peak |qdot|/limit / |tau|/limit")
    for name in (n for n in SWEEP_SCENARIOS if n in wobbles):
        peaks = []
        for offset in offsets:
            arm = arm_for(float(offset))
            peaks.append(feasibility(arm, arm_along_wobble(arm, wobbles[name])))
        velocity = [p.peak_velocity_ratio for p in peaks]
        effort = [p.peak_effort_ratio for p in peaks]
        axes[0].plot(offsets, velocity, "o-", label=name)
        axes[1].plot(offsets, effort, "o-", label=name)
        best = int(np.argmin(np.maximum(velocity, effort)))
        print(f"  {name:20s} " + "  ".join(
            f"{o:+.2f}: {v:.2f}/{e:.2f}" for o, v, e in
            zip(offsets[::2], velocity[::2], effort[::2], strict=True))
              + f"   best max(ratio) {max(velocity[best], effort[best]):.2f} at "
                f"{offsets[best]:+.2f} m")
    for ax, title in zip(axes, ("peak |qdot| / limit", "peak |tau| / limit"), strict=True):
        ax.axhline(1.0, color="k", lw=1)
        ax.set_xlabel("pole centre of mass above the grasp [m] (-0.35: top end, 0.35: lower end)")
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
    axes[0].legend()
    _save(fig, path)


# ---- 3. the default scenario, joint by joint ------------------------------------------------
def default_details(results: dict[str, Feasibility], wobble: Wobble, arm: TalosArm,
                    path: Path) -> ArmMotion:
    """Per-joint table and time series of the default scenario and grasp."""
    motion = arm_along_wobble(arm, wobble)
    print(f"\ndefault: {DEFAULT_ARM_SCENARIO}, grasp {DEFAULT_GRASP} (com_above_grasp "
          f"{arm.mount.com_above_grasp:+.2f} m)")
    print("| joint | vel. limit [rad/s] | peak \\|qdot\\|/limit | effort limit [N m] | peak "
          "\\|tau\\|/limit | least margin to a position limit [rad] |")
    print("|---|---|---|---|---|---|")
    result = results[DEFAULT_GRASP]
    for j, name in enumerate(arm.joint_names):
        print(f"| {name} | {arm.velocity_limit[j]:.2f} | {result.velocity_ratio[j]:.2f} | "
              f"{arm.effort_limit[j]:.2f} | {result.effort_ratio[j]:.2f} | "
              f"{result.limit_margin[j]:.3f} |")
    low, high = result.manipulability_range
    print(f"manipulability along the run {low:.4f} .. {high:.4f} (nominal "
          f"{result.manipulability_nominal:.4f}); worst IK error {result.ik_error:.1e}")
    for grasp, other in results.items():
        print(f"  {grasp:10s} binding joints (velocity, effort): {other.binding()}")
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    last = motion.t >= motion.t[-1] - 1.0
    t = motion.t[last] - motion.t[last][0]
    for j, name in enumerate(arm.joint_names):
        axes[0].plot(t, motion.qdot[last, j] / arm.velocity_limit[j], label=name[:10])
        axes[1].plot(t, motion.tau[last, j] / arm.effort_limit[j], label=name[:10])
    axes[2].plot(t, motion.manipulability[last] / result.manipulability_nominal)
    for ax, label in zip(axes, ("qdot / limit", "tau / limit", "manipulability / nominal"),
                         strict=True):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    for ax in axes[:2]:
        ax.axhline(1.0, color="k", lw=1)
        ax.axhline(-1.0, color="k", lw=1)
    axes[0].legend(ncol=7, fontsize=7, loc="upper center")
    axes[2].set_xlabel("t [s] (last second of the steady window)")
    fig.suptitle(f"{DEFAULT_ARM_SCENARIO}, grasp {DEFAULT_GRASP}: the arm along the steady "
                 "wobble")
    _save(fig, path)
    return motion


def velocity_share(arm: TalosArm, wobble: Wobble, motion: ArmMotion) -> None:
    """The velocity-dependent terms (Coriolis and centrifugal C(q, qdot) qdot in nle,
    M J^+ J_dot qdot): their torque, and the pole acceleration error of a controller
    leaving them out (tau = rnea(q, 0, J^+ A) - J^T w)."""
    model, data, frame = arm.model, arm.data, arm.pole_frame
    s, s_dot, s_dd = np.zeros(6), np.zeros(6), np.zeros(6)
    torque = np.empty_like(motion.tau)
    error, accel = np.empty((motion.t.size, 6)), np.empty((motion.t.size, 6))
    for k in range(motion.t.size):
        q, qdot = motion.q[k], motion.qdot[k]
        s[MODEL_INDEX], s_dot[MODEL_INDEX] = wobble.q_p[k], wobble.qp_dot[k]
        s_dd[MODEL_INDEX] = wobble.qp_dd[k]
        J = arm.pole_jacobian(q)
        accel[k] = coordinates_to_accel(s, s_dot, s_dd)
        static = pin.rnea(model, data, q, np.zeros(7), np.linalg.pinv(J) @ accel[k])
        torque[k] = motion.tau[k] - (static - J.T @ wobble.hoop_wrench[k])
        qdd = pin.aba(model, data, q, qdot, static)  # the hoop wrench term cancels
        pin.forwardKinematics(model, data, q, qdot, qdd)
        error[k] = pin.getFrameClassicalAcceleration(model, data, frame, _LWA).vector - accel[k]
    share = np.abs(torque).max(axis=0) / arm.effort_limit
    scale = [np.linalg.norm(accel[:, :3], axis=1).max(), np.linalg.norm(accel[:, 3:], axis=1).max()]
    lost = [np.linalg.norm(error[:, :3], axis=1).max() / scale[0],
            np.linalg.norm(error[:, 3:], axis=1).max() / scale[1]]
    print("velocity-dependent torque (C(q, qdot) qdot, M J^+ J_dot qdot), peak / limit per "
          "joint: " + " ".join(f"{v:.2f}" for v in share))
    print(f"  left out, the pole's acceleration errs by up to {100 * lost[0]:.0f} % "
          f"(translation) and {100 * lost[1]:.0f} % (rotation) of the wobble's peak "
          f"acceleration ({scale[0]:.1f} m/s^2, {scale[1]:.1f} rad/s^2)")


def shaping_timing(arm: TalosArm, motion: ArmMotion, wobble: Wobble) -> None:
    """Median wall time of InertiaShapingController.step along the wobble's states."""
    controller = InertiaShapingController(arm, BODY, lookahead=0.0025)
    u = np.array([1.0, -1.0, 0.1, 0.1])
    timings = []
    for _ in range(5):
        for k in range(motion.t.size):
            started = time.perf_counter()
            controller.step(motion.q[k], motion.qdot[k], u, wobble.hoop_wrench[k])
            timings.append(time.perf_counter() - started)
    us = 1e6 * np.array(timings)
    print(f"InertiaShapingController.step: median {np.median(us):.0f} us, 90th percentile "
          f"{np.percentile(us, 90):.0f} us over {us.size} calls (this machine)")


# ---- 4. the transient ------------------------------------------------------------------------
def transient(scenario: ArmScenario, arm: TalosArm, cache: Path, path: Path) -> None:
    """Peak ratios per 1 s window: from the paper's initial state, from the targets with
    the pole at rest, and from a state on the steady orbit."""
    model, from_paper = cached_run(scenario, DURATION, cache)
    at_target = initial_state(model, {"z_o": scenario.z_od, "psi": 0.0, "phi": 0.0,
                                      "gamma_dot": scenario.gamma_dot_d})
    _, from_target = cached_run(scenario, 10.0, cache, start=at_target)
    _, from_orbit = cached_run(scenario, 10.0, cache, start=steady_orbit_state(scenario, 15.0))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    print("\ntransient: peak |qdot|/limit / |tau|/limit per 0.5 s window (every second one)")
    for label, run in (("from the paper's initial state", from_paper),
                       ("from z_o = z_od, psi = phi = 0, q_p = 0", from_target),
                       ("from the steady orbit (state at t = 15 s)", from_orbit)):
        wobble = steady_wobble(model, run, run.t[-1] - run.t[0])
        motion = arm_along_wobble(arm, wobble)
        starts = np.arange(0.0, run.t[-1] - 0.25, 0.5)
        peaks = np.array([[np.abs(values[(motion.t >= a) & (motion.t < a + 0.5)]).max(axis=0)
                           .__truediv__(limit).max() for a in starts]
                          for values, limit in ((motion.qdot, arm.velocity_limit),
                                                (motion.tau, arm.effort_limit))])
        whole = feasibility(arm, motion)
        print(f"  {label}: " + " ".join(f"{a:g}s:{v:.2f}/{e:.2f}" for a, v, e in
                                       zip(starts[::2], *peaks[:, ::2], strict=True))
              + f"; whole run {whole.peak_velocity_ratio:.2f}/{whole.peak_effort_ratio:.2f}")
        for ax, values in zip(axes, peaks, strict=True):
            ax.step(starts, values, where="post", label=label)
    for ax, title in zip(axes, ("peak |qdot| / limit", "peak |tau| / limit"), strict=True):
        ax.axhline(1.0, color="k", lw=1)
        _log_axis(ax)
        ax.set_xlabel("window start [s]")
        ax.set_title(f"{scenario.name}, grasp {DEFAULT_GRASP}: {title} per 0.5 s",
                     fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend()
    _save(fig, path)


# ---- 5. the inertia-shaping controller on the arm plant ------------------------------------
def shaping_step(arm: TalosArm, path: Path) -> None:
    """A step in u from rest on the arm plant: pole accelerations against the apparent
    body's u / m_p, u / I_tilt."""
    u = np.array([10.0, -5.0, 0.5, -0.3])
    target = u / [BODY.mass, BODY.mass, BODY.transverse_inertia, BODY.transverse_inertia]
    cases = (("200 Hz, torques for the measured state", 0.005, 0.0),
             ("200 Hz, half a period ahead", 0.005, 0.0025),
             ("1 kHz, half a period ahead", 0.001, 0.0005))
    fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
    names = ("x_dd [m/s^2]", "y_dd [m/s^2]", "alpha1_dd [rad/s^2]", "alpha2_dd [rad/s^2]")
    print("\nwrench step on the arm plant (grasp near_top, u = [10 N, -5 N, 0.5 N m, -0.3 N m] "
          "from rest, 0.3 s): max relative error of the pole's acceleration")
    for label, period, lookahead in cases:
        controller = InertiaShapingController(arm, BODY, lookahead=lookahead)
        substeps = 10
        run = simulate_arm(controller, arm.q_nominal, np.zeros(7), lambda t: (u, None), 0.3,
                           period, period / substeps)
        rates = np.array([arm.pole_state(q, v).s_dot for q, v in
                          zip(run.q[::substeps], run.v[::substeps], strict=True)])
        mean = np.diff(rates, axis=0)[:, MODEL_INDEX] / period
        instant = np.abs(run.s_dd[:, MODEL_INDEX] - target).max(axis=0) / np.abs(target)
        average = np.abs(mean - target).max(axis=0) / np.abs(target)
        residual = np.abs(run.s[:, RESIDUAL_INDEX]).max(axis=0)
        print(f"  {label:40s} instantaneous {np.round(100 * instant, 2)} %, mean over each "
              f"period {np.round(100 * average, 2)} %; |z| {residual[0]:.1e} m, |alpha3| "
              f"{residual[1]:.1e} rad; {controller.saturation_report()}")
        for i, ax in enumerate(axes.flat[:4]):
            ax.plot(run.t, run.s_dd[:, MODEL_INDEX[i]], lw=0.8, label=label)
        axes.flat[4].plot(run.t, 1e3 * run.s[:, 2], label=label)
        axes.flat[5].plot(run.t, 1e3 * run.s[:, 5], label=label)
    for i, ax in enumerate(axes.flat[:4]):
        ax.axhline(target[i], color="k", ls="--", lw=1, label="apparent body u / m")
        ax.axhspan(target[i] * 0.95, target[i] * 1.05, color="0.85", zorder=0)
        ax.set_ylabel(names[i])
    axes.flat[4].set_ylabel("z [mm]")
    axes.flat[5].set_ylabel("alpha3 [mrad]")
    for ax in axes[2]:
        ax.set_xlabel("t [s]")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle("Inertia shaping on the TALOS arm plant: step in u (grey: +-5 %)")
    _save(fig, path)


def shaping_replay(scenario: ArmScenario, arm: TalosArm, motion: ArmMotion, cache: Path,
                   path: Path) -> None:
    """Along the default steady wobble: from the arm's state at each control instant, the
    shaping torques (u and the hoop wrench of the ideal run, measured at that instant)
    held over one period on the arm plant; the pole's mean acceleration over the period
    against the ideal plant's."""
    model, run = cached_run(scenario, DURATION, cache)
    wobble = steady_wobble(model, run, WINDOW, acceleration="exact")
    first = int(np.nonzero(run.t >= wobble.t[0])[0][0])
    period = scenario.control_period
    controller = InertiaShapingController(arm, BODY, lookahead=0.5 * period)
    substeps = 5
    n = wobble.t.size - 1
    arm_mean, ideal_mean = np.empty((n, 4)), np.empty((n, 4))
    peak_command = np.zeros(7)
    for k in range(n):
        q, v = motion.q[k], motion.qdot[k]
        u, w = run.u[first + k], wobble.hoop_wrench[k]
        out = controller.step(q, v, u, w)
        peak_command = np.maximum(peak_command, np.abs(out.tau_command) / arm.effort_limit)
        tau_total = out.tau + arm.pole_jacobian(q).T @ w  # the hoop wrench held as well
        q_end, v_end = q, v
        for _ in range(substeps):
            q_end, v_end, _ = rk4_arm_step(arm, q_end, v_end, tau_total, period / substeps)
        arm_mean[k] = (arm.pole_state(q_end, v_end).qp_dot - arm.pole_state(q, v).qp_dot) / period
        ideal_mean[k] = (run.nu[first + k + 1, 2:] - run.nu[first + k, 2:]) / period
    error = arm_mean - ideal_mean
    scale = np.abs(ideal_mean).max(axis=0)
    print(f"\none-period replay along the steady wobble of {scenario.name} ({n} periods): "
          "pole mean acceleration, arm plant vs ideal plant")
    print("  max |error| / max |ideal| per coordinate [x, y, alpha1, alpha2]: "
          + " ".join(f"{v:.3f}" for v in np.abs(error).max(axis=0) / scale)
          + "; rms: " + " ".join(f"{v:.3f}" for v in np.sqrt((error**2).mean(axis=0)) / scale))
    print("  shaping torque peak |tau_command|/limit per joint: "
          + " ".join(f"{v:.2f}" for v in peak_command) + f"; {controller.saturation_report()}")
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    shown = slice(0, min(n, round(1.0 / period)))
    t = wobble.t[:-1][shown] - wobble.t[0]
    for ax, i, label in ((axes[0], 2, "alpha1_dd [rad/s^2]"), (axes[1], 0, "x_dd [m/s^2]")):
        ax.plot(t, ideal_mean[shown, i], "k-", label="ideal plant (apparent body + hoop)")
        ax.plot(t, arm_mean[shown, i], "r--", label="TALOS arm plant under inertia shaping")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].legend()
    axes[1].set_xlabel("t [s] (first second of the steady window)")
    fig.suptitle(f"{scenario.name}, grasp {DEFAULT_GRASP}: mean pole acceleration over each "
                 "control period")
    _save(fig, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("docs"), help="docs folder")
    parser.add_argument("--cache", type=Path, default=Path("/tmp/hoop_arm_cache"),
                        help="cache of the offline runs")
    args = parser.parse_args()
    figures = args.out / "figures" / "arm"
    figures.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    wobbles, results = scenario_table(args.cache)
    plot_table(results, figures / "feasibility_table.png")
    grasp_sweep(wobbles, figures / "grasp_sweep.png")
    scenario = ARM_SCENARIOS[DEFAULT_ARM_SCENARIO]
    arm = arm_for(DEFAULT_GRASP)
    motion = default_details(results[DEFAULT_ARM_SCENARIO], wobbles[DEFAULT_ARM_SCENARIO], arm,
                             figures / "default_joints.png")
    velocity_share(arm, wobbles[DEFAULT_ARM_SCENARIO], motion)
    transient(scenario, arm, args.cache, figures / "transient.png")
    shaping_step(arm, figures / "shaping_step.png")
    shaping_replay(scenario, arm, motion, args.cache, figures / "shaping_replay.png")
    shaping_timing(arm, motion, wobbles[DEFAULT_ARM_SCENARIO])
    print(f"\ndone in {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
