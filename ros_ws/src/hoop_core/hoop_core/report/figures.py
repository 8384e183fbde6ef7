"""Figures matching the paper's Figs. 2-7, for one run or several on the same axes.

Each function takes a list of (label, Trajectory) and writes one PNG.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from hoop_core.integrate import Trajectory  # noqa: E402
from hoop_core.params import Params, pole_coordinate_names  # noqa: E402
from hoop_core.report.metrics import theta_dot  # noqa: E402

Runs = Sequence[tuple[str, Trajectory]]


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _label(base: str, label: str, runs: Runs) -> str:
    return f"{base} ({label})" if len(runs) > 1 else base


def write_figures(
    runs: Runs, params: Params, pole_dofs: str, gamma_dot_d: float, z_od: float, out: Path
) -> list[Path]:
    """Write fig2..fig7 PNGs into `out`; returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    names = pole_coordinate_names(pole_dofs)
    paths = []

    # Fig. 2: contact coordinates with their references.
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    for label, run in runs:
        axes[0, 0].plot(run.t, run.nu[:, 0], label=_label("real", label, runs))
        axes[0, 1].plot(run.t, run.q[:, 2], label=_label("real", label, runs))
        axes[1, 0].plot(run.t, run.q[:, 3], label=_label("real", label, runs))
        axes[1, 1].plot(run.t, run.q[:, 0], label=_label("real", label, runs))
    axes[0, 0].axhline(gamma_dot_d, ls="--", color="k", label="desired")
    axes[0, 1].axhline(z_od, ls="--", color="k", label="desired")
    for ax, ylabel in zip(axes.flat, [r"$\dot\gamma$ [rad/s]", r"$z_o$ [m]",
                                      r"$\theta$ [rad]", r"$\gamma$ [rad]"],
                          strict=True):
        ax.set_ylabel(ylabel)
        ax.grid(True)
    axes[0, 0].legend(fontsize=7)
    axes[0, 1].legend(fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    fig.suptitle("Fig. 2: contact coordinates, real and desired")
    paths.append(_save(fig, out / "fig2_contact_coordinates.png"))

    # Fig. 3: psi and phi.
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for label, run in runs:
        axes[0].plot(run.t, run.q[:, 1], label=label)
        axes[1].plot(run.t, run.q[:, 4], label=label)
    axes[0].set_ylabel(r"$\psi$ [rad]")
    axes[1].set_ylabel(r"$\phi$ [rad]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True)
    if len(runs) > 1:
        axes[0].legend(fontsize=7)
    fig.suptitle(r"Fig. 3: $\psi$ and $\phi$")
    paths.append(_save(fig, out / "fig3_psi_phi.png"))

    # Fig. 4: theta_dot and the contact minimum sqrt(g0/l_h) (46).
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for label, run in runs:
        ax.plot(run.t, theta_dot(run.q, run.nu, params),
                label=_label(r"$\dot\theta$", label, runs))
    ax.axhline(params.min_contact_theta_dot, ls="--", color="k",
               label=r"$\sqrt{g_0/l_h}$ (46)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("[rad/s]")
    ax.grid(True)
    ax.legend(fontsize=7)
    fig.suptitle(r"Fig. 4: $\dot\theta$ and the minimum for contact")
    paths.append(_save(fig, out / "fig4_theta_dot.png"))

    # Figs. 5-6: pole translations (relative to the start) and angles.
    for number, kind, wanted, unit in ((5, "Cartesian coordinates", ("x", "y", "z"), "m"),
                                       (6, "rotation angles", ("alpha1", "alpha2", "alpha3"),
                                        "rad")):
        present = [n for n in wanted if n in names]
        fig, ax = plt.subplots(figsize=(8, 3.5))
        for label, run in runs:
            for n in present:
                column = run.q[:, 5 + names.index(n)]
                ax.plot(run.t, column - column[0], label=_label(n, label, runs))
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"[{unit}]")
        ax.grid(True)
        if present:
            ax.legend(fontsize=7)
        fig.suptitle(f"Fig. {number}: pole {kind}" + (" w.r.t. the start" if number == 5
                                                      else ""))
        paths.append(_save(fig, out / f"fig{number}_pole_{'xyz' if number == 5 else 'angles'}"
                                      ".png"))

    # Fig. 7: inputs over the first 10 s.
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for label, run in runs:
        first = run.t <= 10.0
        for i, n in enumerate(names):
            ax = axes[0] if n in ("x", "y", "z") else axes[1]
            ax.plot(run.t[first], run.u[first, i], lw=0.7, label=_label(f"u_{n}", label, runs))
    axes[0].set_ylabel("force [N]")
    axes[1].set_ylabel("torque [N m]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True)
        if ax.lines:
            ax.legend(fontsize=7)
    fig.suptitle("Fig. 7: force and torque inputs on the pole (first 10 s)")
    paths.append(_save(fig, out / "fig7_inputs.png"))
    return paths
