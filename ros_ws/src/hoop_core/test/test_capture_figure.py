"""The capture figure (hoop_core.report.capture_figure): written for a run with or without
its contact series, the whole run or its first seconds; a run without rows is refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hoop_core.integrate import Trajectory
from hoop_core.report.capture import capture_verdict
from hoop_core.report.capture_figure import first_rows, plot_capture


def synthetic_run(n: int = 2001, period: float = 0.005) -> Trajectory:
    """A 10 s run settling onto z_od 0.3 m, gamma_dot_d 1 rad/s, with contact series."""
    t = np.arange(n) * period
    q = np.zeros((n, 9))
    q[:, 2] = 0.3 - 0.01 * np.exp(-t)
    q[:, 1] = 0.02 * np.exp(-t) * np.cos(20 * t)
    nu = np.zeros((n, 6))
    nu[:, 0] = 1.0 + 0.1 * np.exp(-t)
    extra = {"contact_normal": 7.0 + np.sin(t), "contact_friction_ratio": 0.1 + 0 * t,
             "wall_time": np.array(1.0)}
    return Trajectory(t=t, q=q, nu=nu, u=np.zeros((n, 4)), extra=extra)


def test_the_figure_of_a_run_and_of_its_transient(tmp_path):
    run = synthetic_run()
    verdict = capture_verdict(run, 10.0, 0.3, 1.0)
    whole = plot_capture(run, tmp_path / "c.png", 1.0, 0.3, verdict, law_start=0.03)
    first = plot_capture(run, tmp_path / "t.png", 1.0, 0.3, verdict, until=2.0, title="x")
    assert whole.stat().st_size > 10_000 and first.stat().st_size > 10_000
    part = first_rows(run, 2.0)
    assert part.t[-1] == pytest.approx(2.0) and part.q.shape == (401, 9)
    assert part.extra["contact_normal"].shape == (401,) and "wall_time" not in part.extra
    del run.extra["contact_friction_ratio"]  # a run that did not record it
    assert plot_capture(run, tmp_path / "n.png", 1.0, 0.3, verdict, law_start=math.nan).is_file()


def test_a_run_without_rows_has_no_figure(tmp_path):
    run = synthetic_run(0)
    with pytest.raises(ValueError, match="no rows"):
        plot_capture(run, tmp_path / "c.png", 1.0, 0.3, {"captured": False})
