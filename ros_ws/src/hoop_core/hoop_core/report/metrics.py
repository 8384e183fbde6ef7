"""Convergence metrics of a run (the keys of `summary.json`, shared by hoop-offline,
hoop-launch and hoop-report).

Inputs are the sampled true state of a `Trajectory` (t [s], q, nu in SPEC §1 order).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hoop_core.integrate import Trajectory
from hoop_core.params import Params, pole_coordinate_names

TAIL_ERRORS = 10.0  # s: window of the hoop error metrics and the drift fit
TAIL_AMPLITUDE = 5.0  # s: window of the oscillation amplitudes
# Per-tick diagnostics of the MuJoCo plant (hoop_core.contact_world.plant) and how the
# summary reduces them over the run after its first sample (key f"{series}_{reduction}"):
# at t = 0 the capsule ring may not touch yet (its corners sit up to 55 um off the model's
# smooth ring), it does within the first tick.
PLANT_DIAGNOSTICS = (("mujoco_slip", "max"), ("mujoco_slip", "median"), ("mujoco_spin", "max"),
                     ("mujoco_normal_force", "min"), ("mujoco_normal_force", "max"),
                     ("mujoco_penetration", "max"), ("mujoco_contact_free_time", "sum"))


def jsonable(value: object) -> object:
    """`value` with non-finite floats replaced by None (JSON has no NaN or infinity)."""
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def theta_dot(q: np.ndarray, nu: np.ndarray, params: Params) -> np.ndarray:
    """theta_dot [rad/s] of sampled states (rows of q, nu), from the constraint (3)."""
    return params.l_h * np.cos(q[:, 4]) / params.r_p * nu[:, 0]


def _window(t: np.ndarray, start: float, end: float) -> np.ndarray:
    return (t >= start - 1e-9) & (t <= end + 1e-9)


def _amplitude(values: np.ndarray) -> float:
    """Half the largest peak-to-peak excursion among the columns (nan if empty)."""
    if values.size == 0 or values.shape[0] < 2:
        return math.nan
    return float(0.5 * (values.max(axis=0) - values.min(axis=0)).max())


def _drift_rate(t: np.ndarray, xy: np.ndarray, period: float, start: float) -> float:
    """Slope [m/s] of a least-squares line through the period-averaged horizontal
    distance of the pole from its start, over t >= start (nan if too short)."""
    if t.size == 0:
        return math.nan
    origin = xy[0]
    mask = t >= start - 1e-9
    tt, pts = t[mask], xy[mask]
    if tt.size < 2 or tt[-1] - tt[0] < 2 * period:
        return math.nan
    n_windows = int((tt[-1] - tt[0]) // period)
    centres, distances = [], []
    for i in range(n_windows):
        sel = (tt >= tt[0] + i * period) & (tt < tt[0] + (i + 1) * period)
        centres.append(tt[sel].mean())
        distances.append(np.linalg.norm(pts[sel].mean(axis=0) - origin))
    if len(centres) < 2:
        return math.nan
    return float(np.polyfit(centres, distances, 1)[0])


def summarize(
    run: Trajectory,
    params: Params,
    pole_dofs: str,
    gamma_dot_d: float,
    z_od: float,
    realtime_factor: float,
) -> dict[str, float | str | None]:
    """The summary metrics (see README / docs for their definitions); NaN where the run
    has no samples to compute them from (a run interrupted before its first tick)."""
    t, q, nu = run.t, run.q, run.nu
    end = float(t[-1]) if t.size else 0.0
    tail = _window(t, end - TAIL_ERRORS, end)
    names = pole_coordinate_names(pole_dofs)
    col = {name: 5 + i for i, name in enumerate(names)}
    theta_dots = theta_dot(q, nu, params)
    period = 2.0 * math.pi * params.r_p / (params.l_h * gamma_dot_d)

    def tail_max(values: np.ndarray) -> float:
        return float(np.abs(values[tail]).max()) if tail.any() else math.nan

    def run_max(cols: list[int]) -> float | None:
        """max |q| of the columns over the run (None: no such column; nan: no sample)."""
        if not cols:
            return None
        return float(np.abs(q[:, cols]).max()) if t.size else math.nan

    xy_cols = [col[n] for n in ("x", "y") if n in col]
    alpha_cols = [col[n] for n in ("alpha1", "alpha2", "alpha3") if n in col]
    last = _window(t, end - TAIL_AMPLITUDE, end)
    before = _window(t, end - 2 * TAIL_AMPLITUDE, end - TAIL_AMPLITUDE) & ~last

    def amplitudes(cols: list[int]) -> tuple[float | None, float | None]:
        if not cols:
            return None, None
        return _amplitude(q[last][:, cols]), _amplitude(q[before][:, cols])

    xy_amp, xy_amp_before = amplitudes(xy_cols)
    alpha_amp, alpha_amp_before = amplitudes(alpha_cols)
    growths = [a / b for a, b in ((xy_amp, xy_amp_before), (alpha_amp, alpha_amp_before))
               if a is not None and b is not None and b > 0.0]
    summary: dict[str, float | str | None] = {
        "duration": end,
        "gamma_dot_err_max": tail_max(nu[:, 0] - gamma_dot_d),
        "z_o_err_max": tail_max(q[:, 2] - z_od),
        "psi_abs_max": tail_max(q[:, 1]),
        "phi_abs_max": tail_max(q[:, 4]),
        "theta_dot_min": float(theta_dots.min()) if t.size else math.nan,
        "theta_dot_contact_min": params.min_contact_theta_dot,
        "pole_xy_abs_max": run_max(xy_cols),
        "pole_alpha_abs_max": run_max(alpha_cols),
        "pole_drift_rate": (
            _drift_rate(t, q[:, xy_cols], period, end - TAIL_ERRORS) if len(xy_cols) == 2
            else None
        ),
        "pole_xy_amplitude": xy_amp,
        "pole_alpha_amplitude": alpha_amp,
        "pole_amplitude_growth": max(growths) if growths else math.nan,
        "stop_reason": run.stop_reason,
        "realtime_factor": realtime_factor,
    }
    normal = run.extra.get("contact_normal")
    if normal is not None and np.isfinite(normal).any():
        pushing = normal > 0.0
        dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
        summary["contact_normal_min"] = float(np.nanmin(normal))
        summary["contact_normal_negative_time"] = float((normal <= 0.0).sum() * dt)
        summary["contact_friction_ratio_max"] = (
            float(run.extra["contact_friction_ratio"][pushing].max()) if pushing.any() else None
        )
    for name, reduction in PLANT_DIAGNOSTICS:
        values = run.extra.get(name)
        if values is not None and np.size(values) > 1:
            summary[f"{name}_{reduction}"] = float(getattr(np, reduction)(values[1:]))
    if run.u.size:
        summary["u_abs_max"] = [float(v) for v in np.abs(run.u).max(axis=0)]
    return summary


def estimation_rms(t: np.ndarray, errors: np.ndarray, names: Sequence[str],
                   tail: float = TAIL_ERRORS) -> dict[str, float]:
    """RMS of estimation errors (N, len(names)) sampled at t (N,) [s], per column: over
    all rows (`<name>_rms`) and over the last `tail` seconds (`<name>_tail_rms`, the
    window of the convergence metrics); rows with a NaN (no estimate) are left out."""
    errors = np.asarray(errors, dtype=float).reshape(len(t), len(names))
    valid = np.isfinite(errors).all(axis=1)
    end = float(t[-1]) if len(t) else 0.0
    out: dict[str, float] = {}
    for suffix, rows in (("rms", valid), ("tail_rms", valid & _window(t, end - tail, end))):
        for i, name in enumerate(names):
            values = errors[rows, i]
            out[f"{name}_{suffix}"] = (float(np.sqrt(np.mean(values**2))) if values.size
                                       else math.nan)
    return out
