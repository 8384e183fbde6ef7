"""The run time-series file `timeseries.npz` (documented in docs/formats.md).

Arrays: t [s] (N,); q (N, 5+m) and nu (N, 2+m) in SPEC §1 order; u (N, m) applied from
t[k]; any extra per-tick series (v_p, u_p, u_q, xi, eta, ...); the string arrays
q_names, nu_names, u_names; stop_reason and pole_dofs as 0-d strings.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hoop_core.integrate import Trajectory
from hoop_core.params import CONTACT_COORDS, pole_coordinate_names


def save_timeseries(path: Path, run: Trajectory, pole_dofs: str) -> Path:
    """Write `run` to an NPZ file at `path`."""
    pole = pole_coordinate_names(pole_dofs)
    extra = {k: v for k, v in run.extra.items() if np.ndim(v) >= 1}
    np.savez_compressed(
        path, t=run.t, q=run.q, nu=run.nu, u=run.u, **extra,
        q_names=np.array([*CONTACT_COORDS, *pole]),
        nu_names=np.array(["gamma_dot", "psi_dot", *(f"{n}_dot" for n in pole)]),
        u_names=np.array([f"u_{n}" for n in pole]),
        stop_reason=np.array(run.stop_reason), pole_dofs=np.array(pole_dofs),
    )
    return path


def load_timeseries(path: Path) -> tuple[Trajectory, str]:
    """Read a file written by save_timeseries: (trajectory, pole_dofs)."""
    with np.load(path) as data:
        fixed = {"t", "q", "nu", "u", "q_names", "nu_names", "u_names", "stop_reason",
                 "pole_dofs"}
        run = Trajectory(t=data["t"], q=data["q"], nu=data["nu"], u=data["u"],
                         stop_reason=str(data["stop_reason"]),
                         extra={k: data[k] for k in data.files if k not in fixed})
        return run, str(data["pole_dofs"])
