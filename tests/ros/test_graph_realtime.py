"""The graph in realtime mode (a short run): paced to the wall clock, it reports the tick
timing and the held and late commands; until the first held command the plant follows
exactly the offline (lockstep) trajectory."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hoop_bringup.run_data import GraphRun
from hoop_core.closed_loop import LoopTiming, run_closed_loop
from hoop_core.scenario import initial_state

DURATION = 3.0
T = 0.005
pytestmark = [pytest.mark.slow, pytest.mark.wallclock]


def test_realtime_run_reports_timing_and_matches_lockstep_until_a_held_command(
        tmp_path, launch, paper_reference):
    result = launch(tmp_path / "run", "--duration", str(DURATION), "--mode", "realtime",
                    "--estimator", "truth_samples")  # the offline loop's
    assert result.returncode == 0, result.stdout + result.stderr
    summary = result.summary
    assert summary["stop_reason"] == "completed" and summary["mode"] == "realtime"
    n_ticks = round(DURATION / T)
    assert summary["timer_periods"] == n_ticks
    for key in ("tick_jitter_ms_p1", "tick_jitter_ms_p50", "tick_jitter_ms_p99"):
        assert math.isfinite(summary[key])
    assert 0 <= summary["late_commands"] <= summary["held_ticks"] <= n_ticks
    assert summary["missed_ticks"] >= 0
    # Paced to the wall clock (loose: the test machine may be loaded).
    assert 0.5 < summary["realtime_factor"] < 1.05
    assert 2.0 < summary["wall_time"]

    model, make_controller = paper_reference
    run = GraphRun.read(result.bag, model, T, with_contact=False).trajectory
    offline = run_closed_loop(model, make_controller(), *initial_state(model), DURATION,
                              LoopTiming(), record_contact=False)
    held = summary["first_held_time"]
    # The state at t_k + T is the first one that a held command can change.
    same = run.t <= (DURATION if held < 0 else held) + 1e-9
    assert same.sum() >= 1
    assert np.array_equal(run.q[same], offline.q[: same.sum()])
    assert np.array_equal(run.nu[same], offline.nu[: same.sum()])
