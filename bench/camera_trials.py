"""What happened in given trials of a camera sweep (issue #18): each trial re-run as
`hoop-sweep` runs it (`hoop_core.sweep.trial`, the same draws and seeds), its
`ControlTick` observed per tick: the estimate's age (the frames lost), its claimed
standard deviations against its true errors, the degraded flag, the frames gated and
re-acquired, and the true |gamma_dot - gamma_dot_d| and |psi|.

Per trial it prints the stop reason, the outages (runs of ticks with an estimate older
than 2 frame periods, from 0.2 s long) with the largest true errors during and in the
second after them, the frames gated / re-acquired and when, and where the objectives'
last 10 s were missed.

Run: .venv/bin/python bench/camera_trials.py studies/vision_burst.yaml 21 23 30
(the ideal pole's trials only)
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from hoop_core.control.tick import ControlTick
from hoop_core.sweep.criteria import failures
from hoop_core.sweep.spec import load_spec
from hoop_core.sweep.trial import _ideal, draw  # noqa: PLC2701 (the trial's own run)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec", type=Path)
    parser.add_argument("trials", type=int, nargs="+")
    parser.add_argument("--min-outage", type=float, default=0.2, help="[s]")
    args = parser.parse_args()
    spec = load_spec(args.spec)
    log: list[tuple] = []
    step = ControlTick.step

    def observed(self: ControlTick, k: int, q_p: np.ndarray, qp_dot: np.ndarray):
        result = step(self, k, q_p, qp_dot)
        core = self.estimator.core
        e = result.estimate
        std = (np.full(7, np.nan) if e is None else np.sqrt(np.diag(e.covariance)))
        log.append((k * self.control_period, math.inf if e is None else e.age,
                    e is not None and e.degraded, core.counters.gated,
                    core.counters.reacquired, std, None if e is None else
                    np.concatenate([e.q_c, e.nu_h])))
        return result

    ControlTick.step = observed  # this process only: the observer around the one tick
    for trial in args.trials:
        log.clear()
        run, summary, targets = _ideal(spec, draw(spec, trial))
        print(f"== trial {trial}: {run.stop_reason}; {'; '.join(failures(summary)) or 'meets'}")
        n = min(len(log), len(run.t))  # a stopped run has no row for its last tick
        t = np.array([r[0] for r in log[:n]])
        age = np.array([r[1] for r in log[:n]])
        degraded = np.array([r[2] for r in log[:n]])
        gated = np.array([r[3] for r in log[:n]])
        reacquired = np.array([r[4] for r in log[:n]])
        std = np.array([r[5] for r in log[:n]])
        err = np.abs(run.nu[:n, 0] - targets["gamma_dot_d"])
        psi = np.abs(run.q[:n, 1])
        est_err = np.array(run.extra["hoop_estimate_error"], dtype=float).reshape(-1, 7)[:n]
        print(f"  degraded ticks {int(degraded.sum())}; gated {int(gated[-1])}"
              + (f" (first at t = {t[np.argmax(gated > 0)]:.3f} s)" if gated[-1] else ""))
        if reacquired[-1]:
            times = t[np.flatnonzero(np.diff(reacquired)) + 1]
            print(f"  re-acquired at t = {', '.join(f'{x:.3f}' for x in times)} s")
        lost = age > 2 * 0.02 + 1e-9
        edges = np.flatnonzero(np.diff(np.concatenate([[0], lost.astype(int), [0]])))
        for begin, end in zip(edges[::2], edges[1::2], strict=True):
            length = age[end - 1]
            if length < args.min_outage:
                continue
            after = slice(begin, min(n, end + 200))
            print(f"  outage from {t[begin] - 0.04:6.3f} s, {length:.3f} s: claimed std / "
                  f"error at its end: gamma_dot {std[end - 1, 5]:.1e} / "
                  f"{est_err[end - 1, 5]:+.1e}, psi {std[end - 1, 1]:.1e} / "
                  f"{est_err[end - 1, 1]:+.1e}, z_o {std[end - 1, 2]:.1e} / "
                  f"{est_err[end - 1, 2]:+.1e}; degraded {bool(degraded[begin:end].any())}; "
                  f"true max to +1 s: |gamma_dot err| {err[after].max():.4f}, |psi| "
                  f"{psi[after].max():.4f}")
        tail = t >= t[-1] - 10.0
        if tail.any():
            i = np.flatnonzero(tail)[np.argmax(err[tail])]
            print(f"  last 10 s: |gamma_dot err| max {err[i]:.4f} at {t[i]:.3f} s; |psi| max "
                  f"{psi[tail].max():.4f}")


if __name__ == "__main__":
    main()
