"""The arm's figure of a closed-loop run (offline `run_arm_closed_loop` or a graph run read
back by hoop_bringup.run_data): per joint the envelopes of |tau| / limit and |qdot| /
limit, the margin to the nearer position limit, and the manipulability against the
nominal posture's, over the run.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hoop_core.arm.closed_loop import ArmLoopRun  # noqa: E402

ENVELOPE = 0.1  # s: window of the peak envelopes


def envelope(t: np.ndarray, values: np.ndarray, width: float, reduce: str = "max"
             ) -> tuple[np.ndarray, np.ndarray]:
    """Per window of `width` [s]: its centre and the max (or min) of each column."""
    edges = np.arange(t[0], t[-1] + 1e-9, width)
    index = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, edges.size - 1)
    op = np.maximum if reduce == "max" else np.minimum
    out = np.full((edges.size, values.shape[1]), -np.inf if reduce == "max" else np.inf)
    op.at(out, index, values)
    return edges + 0.5 * width, out


def plot_arm_joints(arm_run: ArmLoopRun, path: Path, title: str | None = None) -> Path:
    """Torque and speed usage (envelopes over ENVELOPE), position margins and
    manipulability of the run's arm into the PNG `path`; returns it."""
    arm, log = arm_run.arm, arm_run.log
    t = log.t[:-1]
    margins = np.minimum(log.q - arm.lower, arm.upper - log.q)
    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    series = ((np.abs(log.tau) / arm.effort_limit, "max", "|tau| / limit"),
              (np.abs(log.v[:-1]) / arm.velocity_limit, "max", "|qdot| / limit"),
              (margins[:-1], "min", "margin to a position limit [rad]"))
    for ax, (values, reduce, label) in zip(axes[:3], series, strict=True):
        centres, env = envelope(t, values, ENVELOPE, reduce)
        for j, name in enumerate(arm.joint_names):
            ax.plot(centres, env[:, j], label=name.replace("_joint", ""))
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].axhline(1.0, color="k", lw=1)
    axes[1].axhline(1.0, color="k", lw=1)
    axes[2].axhline(0.0, color="k", lw=1)
    axes[2].set_yscale("log")
    axes[3].plot(log.t, arm_run.manipulability() / arm.manipulability(arm.q_nominal), lw=0.6)
    axes[3].set_ylabel("manipulability / nominal")
    axes[3].grid(True, alpha=0.3)
    axes[3].set_xlabel(f"t [s] (envelopes over {ENVELOPE:g} s windows)")
    axes[0].legend(ncol=7, fontsize=7, loc="lower center")
    fig.suptitle(title or f"{arm_run.scenario.name}: the arm in the closed loop "
                 f"({arm_run.saturation})", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
