"""What estimate error the hoop controller tolerates (issue #18: the bounds of the camera
estimate's degraded flag): the paper's scenario (SPEC §4, default controller) on the
truth samples, 30 s, with an offset added to one coordinate of the hoop estimate over
[15, 15.5] s (steady state). Prints per offset the stop reason, the largest |psi| over
15-20 s and what the objectives of the last 10 s fail on (`hoop_core.sweep.criteria.failures`).

Run: nice -n 10 .venv/bin/python bench/controller_tolerance.py
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from hoop_core.closed_loop import run_closed_loop
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.estimation.loop_estimators import ERROR_NAMES, TruthSampleEstimator
from hoop_core.model import HoopPoleModel
from hoop_core.params import Params
from hoop_core.report.metrics import summarize
from hoop_core.scenario import initial_state
from hoop_core.sweep.criteria import failures

WINDOW = (15.0, 15.5)  # [s]
# (index in [q_c; nu_h], offset [rad, m, rad/s])
OFFSETS = ((6, 0.2), (6, 1.0), (6, 3.0), (5, 0.02), (5, 0.1), (5, 0.5), (1, 0.01), (1, 0.05),
           (4, 0.01), (4, 0.05))


class OffsetEstimator(TruthSampleEstimator):
    """The truth samples with `offset` added to entry `index` of [q_c; nu_h] of the
    estimates in WINDOW (the propagator itself is not offset)."""

    def __init__(self, model: HoopPoleModel, index: int, offset: float) -> None:
        super().__init__(model, 0.005, 4)
        truth = self.estimator

        class Offset:
            sample = truth.sample

            def step(self, k: int, v_p: np.ndarray, command: object = None) -> object:
                estimate = truth.step(k, v_p, command)
                if estimate is None or not WINDOW[0] <= k * 0.005 < WINDOW[1]:
                    return estimate
                x = np.concatenate([estimate.q_c, estimate.nu_h])
                x[index] += offset
                return dataclasses.replace(estimate, q_c=x[:5], nu_h=x[5:])

        self.estimator = Offset()


def main() -> None:
    params = Params.paper()
    model = HoopPoleModel(params, "xy_rxry")
    gamma_dot_d = paper_gamma_dot_d(params.r_p, params.l_h)
    config = ControllerConfig.preset("default", gamma_dot_d)
    for index, offset in OFFSETS:
        run = run_closed_loop(model, HoopController(model, config), *initial_state(model), 30.0,
                              record_contact=False,
                              estimator=OffsetEstimator(model, index, offset))
        summary = summarize(run, params, "xy_rxry", gamma_dot_d, 0.3, math.nan)
        after = (run.t >= WINDOW[0]) & (run.t < WINDOW[0] + 5.0)
        print(f"{ERROR_NAMES[index]} + {offset:g}: {run.stop_reason}; largest |psi| in "
              f"{WINDOW[0]:g}-{WINDOW[0] + 5:g} s {np.abs(run.q[after, 1]).max():.3g} rad; "
              f"fails: {'; '.join(failures(summary)) or 'nothing'}", flush=True)


if __name__ == "__main__":
    main()
