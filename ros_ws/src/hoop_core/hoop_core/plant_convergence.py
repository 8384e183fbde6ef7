"""Convergence study of the model plant's integration (the choice of `plant.PLANT_DT` and
`plant.PLANT_METHOD`).

The offline closed loop (`run_closed_loop`, model plant, controller sampled with
zero-order hold) is run at several plant steps of one Runge-Kutta method and compared
tick by tick with the same loop at a fine reference step (same method): the error of a
step is the largest deviation of any coordinate of [q; nu] (SPEC §1 order, SI units: m,
rad, m/s, rad/s) at any control tick.
The issue's criterion for the plant step: an error under 1e-6 against a 0.25 ms reference.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable

import numpy as np

from hoop_core.closed_loop import LoopTiming, run_closed_loop
from hoop_core.control.controller import HoopController
from hoop_core.integrate import COMPLETED, Trajectory
from hoop_core.model import HoopPoleModel

REFERENCE_DT = 0.25e-3  # [s]
ERROR_BOUND = 1e-6  # [m, rad, m/s, rad/s]


def state_error(run: Trajectory, reference: Trajectory) -> float:
    """max |[q; nu] - [q; nu]_reference| over the ticks and coordinates of two runs of the
    same loop (same ticks)."""
    if run.t.shape != reference.t.shape or not np.array_equal(run.t, reference.t):
        raise ValueError(f"runs on different ticks ({run.t.size} and {reference.t.size})")
    return float(max(np.abs(run.q - reference.q).max(), np.abs(run.nu - reference.nu).max()))


def plant_step_errors(
    model: HoopPoleModel,
    controller: HoopController,
    q0: np.ndarray,
    nu0: np.ndarray,
    horizon: float,
    plant_dts: Iterable[float],
    timing: LoopTiming | None = None,
    reference_dt: float = REFERENCE_DT,
    method: str | None = None,
) -> dict[float, float]:
    """`state_error` of the loop over `horizon` [s] from (q0, nu0) at each plant step [s]
    against the loop at reference_dt, integrated by `method` (a name of
    `hoop_core.integrate.METHODS`; default timing's); timing gives the other periods.
    Raises RuntimeError if a run stops early (the errors would compare different
    horizons)."""
    timing = timing or LoopTiming()
    if method is not None:
        timing = dataclasses.replace(timing, plant_method=method)

    def run(dt: float) -> Trajectory:
        trajectory = run_closed_loop(model, controller, q0, nu0, horizon,
                                     dataclasses.replace(timing, plant_dt=dt),
                                     record_contact=False)
        if trajectory.stop_reason != COMPLETED:
            raise RuntimeError(f"plant_dt {dt} s: the run stopped ({trajectory.stop_reason})")
        return trajectory

    reference = run(reference_dt)
    return {dt: state_error(run(dt), reference) for dt in plant_dts}
