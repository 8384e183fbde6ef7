"""The capture figure of a run (issue #14, SPEC §8): the transient against every bound the
verdict (`hoop_core.report.capture`) judges it by, for any start (a launch state or the
orbit), offline or read back from a graph's bag.

Panels over the run's time [s]: on TALOS's arm, per joint |qdot| / limit and |tau| / limit
(the torques applied over each period; their peaks over windows of 1 % of the run, at
most 0.1 s) against 1; z_o against z_od with the tail band
+-5 mm; gamma_dot against gamma_dot_d with +-0.02 rad/s; psi and phi with +-0.01 rad; the
contact's normal force against its least 0.5 N and the friction ratio |F_t| / F_n against
its largest 0.5 (the run's `contact_normal` / `contact_friction_ratio` series, where it has
them). The tail window the tail bounds apply to (the last 5 s) is shaded, the law's start
after a cold start (`hoop_core.control.cold_start`) is a vertical line, and the title
says the verdict. `until` draws the first seconds only (the transient, at the control
rate).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hoop_core.arm.figures import ENVELOPE, envelope  # noqa: E402
from hoop_core.integrate import Trajectory  # noqa: E402
from hoop_core.report.capture import (  # noqa: E402
    FRICTION_SERIES,
    NORMAL_SERIES,
    CaptureCriteria,
    run_series,
)

if TYPE_CHECKING:
    from hoop_core.arm.closed_loop import ArmLoopRun


def _bound(ax: plt.Axes, value: float, label: str) -> None:
    ax.axhline(value, color="r", lw=1.0, ls="--", label=label)


def first_rows(run: Trajectory, until: float) -> Trajectory:
    """The rows of `run` up to `until` [s] (its per-row extra series with them)."""
    keep = run.t <= until + 1e-9
    n = run.t.size
    extra = {k: np.asarray(v)[keep] for k, v in run.extra.items() if np.ndim(v) and len(v) == n}
    return Trajectory(t=run.t[keep], q=run.q[keep], nu=run.nu[keep], u=run.u[keep],
                      stop_reason=run.stop_reason, extra=extra)


def plot_capture(run: Trajectory, path: Path, gamma_dot_d: float, z_od: float,
                 verdict: dict[str, object], arm_run: ArmLoopRun | None = None,
                 law_start: float = math.nan, criteria: CaptureCriteria | None = None,
                 title: str | None = None, until: float | None = None) -> Path:
    """The capture figure (module docstring) of `run` (SPEC §1 order, the true state) with
    the targets gamma_dot_d [rad/s] and z_od [m], the run's `verdict`
    (`capture_verdict`'s dict), its arm (`ArmLoopRun`, None for the ideal pole) and the
    law's start [s] (NaN: no cold start) into the PNG `path`; until [s]: only the run's
    first seconds (the transient; None: the whole run); returns the path. ValueError for
    a run without rows."""
    if run.t.size == 0:
        raise ValueError("the run has no rows: no capture figure")
    end = float(run.t[-1])
    if until is not None:
        run = first_rows(run, until)
    c = criteria or CaptureCriteria()
    t = run.t
    arm_rows = 2 if arm_run is not None else 0
    fig, axes = plt.subplots(arm_rows + 5, 1, figsize=(10, 2.0 * (arm_rows + 5)),
                             sharex=True)
    if arm_run is not None:
        arm, log = arm_run.arm, arm_run.log
        # the peaks over windows of 1 % of the run, at most ENVELOPE (the arm's figure's)
        width = min(ENVELOPE, 0.01 * float(t[-1] - t[0]))
        shown = log.t <= t[-1] + 1e-9
        periods = shown[:log.tau.shape[0]]
        for ax, values, times, label in (
                (axes[0], np.abs(log.v[shown]) / arm.velocity_limit, log.t[shown],
                 "|qdot| / limit"),
                (axes[1], np.abs(log.tau[periods]) / arm.effort_limit,
                 log.t[:log.tau.shape[0]][periods], "|tau| / limit")):
            if times.size and width > 0.0:
                times, values = envelope(times, values, width)
            for j, name in enumerate(arm.joint_names):
                ax.plot(times, values[:, j], lw=0.7, label=name.removesuffix("_joint"))
            _bound(ax, 1.0, "limit")
            ax.set_ylabel(f"{label}\n(peaks per {width:.3g} s)")
        axes[0].legend(ncol=1, fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax_z, ax_g, ax_a, ax_n, ax_f = axes[arm_rows:]
    ax_z.plot(t, run.q[:, 2], lw=0.8, label="z_o")
    ax_z.axhline(z_od, color="k", ls="--", lw=0.8, label="z_od")
    ax_z.axhspan(z_od - c.z_o_err, z_od + c.z_o_err, color="g", alpha=0.15,
                 label=f"+-{c.z_o_err * 1e3:g} mm")
    ax_z.set_ylabel("z_o [m]")
    ax_g.plot(t, run.nu[:, 0], lw=0.8, label="gamma_dot")
    ax_g.axhline(gamma_dot_d, color="k", ls="--", lw=0.8, label="gamma_dot_d")
    ax_g.axhspan(gamma_dot_d - c.gamma_dot_err, gamma_dot_d + c.gamma_dot_err, color="g",
                 alpha=0.15, label=f"+-{c.gamma_dot_err:g} rad/s")
    ax_g.set_ylabel("gamma_dot [rad/s]")
    ax_a.plot(t, run.q[:, 1], lw=0.8, label="psi")
    ax_a.plot(t, run.q[:, 4], lw=0.8, label="phi")
    ax_a.axhspan(-c.psi, c.psi, color="g", alpha=0.15, label=f"+-{c.psi:g} rad")
    ax_a.set_ylabel("psi, phi [rad]")
    for ax, names, bound, label, ylabel in (
            (ax_n, NORMAL_SERIES, c.normal_min, f"least {c.normal_min:g} N",
             "contact normal [N]"),
            (ax_f, FRICTION_SERIES, c.friction_max, f"largest {c.friction_max:g}",
             "|F_t| / F_n")):
        values = run_series(run, names)
        if values is None:
            ax.text(0.5, 0.5, "not recorded by this run", transform=ax.transAxes,
                    ha="center", va="center")
        else:
            ax.plot(t, values, lw=0.8)
        _bound(ax, bound, label)
        ax.set_ylabel(ylabel)
    tail_start = end - c.tail
    for ax in axes:
        if t[0] < tail_start < t[-1]:
            ax.axvspan(tail_start, t[-1], color="0.85", alpha=0.5, lw=0)
        if math.isfinite(law_start):
            ax.axvline(law_start, color="m", lw=1.0, ls=":")
        ax.grid(True, alpha=0.3)
    for ax in (ax_z, ax_g, ax_a, ax_n, ax_f):
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    axes[-1].set_xlabel(("t [s]" if until is None else f"t [s], the first {until:g} s")
                        + " (grey: the last 5 s, where the tail bounds apply"
                        + ("; dotted: the law starts after the cold start)"
                           if math.isfinite(law_start) else ")"))
    failures = verdict.get("capture_failures") or []
    outcome = ("captured" if verdict.get("captured") else
               "not captured: " + "; ".join(str(f) for f in failures[:3])
               + (" ..." if len(failures) > 3 else ""))
    fig.suptitle((f"{title}: " if title else "") + f"SPEC §8 capture: {outcome}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
