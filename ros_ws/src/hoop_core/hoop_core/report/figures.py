"""Figures matching the paper's Figs. 2-7, for one run or several on the same axes.

Each figure function takes the runs (a list of (label, Trajectory)) with what they
share (`FigureSetup`) and writes one PNG.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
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


@dataclass(frozen=True)
class FigureSetup:
    """What the figures share: the runs (label, Trajectory), the parameters, the pole's
    coordinate names and the references gamma_dot_d [rad/s], z_od [m]."""

    runs: Runs
    params: Params
    names: tuple[str, ...]
    gamma_dot_d: float
    z_od: float

    def label(self, base: str, label: str) -> str:
        return _label(base, label, self.runs)


def fig2_contact_coordinates(f: FigureSetup, path: Path) -> Path:
    """Fig. 2: contact coordinates with their references."""
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    for label, run in f.runs:
        for ax, values in ((axes[0, 0], run.nu[:, 0]), (axes[0, 1], run.q[:, 2]),
                           (axes[1, 0], run.q[:, 3]), (axes[1, 1], run.q[:, 0])):
            ax.plot(run.t, values, label=f.label("real", label))
    axes[0, 0].axhline(f.gamma_dot_d, ls="--", color="k", label="desired")
    axes[0, 1].axhline(f.z_od, ls="--", color="k", label="desired")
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
    return _save(fig, path)


def fig3_psi_phi(f: FigureSetup, path: Path) -> Path:
    """Fig. 3: psi and phi."""
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for label, run in f.runs:
        axes[0].plot(run.t, run.q[:, 1], label=label)
        axes[1].plot(run.t, run.q[:, 4], label=label)
    axes[0].set_ylabel(r"$\psi$ [rad]")
    axes[1].set_ylabel(r"$\phi$ [rad]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True)
    if len(f.runs) > 1:
        axes[0].legend(fontsize=7)
    fig.suptitle(r"Fig. 3: $\psi$ and $\phi$")
    return _save(fig, path)


def fig4_theta_dot(f: FigureSetup, path: Path) -> Path:
    """Fig. 4: theta_dot and the contact minimum sqrt(g0/l_h) (46)."""
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for label, run in f.runs:
        ax.plot(run.t, theta_dot(run.q, run.nu, f.params), label=f.label(r"$\dot\theta$", label))
    ax.axhline(f.params.min_contact_theta_dot, ls="--", color="k",
               label=r"$\sqrt{g_0/l_h}$ (46)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("[rad/s]")
    ax.grid(True)
    ax.legend(fontsize=7)
    fig.suptitle(r"Fig. 4: $\dot\theta$ and the minimum for contact")
    return _save(fig, path)


def _pole_figure(f: FigureSetup, path: Path, title: str, wanted: tuple[str, ...],
                 unit: str) -> Path:
    """Pole coordinates `wanted` (those the pole has) relative to their start."""
    present = [n for n in wanted if n in f.names]
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for label, run in f.runs:
        for n in present:
            column = run.q[:, 5 + f.names.index(n)]
            ax.plot(run.t, column - column[0], label=f.label(n, label))
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"[{unit}]")
    ax.grid(True)
    if present:
        ax.legend(fontsize=7)
    fig.suptitle(title)
    return _save(fig, path)


def fig5_pole_xyz(f: FigureSetup, path: Path) -> Path:
    """Fig. 5: the pole's translations relative to the start."""
    return _pole_figure(f, path, "Fig. 5: pole Cartesian coordinates w.r.t. the start",
                        ("x", "y", "z"), "m")


def fig6_pole_angles(f: FigureSetup, path: Path) -> Path:
    """Fig. 6: the pole's rotation angles."""
    return _pole_figure(f, path, "Fig. 6: pole rotation angles", ("alpha1", "alpha2", "alpha3"),
                        "rad")


def fig7_inputs(f: FigureSetup, path: Path) -> Path:
    """Fig. 7: the inputs over the first 10 s."""
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for label, run in f.runs:
        first = run.t <= 10.0
        for i, n in enumerate(f.names):
            ax = axes[0] if n in ("x", "y", "z") else axes[1]
            ax.plot(run.t[first], run.u[first, i], lw=0.7, label=f.label(f"u_{n}", label))
    axes[0].set_ylabel("force [N]")
    axes[1].set_ylabel("torque [N m]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True)
        if ax.lines:
            ax.legend(fontsize=7)
    fig.suptitle("Fig. 7: force and torque inputs on the pole (first 10 s)")
    return _save(fig, path)


FIGURES = (fig2_contact_coordinates, fig3_psi_phi, fig4_theta_dot, fig5_pole_xyz,
           fig6_pole_angles, fig7_inputs)


def write_figures(
    runs: Runs, params: Params, pole_dofs: str, gamma_dot_d: float, z_od: float, out: Path
) -> list[Path]:
    """Write fig2..fig7 PNGs into `out` (each named after its function); returns their
    paths."""
    out.mkdir(parents=True, exist_ok=True)
    setup = FigureSetup(runs, params, pole_coordinate_names(pole_dofs), gamma_dot_d, z_od)
    return [figure(setup, out / f"{figure.__name__}.png") for figure in FIGURES]
