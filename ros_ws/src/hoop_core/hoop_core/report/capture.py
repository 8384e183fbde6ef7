"""The capture criteria of SPEC §8: did a run bring the hoop onto the orbit and keep it
there without crossing a physical limit?

A run is *captured* when
- it completes its duration (the plants stop a run at a joint limit, when the hoop leaves
  the pole or a controller its domain: such a run is not captured);
- over its last `tail` seconds (5 s) |z_o - z_od| <= 5 mm, |gamma_dot - gamma_dot_d| <=
  0.02 rad/s, |psi|, |phi| <= 0.01 rad;
- over the whole run the contact pushed with at least 0.5 N and needed a friction ratio
  |F_t| / F_n of at most 0.5 (the model's contact force under the applied command, from
  the run's series `contact_normal` / `arm_contact_normal` and `contact_friction_ratio`,
  where the loop recorded them; on MuJoCo's contact world the plant itself stops the
  run when the hoop leaves the pole).

Inputs are the sampled true state of a `Trajectory` (t [s], q, nu in SPEC §1 order).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hoop_core.integrate import COMPLETED, Trajectory
from hoop_core.validation import require_finite

# The run's per-tick contact series, by plant: the model's (closed_loop) or the arm's.
NORMAL_SERIES = ("contact_normal", "arm_contact_normal")
FRICTION_SERIES = ("contact_friction_ratio", "arm_contact_friction_ratio")


@dataclass(frozen=True)
class CaptureCriteria:
    """SPEC §8's thresholds: tail [s]; z_o_err [m]; gamma_dot_err [rad/s]; psi, phi [rad];
    normal_min [N]; friction_max [-]."""

    tail: float = 5.0
    z_o_err: float = 5e-3
    gamma_dot_err: float = 0.02
    psi: float = 0.01
    phi: float = 0.01
    normal_min: float = 0.5
    friction_max: float = 0.5

    def __post_init__(self) -> None:
        require_finite(self, vars(self), what="capture criterion")


def run_series(run: Trajectory, names: tuple[str, ...]) -> np.ndarray | None:
    """The first of the run's extra series `names` with a finite value, None if none."""
    for name in names:
        values = run.extra.get(name)
        if values is not None and np.isfinite(np.asarray(values, dtype=float)).any():
            return np.asarray(values, dtype=float)
    return None


def capture_verdict(run: Trajectory, duration: float, z_od: float, gamma_dot_d: float,
                    criteria: CaptureCriteria | None = None) -> dict[str, object]:
    """SPEC §8's verdict on `run`, meant to last `duration` [s], with the targets z_od [m]
    and gamma_dot_d [rad/s]: `captured` (bool), `capture_failures` (the criteria it
    missed, as text; empty when captured) and the figures they were judged on
    (`tail_*` maxima over the last criteria.tail seconds, `contact_normal_min` [N],
    `contact_friction_ratio_max`, NaN where the run has no such series)."""
    c = criteria or CaptureCriteria()
    t = np.asarray(run.t, dtype=float)
    failures: list[str] = []
    end = float(t[-1]) if t.size else 0.0
    if run.stop_reason != COMPLETED:
        failures.append(f"stopped: {run.stop_reason}")
    elif end < duration - 1e-9:
        failures.append(f"ran {end:.3f} s of {duration:.3f} s")
    tail = t >= end - c.tail - 1e-9
    figures: dict[str, float] = {}
    for name, values, bound in (
        ("tail_z_o_err_max", run.q[:, 2] - z_od, c.z_o_err),
        ("tail_gamma_dot_err_max", run.nu[:, 0] - gamma_dot_d, c.gamma_dot_err),
        ("tail_psi_abs_max", run.q[:, 1], c.psi),
        ("tail_phi_abs_max", run.q[:, 4], c.phi),
    ):
        peak = float(np.abs(values[tail]).max()) if tail.any() else math.nan
        figures[name] = peak
        if not peak <= bound:  # NaN fails too
            failures.append(f"{name} {peak:.3g} > {bound:g}")
    normal = run_series(run, NORMAL_SERIES)
    friction = run_series(run, FRICTION_SERIES)
    figures["contact_normal_min"] = math.nan if normal is None else float(np.nanmin(normal))
    figures["contact_friction_ratio_max"] = (math.nan if friction is None
                                             else float(np.nanmax(friction)))
    if normal is not None and not figures["contact_normal_min"] >= c.normal_min:
        failures.append(f"contact normal {figures['contact_normal_min']:.3g} N < "
                        f"{c.normal_min:g} N")
    if friction is not None and not figures["contact_friction_ratio_max"] <= c.friction_max:
        failures.append(f"friction ratio {figures['contact_friction_ratio_max']:.3g} > "
                        f"{c.friction_max:g}")
    return {"captured": not failures, "capture_failures": failures, **figures}


def time_to_capture(run: Trajectory, z_od: float, gamma_dot_d: float,
                    criteria: CaptureCriteria | None = None) -> float:
    """The first instant [s] from which the run stays inside the verdict's tail bounds
    (z_o, gamma_dot, psi, phi) to its end; NaN if it never does."""
    c = criteria or CaptureCriteria()
    inside = ((np.abs(run.q[:, 2] - z_od) <= c.z_o_err)
              & (np.abs(run.nu[:, 0] - gamma_dot_d) <= c.gamma_dot_err)
              & (np.abs(run.q[:, 1]) <= c.psi) & (np.abs(run.q[:, 4]) <= c.phi))
    if not inside[-1]:
        return math.nan
    outside = np.flatnonzero(~inside)
    return float(run.t[0] if outside.size == 0 else run.t[outside[-1] + 1])


def wilson_interval(successes: int, trials: int, z: float = 1.959963984540054
                    ) -> tuple[float, float]:
    """Wilson score interval (default 95 %) of a binomial rate successes / trials;
    ValueError when trials < 1 or successes is outside [0, trials]."""
    if trials < 1 or not 0 <= successes <= trials:
        raise ValueError(f"need 0 <= successes <= trials and trials >= 1, got "
                         f"{successes} of {trials}")
    p = successes / trials
    denom = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)
